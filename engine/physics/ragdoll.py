"""``Ragdoll``: a character that goes limp, falls as its bones' capsules do, comes to rest and gets up again.

Its states (``state``): ``animated`` (its Animator poses it; nothing of it is simulated but its kinematic capsule),
``ragdoll`` (the :class:`~engine.physics.physics_system.PhysicsSystem` simulates its bodies, made from its rig by
:class:`~engine.physics.ragdoll_rig.RagdollRig`, and writes their poses into its joints: ``T_j^W`` comes from the
simulation, and every skinning path skins it as any pose), and ``getting_up`` (its Animator crossfades from the pose
it came to rest in to what it played before, over ``get_up`` seconds; then ``animated``). :meth:`go_limp` starts it:
the bodies begin with the animation's velocities, plus a push. While it is limp its other components (controller,
foot IK, looks, its Animator, its capsule) are off.
"""

from __future__ import annotations

import weakref

import numpy as np
from numba import njit

from engine.animation.clip import AnimationClip
from engine.animation.look_kernels import matrix_quat
from engine.maths import invert_affine
from engine.physics.ragdoll_rig import RagdollRig
from engine.scene.component import Component, structure_changed

STATES = ("animated", "ragdoll", "getting_up")
REST_SPEED = 15.0  # cm/s for a 1.8 m character (in proportion to its height): its bodies' mass-weighted speed
# (physics_system.rest_speed) below it for REST_TIME, and the ragdoll is at rest (PhysX's articulation sleep: its
# kinetic energy per unit mass below a threshold for 0.4 s)
REST_TIME = 0.4
LONGEST = 4.0  # seconds limp at most
RIGS: dict[int, RagdollRig] = {}  # by id of a character's data (while it lives): its instances share one rig


@njit(cache=True)
def world_to_local(world, parents, root, out):  # pragma: no cover - compiled
    """``out`` (J,7): each joint's translation and rotation quaternion (x, y, z, w; w >= 0) in its parent's frame (the
    root's for a root joint), the joints' and the parents' scale taken out of the rotation."""
    a, c, m, inverse = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for j in range(world.shape[0]):
        p = parents[j]
        above = root if p < 0 else world[p]
        for k in range(3):  # unit columns: rotations
            na = np.sqrt(above[0, k] ** 2 + above[1, k] ** 2 + above[2, k] ** 2)
            nc = np.sqrt(world[j, 0, k] ** 2 + world[j, 1, k] ** 2 + world[j, 2, k] ** 2)
            for i in range(3):
                a[i, k] = above[i, k] / na
                c[i, k] = world[j, i, k] / nc
        for i in range(3):  # the parent's 3x3 inverted by its cofactors
            for k in range(3):
                inverse[k, i] = (above[(i + 1) % 3, (k + 1) % 3] * above[(i + 2) % 3, (k + 2) % 3]
                                 - above[(i + 1) % 3, (k + 2) % 3] * above[(i + 2) % 3, (k + 1) % 3])
        det = above[0, 0] * inverse[0, 0] + above[0, 1] * inverse[1, 0] + above[0, 2] * inverse[2, 0]
        d0, d1, d2 = world[j, 0, 3] - above[0, 3], world[j, 1, 3] - above[1, 3], world[j, 2, 3] - above[2, 3]
        for i in range(3):
            out[j, i] = (inverse[i, 0] * d0 + inverse[i, 1] * d1 + inverse[i, 2] * d2) / det
            for k in range(3):
                m[i, k] = a[0, i] * c[0, k] + a[1, i] * c[1, k] + a[2, i] * c[2, k]
        matrix_quat(m, out[j, 3:])  # the local rotation


@njit(cache=True)
def pose_from_bodies(body_world, body_of, scales, riders, ride, held, parents, root, out):  # pragma: no cover
    """``out`` (J,7) each joint's local translation and rotation (:func:`world_to_local`) when the bodies stand at
    ``body_world`` (B,4,4, cm): a joint with a body (``body_of[j] >= 0``) takes its body's matrix with its own
    ``scales[j]`` per column; each of ``riders`` (parents first) rides on its parent by ``ride[j]``; any other joint
    keeps ``held[j]``."""
    world = held.copy()
    for j in range(world.shape[0]):
        b = body_of[j]
        if b >= 0:
            for i in range(4):
                for k in range(3):
                    world[j, i, k] = body_world[b, i, k] * scales[j, k]
                world[j, i, 3] = body_world[b, i, 3]
    for r in range(riders.shape[0]):
        j, p = riders[r], parents[riders[r]]
        for i in range(4):
            for k in range(4):
                world[j, i, k] = (world[p, i, 0] * ride[j, 0, k] + world[p, i, 1] * ride[j, 1, k]
                                  + world[p, i, 2] * ride[j, 2, k] + world[p, i, 3] * ride[j, 3, k])
    world_to_local(world, parents, root, out)


def rig_of(data) -> RagdollRig:
    """The ragdoll rig of a character's data, made once; it goes when the data does (so a data that takes a freed
    one's id is never given its rig)."""
    if id(data) not in RIGS:
        RIGS[id(data)] = RagdollRig.from_data(data)
        weakref.finalize(data, RIGS.pop, id(data), None)
    return RIGS[id(data)]


class Ragdoll(Component):
    """The character's ragdoll (on its root; see the module's doc)."""

    def __init__(self, get_up: float = 1.0):
        self.get_up, self.state = float(get_up), "animated"
        self.rig: RagdollRig | None = None
        self.previous: np.ndarray | None = None  # the joints' world matrices a step ago (for the start velocities)
        self.push = np.zeros(3)
        self.limp_time = self.still_time = 0.0
        self._off: list = []
        self._resume: str | None = None
        self.world: np.ndarray | None = None  # the joints' world matrices at the moment it went limp
        self.size = 1.0  # its height / 1.8 m

    def on_attach(self, owner) -> None:
        self.rig = rig_of(owner.data)
        self.size = float(np.ptp(owner.data.mesh.positions[:, 1])) / 180.0 or 1.0

    # -- going limp and getting up ----------------------------------------------------------------
    def go_limp(self, push=(0.0, 0.0, 0.0)) -> bool:
        """Go limp now (if animated), the bodies moving as the animation did, plus ``push`` (cm/s). Whether it did."""
        if self.state != "animated":
            return False
        character = self.owner
        self.world = character.joint_world_matrices().copy()
        self.push = np.asarray(push, float).reshape(3)
        animator = character.animator
        self._resume = animator.state if animator is not None else None
        self._off = [c for c in [*character.components, *character._joint_component_list()]
                     if c is not self and c.enabled]
        for component in self._off:
            component.enabled = False
        parents = self._parents = np.asarray(character.skeleton.parents)
        self._scales = np.linalg.norm(self.world[:, :3, :3], axis=1)
        self._riders = np.array([j for j in range(len(parents)) if self.rig.body_of[j] < 0 and parents[j] >= 0],
                                np.int64)
        self._ride = np.zeros_like(self.world)  # (each rider's place on its parent, as it was when it went limp)
        for j in self._riders:
            self._ride[j] = invert_affine(self.world[parents[j]]) @ self.world[j]
        self.state, self.limp_time, self.still_time = "ragdoll", 0.0, 0.0
        structure_changed()
        return True

    def start_velocities(self, dt: float) -> np.ndarray:
        """(B,3) each body's velocity as the animation moved its joint (cm/s), plus the push."""
        joints = self.rig.joints
        if self.previous is None or dt <= 0:
            moving = np.zeros((len(joints), 3))
        else:
            moving = (self.world[joints, :3, 3] - self.previous[joints, :3, 3]) / dt
        return moving + self.push

    def remember(self) -> None:
        """Animated: the joints' world matrices now (the next step's start velocities, if it goes limp)."""
        self.previous = self.owner.joint_world_matrices().copy()

    def write_pose(self, body_world: np.ndarray) -> None:
        """The bodies' world matrices (B,4,4, cm) into the character's pose: each joint with a body takes its body's
        (with the joint's own scale), the others ride along with their parents as they were when it went limp (one
        compiled call, :func:`pose_from_bodies`)."""
        character = self.owner
        pose = character.pose
        out = np.empty((len(self.world), 7))
        pose_from_bodies(np.ascontiguousarray(body_world), self.rig.body_of, self._scales, self._riders, self._ride,
                         self.world, self._parents, np.ascontiguousarray(character.world_matrix), out)
        pose.translations[:] = out[:, :3]
        pose.rotations[:] = out[:, 3:]
        pose.dirty = True
        character._invalidate_attachments()

    def locals_into(self, world: np.ndarray, translations: np.ndarray, rotations: np.ndarray) -> None:
        """Every joint's local translation and rotation (scale out) of joint world matrices ``world`` (J,4,4), in one
        compiled pass (:func:`world_to_local`)."""
        out = np.empty((len(world), 7))
        world_to_local(np.ascontiguousarray(world), self._parents, np.ascontiguousarray(self.owner.world_matrix), out)
        translations[:] = out[:, :3]
        rotations[:] = out[:, 3:]

    def after_step(self, dt: float, speed: float) -> None:
        """Limp: at rest (its bodies' mass-weighted ``speed`` below :data:`REST_SPEED` for :data:`REST_TIME`), or
        limp too long, it gets up. Getting up: animated again once the crossfade is over."""
        if self.state == "ragdoll":
            self.limp_time += dt
            self.still_time = self.still_time + dt if speed < REST_SPEED * self.size else 0.0
            if self.still_time >= REST_TIME or self.limp_time >= LONGEST:
                self.stand_up()
        elif self.state == "getting_up":
            animator = self.owner.animator
            if animator is None or animator.fade is None:
                self.state = "animated"

    def stand_up(self) -> None:
        """From the pose it lies in: the character's root under its hips, its Animator crossfading from that pose to
        what it played before, its components on again."""
        character = self.owner
        world = character.joint_world_matrices().copy()
        hips = world[self.rig.joints[0], :3, 3]
        character.position = np.array([hips[0], character.position[1], hips[2]])
        root = character.world_matrix
        parents = self._parents
        t, q = np.zeros((len(parents), 3)), np.zeros((len(parents), 4))
        self.locals_into(world, t, q)
        scales = np.linalg.norm(world[:, :3, :3], axis=1).mean(axis=1) / \
            np.linalg.norm(root[:3, :3], axis=0).mean()
        pose_clip = AnimationClip("lying", 30.0, t[None], q[None], scales[None], list(character.skeleton.names))
        for component in self._off:
            component.enabled = True
        self._off = []
        animator = character.animator
        if animator is not None:
            name = "lying"
            if name in animator.clips:
                animator.clips[name] = pose_clip.reordered(character.skeleton.names)
            else:
                name = animator.add_clip(pose_clip)
            animator.set_clip(name)
            animator.play(self._resume, fade=self.get_up)
        self.state = "getting_up"
        structure_changed()
