"""``Editor``: pose a character's joints by hand and by IK, key them over a clip, undo, save as HTR and glTF.

The lab's last line: combine the labs and "you will end up with a pretty powerful animation editor". The editor
holds a :class:`~engine.editing.keyed_clip.KeyedClip` over one of the character's clips (or over the bind pose),
the current frame, the selection, the edits made since the last key (``pending``: as in Blender or Maya, an
unkeyed edit is dropped when the frame changes) and pinned effectors. Every change is undoable: each edit saves
the state before it, so undo restores the pose bit for bit. Playing the result is the Animator's job: the baked
clip is handed to it (:meth:`play`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from engine.animation.clip import AnimationClip
from engine.animation.ik import orthonormal, solve_ccd, solve_two_bone
from engine.editing.keyed_clip import INTERPOLATIONS, KeyedClip, bind_clip
from engine.errors import EngineError
from engine.maths import matrix_to_quat, quat_multiply, quat_to_matrix
from engine.maths.rotation import axis_quat

AXES = {"x": 0, "y": 1, "z": 2}


@dataclass
class State:
    """What undo restores."""

    keys: tuple
    pending: dict
    frame: int
    selected: list[int]
    pins: dict
    pending_morphs: dict


@dataclass
class Editor:
    """Edits ``character``'s clip ``clip`` (an AnimationClip of its skeleton; None: a new clip of ``frames`` frames
    from the bind pose)."""

    character: object
    clip: AnimationClip | None = None
    frames: int = 60
    fps: float = 30.0
    interpolation: str = "linear"
    keyed: KeyedClip = field(init=False)
    frame: int = 0
    selected: list[int] = field(default_factory=list)
    pending: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    pins: dict[int, np.ndarray] = field(default_factory=dict)
    pending_morphs: dict[int, float] = field(default_factory=dict)  # morph weights set but not keyed

    def __post_init__(self) -> None:
        skeleton = self.character.skeleton
        base = self.clip if self.clip is not None else bind_clip(skeleton, self.frames, self.fps, "edited")
        names = self.character.morphs.names
        self.keyed = KeyedClip(skeleton, base.with_morphs(names) if names else base, morph_names=names)
        self._undo: list[State] = []
        self._redo: list[State] = []
        self.character.animator.enabled = False  # the editor poses the character; play() hands the clip back
        self.pose()

    # -- the state --------------------------------------------------------------------------------
    @property
    def skeleton(self):
        return self.character.skeleton

    def joint(self, name: str) -> int:
        if name not in self.skeleton:
            close = [n for n in self.skeleton.names if name.lower() in n.lower()]
            hint = f" (did you mean {', '.join(close[:3])}?)" if close else ""
            raise EngineError(f"no joint {name!r} in the skeleton{hint}")
        return self.skeleton.index(name)

    def _state(self) -> State:
        return State(self.keyed.snapshot(), copy.deepcopy(self.pending), self.frame, list(self.selected),
                     copy.deepcopy(self.pins), dict(self.pending_morphs))

    def _restore(self, state: State) -> None:
        self.keyed.restore(state.keys)
        self.pending, self.frame = state.pending, state.frame
        self.selected, self.pins, self.pending_morphs = state.selected, state.pins, state.pending_morphs
        self.pose()

    def _edit(self) -> None:
        """Before any change: the state to undo to."""
        self._undo.append(self._state())
        self._redo.clear()

    def undo(self) -> bool:
        if not self._undo:
            return False
        self._redo.append(self._state())
        self._restore(self._undo.pop())
        return True

    def redo(self) -> bool:
        if not self._redo:
            return False
        self._undo.append(self._state())
        self._restore(self._redo.pop())
        return True

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    # -- the pose ---------------------------------------------------------------------------------
    def pose(self):
        """The character posed at the current frame: the base, the keys' offsets, then the unkeyed edits."""
        pose = self.character.pose
        pose.sample(self.keyed.base, float(self.frame), loop=False)
        self.keyed.apply(pose.trs, float(self.frame))
        for joint, (rotation, translation) in self.pending.items():
            pose.rotations[joint] = rotation
            pose.translations[joint] = translation
        if len(pose.morph_weights):
            self.keyed.apply_morphs(pose.morph_weights, float(self.frame))
            for target, weight in self.pending_morphs.items():
                pose.morph_weights[target] = weight
        pose.dirty = True
        self.character._invalidate_attachments()
        return self.character.computed_pose()

    def world(self) -> np.ndarray:
        return self.character.computed_pose().world

    def _parent_rotation(self, joint: int) -> np.ndarray:
        parent = int(self.skeleton.parents[joint])
        matrix = self.world()[parent] if parent >= 0 else self.character.world_matrix
        return orthonormal(matrix[:3, :3])

    def _set_local(self, joint: int, rotation: np.ndarray | None = None, translation: np.ndarray | None = None) -> None:
        pose = self.character.pose
        rotation = pose.rotations[joint].copy() if rotation is None else np.asarray(rotation, float)
        translation = pose.translations[joint].copy() if translation is None else np.asarray(translation, float)
        self.pending[joint] = (rotation / np.linalg.norm(rotation), translation)
        self.pose()

    # -- edits ------------------------------------------------------------------------------------
    def select(self, names: list[str] | str) -> None:
        names = [names] if isinstance(names, str) else names
        chosen = list(range(len(self.skeleton))) if names == ["all"] else [] if names == ["none"] else \
            [self.joint(n) for n in names]
        self._edit()
        self.selected = chosen

    def _selection(self) -> list[int]:
        if not self.selected:
            raise EngineError("no joint selected: select JOINT first")
        return self.selected

    def rotate(self, axis: str, degrees: float, space: str = "local") -> None:
        """Turn each selected joint by ``degrees`` about its own ``axis`` (``local``) or the world's (``world``)."""
        if axis not in AXES:
            raise EngineError(f"expected an axis x, y or z, got {axis!r}")
        joints = self._selection()
        self._edit()
        turn = axis_quat(AXES[axis], np.radians(degrees))
        for joint in joints:
            current = self.character.pose.rotations[joint].copy()
            if space == "local":
                new = quat_multiply(current, turn)
            else:  # about a world axis through the joint: P⁻¹ R P q
                parent = self._parent_rotation(joint)
                new = matrix_to_quat(parent.T @ quat_to_matrix(turn) @ parent @ quat_to_matrix(current))
            self._set_local(joint, rotation=new)
        self._hold_pins(exclude=joints)

    def begin_drag(self) -> None:
        """A drag (the gizmo, a numeric field) starts: one undo step for all of it."""
        self._edit()

    def cancel_drag(self) -> None:
        """A drag that changed nothing: its undo step is dropped."""
        if self._undo:
            self._undo.pop()

    def set_world_rotation(self, joint: int, rotation: np.ndarray, record: bool = True) -> None:
        """The joint's world rotation (3x3) set outright (the gizmo; ``record=False`` inside a drag)."""
        self.set_local_rotation(joint, matrix_to_quat(self._parent_rotation(joint).T @ orthonormal(rotation)), record)

    def set_local_rotation(self, joint: int, rotation: np.ndarray, record: bool = True) -> None:
        """The joint's local rotation (a quaternion) set outright (the panel's fields)."""
        if record:
            self._edit()
        self._set_local(joint, rotation=rotation)
        self._hold_pins(exclude=[joint])

    def move(self, offset: np.ndarray, record: bool = True) -> None:
        """Move the skeleton's root joint(s) among the selection (or the first root) by ``offset`` world cm."""
        roots = [j for j in (self.selected or []) if self.skeleton.parents[j] < 0] or \
            [int(np.flatnonzero(self.skeleton.parents < 0)[0])]
        if record:
            self._edit()
        for joint in roots:
            parent = self.character.world_matrix
            local = np.linalg.solve(parent[:3, :3], np.asarray(offset, float))
            self._set_local(joint, translation=self.character.pose.translations[joint] + local)
        self._hold_pins(exclude=roots)

    def ik(self, name: str, target: np.ndarray, chain: int = 2, record: bool = True) -> float:
        """Put joint ``name`` at ``target`` (world cm) by turning the ``chain`` joints above it: two-bone IK for
        2 (a limb, its middle joint bending as it bent), CCD for longer chains. Bone lengths are kept; an
        unreachable target is pointed at, the chain straight. Returns the distance left (cm)."""
        tip = self.joint(name)
        joints = [tip]
        for _ in range(chain):
            parent = int(self.skeleton.parents[joints[-1]])
            if parent < 0:
                raise EngineError(f"{name} has fewer than {chain} joints above it; use chain {len(joints) - 1}")
            joints.append(parent)
        joints.reverse()
        if record:
            self._edit()
        pose = self.character.computed_pose()
        target = np.asarray(target, float)
        if chain == 2:
            a, b, c = joints
            pole = pose.world[b, :3, 3] + (pose.world[b, :3, 3] - (pose.world[a, :3, 3] + pose.world[c, :3, 3]) / 2)
            solve_two_bone(pose, (a, b, c), target, pole, self.character.world_matrix)
        else:
            solve_ccd(pose, joints, target, self.character.world_matrix)
        for joint in joints[:-1]:
            self.pending[joint] = (pose.rotations[joint].copy(), pose.translations[joint].copy())
        self.pose()
        self._hold_pins(exclude=joints)
        # what the solve moved joins the selection, so that the next key keys the limb's new pose
        self.selected = list(dict.fromkeys([*self.selected, *joints, *self.pending]))
        return float(np.linalg.norm(self.world()[tip, :3, 3] - target))

    def pin(self, name: str, pinned: bool = True) -> None:
        """Pin (or unpin) an effector where it stands now: later edits re-solve its limb to keep it there."""
        joint = self.joint(name)
        self._edit()
        if pinned:
            self.pins[joint] = self.world()[joint, :3, 3].copy()
        else:
            self.pins.pop(joint, None)

    def _hold_pins(self, exclude: list[int]) -> None:
        for joint, where in self.pins.items():
            if joint in exclude:
                continue
            b = int(self.skeleton.parents[joint])
            a = int(self.skeleton.parents[b]) if b >= 0 else -1
            if a < 0 or np.linalg.norm(self.world()[joint, :3, 3] - where) < 1e-9:
                continue  # (a root, or a joint with no two above it, has no limb to re-solve)
            pose = self.character.computed_pose()
            pole = pose.world[b, :3, 3] + (pose.world[b, :3, 3] - (pose.world[a, :3, 3] + pose.world[joint, :3, 3]) / 2)
            solve_two_bone(pose, (a, b, joint), where, pole, self.character.world_matrix)
            for k in (a, b):
                self.pending[k] = (pose.rotations[k].copy(), pose.translations[k].copy())
            self.pose()

    def set_frame(self, frame: int) -> None:
        if not 0 <= frame < self.keyed.num_frames:
            raise EngineError(f"frame {frame} is outside the clip (0 to {self.keyed.num_frames - 1}, 0-based)")
        self._edit()
        self.frame, self.pending, self.pending_morphs = int(frame), {}, {}
        self.pose()

    def morph(self, name: str, weight: float, record: bool = True) -> None:
        """Set a morph target's weight at the current frame (keyed by the next :meth:`key`; ``record``: its own undo
        step, else a drag's, begun by :meth:`begin_drag`)."""
        targets = self.character.morphs.targets
        if targets is None:
            raise EngineError(f"{self.character.name!r} has no morph targets")
        try:
            target = targets.index(name)
        except KeyError as exc:
            raise EngineError(exc.args[0]) from None
        if not np.isfinite(weight):
            raise EngineError(f"a morph weight must be a finite number, got {weight}")
        if record:
            self._edit()
        self.pending_morphs[target] = float(weight)
        self.pose()

    def key(self, every: bool = False, interpolation: str | None = None) -> list[int]:
        """Key the selected joints (or ``every`` joint) at the current frame, as they stand now, and every morph
        weight set here (with ``every``: every morph target's weight)."""
        interpolation = interpolation or self.interpolation
        if interpolation not in INTERPOLATIONS:
            raise EngineError(f"expected an interpolation {' or '.join(INTERPOLATIONS)}, got {interpolation!r}")
        morphs = dict(self.pending_morphs)
        if every:
            held = self.character.pose.morph_weights  # (float32: keyed as their shortest decimals)
            morphs = dict(enumerate(float(str(w)) for w in held)) | morphs
        joints = list(range(len(self.skeleton))) if every else ([] if morphs and not self.selected else
                                                               self._selection())
        self._edit()
        pose = self.character.pose
        base_t, base_q, _ = self.keyed.base.sample(float(self.frame), loop=False)
        for joint in joints:
            inverse = base_q[joint] * np.array([-1.0, -1.0, -1.0, 1.0])
            offset = quat_multiply(inverse, pose.rotations[joint])
            self.keyed.set_key(joint, self.frame, offset, pose.translations[joint] - base_t[joint], interpolation)
            self.pending.pop(joint, None)
        for target, weight in morphs.items():
            self.keyed.morph_keys.setdefault(target, {})[self.frame] = weight
        self.pending_morphs = {}
        self.pose()
        return joints

    def delete_key(self, every: bool = False) -> int:
        joints = list(range(len(self.skeleton))) if every else self._selection()
        self._edit()
        removed = sum(self.keyed.delete_key(j, self.frame) for j in joints)
        for target in list(self.keyed.morph_keys) if every else []:
            frames = self.keyed.morph_keys[target]
            removed += frames.pop(self.frame, None) is not None
            if not frames:
                del self.keyed.morph_keys[target]
        self.pending = {j: v for j, v in self.pending.items() if j not in joints}
        self.pose()
        return removed

    def retime(self, frame: int, to: int) -> int:
        """Move the keys at ``frame`` (of the selection, or of every joint) to frame ``to``."""
        for f in (frame, to):
            if not 0 <= f < self.keyed.num_frames:
                raise EngineError(f"frame {f} is outside the clip (0 to {self.keyed.num_frames - 1})")
        self._edit()
        moved = self.keyed.move_key(frame, to, self.selected or None)
        self.pose()
        return moved

    # -- the result -------------------------------------------------------------------------------
    def baked(self) -> AnimationClip:
        return self.keyed.baked(self.keyed.base.name)

    def play(self, loop: bool = True) -> str:
        """Hand the edited clip to the character's Animator and let it play (the editor stops posing)."""
        animator = self.character.animator
        name = animator.add_clip(self.baked())
        animator.set_clip(name)
        animator.playback.loop = loop
        animator.enabled = True
        return name

    def apply(self) -> str:
        """The edited clip replaces, in the character (its data and its Animator), the clip it was made over (or
        what the last apply put there); a new clip joins them. Returns its name in the Animator."""
        clip = self.baked()
        data, animator = self.character.data, self.character.animator
        old = getattr(self, "_applied", None) or self.clip
        self._applied = clip
        places = [k for k, c in enumerate(data.clips) if c is old] if old is not None else []
        if not places:
            return self.character.add_clip(clip)
        data.clips[places[0]] = clip.reordered(self.skeleton.names)
        name = next((n for n, c in animator.clips.items() if c is old), None)
        if name is None:
            return animator.add_clip(data.clips[places[0]])
        animator.clips[name] = data.clips[places[0]]
        self._applied = data.clips[places[0]]
        return name

    def playing_frame(self) -> int:
        """The frame the played clip is at (what the timeline shows during playback)."""
        playback = self.character.animator.playback
        return min(int(playback.frame), self.keyed.num_frames - 1)

    def stop(self) -> None:
        """Stop playback where it is: editing goes on at that frame."""
        frame = self.playing_frame() if self.character.animator.enabled else self.frame
        self.character.animator.enabled = False
        self.frame, self.pending, self.pending_morphs = frame, {}, {}
        self.pose()

    def save(self, path: str | Path) -> Path:
        """The edited clip as HTR (the lab's format), or the character with it as glTF (.glb/.gltf)."""
        from engine.formats.files import check_writable
        path = Path(path)
        check_writable(path)
        clip = self.baked()
        if path.suffix.lower() == ".htr":
            from engine.animation.htr_export import clip_to_htr
            from engine.formats.htr import write_htr
            write_htr(clip_to_htr(self.skeleton, clip), path)
        elif path.suffix.lower() in (".glb", ".gltf"):
            from dataclasses import replace

            from engine.convert.gltf_writer import export_glb
            data = self.character.data
            others = [c for c in data.clips if c.name != clip.name]
            export_glb(replace(data, clips=[clip, *others]), path, self.character.name)
        else:
            raise EngineError(f"{path}: save writes .htr or .glb/.gltf")
        return path
