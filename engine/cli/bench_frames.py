"""Benchmarks of whole frames (update + skinning + upload): beside raylib, crowds, and scaling tables."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from engine.cli.frame_cost import Uploader, median_frame_ms, path_costs
from engine.errors import EngineError
from engine.skinning import SkinnedGameObject
from engine.skinning.skinned_game_object import SKINNING_PATHS

PEER_ROUNDS = 5  # beside raylib: each path (and raylib) is timed this many times, the best median kept


def label(path: str) -> str:
    """A path's name in the tables: the gpu path's figure is its CPU side (the pose and palette upload)."""
    return "gpu CPU side" if path == "gpu" else path


def raylib_ms(model: Path, clip: int, frames: int) -> tuple[float | None, str]:
    """raylib's median ``UpdateModelAnimation`` time on ``model`` in a child process, or None and why not."""
    if importlib.util.find_spec("pyray") is None:
        return None, "raylib is not installed (pip install -e '.[bench]'): its column is left empty"
    command = [sys.executable, "-m", "engine.cli.raylib_peer", str(model), "--clip", str(clip), "--frames", str(frames),
               "--rounds", str(PEER_ROUNDS)]
    if not os.environ.get("DISPLAY"):
        if shutil.which("xvfb-run") is None:
            return None, "no display and no xvfb-run (apt-get install xvfb) for raylib's window: its column is left empty"
        command = ["xvfb-run", "-a", *command]
    try:
        run = subprocess.run(command, capture_output=True, text=True, timeout=300)
        result = json.loads(run.stdout.strip().splitlines()[-1])
    except (subprocess.TimeoutExpired, json.JSONDecodeError, IndexError, OSError) as exc:
        return None, f"raylib did not run on {model} ({type(exc).__name__}): its column is left empty"
    if "error" in result:
        return None, result["error"]
    return result["median_ms"], f"raylib {result['vertices']:,} vertices, {result['bones']} bones"


def run_peer(args) -> None:
    from engine.convert.gltf import load_gltf_character
    from engine.rendering.context import headless_context

    if not args.model:
        raise EngineError("bench --peer raylib needs MODEL.glb")
    model = Path(args.model)
    first = load_gltf_character(model)
    if not 0 <= args.clip < len(first.clips):
        raise EngineError(f"{model}: --clip {args.clip} is outside 0..{len(first.clips) - 1}")
    window = headless_context()
    ms, ms_dq = (path_costs(lambda: SkinnedGameObject.instance(first.data, first.name), args.frames, args.clip, method,
                            PEER_ROUNDS) for method in ("linear", "dq"))
    draw_ms, renderer = gpu_draw_ms(first, args.clip, min(args.frames, 60))
    window.close()
    peer, note = raylib_ms(model, args.clip, args.frames)
    vertices, joints = first.data.drawn, len(first.joints)
    if args.json:
        print(json.dumps({"model": str(model), "vertices": vertices, "joints": joints, "raylib_ms": peer, "ms": ms,
                          "ms_dq": ms_dq, "gpu_draw_ms": draw_ms, "renderer": renderer}))
        return
    print(f"{model.name}: {vertices:,} vertices, {joints} joints, clip {first.clips[args.clip].name!r}; best of "
          f"{PEER_ROUNDS} medians of {args.frames} frames of update(1/60) + skinning + upload ({note})")
    print(f"{'path':<16} | {'ms/frame':>9} | {'raylib ms':>9} | {'ratio':>6} | {'vs linear':>9}")
    print("-" * 61)
    for suffix, table in (("", ms), (" dq", ms_dq)):  # the dual-quaternion rows: the same path, the other method
        for path in SKINNING_PATHS:
            ratio = f"{table[path] / peer:>5.2f}x" if peer else "     -"
            versus = f"{table[path] / ms[path]:>8.2f}x"
            print(f"{label(path) + suffix:<16} | {table[path]:>9.3f} | {peer if peer else float('nan'):>9.3f} | {ratio} | "
                  f"{versus}")
    print(f"{'gpu draw':<16} | {draw_ms:>9.3f} | {'':>9} | {'':>6} |")
    print(f"(gpu CPU side: the pose and the palette upload; the skinning is the vertex shader's, in 'gpu draw': one draw "
          f"of the character at {DRAW_SIZE[0]}x{DRAW_SIZE[1]} to glFinish, on {renderer})")
    print()


DRAW_SIZE = (320, 240)


def gpu_draw_ms(character, clip: int, frames: int) -> tuple[float, str]:
    """Median ms of one gpu-path draw of ``character`` (its vertex shader skinning, rasterising, up to glFinish),
    offscreen at DRAW_SIZE, and the GL renderer that ran it (llvmpipe is the CPU)."""
    from pyglet.gl import gl_info

    from engine.rendering.character_view import CharacterView
    from engine.rendering.frames import render_frames

    character = SkinnedGameObject.instance(character.data, character.name)
    character.animator.set_clip(clip)
    view = CharacterView(character, None, gpu=True)
    character.skinning_path = "gpu"
    times = [t["draw_ms"] for _, t in render_frames(character, view, DRAW_SIZE, frames + 1, 60.0)][1:]
    return float(np.median(times)), gl_info.get_renderer()


def run_crowd(count: int, frames: int) -> None:
    """``count`` sample characters on one shared SkinData, each with its own clip, phase and vertex buffer."""
    from engine.rendering.context import headless_context
    from engine.skinning.sample import load_sample

    window = headless_context()
    from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer  # pyglet's GL, once headless is chosen
    template = load_sample()
    print(f"crowd of {count} sample characters ({template.data.drawn:,} vertices, {len(template.joints)} joints each), "
          f"median of {frames} frames of update + skinning + upload for all of them")
    print(f"{'path':<12} | {'ms/frame':>9} | {'ms each':>8}")
    print("-" * 35)
    for path in SKINNING_PATHS:
        crowd = [SkinnedGameObject.instance(template.data, f"npc{i}") for i in range(count)]
        shared = GpuMeshRenderer(crowd[0]) if path == "gpu" else None
        uploaders = []
        for i, character in enumerate(crowd):
            character.animator.set_clip(i)
            character.animator.seek(seconds=(0.37 * i) % character.animator.current.duration)
            uploaders.append(Uploader(character, path, shared))
        ms = median_frame_ms(uploaders, frames)
        print(f"{label(path):<12} | {ms:>9.3f} | {ms / count:>8.3f}")
    window.close()
    print("(the largest crowd within a frame is searched for, not extrapolated from this: bench --crowd-max)")
    print()


def run_scaling(vertex_counts: list[int], joint_counts: list[int], frames: int) -> None:
    """The synthetic mesh at each vertex count (41 joints), then at 10,000 vertices with each joint count."""
    from engine.cli.bench import JOINTS, synthetic_character
    from engine.rendering.context import headless_context

    window = headless_context()
    frames = min(frames, 60)
    print(f"ms per frame (update + skinning + upload, median of {frames}) against size; 4 influences per vertex")
    print(f"{'vertices':>9} | {'joints':>6} | " + " | ".join(f"{label(p):>12}" for p in SKINNING_PATHS))
    print("-" * 60)
    cases = [(v, JOINTS) for v in vertex_counts] + [(10_000, j) for j in joint_counts]
    for vertices, joints in cases:
        base = synthetic_character(vertices, joints=joints)
        ms = path_costs(lambda base=base: SkinnedGameObject.instance(base.data), frames)
        print(f"{vertices:>9,} | {joints:>6} | " + " | ".join(f"{ms[p]:>12.3f}" for p in SKINNING_PATHS))
    window.close()
    print()
