"""``bench --scene-max``: the largest number of NPCs the playable scene holds in one 60 Hz frame, on each path.

The scene is the sample scene (or ``--scene FILE``) with N NPCs in its first crowd, everything on: locomotion blend
spaces, the upper-body layer, look-at, foot IK, collision and steering. Its frame (:mod:`engine.gameplay.frame_budget`)
is one fixed step and the skinning and upload: on the gpu path, its CPU side (pose and palette upload; the vertex
shader skins). The NPCs first walk for ``WARM_UP`` s, so that the frames timed are of a scene in motion; then the best of
``REPEATS`` medians of ``--frames`` frames (at most 30) is kept. The largest
N whose median frame is within 16.7 ms is found as ``--crowd-max`` finds its crowds, and raylib's own crowd
(``--peer raylib``) is measured in the same run. Beside it, the frame's parts by system at ``--scene-counts`` NPCs
(8, 100 and 1,000).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from engine.errors import EngineError
from engine.gameplay.frame_budget import budget_table, medians, step_frame

WARM_UP = 2.0  # s of the scene played before frames are timed
REPEATS = 3  # medians of frames taken one after the other: the best is kept
SAMPLE_SCENE = Path(__file__).resolve().parents[2] / "game" / "scenes" / "sample.toml"  # the demo's, as data


def default_scene() -> Path:
    if not SAMPLE_SCENE.is_file():
        raise EngineError(f"the sample scene is not at {SAMPLE_SCENE} (an install without the game): give --scene FILE")
    return SAMPLE_SCENE


def scene_frames(scene_file, npcs: int, path: str, frames: int, repeats: int = REPEATS) -> dict[str, float]:
    """The median parts of ``frames`` frames of the scene with ``npcs`` NPCs on ``path``, after the warm-up; the best
    of ``repeats`` such medians, one after the other (this machine's speed moves by half from one second to the
    next). A scene already three budgets over after a few frames stops there."""
    from engine.gameplay.input import parse_script
    from engine.gameplay.playable import attach_view, build_scene

    game = build_scene(scene_file or default_scene(), npcs=npcs, script=parse_script("hold W 3; hold D 1; hold W 30"),
                       path=path)
    view = attach_view(game)
    renderers = view.palette_uploaders() if path == "gpu" else None
    if renderers:
        renderers[0].program.use()  # (their uniforms go to the program they share)
    warm, chunks = int(WARM_UP * 60), []
    for k in range(warm):
        parts = step_frame(game, renderers)
        if k >= 5 and parts["frame"] > 3 * 1000 / 60:  # far over the budget already: no need to wait
            chunks.append([parts] + [step_frame(game, renderers) for _ in range(2)])
            break
    else:
        chunks = [[step_frame(game, renderers) for _ in range(frames)] for _ in range(repeats)]
    view.release()
    return min((medians(chunk) for chunk in chunks), key=lambda parts: parts["frame"])


def scene_max(scene_file, path: str, frames: int, limit: int = 4000) -> tuple[int, float]:
    from engine.cli.crowd_search import largest_within

    def measured(n: int) -> float:
        ms = scene_frames(scene_file, n, path, frames)["frame"]
        print(f"  {path}: {n:,} NPCs, {ms:.1f} ms a frame", file=sys.stderr, flush=True)
        return ms
    return largest_within(measured, start=8, limit=limit)


def run_scene_max(args) -> None:
    from engine.cli.bench_peers import peer_crowds
    from engine.rendering.context import headless_context
    from engine.skinning.sample import load_sample

    window = headless_context()
    frames = max(5, min(args.frames, 30))
    found = {path: scene_max(args.scene, path, frames) for path in ("palette", "gpu")}
    table = {f"{n:,} NPCs": scene_frames(args.scene, n, "palette", frames) for n in args.scene_counts}
    gpu_table = {f"{n:,} NPCs": scene_frames(args.scene, n, "gpu", frames) for n in args.scene_counts}
    window.close()
    peers = peer_crowds(args.peer or [], load_sample().data, frames)
    result = {"scene_max": {p: n for p, (n, _) in found.items()},
              "ms_at_max": {p: round(ms, 3) for p, (_, ms) in found.items()},
              "peers": {name: value["crowd_max"] for name, value in peers.items()},
              "peer_notes": {name: value.get("note", "") for name, value in peers.items()},
              "parts_ms": {"palette": {k: {p: round(v, 3) for p, v in c.items()} for k, c in table.items()},
                           "gpu": {k: {p: round(v, 3) for p, v in c.items()} for k, c in gpu_table.items()}}}
    if args.json:
        print(json.dumps(result))
        return
    print("the playable scene with N NPCs (locomotion, layers, look-at, foot IK, collision, steering): the largest N "
          "whose median frame is within 16.7 ms")
    for path, (n, ms) in found.items():
        label = "gpu (CPU side)" if path == "gpu" else path
        print(f"{label:<15} | {n:>6,} NPCs | {ms:6.2f} ms")
    for name, value in peers.items():
        n = value["crowd_max"]
        print(f"{name + ' crowd':<15} | {n if n is not None else '-':>6} chars | {value.get('note', '')}")
    for label, columns in (("palette path", table), ("gpu path, CPU side", gpu_table)):
        print(f"\n{label}:")
        print(budget_table(columns))
