"""``Pose``: the local TRS of every joint of one character, and the matrices made from it, in batches.

Per frame a character samples its clip (and crossfades) straight into these arrays, then
:meth:`Pose.compute` turns them into local, world and skinning matrices for all joints in one compiled
call. The joints' ``GameObject`` s read views of these arrays; a joint moved by hand writes into them
and marks the pose dirty.
"""

from __future__ import annotations

import ctypes

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.pose_kernels import interpolate_trs, pose_matrices, sample_clip
from engine.maths import polar


class Pose:
    """Local ``translations`` (J,3) cm, ``rotations`` (J,4) quaternions, ``scales`` (J,3) and ``shears`` (J,3),
    which are views of one packed (J,13) array ``trs`` (what the kernels take); a joint's local matrix is
    ``T · R · S`` with ``S`` the symmetric stretch of diagonal ``scales`` and off-diagonal ``shears`` (xy, xz, yz:
    zero but where a file's scale inheritance shears, see :func:`engine.maths.polar`), ``stretch`` the six together;
    the results ``local``/``world`` (J,4,4), and the
    float32 palette whose last row is the character root's own matrix (for vertices no joint moves):

    - ``skin`` (J+1,12): each joint's ``T_j^W · (T_j^Bind)^-1`` as three rows of four;
    - ``normal`` (J+1,12): its normal rotation, three rows of four whose last entry is 0;
    - ``dq`` (J+1,8) and ``dq_scale`` (J+1,12): for dual-quaternion skinning, its unit dual quaternion and
      scale/shear matrix (three rows of four, last entry 0).

    ``skin`` and ``normal`` are the two halves of one array ``palette_rows`` (and ``dq``/``dq_scale`` of
    ``dq_rows``), so that the GPU path uploads each in one call. ``dq_rigid``: whoever computes the dual
    quaternions says whether every scale matrix is the identity (then dual-quaternion skinning has no phase 1)."""

    def __init__(self, skeleton: Skeleton):
        n = len(skeleton)
        self.parents = np.ascontiguousarray(skeleton.parents, dtype=np.int64)
        self.inverse_bind = np.ascontiguousarray(np.concatenate([skeleton.inverse_bind, np.eye(4)[None]]))
        self.trs = np.ascontiguousarray(np.concatenate(polar(skeleton.bind_local), axis=1))
        self._views()
        self.local = np.zeros((n, 4, 4))
        self.world = np.zeros((n, 4, 4))
        self.palette_rows = np.zeros((2 * (n + 1), 12), np.float32)
        self.dq_rows = np.zeros(20 * (n + 1), np.float32)
        self._palette_views()
        self.dq_rigid = False
        self.dirty = True
        self._pointers = None
        self.morph_rows = 0  # vec4 rows of morph weights right after ``palette_rows`` in memory (hold_morphs)
        self._morph_weights = np.zeros(0, np.float32)  # (M,) the character's morph target weights (hold_morphs)
        self.batch, self.batch_row = None, -1  # the batch (its ``world`` and ``palette`` arrays) whose row this pose is

    def hold_morphs(self, weights: np.ndarray) -> None:
        """Keep the character's (M,) morph weights, in float32, right after ``palette_rows`` in one buffer: one GL
        upload then sends the palette and the weights (:attr:`morph_rows` vec4 rows of them, zero-padded)."""
        rows = self.palette_rows
        self.morph_rows = -(-len(weights) // 4)
        buffer = np.zeros(rows.size + 4 * self.morph_rows, np.float32)
        buffer[: rows.size] = rows.ravel()
        self.palette_rows = buffer[: rows.size].reshape(rows.shape)
        self._morph_weights = buffer[rows.size: rows.size + len(weights)]
        self._morph_weights[:] = weights
        self._palette_views()
        self._pointers = None

    @property
    def morph_weights(self) -> np.ndarray:
        """(M,) float32: the morph target weights (by channel)."""
        return self._morph_weights

    @morph_weights.setter
    def morph_weights(self, weights) -> None:
        """New weights go into the held ones where they fit (so they still follow the palette, for the GPU's upload);
        else they replace them."""
        weights = np.asarray(weights, np.float32)
        if self.morph_rows and weights.shape == self._morph_weights.shape:
            self._morph_weights[:] = weights
        else:
            self._morph_weights, self.morph_rows = np.ascontiguousarray(weights), 0

    @classmethod
    def like(cls, other: Pose) -> Pose:
        """A second pose of the same skeleton (a scratch pose for blending), starting as a copy of ``other``."""
        pose = cls.__new__(cls)
        pose.parents, pose.inverse_bind = other.parents, other.inverse_bind
        for name in ("trs", "local", "world", "palette_rows", "dq_rows"):
            setattr(pose, name, getattr(other, name).copy())
        pose._views()
        pose._palette_views()
        pose.dq_rigid, pose.dirty, pose._pointers = other.dq_rigid, True, None
        pose.morph_rows, pose._morph_weights = 0, other.morph_weights.copy()
        pose.batch, pose.batch_row = None, -1
        return pose

    def use_arrays(self, trs: np.ndarray, local: np.ndarray, world: np.ndarray, palette_rows: np.ndarray,
                   batch=None, row: int = -1) -> None:
        """Keep the pose in these arrays (a crowd's rows, or copies of its own again): the named views follow.
        ``batch``: the batch whose row ``row`` they are, with its (N,J,4,4) ``world`` and (N,2,J+1,12) ``palette``
        arrays (a system reads many poses' joints or palettes from them in one index)."""
        self.trs, self.local, self.world, self.palette_rows = trs, local, world, palette_rows
        self.batch, self.batch_row = batch, row
        self.morph_rows = 0  # (the weights no longer follow the palette in memory)
        self._views()
        self._palette_views()
        self._pointers = None

    def _views(self) -> None:
        self.translations, self.rotations, self.scales = self.trs[:, 0:3], self.trs[:, 3:7], self.trs[:, 7:10]
        self.shears, self.stretch = self.trs[:, 10:13], self.trs[:, 7:13]

    def _palette_views(self) -> None:
        rows = len(self.palette_rows) // 2
        self.skin, self.normal = self.palette_rows[:rows], self.palette_rows[rows:]
        self.dq, self.dq_scale = self.dq_rows[: 8 * rows].reshape(rows, 8), self.dq_rows[8 * rows:].reshape(rows, 12)

    def __len__(self) -> int:
        return len(self.parents)

    def sample(self, clip: AnimationClip, frame_position: float, loop: bool = True) -> None:
        """The clip's local pose at a fractional frame (lerp translation and stretch, slerp rotation)."""
        weights = self.morph_weights
        tracks = clip.weight_tracks_for(len(weights))
        sample_clip(clip.packed_tracks, tracks, float(frame_position), bool(loop), self.trs, weights)
        if tracks.shape[1] != len(weights):  # (a clip that animates some targets, or none: the rest keep theirs)
            clip.sample_morphs(frame_position, loop, weights)
        self.dirty = True

    def blend_from(self, other: Pose, weight: float) -> None:
        """Crossfade: ``weight`` 0 keeps ``other``'s pose, 1 keeps this one."""
        interpolate_trs(other.trs, self.trs, float(weight), self.trs)
        self.blend_morphs_from(other, weight)
        self.dirty = True

    def blend_morphs_from(self, other: Pose, weight: float) -> None:
        """The morph weights' crossfade alone: ``weight`` 0 keeps ``other``'s, 1 keeps these."""
        if len(self.morph_weights):
            self.morph_weights[:] = other.morph_weights + float(weight) * (self.morph_weights - other.morph_weights)

    def compute(self, root: np.ndarray) -> None:
        """Local, world (under ``root``) and skinning matrices of every joint, in one call."""
        pose_matrices(self.trs, self.parents, root, self.inverse_bind, self.local, self.world, self.skin, self.normal)
        self.dirty = False

    def pointers(self) -> tuple:
        """C pointers to ``palette_rows`` and ``dq_rows`` (made once: the arrays never move), for GL uploads."""
        if self._pointers is None:
            self._pointers = tuple(a.ctypes.data_as(ctypes.POINTER(ctypes.c_float))
                                   for a in (self.palette_rows, self.dq_rows))
        return self._pointers

    def palette(self) -> np.ndarray:
        """The skinning matrices as (J+1,4,4): ``T_j^W · (T_j^Bind)^-1`` per joint, then the root."""
        out = np.zeros((len(self.skin), 4, 4))
        out[:, :3, :] = self.skin.reshape(-1, 3, 4)
        out[:, 3, 3] = 1.0
        return out
