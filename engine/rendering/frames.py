"""Rendering a character's frames offscreen, one image and one set of timings per frame."""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from engine.rendering.character_view import CharacterView
from engine.rendering.offscreen import Offscreen
from engine.skinning import SkinnedGameObject


def render_frames(character: SkinnedGameObject, view: CharacterView, size: tuple[int, int], frames: int,
                  fps: float) -> Iterator[tuple[np.ndarray, dict[str, float]]]:
    """Yield (H,W,3) images of ``frames`` frames ``1/fps`` s apart, with the frame's timings in ms."""
    target = Offscreen(*size)
    view.camera.aspect = size[0] / size[1]
    for i in range(frames):
        if i:
            character.update(1.0 / fps)
        target.bind()
        start = time.perf_counter()
        character.draw()
        total = (time.perf_counter() - start) * 1000
        yield target.read(), {"total_ms": total, "skin_ms": character.stats["skin_ms"], **view.timing}
