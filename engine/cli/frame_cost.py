"""The per-frame cost the benchmarks compare: ``update(dt)`` + skinning + the one upload, per path.

``tree`` and ``palette`` upload the skinned interleaved vertex array into the character's vertex
buffer (``glBufferSubData``); ``gpu`` computes the pose and uploads the joint palette (uniforms).
Nothing is drawn. Needs a current GL context (:func:`engine.rendering.context.headless_context`).
"""

from __future__ import annotations

import time

import numpy as np

from engine.skinning import SkinnedGameObject
from engine.skinning.skinned_game_object import SKINNING_PATHS

DT = 1.0 / 60.0


class Uploader:
    """One character's GPU side for the benchmark: its own vertex buffer, or the GPU-skinning palette."""

    def __init__(self, character: SkinnedGameObject, path: str, gpu_renderer=None):
        from pyglet import gl

        from engine.rendering.gl_utils import BufferUpload, buffer

        self.character, self.path = character, path
        character.skinning_path = path
        character.mesh_listeners.clear()
        if path == "gpu":
            from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
            self.renderer = gpu_renderer or GpuMeshRenderer(character)
        else:
            character.mesh_listeners.append(BufferUpload(gl.GL_ARRAY_BUFFER, buffer(gl.GL_ARRAY_BUFFER, character.vertices)))

    def frame(self) -> None:
        character = self.character
        character.update(DT)
        character.draw()
        if self.path == "gpu":
            self.renderer.program.use()
            self.renderer.upload_palette(character)


def median_frame_ms(uploaders: list[Uploader], frames: int) -> float:
    """Median wall time (ms) of one frame of every uploader, after a few untimed frames."""
    for _ in range(5):
        for u in uploaders:
            u.frame()
    times = np.empty(frames)
    for i in range(frames):
        start = time.perf_counter()
        for u in uploaders:
            u.frame()
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1000)


def path_costs(make_character, frames: int, clip: int = 0, method: str = "linear", rounds: int = 1) -> dict[str, float]:
    """Median ms per frame for each path (``method``: linear or dq), each on a fresh character. With ``rounds``, the
    paths take turns that many times and each keeps its best median (a slower spell of the machine then does not
    land on one path only)."""
    uploaders = {}
    for path in SKINNING_PATHS:
        character = make_character()
        character.animator.set_clip(clip)
        character.skinning_method = method
        uploaders[path] = Uploader(character, path)
    best = dict.fromkeys(SKINNING_PATHS, float("inf"))
    for _ in range(rounds):
        for path, uploader in uploaders.items():
            best[path] = min(best[path], median_frame_ms([uploader], frames))
    return best
