"""The peers' own crowds for ``bench --crowd-max --peer NAME``, each in a child process on the sample character
exported as GLB (the same mesh, skeleton and clips): raylib's N models each ``UpdateModelAnimation``, Panda3D's N
Actors posed and CPU-skinned (``animate_vertices``). A peer that is not installed is reported as such (None)."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

MODULES = {"raylib": ("pyray", "engine.cli.raylib_peer", "pip install -e '.[bench]'"),
           "panda3d": ("panda3d", "engine.cli.panda3d_peer", "pip install panda3d panda3d-gltf")}


def peer_crowds(names: list[str], data, frames: int, limit: int = 4096) -> dict[str, dict]:
    """``{name: {"crowd_max": N or None, "ms": ..., "note": ...}}`` for each peer asked for, its search up to
    ``limit`` characters."""
    if not names:
        return {}
    from engine.convert.gltf_writer import export_glb
    out = {}
    with tempfile.TemporaryDirectory() as folder:
        model = Path(folder) / "sample.glb"
        export_glb(data, model, "sample")
        for name in names:
            module, entry, install = MODULES[name]
            if importlib.util.find_spec(module) is None:
                out[name] = {"crowd_max": None, "note": f"{name} is not installed ({install})"}
                continue
            command = [sys.executable, "-m", entry, str(model), "--crowd-max", "--frames", str(frames),
                       "--limit", str(limit)]
            if name == "raylib" and not os.environ.get("DISPLAY"):
                if shutil.which("xvfb-run") is None:
                    out[name] = {"crowd_max": None, "note": "no display and no xvfb-run for raylib's window"}
                    continue
                command = ["xvfb-run", "-a", *command]
            try:
                run = subprocess.run(command, capture_output=True, text=True, timeout=900)
                result = json.loads(run.stdout.strip().splitlines()[-1])
            except (subprocess.TimeoutExpired, json.JSONDecodeError, IndexError, OSError) as exc:
                out[name] = {"crowd_max": None, "note": f"{name} did not run ({type(exc).__name__})"}
                continue
            out[name] = result if "error" not in result else {"crowd_max": None, "note": result["error"]}
    return out
