"""``SkinnedGameObject``: the lab's character. The root owns the mesh and the pose; joints are its children.

Per frame, as in the lab: ``update(dt)`` runs the root's components, among them its
:class:`~engine.animation.animator.Animator` (the one player of clips), which samples the clips into the
character's :class:`Pose` (every joint's local TRS at once); every joint's matrices are then computed in one
batch, and the joint objects read their ``local_matrix``/``world_matrix`` from it. ``draw()`` on the root then
skins the mesh:

- ``"tree"``, the lab's recursion: each joint adds its term of the skinning equation
  (:func:`~engine.skinning.equation.joint_term`) for all the vertices it moves into its slice of the
  character's :class:`~engine.skinning.tree_accumulator.TreeAccumulator`; the root sums them per vertex,
  renormalises the normals and writes the result into the interleaved float32 vertex array;
- ``"palette"``: all joints at once, the compiled blend (:func:`~engine.skinning.kernels.palette_blend`, or
  :mod:`~engine.skinning.dq_kernels` for dual quaternions) writing the same array;
- ``"gpu"``: nothing is skinned on the CPU; the renderer uploads the joint palette and the shader skins.

The vertex array is handed to ``mesh_listeners`` once per frame (one upload); several characters made
with :meth:`instance` share one :class:`SkinData` and each has its own pose and vertex array.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from engine.animation.animator import Animator
from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.pose import Pose
from engine.animation.rebind import rebind
from engine.animation.retarget import retarget, sole_points
from engine.errors import FormatError, MismatchError, listed
from engine.formats.morph_targets import MorphTargets
from engine.formats.obj import OBJMesh, read_obj
from engine.formats.weights import JointWeights, SkinWeights, read_weights
from engine.scene.component import run_update
from engine.scene.game_object import MOVES, GameObject, SceneGraphError
from engine.scene.told import told_property
from engine.skinning.bind_fit import require_fit
from engine.skinning.dq_kernels import dual_quaternion_blend, dual_quaternion_palette
from engine.skinning.equation import normal_matrix, skinning_matrix
from engine.skinning.kernels import morphed_blend, palette_blend
from engine.skinning.morphs import MorphWeights, add_morphs, morphed_rows
from engine.skinning.skin_data import SkinData
from engine.skinning.tree_accumulator import TreeAccumulator

MeshListener = Callable[[np.ndarray], None]
SKINNING_PATHS = ("tree", "palette", "gpu")
"""Where the skinning equation is evaluated: the lab's tree walk, the compiled palette blend, or the vertex shader."""
# linear: the lab's equation; dq: dual quaternions; blend: per vertex between them by the weights' blendWeights
SKINNING_METHODS = ("linear", "dq", "blend")


def _pose_property(field: str, base: property) -> property:
    """``GameObject``'s ``position``/``rotation``/``scale``; on a joint it reads and writes the character's pose."""

    def get(self) -> np.ndarray:
        at = self._joint_pose()
        return base.fget(self) if at is None else getattr(at[0], field)[at[1]].copy()

    def set_(self, value) -> None:
        at = self._joint_pose()
        if at is None:
            base.fset(self, value)
            return
        pose, j = at
        parts = {"translations": pose.translations[j], "rotations": pose.rotations[j], "scales": pose.scales[j]}
        value = np.asarray(value, dtype=np.float64)
        parts[field] = value / np.linalg.norm(value) if field == "rotations" else value
        self.set_local(parts["translations"], parts["rotations"], parts["scales"])

    return property(get, set_)


SETTINGS = [0]  # counts every change of any character's skinning path or method (a batch's lists are made again)


def _settings_changed(character) -> None:
    """A setting its crowd's batch relies on was set: counted in :data:`SETTINGS`, and its crowd told."""
    SETTINGS[0] += 1
    character._tell_crowd()


def _soles(skin: SkinWeights, skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray] | None:
    """The weights file's bind points that the skeleton's feet carry (:func:`~engine.animation.retarget.sole_points`,
    each by its heaviest joint); None when the file has no points."""
    from engine.skinning.weights_error import weight_table
    points = np.asarray(skin.points, float)
    if not len(points):
        return None
    owners = weight_table(skin, skeleton, skin.vertex_count())[: len(points)].argmax(axis=1)
    return sole_points(skeleton, points, owners)


def _clips_for(paths: list[str | Path], skin: SkinWeights, weights_name: str,
               bind: Skeleton | None = None) -> tuple[Skeleton, list[AnimationClip]]:
    """The character's skeleton and every HTR's clip for it. The skeleton is the first HTR whose joints include
    every joint the weights name, or else the ``bind`` skeleton (``--bind-pose``) if it has them. A clip for
    another rig is retargeted onto it (:mod:`engine.animation.retarget`), with a warning that says so. Neither:
    the first HTR is named, with what it lacks."""
    loaded = [AnimationClip.load(p) for p in paths]
    fits = [all(n in clip.joint_names for n in skin.joint_names) for _, clip in loaded]
    if any(fits):
        skeleton = loaded[fits.index(True)][0]
    elif bind is not None and all(n in bind for n in skin.joint_names):
        skeleton = bind
    else:
        lacking = [n for n in skin.joint_names if n not in loaded[0][1].joint_names]
        raise MismatchError(f"{paths[0]}: this clip's skeleton lacks {len(lacking)} of the {len(skin.joint_names)} "
                            f"joints {weights_name} names ({listed(lacking, 5)}): it cannot be this mesh's skeleton "
                            "(with --bind-pose FILE of the mesh's rig, it is retargeted onto that rig)")
    clips = []
    own = [all(n in clip.joint_names for n in skeleton.names) for _, clip in loaded]
    # (a clip of another rig stands the skin's lowest point on its feet on the ground, not the feet's lowest joint)
    soles = _soles(skin, skeleton) if bind is None and not all(own) else None
    for path, (rig, clip), fits in zip(paths, loaded, own, strict=True):
        if fits:
            clips.append(clip)
            continue
        moved, joints = retarget(clip, rig, skeleton, soles=soles)
        warnings.warn(f"{path}: a clip for another rig ({len(rig)} joints): {joints.line()}", stacklevel=3)
        clips.append(moved)
    return skeleton, clips


def _morphs_beside(obj: str | Path, mesh: OBJMesh, clips: list[AnimationClip]
                   ) -> tuple[MorphTargets | None, list[AnimationClip]]:
    """The OBJ's morph targets when ``<stem>_morphs.json`` is beside it (what ``convert`` writes), and the clips with
    the weight tracks it has for them (by HTR file name); a track of another length than its clip is refused."""
    from engine.formats.morph_files import morph_json_for, read_morph_files
    path = morph_json_for(obj)
    if not path.is_file():
        return None, clips
    targets, tracks = read_morph_files(path, mesh)
    out = []
    for clip in clips:
        if clip.name in tracks:
            names, weights = tracks[clip.name]
            if len(weights) != clip.num_frames:
                raise FormatError(path, f"clips.{clip.name}.weights", f"{len(weights)} weights per target for a clip "
                                  f"of {clip.num_frames} frames: one per frame expected")
            clip = replace(clip, morph_names=names, morph_weights=weights)
        out.append(clip)
    return targets, out


class SkinnedGameObject(GameObject):
    """A joint of a skinned character, or, for the root made by :meth:`load`, the character itself."""

    # whether the tree path calls the lab's functions joint by joint (a handout's student code). The course kit
    # sets it from outside (``game``'s viewer, the grader): the core knows nothing of handouts
    lab_functions_default = False
    crowd = None  # the Crowd whose batch updates and draws this character, if one does (engine/skinning/crowd.py)

    def __init__(self, name: str, character: SkinnedGameObject | None = None, joint_index: int = -1):
        super().__init__(name)
        self.character = character if character is not None else self
        self.joint_index = joint_index
        self.slot = joint_index  # the joint's slot in the accumulator (the root's is the last, set at load)
        self._placed = False  # a joint, once under its skeleton parent, stays there

    @property
    def is_root(self) -> bool:
        return self.character is self

    def _tell_crowd(self) -> None:
        """Something the crowd's batch relies on changed (a joint set by hand, a move, a component, the path)."""
        crowd = self.character.crowd
        if crowd is not None:
            crowd.touch(self.character)

    skinning_path = told_property("skinning_path", "``tree``, ``palette`` or ``gpu`` (:data:`SKINNING_PATHS`).",
                                  _settings_changed)
    skinning_method = told_property("skinning_method", "``linear``, ``dq`` or ``blend`` (:data:`SKINNING_METHODS`).",
                                    _settings_changed)

    # -- building the character ------------------------------------------------------------------
    @classmethod
    def load(cls, obj: str | Path, weights: str | Path, htr: str | Path | Sequence[str | Path],
             name: str | None = None, bind: str = "auto", bind_pose: str | Path | Skeleton | None = None
             ) -> SkinnedGameObject:
        """Load the lab's three files (several HTR files give several clips of one skeleton).

        ``bind``: how the weights meet the OBJ's ``v`` lines (``auto``, ``index``, ``position``; see
        :func:`~engine.skinning.vertex_match.match_vertices`). ``bind_pose``: the bind skeleton from another file of
        the same rig (an HTR path, or a :class:`Skeleton` read from an FBX or glTF), for an HTR whose base pose is
        no bind pose. A base pose that cannot be the mesh's bind pose is refused (a :class:`MismatchError`)."""
        paths = [htr] if isinstance(htr, (str, Path)) else list(htr)
        skin = read_weights(weights)
        bind_skeleton = None
        source = str(paths[0])
        if bind_pose is not None:
            source = str(bind_pose) if not isinstance(bind_pose, Skeleton) else "the bind pose given"
            bind_skeleton = AnimationClip.load(bind_pose)[0] if not isinstance(bind_pose, Skeleton) else bind_pose
        skeleton, clips = _clips_for(paths, skin, Path(weights).name, bind_skeleton)
        if bind_skeleton is not None and skeleton is not bind_skeleton:
            skeleton = rebind(skeleton, bind_skeleton, source)
        mesh = read_obj(obj)
        morphs, clips = _morphs_beside(obj, mesh, clips)
        data = SkinData.build(mesh, skin, skeleton, clips, bind, morphs)
        require_fit(data.mesh.positions, data.binding.matrix, skeleton, source, str(obj))
        return cls.instance(data, name or Path(obj).stem)

    @classmethod
    def from_data(cls, mesh: OBJMesh, weights: SkinWeights, skeleton: Skeleton,
                  clips: Sequence[AnimationClip], name: str = "character", bind: str = "auto",
                  morphs: MorphTargets | None = None) -> SkinnedGameObject:
        """A character of data in memory (no bind-pose check: the caller made it consistent); ``morphs``: its mesh's
        morph targets."""
        return cls.instance(SkinData.build(mesh, weights, skeleton, list(clips), bind, morphs), name)

    @classmethod
    def instance(cls, data: SkinData, name: str = "character") -> SkinnedGameObject:
        """A character on shared bind data: its own joints, pose and vertex array, and an :class:`Animator` of its
        clips (one layer: the base), playing the first."""
        root = cls(name)
        root._init_character(data)
        if data.clips:
            root.add_component(Animator(data.clips)).set_clip(0)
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

    @classmethod
    def from_skeleton(cls, skeleton: Skeleton, clips: Sequence[AnimationClip], name: str = "skeleton") -> SkinnedGameObject:
        """A skeleton with no skin (an HTR alone): a marker at each joint stands in for the mesh."""
        from engine.skinning.joint_markers import joint_markers
        mesh, weights = joint_markers(skeleton)
        return cls.from_data(mesh, weights, skeleton, clips, name)

    def _init_character(self, data: SkinData) -> None:
        self.data = data
        self.pose = Pose(data.skeleton)
        if data.morphs is not None:
            self.pose.hold_morphs(data.morphs.targets.defaults)
        self._morphed_columns: np.ndarray | None = None  # the morphed bind mesh by component, and the weights it has
        self._morphed_for: bytes | None = None
        self._blended_for: bytes | None = None  # the morph weights the last morphed blend had
        # the intermediate mesh ("we are effectively creating a new OBJ file every frame"), as uploaded
        self.vertices = data.vertices.copy()
        self.batch_skinned = False
        self.accumulator = TreeAccumulator(data, self.pose)
        self.slot = len(data.skeleton.names)  # the root's slot in it: the vertices no joint moves
        self.skinning_path = "tree"
        self.skinning_method = "blend" if data.blend.any() else "linear"  # a dual-quaternion skin says so
        self.lab_functions = SkinnedGameObject.lab_functions_default
        self.mesh_listeners: list[MeshListener] = []
        self.stats = {"joint_visits": 0, "mesh_handoffs": 0, "skin_ms": 0.0}
        self._root_moved = True
        self._attachments: list[GameObject] | None = None
        self._extras: list[GameObject] | None = None
        self._joint_components: list | None = None
        self.joints: list[SkinnedGameObject] = []
        for j, joint_name in enumerate(data.skeleton.names):
            joint = SkinnedGameObject(joint_name, self, j)
            joint.slot = j
            parent = self if data.skeleton.parents[j] < 0 else self.joints[data.skeleton.parents[j]]
            GameObject.add_child(parent, joint)
            joint._placed = True  # from now on it stays under this parent
            self.joints.append(joint)
        self._animator: Animator | None = None

    # shared data, by its lab names
    @property
    def bind_mesh(self) -> OBJMesh:
        return self.data.mesh

    @property
    def skeleton(self) -> Skeleton:
        return self.data.skeleton

    @property
    def clips(self) -> list[AnimationClip]:
        return self.data.clips

    @property
    def binding(self):
        return self.data.binding

    @property
    def morphs(self) -> MorphWeights:
        """The morph targets' weights by name (``character.morphs["Smile"] = 0.7``); empty when the mesh has none."""
        return MorphWeights(self)

    def shape_weights(self) -> np.ndarray:
        """(S,) how much of each morph shape the pose's weights apply (in-betweens resolved); empty without morphs."""
        morphs = self.data.morphs
        return np.zeros(0) if morphs is None else morphs.targets.shape_weights(self.pose.morph_weights)

    @property
    def morphing(self) -> bool:
        """Whether any morph shape is applied now (a weight not zero)."""
        return self.data.morphs is not None and np.count_nonzero(self.pose.morph_weights) > 0

    def bind_columns_now(self) -> np.ndarray:
        """(6,G) the bind positions and normals the CPU paths skin now: the bind mesh's, or with the morph targets
        at their weights added (one compiled pass, made again only when the weights change)."""
        data = self.data
        if not self.morphing:
            return data.bind_columns
        weights = self.pose.morph_weights.tobytes()  # (a bytes compare: the quickest test of 50 floats)
        if self._morphed_for != weights:
            if self._morphed_columns is None:
                self._morphed_columns = np.empty_like(data.bind_columns)
            shape_weights = self.shape_weights()
            active = np.flatnonzero(shape_weights)
            morphs = data.morphs
            add_morphs(data.bind_columns, *morphs.kernel_layout, active, shape_weights[active], self._morphed_columns)
            self._morphed_for = weights
        return self._morphed_columns

    # -- a joint's transform lives in the character's pose ---------------------------------------
    def _joint_pose(self) -> tuple[Pose, int] | None:
        return (self.character.pose, self.joint_index) if self.joint_index >= 0 else None

    position = _pose_property("translations", GameObject.position)
    rotation = _pose_property("rotations", GameObject.rotation)
    scale = _pose_property("scales", GameObject.scale)

    def set_local(self, position, rotation, scale) -> None:
        at = self._joint_pose()
        if at is None:
            super().set_local(position, rotation, scale)
            return
        pose, j = at
        pose.translations[j] = np.asarray(position, dtype=np.float64).reshape(3)
        pose.rotations[j] = np.asarray(rotation, dtype=np.float64).reshape(4)
        pose.scales[j] = np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,))
        pose.dirty = True
        self._invalidate_world()
        self._tell_crowd()

    @property
    def local_matrix(self) -> np.ndarray:
        if self.is_root:
            return super().local_matrix
        return self.character.computed_pose().local[self.joint_index]

    @property
    def world_matrix(self) -> np.ndarray:
        if self.is_root:
            return super().world_matrix
        return self.character.computed_pose().world[self.joint_index]

    def _simple_move(self) -> bool:
        return self.is_root and self.crowd is None and not self._extras_list() and not self._attachment_list()

    def _invalidate_world(self) -> None:
        if self.is_root:  # the joints read the pose (no cache of their own): what hangs from them is told once
            self._root_moved = True
            self._tell_crowd()
            self._world = None
            MOVES[0] += 1
            for child in self._extras_list():
                child._invalidate_world()
            self._invalidate_attachments()
        else:  # the joints' world matrices are recomputed as a batch; objects hanging from joints are told
            self.character._invalidate_attachments()

    def _attachment_list(self) -> list[GameObject]:
        """Objects attached to joints (not joints themselves), in skeleton order."""
        if self._attachments is None:
            self._attachments = [c for j in self.joints for c in j.children if not isinstance(c, SkinnedGameObject)]
        return self._attachments

    def _invalidate_attachments(self) -> None:
        """Objects attached to joints drop their cached world matrices."""
        for attached in self._attachment_list():
            attached._invalidate_world()

    def _extras_list(self) -> list[GameObject]:
        """The root's children that are not joints (kept until the children change)."""
        if self._extras is None:
            self._extras = [c for c in self.children if not isinstance(c, SkinnedGameObject)]
        return self._extras

    def _joint_component_list(self) -> list:
        """The joints' components in skeleton order (kept until a joint's components change)."""
        if self._joint_components is None:
            self._joint_components = [c for joint in self.joints for c in joint.components]
        return self._joint_components

    def add_component(self, component):
        self.character._joint_components = None
        self._tell_crowd()
        return super().add_component(component)

    def remove_component(self, component) -> None:
        self.character._joint_components = None
        self._tell_crowd()
        super().remove_component(component)

    def check_move(self, parent: GameObject | None) -> None:
        """A joint stays where its skeleton puts it: under its parent joint (or the character's root)."""
        if self.is_root or not self._placed:
            return
        skeleton_parent = self.character.skeleton.parents[self.joint_index]
        expected = self.character if skeleton_parent < 0 else self.character.joints[skeleton_parent]
        if parent is not expected:
            raise SceneGraphError(f"joint {self.name!r} belongs to {self.character.name!r}'s skeleton, under "
                                  f"{expected.name!r}: it cannot be moved (attach an object to it instead)")

    def add_child(self, child: GameObject, keep_world: bool = False) -> GameObject:
        self.character._attachments = self.character._extras = None
        self._tell_crowd()
        return super().add_child(child, keep_world)

    def _forget_child(self, child: GameObject) -> None:
        """A child leaves (removed, or moved under another parent, which may not be of this character): the
        character's lists of its extras and attachments are made again."""
        self.character._attachments = self.character._extras = None
        self._tell_crowd()
        super()._forget_child(child)

    def computed_pose(self) -> Pose:
        """The pose with every joint's matrices up to date (computed in one batch when anything changed)."""
        pose = self.pose
        if pose.dirty or self._root_moved:
            pose.compute(self.world_matrix)
            self._root_moved = False
        return pose

    def joint_world_matrices(self) -> np.ndarray:
        """(J,4,4) world matrices of the joints, in skeleton order."""
        return self.computed_pose().world

    @property
    def gpu_palette(self) -> np.ndarray:
        """(J+1,4,4) skinning matrices ``T_j^W · (T_j^Bind)^-1``, then the root's (for unweighted vertices)."""
        return self.computed_pose().palette()

    # -- the animator ----------------------------------------------------------------------------
    def add_clip(self, clip: AnimationClip) -> str:
        """A clip of this skeleton's joints (in any order) for this character: kept with its data and handed to its
        animator; returns its name there."""
        clip = clip.reordered(self.skeleton.names)
        self.data.clips.append(clip)
        return self.animator.add_clip(clip) if self.animator is not None else clip.name

    @property
    def animator(self) -> Animator | None:
        """The character's :class:`Animator` (the first on its root), which plays its clips; None when it has none."""
        if self._animator is None or self._animator.owner is not self:
            self._animator = self.get_component(Animator)
        return self._animator

    def update(self, dt: float) -> None:
        """The root updates components as the scene graph does: its own (the :class:`Animator` poses the joints), its
        non-joint children, and, parents first, each joint's components and attachments."""
        if not self.is_root:
            super().update(dt)
            return
        for component in list(self.components):
            if component.enabled and component.system is None:
                run_update(component, dt)
        for child in self._extras_list():
            child.update(dt)
        for component in self._joint_component_list():  # a flat walk, parents first, instead of the recursion
            if component.enabled and component.system is None:
                run_update(component, dt)
        for attached in self._attachment_list():
            attached.update(dt)

    update.runs_components_only = True

    # -- drawing: the lab's skinning pipeline ----------------------------------------------------
    def draw(self) -> None:
        if not self.is_root:
            self.add_skinning_terms()
            for child in self.children:
                child.draw()
            return
        start = time.perf_counter()
        stats, method, path = self.stats, self.skinning_method, self.skinning_path
        stats["joint_visits"] = 0
        if path == "gpu" and method == "linear":  # (the shader skins: the pose is all there is to make)
            self.computed_pose()
            for child in self._extras_list():
                child.draw()
            stats["skin_ms"] = (time.perf_counter() - start) * 1000.0
            if self.components:
                self.draw_components()
            return
        pose = self.computed_pose()
        if method not in SKINNING_METHODS:
            raise ValueError(f"unknown skinning method {method!r}; expected one of {SKINNING_METHODS}")
        if method != "linear" and path != "palette":  # (the palette path does it itself)
            pose.dq_rigid = dual_quaternion_palette(pose.skin, pose.dq, pose.dq_scale)  # each joint's rigid part, scale
        if path == "tree":
            try:
                self.accumulator.use_bind(morphed_rows(self.data.bind_rows, self.data.morphs, self.shape_weights())
                                          if self.morphing else None)
                self.accumulator.prepare(method)
                self.add_skinning_terms()  # the root's own term: the vertices no joint moves
                for child in self.children:
                    child.draw()
                self.finish_tree()
                stats["not_implemented"] = ""
            except NotImplementedError as exc:  # a handout whose stubs are not filled in: the bind pose, and why
                if not self.lab_functions:
                    raise
                self.vertices[:] = self.data.vertices
                stats["not_implemented"] = str(exc)
        else:  # no tree walk: only what is not a joint is drawn
            if path == "palette":
                if self.batch_skinned:  # a Crowd has just skinned it with the others
                    self.batch_skinned = False
                else:
                    self.skin_palette()
            for child in self._extras_list():
                child.draw()
        if path != "gpu":  # the shader skins the bind mesh itself: nothing to hand over
            stats["mesh_handoffs"] += 1
            for listener in self.mesh_listeners:
                listener(self.vertices)
        stats["skin_ms"] = (time.perf_counter() - start) * 1000.0
        if self.components:
            self.draw_components()

    def finish_tree(self) -> None:
        """The root's sum of the joints' terms per vertex (``sum_j``), into the vertex array."""
        self.accumulator.finish(self.skinning_method, self.vertices,
                                self.data.dq_work if self.skinning_method != "linear" else None, self.lab_functions)

    def add_skinning_terms(self) -> None:
        """This joint's term of the skinning equation, for all of its vertices and normals at once."""
        character = self.character
        if self.joint_index >= 0:
            character.stats["joint_visits"] += 1
        method = character.skinning_method
        if not character.lab_functions:  # the joint's term matrix, made for all joints at once by the root
            character.accumulator.add(self.slot, method)
            return
        if method != "dq":  # the lab's functions, one joint at a time (a handout's student code)
            world = character.pose.world[self.joint_index] if self.joint_index >= 0 else character.world_matrix
            bind = character.skeleton.bind_world[self.joint_index] if self.joint_index >= 0 else np.eye(4)
            skin = skinning_matrix(world, bind)
            character.accumulator.add_lab(self.slot, skin[:3], normal_matrix(skin))
        if method != "linear":
            character.accumulator.add(self.slot, "dq")

    def skin_palette(self) -> None:
        """The whole equation at once over the joint matrix palette (no tree walk)."""
        pose, data, method = self.computed_pose(), self.data, self.skinning_method
        if method == "linear" and data.morphs is not None:
            weights = self.pose.morph_weights.tobytes()  # (bytes compares: the quickest tests of 50 floats)
            if weights != self._blended_for and weights != data.no_morph_bytes and data.runs_pay:
                self._blended_for = weights  # changing weights: each run morphed where the blend reads it
                morphed_blend(pose.skin, pose.normal, data.blend_runs, data.morph_pieces, self.shape_weights(),
                              data.bind_columns, self.vertices)
                return
            # (weights that stand still: the morphed bind mesh made once, then the plain blend reads it)
        columns = self.bind_columns_now()
        if method != "dq":
            palette_blend(pose.skin, pose.normal, data.blend_runs, data.joints, data.weights, columns, self.vertices)
        if method != "linear":
            pose.dq_rigid = dual_quaternion_palette(pose.skin, pose.dq, pose.dq_scale)
            dual_quaternion_blend(pose.dq, pose.dq_scale, pose.dq_rigid, data.joints, data.weights, columns,
                                  data.blend, method == "blend", data.dq_work, self.vertices)

    # -- the skinned mesh as an OBJMesh ----------------------------------------------------------
    @property
    def skinned_mesh(self) -> OBJMesh:
        """The current skinned mesh in the bind mesh's ``v`` order and topology, one normal per GPU vertex."""
        data, mesh = self.data, self.data.mesh
        positions = np.zeros((mesh.vertex_count, 3))
        positions[data.corner_v] = self.vertices[:, :3]
        skinned = mesh.copy()
        skinned.positions = positions
        skinned.normals = self.vertices[: data.drawn, 3:6].astype(np.float64)
        skinned.corners[:, 2] = np.arange(data.drawn)
        return skinned

    def pose_mesh(self, frame: int | None = None, seconds: float | None = None) -> OBJMesh:
        """The skinned mesh at a whole frame (0 is the first in the file) or a time of the animator's clip (or the
        pose as it stands), without GL."""
        if self.animator is not None and (frame is not None or seconds is not None):
            self.animator.seek(frame, seconds)
        self.draw()
        if self.skinning_path == "gpu":
            self.skin_palette()
        return self.skinned_mesh
