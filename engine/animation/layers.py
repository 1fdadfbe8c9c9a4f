"""Animation layers: a clip played over part of the skeleton (a joint mask), faded in and out, with events.

A mask gives each joint a weight: 1 for the masked subtree (e.g. from ``Spine1`` up), ramping down over
the joints just below it, so the layer's pose meets the base pose at the boundary without a step. A layer
plays one clip at a time, once; its weight fades in when it starts and out before it ends, and events at
normalised times of the clip (``"jab_hit"`` at 0.4) fire once per play.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from engine.animation.blend import blend_masked, fade_weight
from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.pose import Pose


def joint_mask(skeleton: Skeleton, top: str, ramp: int = 1) -> np.ndarray:
    """(J,) weights: 1 for ``top`` and everything below it in the hierarchy; its ``ramp`` ancestors get
    1/(ramp+1) steps down to 0 (the blend boundary); every other joint 0."""
    parents = skeleton.parents
    mask = np.zeros(len(parents))
    root = skeleton.index(top)
    for j in range(len(parents)):
        if _below(parents, j, root):
            mask[j] = 1.0
    p, k = parents[root], 1
    while p >= 0 and k <= ramp:
        mask[p] = 1.0 - k / (ramp + 1)
        p, k = parents[p], k + 1
    return mask


def _below(parents: np.ndarray, j: int, root: int) -> bool:
    """Whether joint ``j`` is ``root`` or one of its descendants."""
    while j >= 0:
        if j == root:
            return True
        j = parents[j]
    return False


@dataclass
class Event:
    at: float  # normalised time of the clip, 0 to 1
    name: str


PLAYING = [0]  # counts every change of what an Animator or a layer plays
CHANGED: weakref.WeakSet = weakref.WeakSet()  # the Animators whose playing changed, until a batch looks at them


def playing_changed(animator) -> None:
    """What ``animator`` plays changed (its clip, blend space, crossfade, batch, listener, layers or enabled): a
    batch that steps it looks at it again."""
    PLAYING[0] += 1
    if animator is not None:
        CHANGED.add(animator)


@dataclass
class Layer:
    """One masked layer. ``play(clip)`` starts a one-shot clip; ``apply`` blends it over a base pose."""

    def __setattr__(self, name: str, value) -> None:
        if name == "clip":  # (what it plays: told to its Animator's batch)
            owner = self.__dict__.get("_animator")
            playing_changed(owner() if owner is not None else None)
        object.__setattr__(self, name, value)

    name: str
    mask: np.ndarray
    fade: float = 0.2
    clip: AnimationClip | None = None
    time: float = 0.0
    events: dict[str, list[Event]] = field(default_factory=dict)
    _scratch: Pose | None = None

    @property
    def duration(self) -> float:
        return self.clip.num_frames / self.clip.fps if self.clip is not None else 0.0

    @property
    def playing(self) -> bool:
        return self.clip is not None

    @property
    def weight(self) -> float:
        """The layer's strength now: fades in over ``fade`` seconds, out over the last ``fade`` seconds."""
        if self.clip is None:
            return 0.0
        return min(fade_weight(self.time, self.fade), fade_weight(self.duration - self.time, self.fade))

    def play(self, clip: AnimationClip) -> None:
        """Start ``clip`` from its beginning (a clip already playing is restarted only once it ends)."""
        if self.clip is None:
            self.clip, self.time = clip, 0.0

    def advance(self, dt: float, emit: Callable[[str], None]) -> None:
        if self.clip is None:
            return
        before, self.time = self.time, self.time + dt
        for event in self.events.get(self.clip.name, []):
            if before < event.at * self.duration <= self.time:
                emit(event.name)
        if self.time >= self.duration:
            self.clip = None

    def apply(self, pose: Pose) -> None:
        """Blend the layer's clip over ``pose`` by mask × weight (nothing when it is not playing)."""
        weight = self.weight
        if self.clip is None or weight <= 0:
            return
        if self._scratch is None:
            self._scratch = Pose.like(pose)
        frame = min(self.time * self.clip.fps, self.clip.num_frames - 1)
        self._scratch.sample(self.clip, frame, loop=False)
        blend_masked(pose, self._scratch, self.mask * weight)
        self.apply_morphs(pose)

    def apply_morphs(self, pose: Pose) -> None:
        """The layer's weight tracks over ``pose``'s by the layer's weight (a face layer: the joint mask is for
        joints)."""
        weight = self.weight
        if self.clip is None or weight <= 0 or self.clip.morph_weights is None or not len(pose.morph_weights):
            return
        values = pose.morph_weights.copy()
        self.clip.sample_morphs(min(self.time * self.clip.fps, self.clip.num_frames - 1), False, values)
        pose.morph_weights += weight * (values - pose.morph_weights)
