"""A ``Skeleton`` (hierarchy and bind pose) and ``AnimationClip`` s (per-frame local TRS tracks), from HTR.

Working unit: centimetres. As FORMATS.md says, a joint's local pose at frame f is translation
``base T + frame T``, rotation ``R(base) @ R(frame)``, uniform scale ``BoneScaleFactor``; the bind pose
is the world transform built from ``[BasePosition]`` alone.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from engine.animation.fk import local_matrices, segment_trs, world_matrices
from engine.animation.pose_kernels import frame_pair, sample_tracks
from engine.errors import MismatchError
from engine.formats.htr import HTRFile, read_htr
from engine.maths import compose, invert_affine, slerp, unpack_stretch


def base_pose(htr: HTRFile) -> tuple[np.ndarray, np.ndarray]:
    """Translation (cm) and rotation quaternion of every segment's ``[BasePosition]`` (a zero frame over it)."""
    still = np.zeros((1, len(htr.segments), 7))
    still[..., 6] = 1.0
    t, q, _ = segment_trs(htr.base, still, htr.rotation_order, htr.degrees, htr.to_cm)
    return t[0], q[0]


def joint_depths(parents: np.ndarray) -> np.ndarray:
    """Each joint's depth in the hierarchy (0 for a root); parents come before children."""
    depth = np.zeros(len(parents), np.int64)
    for j, p in enumerate(parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    return depth


def ancestors(parents: np.ndarray, joint: int) -> list[int]:
    """The joints above ``joint``, its parent first, up to its root."""
    out = []
    while parents[joint] >= 0:
        joint = int(parents[joint])
        out.append(joint)
    return out


def descendants(parents: np.ndarray, joint: int) -> np.ndarray:
    """``joint`` and every joint below it, in skeleton order; parents come before children."""
    inside = np.zeros(len(parents), bool)
    inside[joint] = True
    for j, p in enumerate(parents):
        if p >= 0 and inside[p]:
            inside[j] = True
    return np.flatnonzero(inside)


def hierarchy_levels(parents: np.ndarray) -> list[np.ndarray]:
    """Joint indices grouped by depth (roots first): every joint's parent is in an earlier group."""
    depth = joint_depths(parents)
    return [np.nonzero(depth == d)[0] for d in range(int(depth.max(initial=-1)) + 1)]


def world_from_local(local: np.ndarray, parents: np.ndarray, root: np.ndarray | None = None) -> np.ndarray:
    """World matrices (..., J, 4, 4) from local ones, one batched product per depth of the hierarchy.

    Parents come before children; a joint whose parent is -1 hangs from ``root`` (identity if None).
    """
    parents = np.asarray(parents)
    world = np.empty_like(local)
    for level in hierarchy_levels(parents):
        above = parents[level]
        top = above < 0
        world[..., level[~top], :, :] = world[..., above[~top], :, :] @ local[..., level[~top], :, :]
        world[..., level[top], :, :] = local[..., level[top], :, :] if root is None else root @ local[..., level[top], :, :]
    return world


@dataclass
class Skeleton:
    """Joint names, parent indices (-1 for a root), and the bind pose: local, world and inverse world."""

    names: list[str]
    parents: np.ndarray
    bind_local: np.ndarray

    def __post_init__(self) -> None:
        self.bind_world = world_matrices(self.bind_local, self.parents)
        self.inverse_bind = invert_affine(self.bind_world)  # (T_j^Bind)^-1, once, at load
        self._index = {n: i for i, n in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self._index[name]

    def __contains__(self, name: str) -> bool:
        return name in self._index

    @classmethod
    def from_htr(cls, htr: HTRFile) -> Skeleton:
        t, q = base_pose(htr)
        return cls(list(htr.segments), htr.parent_indices(), local_matrices(t, q, np.ones(len(t))))

    def bone_segments(self, world: np.ndarray) -> np.ndarray:
        """(B,2,3) line segments from each joint to its parent, for drawing the skeleton."""
        child = np.nonzero(self.parents >= 0)[0]
        return np.stack([world[self.parents[child], :3, 3], world[child, :3, 3]], axis=1)


NO_WEIGHT_TRACKS = np.zeros((1, 0))  # a clip's morph weight tracks where it samples none with its joints


@dataclass
class AnimationClip:
    """Local joint tracks: ``translations`` (F,J,3) cm, ``rotations`` (F,J,4) quaternions, ``scales`` (F,J).

    ``stretch`` (F,J,6), when a clip has it, replaces the uniform ``scales`` by a symmetric scale/shear matrix per
    joint and frame (packed ``xx yy zz xy xz yz``, :func:`engine.maths.polar`): what a clip read straight from
    an FBX or glTF needs where joints scale unevenly or inherit scale in their own way (the lab's HTR holds one
    scale per joint); ``scales`` is then its mean diagonal."""

    name: str
    fps: float
    translations: np.ndarray
    rotations: np.ndarray
    scales: np.ndarray
    joint_names: list[str]
    stretch: np.ndarray | None = None
    morph_names: list[str] | None = None  # the morph targets whose weights the clip animates
    morph_weights: np.ndarray | None = None  # (F,M) their weights, frame by frame (NaN: a target it leaves alone)

    @property
    def num_frames(self) -> int:
        return self.translations.shape[0]

    @property
    def duration(self) -> float:
        """Seconds of one loop: every frame is shown for 1/fps."""
        return self.num_frames / self.fps

    @classmethod
    def from_htr(cls, htr: HTRFile, name: str | None = None) -> AnimationClip:
        frames = np.swapaxes(htr.frames, 0, 1)  # (F, J, 7)
        translations, rotations, scales = segment_trs(htr.base, frames, htr.rotation_order, htr.degrees, htr.to_cm)
        if name is None:
            name = htr.path.stem if htr.path is not None else "clip"
        return cls(name, htr.fps, translations, rotations, scales, list(htr.segments))

    @classmethod
    def load(cls, path: str | Path) -> tuple[Skeleton, AnimationClip]:
        htr = read_htr(path)
        return Skeleton.from_htr(htr), cls.from_htr(htr)

    def frame_pose(self, frame: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact local (translation, rotation, scale) of one frame, as the lab shows it."""
        return self.translations[frame], self.rotations[frame], self.scales[frame]

    def frame_pair(self, frame_position: float, loop: bool = True) -> tuple[int, int, float]:
        """The two whole frames around a fractional one, and how far (0..1) it is from the first (the same
        function the compiled sampling uses)."""
        return frame_pair(self.num_frames, float(frame_position), bool(loop))

    def sample(self, frame_position: float, loop: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Local pose at a fractional frame: lerp translation and scale, slerp rotation (the numpy reference
        of :meth:`engine.animation.pose.Pose.sample`)."""
        f0, f1, alpha = self.frame_pair(frame_position, loop)
        if f0 == f1:
            return self.frame_pose(f0)
        t = (1 - alpha) * self.translations[f0] + alpha * self.translations[f1]
        s = (1 - alpha) * self.scales[f0] + alpha * self.scales[f1]
        q = slerp(self.rotations[f0], self.rotations[f1], alpha)
        return t, q, s

    @cached_property
    def packed_tracks(self) -> np.ndarray:
        """(F,J,13) contiguous translation, rotation and stretch of every frame, as the kernels take them."""
        stretch = self.stretch
        if stretch is None:
            stretch = np.concatenate([np.repeat(self.scales[..., None], 3, axis=-1),
                                      np.zeros(self.scales.shape + (3,))], axis=-1)
        return np.ascontiguousarray(np.concatenate([self.translations, self.rotations, stretch], axis=-1),
                                    dtype=np.float64)

    def frame_matrices(self) -> np.ndarray:
        """(F,J,4,4) every frame's local ``T · R · S`` (``S`` the stretch where the clip has one)."""
        tracks = self.packed_tracks
        m = compose(tracks[..., :3], tracks[..., 3:7], 1.0)
        m[..., :3, :3] = m[..., :3, :3] @ unpack_stretch(tracks[..., 7:13])
        return m

    def local_matrices(self, frame_position: float, loop: bool = True) -> np.ndarray:
        t, q, s = self.sample(frame_position, loop)
        return compose(t, q, s)

    def reordered(self, names: list[str]) -> AnimationClip:
        """This clip with joints in the order ``names`` (every name must be a joint of the clip)."""
        missing = [n for n in names if n not in self.joint_names]
        if missing:
            raise MismatchError(f"clip {self.name!r} has no track for joint {missing[0]!r} of the skeleton "
                                f"({len(missing)} joints missing): is it from another skeleton?")
        idx = [self.joint_names.index(n) for n in names]
        return AnimationClip(self.name, self.fps, self.translations[:, idx], self.rotations[:, idx],
                             self.scales[:, idx], list(names), None if self.stretch is None else self.stretch[:, idx],
                             self.morph_names, self.morph_weights)

    def with_morphs(self, names: list[str]) -> AnimationClip:
        """This clip with its weight tracks in the order of a character's morph targets ``names`` (NaN columns for the
        targets it does not animate; a track for a target the character lacks is dropped)."""
        if self.morph_names is None or self.morph_names == names:
            return self
        weights = np.full((self.num_frames, len(names)), np.nan)
        for k, name in enumerate(self.morph_names):
            if name in names:
                weights[:, names.index(name)] = self.morph_weights[:, k]
        return replace(self, morph_names=list(names), morph_weights=weights)

    def sample_morphs(self, frame_position: float, loop: bool, out: np.ndarray) -> None:
        """The weight tracks at a fractional frame (linear between frames) into ``out`` (M,), the targets the clip
        leaves alone (NaN tracks) untouched. Nothing when it has no tracks."""
        if self.morph_weights is None or not len(out):
            return
        columns, tracks = self.morph_tracks
        if len(columns) == len(out):  # (every target: one compiled call)
            sample_tracks(tracks, self.num_frames, float(frame_position), bool(loop), out)
            return
        f0, f1, alpha = self.frame_pair(frame_position, loop)
        out[columns] = tracks[f0] + alpha * (tracks[f1] - tracks[f0])

    def weight_tracks_for(self, count: int) -> np.ndarray:
        """What :func:`~engine.animation.pose_kernels.sample_clip` samples with the joints for a mesh of ``count``
        targets: every target's weight track (F,count) where the clip animates them all, else none (F,0): a clip
        that animates only some (:meth:`sample_morphs` then) or none."""
        if self.morph_weights is None or not count:
            return NO_WEIGHT_TRACKS
        columns, tracks = self.morph_tracks
        return tracks if len(columns) == count else NO_WEIGHT_TRACKS

    @cached_property
    def morph_tracks(self) -> tuple[np.ndarray, np.ndarray]:
        """The targets the weight tracks animate (columns of ``morph_weights`` with a number at every frame; a track
        with gaps holds its last number across them) and those tracks, (F,A)."""
        weights = self.morph_weights
        columns = np.flatnonzero(~np.isnan(weights).all(axis=0))
        tracks = weights[:, columns].copy()
        for k in range(tracks.shape[1]):  # (gaps: the last number before, or the first after)
            gaps = np.isnan(tracks[:, k])
            if gaps.any():
                known = np.flatnonzero(~gaps)
                tracks[gaps, k] = tracks[known[np.clip(np.searchsorted(known, np.flatnonzero(gaps)) - 1, 0, None)], k]
        return columns, np.ascontiguousarray(tracks)
