"""A 1D blend space: clips placed along one parameter (idle 0, walk, run by speed), phase-synchronised.

All clips share one normalised phase (0 to 1 over a cycle): the two neighbours of the parameter are sampled
at the same phase and blended, and the phase advances at the blended cycle rate, so walk and run put
their feet down together and blending them never makes the feet stutter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.animation.clip import AnimationClip
from engine.animation.pose import Pose


@dataclass
class BlendPoint:
    name: str
    clip: AnimationClip
    value: float

    @property
    def duration(self) -> float:
        return self.clip.num_frames / self.clip.fps


class BlendSpace1D:
    """Clips at increasing parameter values; :meth:`weights` says how much of each shows at a value."""

    def __init__(self, points: list[BlendPoint]):
        if not points:
            raise ValueError("a blend space needs at least one clip")
        self.points = sorted(points, key=lambda p: p.value)
        self.values = np.array([p.value for p in self.points])
        if (np.diff(self.values) <= 0).any():
            raise ValueError("the blend space's clips need distinct parameter values")
        self._phase = 0.0
        self._kept: tuple | None = None  # (array, row) where a batch keeps the phase while it steps this space
        self._scratch: Pose | None = None

    @property
    def phase(self) -> float:
        """How far through its cycle it is (0 to 1): its own, or a batch's row while a batch steps it."""
        kept = self._kept
        return self._phase if kept is None else float(kept[0][kept[1]])

    @phase.setter
    def phase(self, value: float) -> None:
        kept = self._kept
        if kept is None:
            self._phase = value
        else:
            kept[0][kept[1]] = value

    def keep_phase_in(self, array, row: int) -> None:
        """Keep the phase in ``array[row]`` (a batch's), from now on."""
        phase = self.phase
        self._kept = (array, row)
        array[row] = phase

    def keep_phase_here(self) -> None:
        """The phase back in this object, as the batch's row has it."""
        self._phase, self._kept = self.phase, None

    def neighbours(self, x: float) -> tuple[int, int, float]:
        """The two points around ``x`` and how far from the first to the second (clamped at the ends)."""
        if len(self.points) == 1 or x <= self.values[0]:
            return 0, 0, 0.0
        if x >= self.values[-1]:
            last = len(self.points) - 1
            return last, last, 0.0
        b = int(np.searchsorted(self.values, x, side="right"))
        a = b - 1
        return a, b, float((x - self.values[a]) / (self.values[b] - self.values[a]))

    def weights(self, x: float) -> dict[str, float]:
        a, b, t = self.neighbours(x)
        out = {p.name: 0.0 for p in self.points}
        out[self.points[a].name] += 1.0 - t
        out[self.points[b].name] += t
        return out

    def cycle_duration(self, x: float) -> float:
        """Seconds per cycle at ``x``: the neighbours' durations blended (the slowest stepping clip below it)."""
        a, b, t = self.neighbours(x)
        da, db = self.points[a].duration, self.points[b].duration
        if self.points[a].value <= 0 < self.points[b].value:  # from standing: keep the stepping clip's rate
            da = db
        return (1 - t) * da + t * db

    def advance(self, dt: float, x: float) -> None:
        self.phase = (self.phase + dt / self.cycle_duration(x)) % 1.0

    def sample(self, pose: Pose, x: float) -> None:
        """The blended pose at the current phase and ``x`` into ``pose``."""
        a, b, t = self.neighbours(x)
        first = self.points[a].clip
        pose.sample(first, self.phase * first.num_frames)
        if t > 0:
            if self._scratch is None or len(self._scratch) != len(pose):
                self._scratch = Pose.like(pose)
            second = self.points[b].clip
            self._scratch.sample(second, self.phase * second.num_frames)
            pose.blend_from(self._scratch, 1.0 - t)  # weight 1 keeps ``pose`` (the first clip)
