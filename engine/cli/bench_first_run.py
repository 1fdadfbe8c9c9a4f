"""``bench --only first-run``: each one-off command's first run after an install, as a newcomer meets it.

Each command runs in a child process with an empty compile cache (``NUMBA_CACHE_DIR`` a new folder) and the compile
notice on (as on a terminal), on the shared files where they are here (``../shared`` or ``SKINNING_SHARED``), else on
the sample's. The table gives when its first line came, when it ended, its exit code and its first words: how long a
newcomer waits in silence, and how long the first run takes.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from engine.cli.shared_files import ROOT, shared_folder


def commands(out: Path) -> dict[str, list[str]]:
    """The one-off commands (``python -m engine`` arguments) on the shared files, or the sample's where those are not
    here."""
    shared = shared_folder()
    assets = ROOT / "assets"
    fbx, gltf, htr = (shared / "fbx" / "maya_kenney_character_7700_binary.fbx", shared / "gltf" / "greenman.glb",
                      shared / "lab" / "jab.HTR")
    sample = [str(assets / "guy.obj"), "--weights", str(assets / "guy_weights.xml"), "--htr",
              str(assets / "guy_jab.htr")]
    if not gltf.exists():
        from engine.convert.gltf_writer import export_glb
        from engine.skinning.sample import load_sample
        gltf = export_glb(load_sample().data, out / "guy.glb", "guy")
    model = fbx if fbx.exists() else gltf
    return {
        "convert (FBX)" if fbx.exists() else "convert (glTF)": ["convert", str(model), "--out", str(out / "convert")],
        "convert (glTF)": ["convert", str(gltf), "--out", str(out / "gltf")],
        "pose": ["pose", "--fbx" if model == fbx else "--gltf", str(model), "--frame", "4", "--out", str(out / "p.obj")],
        "validate": ["validate", "--obj", *sample],
        "export": ["export", str(assets / "guy.obj"), "--gltf", str(out / "guy_export.glb")],
        "retarget": ["retarget", str(htr if htr.exists() else assets / "guy_walk.htr"), "--to",
                     str(assets / "guy_idle.htr"), "--out", str(out / "retargeted.htr")],
        "weights": ["weights", str(gltf), "--out", str(out / "weights.xml")],
    }


def first_run(arguments: list[str]) -> dict:
    """One command's first run: seconds to its first line and to its end, its exit code, its first line."""
    with tempfile.TemporaryDirectory(prefix="first_run_cache_") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "SKINNING_COMPILE_NOTICE": "1", "PYTHONUNBUFFERED": "1"}
        command = arguments if arguments[0] == sys.executable else [sys.executable, "-m", "engine", *arguments]
        start = time.perf_counter()
        with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                              cwd=ROOT) as process:
            first = process.stdout.readline()
            said = time.perf_counter() - start
            process.stdout.read()
            process.wait()
        return {"first_line_s": said, "total_s": time.perf_counter() - start, "code": process.returncode,
                "first_line": first.strip()}


def run_first_runs(chosen: dict[str, list[str]] | None = None) -> dict[str, dict]:
    """Print the table (``chosen``: name → arguments, by default :func:`commands`); returns its rows."""
    with tempfile.TemporaryDirectory(prefix="first_run_out_") as folder:
        table = chosen if chosen is not None else commands(Path(folder))
        print("first runs after an install: an empty compile cache, the compile notice on (as on a terminal)\n")
        header = f"{'command':<16} | {'first line s':>12} | {'done s':>7} | {'exit':>4} | first words"
        print(header)
        print("-" * len(header))
        rows = {}
        for name, arguments in table.items():
            row = rows[name] = first_run(arguments)
            print(f"{name:<16} | {row['first_line_s']:>12.2f} | {row['total_s']:>7.2f} | {row['code']:>4} | "
                  f"{row['first_line'][:60]}")
        print()
    return rows
