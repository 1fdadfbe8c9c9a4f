"""``SkinnedGameObject``: the lab's character. The root owns the mesh and playback; joints are its children.

Per frame, as in the lab: ``update(dt)`` poses every joint from its clip track; ``draw()`` on the root
clears the intermediate mesh, recurses so that each joint computes its term of the skinning equation
(:func:`~engine.skinning.equation.joint_term`) for all the vertices it moves at once and stores it in
the intermediate mesh's accumulator, then sums the terms per vertex, renormalises the normals, rebuilds
the GPU arrays of the skinned :class:`OBJMesh` once and hands them to whoever renders (``mesh_listeners``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import sparse

from engine.animation.blend import blend_poses, fade_weight
from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.playback import Playback
from engine.formats.obj import OBJMesh, read_obj
from engine.formats.weights import JointWeights, SkinWeights, read_weights
from engine.scene.game_object import GameObject
from engine.skinning.binding import SkinBinding
from engine.skinning.equation import (
    PaletteSkinner,
    joint_normal_term,
    joint_term,
    normal_matrix,
    normalize_rows,
    skinning_matrices,
    weighted_points,
)

MeshListener = Callable[[dict[str, np.ndarray]], None]


class _Accumulator:
    """Where the joints' terms go: one row per (vertex, joint) pair, each joint's rows contiguous.

    ``total()`` sums the rows of each vertex: ``sum_j`` of the skinning equation.
    """

    def __init__(self, matrix: sparse.csr_matrix):
        csc = matrix.tocsc()
        csc.sort_indices()
        self.slices = [slice(int(a), int(b)) for a, b in zip(csc.indptr[:-1], csc.indptr[1:], strict=True)]
        self.rows = [csc.indices[s].copy() for s in self.slices]
        self.weights = [csc.data[s].copy() for s in self.slices]
        nnz = len(csc.indices)
        self.sum = sparse.csr_matrix((np.ones(nnz), (csc.indices, np.arange(nnz))), shape=(matrix.shape[0], nnz))
        self.terms = np.zeros((nnz, 3))

    def clear(self) -> None:
        self.terms[:] = 0.0

    def total(self) -> np.ndarray:
        return self.sum @ self.terms


@dataclass
class _Fade:
    """The clip being faded out: it keeps playing while its weight goes to 0 over ``duration`` seconds."""

    clip: AnimationClip
    playback: Playback
    duration: float
    elapsed: float = 0.0

    def advance(self, dt: float) -> None:
        self.playback.advance(dt)
        self.elapsed += dt

    @property
    def done(self) -> bool:
        return self.elapsed >= self.duration


class SkinnedGameObject(GameObject):
    """A joint of a skinned character, or, for the root made by :meth:`load`, the character itself."""

    def __init__(self, name: str, character: SkinnedGameObject | None = None, joint_index: int = -1):
        super().__init__(name)
        self.character = character if character is not None else self
        self.joint_index = joint_index
        # a joint's share of the equation: the vertices it moves, their weights, and w_ji·v_i, w_ji·n_i
        self.inverse_bind = np.eye(4)
        self.vertex_indices = np.zeros(0, np.int64)
        self.vertex_weights = np.zeros(0)
        self.weighted_bind_points = np.zeros((0, 4))
        self.weighted_bind_normals = np.zeros((0, 3))
        self.vertex_slots = slice(0, 0)
        self.corner_slots = slice(0, 0)

    @property
    def is_root(self) -> bool:
        return self.character is self

    # -- building the character ------------------------------------------------------------------
    @classmethod
    def load(cls, obj: str | Path, weights: str | Path, htr: str | Path | Sequence[str | Path],
             name: str | None = None) -> SkinnedGameObject:
        """Load the lab's three files (several HTR files give several clips of one skeleton)."""
        paths = [htr] if isinstance(htr, (str, Path)) else list(htr)
        skeleton, first = AnimationClip.load(paths[0])
        clips = [first] + [AnimationClip.load(p)[1] for p in paths[1:]]
        return cls.from_data(read_obj(obj), read_weights(weights), skeleton, clips, name or Path(obj).stem)

    @classmethod
    def from_data(cls, mesh: OBJMesh, weights: SkinWeights, skeleton: Skeleton,
                  clips: Sequence[AnimationClip], name: str = "character") -> SkinnedGameObject:
        root = cls(name)
        root._init_character(mesh, weights, skeleton, list(clips))
        return root

    @classmethod
    def from_static_mesh(cls, mesh: OBJMesh, name: str = "mesh") -> SkinnedGameObject:
        """A mesh with no skeleton (a posed OBJ, say): one root joint carries every vertex."""
        n = mesh.vertex_count
        skeleton = Skeleton(["Root"], np.array([-1]), np.eye(4)[None])
        weights = SkinWeights([JointWeights("Root", np.arange(n), np.ones(n))], points=mesh.positions.copy())
        clip = AnimationClip("static", 30.0, np.zeros((1, 1, 3)), np.array([[[0.0, 0.0, 0.0, 1.0]]]),
                             np.ones((1, 1)), ["Root"])
        return cls.from_data(mesh, weights, skeleton, [clip], name)

    def _init_character(self, mesh: OBJMesh, weights: SkinWeights, skeleton: Skeleton,
                        clips: list[AnimationClip]) -> None:
        mesh.ensure_normals()
        self.bind_mesh = mesh
        self.skeleton = skeleton
        self.clips = [c.reordered(skeleton.names) for c in clips]
        self.binding = SkinBinding.build(mesh, weights, skeleton)
        # the intermediate mesh ("we are effectively creating a new OBJ file every frame"): same v order
        # and topology; one normal per GPU vertex, since a normal follows its corner's v weights
        skinned = mesh.copy()
        skinned.normals = mesh.normals[mesh.corners[:, 2]]
        skinned.corners[:, 2] = np.arange(len(mesh.corners))
        self.skinned_mesh = skinned
        self.bind_normals = skinned.normals.copy()
        self.vertex_terms = _Accumulator(self.binding.matrix)
        self.normal_terms = _Accumulator(self.binding.corner_matrix)
        self.palette = PaletteSkinner(self.binding.matrix, self.binding.corner_matrix, mesh.positions,
                                      self.bind_normals, dtype=np.float64)
        self._unweighted = self.binding.unweighted
        self._unweighted_corners = np.nonzero(self.palette.rest_corners)[0]
        # "tree": the lab's recursion; "palette": all joints at once; "gpu": only the palette, for a shader
        self.skinning_path = "tree"
        self.gpu_palette = np.tile(np.eye(4), (len(skeleton) + 1, 1, 1))
        self.mesh_listeners: list[MeshListener] = []
        self.stats = {"joint_visits": 0, "mesh_handoffs": 0, "skin_ms": 0.0}
        self.joints: list[SkinnedGameObject] = []
        for j, joint_name in enumerate(skeleton.names):
            joint = SkinnedGameObject(joint_name, self, j)
            joint.inverse_bind = skeleton.inverse_bind[j]
            joint.vertex_slots, joint.corner_slots = self.vertex_terms.slices[j], self.normal_terms.slices[j]
            joint.vertex_indices, joint.vertex_weights = self.vertex_terms.rows[j], self.vertex_terms.weights[j]
            joint.weighted_bind_points = weighted_points(joint.vertex_weights, mesh.positions[joint.vertex_indices])
            joint.weighted_bind_normals = (self.bind_normals[self.normal_terms.rows[j]]
                                           * self.normal_terms.weights[j][:, None])
            parent = self if skeleton.parents[j] < 0 else self.joints[skeleton.parents[j]]
            parent.add_child(joint)
            joint.set_local_matrix(skeleton.bind_local[j])
            self.joints.append(joint)
        self._pose = None
        self._fade: _Fade | None = None
        self.clip_index = 0
        self.playback = Playback(self.clips[0].num_frames, self.clips[0].fps) if self.clips else None
        self.set_clip(0)

    # -- playback --------------------------------------------------------------------------------
    @property
    def clip(self) -> AnimationClip | None:
        return self.clips[self.clip_index] if self.clips else None

    def set_clip(self, index: int, fade: float = 0.0) -> None:
        """Play clip ``index`` from its start; with ``fade`` seconds, crossfade from the current clip."""
        if not self.clips:
            return
        old_clip, old = self.clip, self.playback
        self.clip_index = index % len(self.clips)
        clip = self.clip
        self.playback = Playback(clip.num_frames, clip.fps, speed=old.speed, loop=old.loop,
                                 playing=old.playing, mode=old.mode)
        self._fade = _Fade(old_clip, old, fade) if fade > 0 and old_clip is not clip else None
        self.apply_pose()

    def apply_pose(self) -> None:
        """Sample the clip at the playback position; every joint then takes its local pose from it."""
        if self.clip is None:
            return
        self._pose = self.clip.sample(self.playback.frame_position, self.playback.loop)
        if self._fade is not None:
            fade = self._fade
            previous = fade.clip.sample(fade.playback.frame_position, fade.playback.loop)
            self._pose = blend_poses(previous, self._pose, fade_weight(fade.elapsed, fade.duration))
        for joint in self.joints:
            joint.pose_from_clip()

    def pose_from_clip(self) -> None:
        """A joint's local transform for the current time, from its own track."""
        t, q, s = self.character._pose
        j = self.joint_index
        self.set_local(t[j], q[j], s[j])

    def update(self, dt: float) -> None:
        if self.is_root and self.clip is not None:
            self.playback.advance(dt)
            if self._fade is not None:
                self._fade.advance(dt * self.playback.speed if self.playback.playing else 0.0)
                if self._fade.done:
                    self._fade = None
            self.apply_pose()
        super().update(dt)

    # -- drawing: the lab's skinning pipeline ----------------------------------------------------
    def draw(self) -> None:
        if not self.is_root:
            self.add_skinning_terms()
            for child in self.children:
                child.draw()
            return
        start = time.perf_counter()
        self.stats["joint_visits"] = 0
        mesh = self.skinned_mesh
        if self.skinning_path in ("gpu", "palette"):  # no tree walk: only what is not a joint is drawn
            if self.skinning_path == "gpu":
                self.gpu_palette = np.concatenate([skinning_matrices(self.joint_world_matrices(),
                                                                     self.skeleton.inverse_bind), self.world_matrix[None]])
            else:
                self.skin_palette()
            for child in self.children:
                if not isinstance(child, SkinnedGameObject):
                    child.draw()
        else:
            self.vertex_terms.clear()
            self.normal_terms.clear()
            for child in self.children:
                child.draw()
            mesh.positions = self.vertex_terms.total()  # v'_i = sum_j of the joints' terms
            mesh.normals = self.normal_terms.total()
            self._skin_unweighted()
            mesh.normals = normalize_rows(mesh.normals)
        if self.skinning_path != "gpu":  # the shader skins the bind mesh itself: nothing to hand over
            arrays = mesh.update()
            self.stats["mesh_handoffs"] += 1
            for listener in self.mesh_listeners:
                listener(arrays)
        self.stats["skin_ms"] = (time.perf_counter() - start) * 1000.0
        self.draw_components()

    def add_skinning_terms(self) -> None:
        """This joint's term of the skinning equation, for all of its vertices and normals at once."""
        character = self.character
        character.stats["joint_visits"] += 1
        if not len(self.vertex_indices):
            return
        skin = skinning_matrices(self.world_matrix, self.inverse_bind)  # T_j^W · (T_j^Bind)^-1
        character.vertex_terms.terms[self.vertex_slots] = joint_term(skin, self.weighted_bind_points)
        character.normal_terms.terms[self.corner_slots] = joint_normal_term(normal_matrix(skin),
                                                                            self.weighted_bind_normals)

    def _skin_unweighted(self) -> None:
        """Vertices no joint moves stay in the bind pose, carried by the character root."""
        rest = self.world_matrix
        if len(self._unweighted):
            p = self.bind_mesh.positions[self._unweighted]
            self.skinned_mesh.positions[self._unweighted] = p @ rest[:3, :3].T + rest[:3, 3]
        if len(self._unweighted_corners):
            n = self.bind_normals[self._unweighted_corners]
            self.skinned_mesh.normals[self._unweighted_corners] = n @ normal_matrix(rest).T

    def joint_world_matrices(self) -> np.ndarray:
        """(J,4,4) world matrices of the joints, in skeleton order."""
        return np.stack([j.world_matrix for j in self.joints])

    def skin_palette(self) -> None:
        """The whole equation at once over the joint matrix palette (no tree walk)."""
        skin = skinning_matrices(self.joint_world_matrices(), self.skeleton.inverse_bind)
        self.skinned_mesh.positions = self.palette.skin_positions(skin, rest=self.world_matrix)
        self.skinned_mesh.normals = self.palette.skin_normals(skin, rest=self.world_matrix)

    def pose_mesh(self, frame: int | None = None, seconds: float | None = None) -> OBJMesh:
        """The skinned mesh at a whole frame (0 is the first in the file) or a time, without GL."""
        if frame is not None:
            self.playback.seek_frame(frame)
        elif seconds is not None:
            self.playback.seek_time(seconds)
        self.apply_pose()
        self.draw()
        return self.skinned_mesh
