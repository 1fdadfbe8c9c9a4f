"""``PhysicsSystem``: every rigid body of a scene simulated by MuJoCo, one engine call per scene step.

MuJoCo (``mujoco``, DeepMind's, maintained) is the engine: capsules, boxes, convex hulls, joints with limits, a
stable contact solver, and a 20-box scene steps in about a tenth of Bullet's time here (``python -m engine bench
--only physics``, which runs both). Each scene step (1/60 s) the system

1. moves every kinematic body's mocap to its owner's world pose (the controllers have moved them);
2. hands over any motion a script gave a dynamic body (:meth:`RigidBody.set_motion`);
3. steps the model ``dt / step`` times in one call (``mj_step`` with ``nstep``);
4. writes every dynamic body's pose back to its owner, and its velocity and spin to its RigidBody.

The model is made again when the scene's structure changes (a body added or removed), the moving bodies keeping
where they are and how they move. A state MuJoCo cannot go on from (NaN) is put back to the last good one, with a
warning, never a crash.
"""

from __future__ import annotations

import warnings

import numpy as np

from engine.errors import EngineError
from engine.maths import decompose, invert_affine, matrix_to_quat, quat_to_matrix
from engine.physics.bodies import Collider, RigidBody
from engine.physics.mujoco_model import CM, bind_relative, mjcf
from engine.physics.ragdoll import Ragdoll
from engine.scene.system import System

GRAVITY = (0.0, -981.0, 0.0)  # cm/s², Y up
UNSTABLE = ()  # MuJoCo's warnings of a state it cannot go on from (set below, once mujoco is imported)
STEP = 1.0 / 240.0  # seconds a physics step


def rest_speed(speeds: np.ndarray, masses: np.ndarray) -> float:
    """A ragdoll's speed for coming to rest (cm/s): the root mean square of its bodies' speeds, each weighted by its
    mass, i.e. its kinetic energy per unit mass, as PhysX puts an articulation to sleep. A hand still sliding on the
    floor keeps a lying body awake no longer than its share of the body's mass says."""
    total = float(masses.sum())
    return float(np.sqrt((masses * speeds * speeds).sum() / total)) if total > 0 else 0.0


class PhysicsSystem(System):
    kind = RigidBody
    name = "physics"

    def __init__(self, gravity=GRAVITY, step: float = STEP):
        super().__init__()
        global UNSTABLE
        UNSTABLE = UNSTABLE or _unstable_warnings()
        gravity = np.asarray(gravity, float).reshape(3)
        if not np.isfinite(gravity).all():
            raise EngineError(f"gravity must be three finite numbers (cm/s²), got {gravity.tolist()}")
        if not (np.isfinite(step) and 0 < step <= 0.1):
            raise EngineError(f"the physics step must be from 0 to 0.1 s, got {step:g}")
        self.gravity, self.step_seconds = gravity, float(step)
        self.model = self.data = None
        self.bodies: list[RigidBody] = []
        self.ragdolls: list[Ragdoll] = []
        self.limp: list[Ragdoll] = []
        self._limp_before: dict[int, int] = {}
        self._continued: set[int] = set()
        self._layout: tuple = ()
        self.step_dt = 1.0 / 60.0
        self.warned = False

    # -- the model -------------------------------------------------------------------------------
    def adopt(self, members: list) -> None:
        import mujoco
        old = {id(b): k for k, b in enumerate(self.bodies)}
        state = None
        if self.data is not None:
            state = (self.model, self.data)
        self.members = list(members)
        self.ragdolls = [m for m in members if isinstance(m, Ragdoll)]
        self.bodies = [m for m in members if isinstance(m, RigidBody) and m.enabled]
        self.limp = [r for r in self.ragdolls if r.state == "ragdoll"]
        self._layout = self._states()
        missing = next((b for b in self.bodies if b.owner.get_component(Collider) is None), None)
        if missing is not None:
            raise EngineError(f"{missing.owner.name}: a RigidBody needs a Collider on the same object (its shape)")
        self.model = mujoco.MjModel.from_xml_string(mjcf(self.bodies, self.gravity, self.step_seconds,
                                                         [(r.rig, r.world) for r in self.limp]))
        self.data = mujoco.MjData(self.model)
        self.dynamic = np.array([k for k, b in enumerate(self.bodies) if b.kind == "dynamic"], np.int64)
        self.kinematic = np.array([k for k, b in enumerate(self.bodies) if b.kind == "kinematic"], np.int64)
        body_ids = np.array([self.model.body(f"b{k}").id for k in range(len(self.bodies))], np.int64)
        self.body_ids = body_ids
        self.mocap = np.array([self.model.body_mocapid[body_ids[k]] for k in self.kinematic], np.int64)
        self.qpos = np.array([self.model.jnt_qposadr[self.model.body_jntadr[body_ids[k]]] for k in self.dynamic],
                             np.int64)
        self.qvel = np.array([self.model.jnt_dofadr[self.model.body_jntadr[body_ids[k]]] for k in self.dynamic],
                             np.int64)
        if state is not None:  # the moving bodies go on as they were
            old_model, old_data = state
            for row, k in enumerate(self.dynamic):
                before = old.get(id(self.bodies[k]))
                if before is None or self.bodies[k].kind != "dynamic":
                    continue
                joint = old_model.body_jntadr[old_model.body(f"b{before}").id]
                q, v = old_model.jnt_qposadr[joint], old_model.jnt_dofadr[joint]
                self.data.qpos[self.qpos[row]:self.qpos[row] + 7] = old_data.qpos[q:q + 7]
                self.data.qvel[self.qvel[row]:self.qvel[row] + 6] = old_data.qvel[v:v + 6]
        self._start_ragdolls(state)
        mujoco.mj_forward(self.model, self.data)
        self.limp_bodies = [np.array([self.model.body(f"r{r}_{b}").id for b in range(len(doll.rig))])
                            for r, doll in enumerate(self.limp)]
        lifted = False
        for r, doll in enumerate(self.limp):  # a ragdoll starts out of the floor (a foot's capsule is fatter than the foot)
            depth = -self.lowest_point(r)
            if depth > 0 and id(doll) not in self._continued:
                root = self.model.body(f"r{r}_0").id  # (a rig's root body is its first)
                self.data.qpos[self.model.jnt_qposadr[self.model.body_jntadr[root]] + 1] += depth
                lifted = True
        if lifted:
            mujoco.mj_forward(self.model, self.data)
        self._limp_ids = np.concatenate([*self.limp_bodies, np.zeros(0, np.int64)]).astype(np.int64)
        ends = np.cumsum([0, *map(len, self.limp_bodies)])
        self._limp_rows = [slice(int(a), int(b)) for a, b in zip(ends[:-1], ends[1:], strict=True)]
        self._limp_world = np.tile(np.eye(4), (len(self._limp_ids), 1, 1))  # (the bottom rows stay 0 0 0 1)
        self._limp_last = self.data.xpos[self._limp_ids].copy()
        self._limp_mass = self.model.body_mass[self._limp_ids].copy()

    def _states(self) -> tuple:
        return tuple(r.state for r in self.ragdolls) + tuple(b.enabled for b in self.members if isinstance(b, RigidBody))

    def _start_ragdolls(self, state) -> None:
        """Each limp ragdoll's joints as its character stood when it went limp (a ragdoll already limp before the
        model was made again: as it lay), its root moving as the animation did."""
        model, data = self.model, self.data
        old_model, old_data = state if state is not None else (None, None)
        self._continued = {id(doll) for doll in self.limp if old_model is not None and id(doll) in self._limp_before}
        for r, doll in enumerate(self.limp):
            rig = doll.rig
            continued = id(doll) in self._continued
            for b in range(len(rig)):
                body = model.body(f"r{r}_{b}")
                joint = model.body_jntadr[body.id]
                q, v = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
                if continued:
                    before = self._limp_before[id(doll)]
                    old_joint = old_model.body_jntadr[old_model.body(f"r{before}_{b}").id]
                    oq, ov = old_model.jnt_qposadr[old_joint], old_model.jnt_dofadr[old_joint]
                    width, dofs = (7, 6) if rig.parent_body[b] < 0 else ((1, 1) if rig.hinge_axis[b].any() else (4, 3))
                    data.qpos[q:q + width] = old_data.qpos[oq:oq + width]
                    data.qvel[v:v + dofs] = old_data.qvel[ov:ov + dofs]
                    continue
                if rig.parent_body[b] < 0:
                    data.qvel[v:v + 3] = doll.start_velocities(self.step_dt)[b] * CM
                    continue
                now = bind_relative(rig, b, doll.world)
                bind = bind_relative(rig, b, rig.bind_world)
                turn = bind[:3, :3].T @ now[:3, :3]
                x, y, z, w = matrix_to_quat(turn)
                if rig.hinge_axis[b].any():  # the turn about its axis (a twist or a sideways bend is let go)
                    sign = 1.0 if w >= 0 else -1.0
                    angle = 2 * np.arctan2(sign * np.dot((x, y, z), rig.hinge_axis[b]), abs(w))
                    low, high = np.radians(rig.hinge_range[b])
                    data.qpos[q] = float(np.clip(angle, low, high))
                else:
                    data.qpos[q:q + 4] = (w, x, y, z)
        self._limp_before = {id(doll): r for r, doll in enumerate(self.limp)}

    def claims(self, component) -> bool:
        return isinstance(component, (RigidBody, Ragdoll))

    # -- a step ----------------------------------------------------------------------------------
    def step_batch(self, members: list, dt: float) -> None:
        self._advance(dt)

    def step_each(self, members: list, dt: float) -> None:  # (one engine call either way: the same step)
        self._advance(dt)

    def _advance(self, dt: float) -> None:
        import mujoco
        if self.model is None:
            return
        self.step_dt = dt
        if self._states() != self._layout:  # a ragdoll went limp or stood up this step: the model made again
            self.adopt(self.members)
        for doll in self.ragdolls:
            if doll.state == "animated":
                doll.remember()
        data = self.data
        if len(self.kinematic):
            owners = [self.bodies[k].owner for k in self.kinematic]
            data.mocap_pos[self.mocap] = np.array([_world_position(o) for o in owners]) * CM
            data.mocap_quat[self.mocap] = np.array([_world_rotation(o) for o in owners])[:, [3, 0, 1, 2]]
        for row, k in enumerate(self.dynamic):
            body = self.bodies[k]
            if body.pushed is not None:
                velocity, spin = body.pushed
                rotation = quat_to_matrix(_engine_quat(data.qpos[self.qpos[row] + 3:self.qpos[row] + 7]))
                data.qvel[self.qvel[row]:self.qvel[row] + 3] = velocity * CM
                data.qvel[self.qvel[row] + 3:self.qvel[row] + 6] = rotation.T @ spin  # (a free joint's spin: local)
                body.pushed = None
        good = (data.qpos.copy(), data.qvel.copy(), data.time)
        unstable = [data.warning[w].number for w in UNSTABLE]
        mujoco.set_mju_user_warning(_quiet)  # (MuJoCo's own print: the warning below says it in the engine's words)
        try:
            mujoco.mj_step(self.model, data, nstep=max(1, int(round(dt / self.step_seconds))))
        finally:
            mujoco.set_mju_user_warning(None)
        reset = any(data.warning[w].number > n for w, n in zip(UNSTABLE, unstable, strict=True))
        if reset or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):  # (MuJoCo resets to the start)
            data.qpos[:], data.qvel[:] = good[0], 0.0
            data.time = good[2]
            mujoco.mj_forward(self.model, data)
            if not self.warned:
                warnings.warn("physics: the simulation became unstable (NaN); the bodies were put back where they "
                              "were, at rest", stacklevel=2)
                self.warned = True
        self._write_back()
        self._write_ragdolls(dt)

    def _write_ragdolls(self, dt: float) -> None:
        """Every limp ragdoll's bodies into its character's pose; each ragdoll told how fast its bodies move (all the
        limp bodies read from the engine at once)."""
        data = self.data
        if self.limp:
            ids, world = self._limp_ids, self._limp_world
            positions = data.xpos[ids]
            world[:, :3, :3] = data.xmat[ids].reshape(-1, 3, 3)
            world[:, :3, 3] = positions / CM
            speeds = np.linalg.norm(positions - self._limp_last, axis=1) / (CM * max(dt, 1e-9))
            self._limp_last = positions
            for r, doll in enumerate(self.limp):
                rows = self._limp_rows[r]
                if doll.state == "ragdoll":
                    doll.write_pose(world[rows])
                doll.after_step(dt, rest_speed(speeds[rows], self._limp_mass[rows]))
        for doll in self.ragdolls:
            if doll.state == "getting_up":
                doll.after_step(dt, 0.0)

    def _write_back(self) -> None:
        """Every dynamic body's pose to its owner, its velocity and spin to it (all read at once)."""
        if not len(self.dynamic):
            return
        data = self.data
        at = self.qpos[:, None] + np.arange(7)
        q = data.qpos[at]  # (N,7): position, then w x y z
        rotations = q[:, [4, 5, 6, 3]]
        rotations /= np.linalg.norm(rotations, axis=1, keepdims=True)
        positions = q[:, :3] / CM
        v = data.qvel[self.qvel[:, None] + np.arange(6)]
        turns = quat_to_matrix(rotations)
        spins = np.einsum("nij,nj->ni", turns, v[:, 3:6])
        for row, k in enumerate(self.dynamic):
            body = self.bodies[k]
            owner = body.owner
            if _at_top(owner):
                owner.set_local(positions[row], rotations[row], owner._scale)  # (one invalidation)
            else:  # (under a moved parent: its local pose)
                world = np.eye(4)
                world[:3, :3], world[:3, 3] = turns[row], positions[row]
                local = invert_affine(owner.parent.world_matrix) @ world
                owner.position, owner.rotation = local[:3, 3], matrix_to_quat(local[:3, :3])
            body.velocity, body.spin = v[row, :3] / CM, spins[row]

    # -- what the log and the tests read ---------------------------------------------------------
    def lowest_point(self, r: int) -> float:
        """The lowest point of limp ragdoll ``r``'s capsules (metres, MuJoCo's y)."""
        doll, ids = self.limp[r], self.limp_bodies[r]
        xpos, xmat = self.data.xpos[ids], self.data.xmat[ids].reshape(-1, 3, 3)
        tips = xpos + np.einsum("bij,bj->bi", xmat, doll.rig.tips * CM)
        return float((np.minimum(xpos[:, 1], tips[:, 1]) - doll.rig.radius * CM).min())

    def contacts_with(self, body: RigidBody) -> int:
        """How many contacts ``body`` has now."""
        geom = self.model.geom(f"g{self.bodies.index(body)}").id
        contacts = self.data.contact[: self.data.ncon]
        return int(np.count_nonzero((contacts.geom1 == geom) | (contacts.geom2 == geom)))


def _at_top(owner) -> bool:
    """Whether ``owner`` hangs from the scene's root (or from nothing): its local pose is its world pose."""
    parent = owner.parent
    return parent is None or parent.parent is None


def _world_position(owner) -> np.ndarray:
    return owner.position if _at_top(owner) else owner.world_matrix[:3, 3]


def _world_rotation(owner) -> np.ndarray:
    return owner.rotation if _at_top(owner) else decompose(owner.world_matrix)[1]


def _engine_quat(q) -> np.ndarray:
    """MuJoCo's (w, x, y, z) as the engine's (x, y, z, w), unit."""
    w, x, y, z = q
    out = np.array([x, y, z, w], float)
    return out / np.linalg.norm(out)


def _quiet(message: str) -> None:
    """MuJoCo's warning printer, silenced while it steps (the system says what happened)."""


def _unstable_warnings() -> tuple:
    import mujoco
    w = mujoco.mjtWarning
    return (w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADQACC)
