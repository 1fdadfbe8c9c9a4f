"""``bench --only morphs``: what active morph targets cost a frame, on the palette path and the gpu path's CPU side.

The sample character walking, with 0 and ``counts`` morph targets, each a local shape (a face's or a muscle's: the skin
within ``radius`` cm of a point, about 3% of the mesh), every weight animated by the walk's weight tracks and changing
every frame (the worst case: the deltas are added again each frame). A frame is the character's update and
draw; on the gpu path also the palette and morph weights handed to GL (headless), since there the shader adds the
deltas.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from engine.cli.timing import best_time
from engine.formats.morph_targets import MorphShape, MorphTargets


def local_shapes(positions: np.ndarray, count: int, radius: float = 12.0, seed: int = 0) -> MorphTargets:
    """``count`` shapes, each a smooth bump on the v lines within ``radius`` of a random point of the mesh."""
    rng = np.random.default_rng(seed)
    shapes = []
    for k in range(count):
        centre = positions[rng.integers(len(positions))]
        distance = np.linalg.norm(positions - centre, axis=1)
        near = np.flatnonzero(distance < radius)
        bump = np.exp(-(distance[near] / radius) ** 2 * 3.0)[:, None]
        shapes.append(MorphShape(k, 1.0, near, bump * rng.normal(0.0, 2.0, 3)))
    return MorphTargets([f"target{k}" for k in range(count)], shapes)


def morph_character(count: int):
    """The sample with ``count`` local morph targets whose weights its walk animates (none: its own data)."""
    from engine.formats.weights import read_weights
    from engine.skinning import SkinData, SkinnedGameObject
    from engine.skinning.sample import SAMPLE, load_sample
    guy = load_sample()
    if not count:
        return guy
    targets = local_shapes(guy.bind_mesh.positions, count)
    clips = []
    for c in guy.clips:
        t = np.arange(c.num_frames)[:, None] / c.fps
        weights = 0.5 + 0.5 * np.sin(t * 6.0 + np.linspace(0.0, np.pi, count)[None])  # (every frame, every target)
        clips.append(replace(c, morph_names=list(targets.names), morph_weights=weights))
    data = SkinData.build(guy.bind_mesh, read_weights(SAMPLE["weights"]), guy.skeleton, clips, morphs=targets)
    return SkinnedGameObject.instance(data, f"guy with {count} morph targets")


def frame_runner(character, path: str, renderer=None):
    """One frame of ``character`` on ``path``: the update (the walk and its weights) and draw (and the gpu path's
    uploads), run once here (compiled, laid out)."""
    character.skinning_path = path
    character.animator.set_clip("guy_walk")

    def run_frame() -> None:
        character.update(1 / 60)
        character.draw()
        if renderer is not None:
            renderer.upload_palette(character)

    run_frame()
    return run_frame


ROUNDS = 40  # each row is timed in this many bursts, taken in turn with the other rows'


def run_morphs(counts: list[int], repeat: int = 200) -> dict[tuple[str, int], float]:
    """Print the table; returns seconds per frame (the best) by (path, targets). The rows' frames are timed in
    turns of ``repeat`` frames (:data:`ROUNDS` turns each), so that a slow spell of the machine falls on every row
    alike rather than on one."""
    from engine.rendering.context import headless_context
    window = headless_context()
    from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
    print(f"morph targets: the sample ({morph_character(0).data.vertex_count:,} GPU vertices), every weight changing "
          f"every frame, best of {ROUNDS} x {repeat} frames, the rows in turn")
    print("palette: update + draw (each run of the blend morphed where it is read); gpu: the CPU side only (update, draw,")
    print("the palette and the active weights handed to GL), the shader adds the deltas\n")
    runners, renderers = {}, []
    for path in ("palette", "gpu"):
        for count in [0, *counts]:
            character = morph_character(count)
            renderer = GpuMeshRenderer(character) if path == "gpu" else None
            if renderer is not None:
                renderers.append(renderer)
            runners[(path, count)] = frame_runner(character, path, renderer)
    results = dict.fromkeys(runners, float("inf"))
    for _ in range(ROUNDS):
        for key, run_frame in runners.items():
            results[key] = min(results[key], best_time(run_frame, repeat, warmup=False))
    header = f"{'path':<22} | {'targets':>7} | {'ms/frame':>9} | {'vs none':>8}"
    print(header)
    print("-" * len(header))
    for (path, count), seconds in results.items():
        label = "palette" if path == "palette" else "gpu path's CPU side"
        print(f"{label:<22} | {count:>7} | {seconds * 1000:>9.3f} | {seconds / results[(path, 0)]:>7.2f}x")
    print()
    for renderer in renderers:
        renderer.release()
    window.close()
    return results
