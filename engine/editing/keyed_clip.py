"""``KeyedClip``: keys set by hand over a base clip, as an animation layer.

Edits are **offsets**, as an additive layer in Maya or Blender's NLA: a key holds, for one joint at one frame, the
rotation that turns the base clip's local rotation into the posed one (``local = base · offset``) and the
translation added to the base's. Between a joint's keys the offsets are slerped (``linear``) or follow a
Catmull-Rom spline through the neighbouring keys (``catmull-rom``, the key's own choice, for the span after it);
before the first key and after the last they hold. Joints without keys play the base clip as it is, so editing on
top of a clip keeps all of its frames; a new clip starts from the bind pose (a base that holds it).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.maths import polar, quat_multiply, slerp

INTERPOLATIONS = ("linear", "catmull-rom")


@dataclass
class Key:
    """One joint's key at one frame: the offset over the base clip, and how it goes on to the next key."""

    rotation: np.ndarray            # (4,) the offset quaternion (x, y, z, w)
    translation: np.ndarray         # (3,) cm added to the base's
    interpolation: str = "linear"   # towards the next key

    def copy(self) -> Key:
        return Key(self.rotation.copy(), self.translation.copy(), self.interpolation)


def _catmull_rom(p0, p1, p2, p3, t: float) -> np.ndarray:
    t2, t3 = t * t, t * t * t
    return 0.5 * (2 * p1 + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 + (3 * p1 - p0 - 3 * p2 + p3) * t3)


def bind_clip(skeleton: Skeleton, frames: int, fps: float = 30.0, name: str = "new") -> AnimationClip:
    """A clip of ``frames`` frames holding the bind pose: what a new clip is keyed over."""
    t, q, stretch = polar(skeleton.bind_local)
    uniform = np.allclose(stretch[:, 3:], 0.0, atol=1e-9) and np.allclose(stretch[:, :3], stretch[:, :1], atol=1e-9)
    return AnimationClip(name, fps, np.repeat(t[None], frames, 0), np.repeat(q[None], frames, 0),
                         np.repeat(stretch[None, :, :3].mean(axis=2), frames, 0), list(skeleton.names),
                         None if uniform else np.repeat(stretch[None], frames, 0))


@dataclass
class KeyedClip:
    """The base clip (every joint of ``skeleton``, in its order) and the keys: ``keys[joint][frame]``."""

    skeleton: Skeleton
    base: AnimationClip
    keys: dict[int, dict[int, Key]] = field(default_factory=dict)
    morph_keys: dict[int, dict[int, float]] = field(default_factory=dict)  # morph target → frame → its weight
    morph_names: list[str] = field(default_factory=list)  # the character's morph targets (what ``morph_keys`` index)

    def __post_init__(self) -> None:
        self.base = self.base.reordered(self.skeleton.names)

    @property
    def num_frames(self) -> int:
        return self.base.num_frames

    @property
    def fps(self) -> float:
        return self.base.fps

    def snapshot(self) -> tuple[dict[int, dict[int, Key]], dict[int, dict[int, float]]]:
        return copy.deepcopy(self.keys), copy.deepcopy(self.morph_keys)

    def restore(self, snapshot: tuple) -> None:
        self.keys, self.morph_keys = snapshot

    def morph_weight(self, target: int, frame: float) -> float | None:
        """A morph target's keyed weight at a fractional frame (linear between its keys, held before the first and
        after the last), or None where it has no keys."""
        frames = self.morph_keys.get(target)
        if not frames:
            return None
        times = sorted(frames)
        return float(np.interp(frame, times, [frames[t] for t in times]))

    def apply_morphs(self, weights: np.ndarray, frame: float) -> None:
        """The keyed morph targets' weights at ``frame`` into ``weights`` (the others keep the base's)."""
        for target in self.morph_keys:
            weights[target] = self.morph_weight(target, frame)

    def key_frames(self, joints: list[int] | None = None) -> list[int]:
        """Every frame that has a key (of ``joints``, or of any joint and morph target), in order."""
        chosen = self.keys if joints is None else {j: self.keys.get(j, {}) for j in joints}
        morphs = self.morph_keys.values() if joints is None else []
        return sorted({f for frames in [*chosen.values(), *morphs] for f in frames})

    def set_key(self, joint: int, frame: int, rotation: np.ndarray, translation: np.ndarray,
                interpolation: str = "linear") -> None:
        self.keys.setdefault(joint, {})[int(frame)] = Key(np.asarray(rotation, float) / np.linalg.norm(rotation),
                                                           np.asarray(translation, float).copy(), interpolation)

    def delete_key(self, joint: int, frame: int) -> bool:
        frames = self.keys.get(joint, {})
        if int(frame) not in frames:
            return False
        del frames[int(frame)]
        if not frames:
            del self.keys[joint]
        return True

    def move_key(self, frame: int, to: int, joints: list[int] | None = None) -> int:
        """Retime: the keys at ``frame`` (of ``joints``, or all) to frame ``to``; how many moved."""
        moved = 0
        for joint in list(self.keys if joints is None else joints):
            frames = self.keys.get(joint, {})
            if int(frame) in frames:
                frames[int(to)] = frames.pop(int(frame))
                moved += 1
        for frames in self.morph_keys.values() if joints is None else []:
            if int(frame) in frames:
                frames[int(to)] = frames.pop(int(frame))
                moved += 1
        return moved

    def offset(self, joint: int, frame: float) -> tuple[np.ndarray, np.ndarray]:
        """The joint's offset (rotation, translation) at a fractional frame: identity without keys."""
        frames = self.keys.get(joint)
        if not frames:
            return np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3)
        times = sorted(frames)
        if frame <= times[0]:
            k = frames[times[0]]
            return k.rotation, k.translation
        if frame >= times[-1]:
            k = frames[times[-1]]
            return k.rotation, k.translation
        i = int(np.searchsorted(times, frame, side="right")) - 1
        f0, f1 = times[i], times[i + 1]
        a, b = frames[f0], frames[f1]
        t = (frame - f0) / (f1 - f0)
        if a.interpolation == "catmull-rom":
            before = frames[times[max(i - 1, 0)]]
            after = frames[times[min(i + 2, len(times) - 1)]]
            qs = [before.rotation, a.rotation, b.rotation, after.rotation]
            for k in range(1, 4):  # one hemisphere, so that the spline takes the short way
                if np.dot(qs[k], qs[k - 1]) < 0:
                    qs[k] = -qs[k]
            q = _catmull_rom(*qs, t)
            return q / np.linalg.norm(q), _catmull_rom(before.translation, a.translation, b.translation,
                                                       after.translation, t)
        return slerp(a.rotation, b.rotation, t), a.translation + t * (b.translation - a.translation)

    def apply(self, trs: np.ndarray, frame: float) -> None:
        """The keys' offsets on a local pose (J,13) that holds the base at ``frame``."""
        for joint in self.keys:
            rotation, translation = self.offset(joint, frame)
            trs[joint, 3:7] = quat_multiply(trs[joint, 3:7], rotation)
            trs[joint, 0:3] += translation

    def baked(self, name: str | None = None) -> AnimationClip:
        """Every frame of the base with the keys applied: the clip to play, save or export."""
        base = self.base
        translations, rotations = base.translations.copy(), base.rotations.copy()
        for joint in self.keys:
            for f in range(base.num_frames):
                rotation, translation = self.offset(joint, float(f))
                rotations[f, joint] = quat_multiply(rotations[f, joint], rotation)
                translations[f, joint] += translation
        stretch = None if base.stretch is None else base.stretch.copy()
        names, weights = base.morph_names, None if base.morph_weights is None else base.morph_weights.copy()
        if self.morph_keys:
            if weights is None:
                names = list(self.morph_names)
                weights = np.full((base.num_frames, len(names)), np.nan)
            for target in self.morph_keys:
                weights[:, target] = [self.morph_weight(target, float(f)) for f in range(base.num_frames)]
        return AnimationClip(name or base.name, base.fps, translations, rotations, base.scales.copy(),
                             list(base.joint_names), stretch, names, weights)
