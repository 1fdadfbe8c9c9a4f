"""``PlaybackBatch``: the clocks of many playbacks (one row each) advanced in one numpy step.

A :class:`~engine.animation.playback.Playback` bound to a row reads and writes it (time, speed, loop, pause);
the batch also keeps each row's Animator clock. :meth:`PlaybackBatch.advance` is :meth:`Playback.advance
<engine.animation.playback.Playback.advance>` in interpolated mode and :meth:`Animator.update
<engine.animation.animator.Animator.update>`'s clock, for every row at once, in the same floating-point steps (so a
row gives, bit for bit, what its playback gives alone).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

FIELDS = {"time": np.float64, "speed": np.float64, "loop": np.bool_, "playing": np.bool_, "fps": np.float64,
          "frames": np.float64, "clock": np.float64}


class PlaybackBatch:
    """Arrays of ``n`` rows: ``time`` (s), ``speed``, ``loop``, ``playing``, the clip's ``fps`` and ``frames``, and
    ``clock`` (the Animator's time). ``on_change(row)`` hears of a bound playback whose mode changed."""

    def __init__(self, n: int = 0):
        self.on_change: Callable[[int], None] | None = None
        for name, kind in FIELDS.items():
            setattr(self, name, np.zeros(n, kind))

    def __len__(self) -> int:
        return len(self.time)

    def resize(self, n: int) -> None:
        """``n`` rows, the first ones keeping their values (bound playbacks read the new arrays)."""
        for name, kind in FIELDS.items():
            old = getattr(self, name)
            new = np.zeros(n, kind)
            keep = min(n, len(old))
            new[:keep] = old[:keep]
            setattr(self, name, new)

    def changed(self, row: int) -> None:
        if self.on_change is not None:
            self.on_change(row)

    def advance(self, dt: float, rows: np.ndarray) -> None:
        """Every row where ``rows`` (a bool mask): its clock by ``dt``, and, if playing, its time by ``dt * speed``,
        wrapped (loop) or clamped to the last frame, as one interpolated playback advances."""
        self.clock[rows] += dt
        moving = np.flatnonzero(rows & self.playing)
        if not len(moving):
            return
        frames, fps = self.frames[moving], self.fps[moving]
        time = self.time[moving] + dt * self.speed[moving]
        wrapped = np.remainder(time, frames / fps)
        clamped = np.minimum(np.maximum(time, 0.0), (frames - 1.0) / fps)
        self.time[moving] = np.where(self.loop[moving], wrapped, clamped)
