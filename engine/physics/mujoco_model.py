"""The scene's bodies as a MuJoCo model (MJCF text): metres inside MuJoCo, centimetres outside, Y up on both sides.

Each :class:`~engine.physics.bodies.RigidBody` becomes, by its kind, a geom of the world (static), a mocap body
(kinematic: MuJoCo moves nothing that pushes it, and it pushes what it meets) or a body with a free joint (dynamic),
named ``b<k>`` by its place in the list. The ground is a plane through y = 0, its normal +Y (MuJoCo's plane faces
its local +Z: it is turned by -90° about X).
"""

from __future__ import annotations

import numpy as np

from engine.maths import decompose, matrix_to_quat
from engine.physics.bodies import RigidBody
from engine.physics.ragdoll_rig import unscaled

CM = 0.01  # MuJoCo runs in metres
GROUND_TURN = "0.70710678 -0.70710678 0 0"  # w x y z: the plane's +Z to +Y


def numbers(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def mj_quat(q) -> str:
    """The engine's (x, y, z, w) quaternion as MJCF's ``w x y z``."""
    x, y, z, w = np.asarray(q, float)
    return numbers((w, x, y, z))


def _geom(body: RigidBody, k: int, assets: list[str]) -> str:
    c = body.collider
    friction = f'friction="{c.friction:.6g} 0.005 0.0001"'
    mass = f' mass="{body.mass:.9g}"' if body.kind == "dynamic" else ""
    if c.shape == "box":
        return f'<geom name="g{k}" type="box" size="{numbers(c.size * 0.5 * CM)}" {friction}{mass}/>'
    if c.shape == "sphere":
        return f'<geom name="g{k}" type="sphere" size="{c.radius * CM:.9g}" {friction}{mass}/>'
    if c.shape == "capsule":
        r = c.radius * CM
        return (f'<geom name="g{k}" type="capsule" fromto="0 {r:.9g} 0 0 {c.height * CM - r:.9g} 0" size="{r:.9g}" '
                f'{friction}{mass}/>')
    assets.append(f'<mesh name="m{k}" vertex="{numbers(c.points * CM)}"/>')
    return f'<geom name="g{k}" type="mesh" mesh="m{k}" {friction}{mass}/>'


RAGDOLL_TYPE, RAGDOLL_AFFINITY = 2, 1  # a ragdoll's capsules meet the world and the props, not each other
TWIST_PATCH = 1.0  # a lying capsule's contact patch for turning on the spot (torsional friction): its radius
ROLLING = 0.02  # rolling resistance over the radius, as a soft tyre's (without it a limb rolls on for a second)


def ragdoll_friction(radius: float) -> str:
    """A ragdoll capsule's friction (radius in m): sliding 0.9, and turning and rolling resisted as a body lying on its
    flesh is (MuJoCo's ``condim`` 6), so a limp character comes to rest rather than spinning or rolling slowly on."""
    return f'condim="6" friction="0.9 {TWIST_PATCH * radius:.6g} {ROLLING * radius:.6g}"'


SETTLE = 0.3  # seconds: each joint's damping stops its body's turning in about this time (a limp body, not a spinning one)
DENSITY = 1000.0  # kg/m³ (MuJoCo's default: water, about a body's)


def joint_damping(rig, b: int) -> float:
    """Body ``b``'s joint damping (N·m·s/rad): its capsule's moment of inertia about the joint over :data:`SETTLE`, so a
    2.7 m blob settles as soon as a 1.8 m person."""
    r, length = rig.radius[b] * CM, float(np.linalg.norm(rig.tips[b])) * CM
    mass = DENSITY * np.pi * r * r * (length + 4.0 * r / 3.0)
    return max(mass * (length * length / 3.0 + r * r / 2.0) / SETTLE, 0.01)
# a ragdoll's contacts and joint limits: stiffer than MuJoCo's defaults (0.02 s), as stiff as a 240 Hz step allows
# (2.4 steps), so that a capsule stays out of the floor and a joint within its range to a centimetre and a degree
STIFF_LIMIT = 'solreflimit="0.01 1" solimplimit="0.95 0.99 0.001"'
SOFTNESS = 10.0  # degrees: a limit is soft by a few degrees, so each joint's range is declared this far inside the rig's
# contacts from 1 cm away (a capsule falling at 5 m/s moves 2 cm a step): it lands on the floor, not in it
STIFF = 'solref="0.01 1" solimp="0.95 0.99 0.001" margin="0.01"'


def ragdoll_bodies(r: int, rig, world: np.ndarray) -> str:
    """Ragdoll ``r``'s nested bodies (named ``r<r>_<b>``): the root's at its joint's world pose ``world`` (J,4,4,
    cm) with a free joint, each other body at its bind-pose place in its parent's frame with a ball joint (its
    start, the pose of ``world``, is set apart: :func:`ball_starts`)."""
    children: dict[int, list[int]] = {}
    for b, parent in enumerate(rig.parent_body):
        children.setdefault(int(parent), []).append(b)

    def body(b: int, place: str) -> str:
        tip = rig.tips[b] * CM
        geom = (f'<geom name="r{r}_g{b}" type="capsule" fromto="0 0 0 {numbers(tip)}" size="{rig.radius[b] * CM:.9g}" '
                f'contype="{RAGDOLL_TYPE}" conaffinity="{RAGDOLL_AFFINITY}" {ragdoll_friction(rig.radius[b] * CM)} {STIFF}/>')
        if rig.parent_body[b] < 0:
            joint = '<freejoint/>'
        elif rig.hinge_axis[b].any():
            joint = (f'<joint name="r{r}_j{b}" type="hinge" axis="{numbers(rig.hinge_axis[b])}" '
                     f'range="{numbers(rig.hinge_range[b] + [SOFTNESS, -SOFTNESS])}" limited="true" '
                     f'damping="{joint_damping(rig, b):.6g}" armature="0.005" '
                     f'{STIFF_LIMIT}/>')
        else:
            joint = (f'<joint name="r{r}_j{b}" type="ball" range="0 {rig.limit[b] - SOFTNESS:.6g}" limited="true" '
                     f'damping="{joint_damping(rig, b):.6g}" armature="0.005" {STIFF_LIMIT}/>')
        inner = "".join(body(c, _bind_place(rig, c)) for c in children.get(b, []))
        return f'<body name="r{r}_{b}" {place}>{joint}{geom}{inner}</body>'

    root = children[-1][0]
    position, rotation, _ = decompose(world[rig.joints[root]])
    return body(root, f'pos="{numbers(position * CM)}" quat="{mj_quat(rotation)}"')


def bind_relative(rig, b: int, skeleton_world: np.ndarray) -> np.ndarray:
    """Body ``b``'s frame in its parent body's (unscaled, cm), from joint world matrices ``skeleton_world``."""
    parent = rig.joints[rig.parent_body[b]]
    a, c = unscaled(skeleton_world[parent]), unscaled(skeleton_world[rig.joints[b]])
    return np.linalg.inv(a) @ c


def _bind_place(rig, b: int) -> str:
    relative = bind_relative(rig, b, rig.bind_world)
    return f'pos="{numbers(relative[:3, 3] * CM)}" quat="{mj_quat(matrix_to_quat(relative[:3, :3]))}"'


def mjcf(bodies: list[RigidBody], gravity, step: float, ragdolls=()) -> str:
    """The model of these bodies (each placed where its owner's world matrix puts it) and ragdolls (each as
    :func:`ragdoll_bodies` makes it from its rig and joint world matrices) under ``gravity`` (cm/s²), stepped every
    ``step`` seconds."""
    assets: list[str] = []
    parts: list[str] = [ragdoll_bodies(r, rig, world) for r, (rig, world) in enumerate(ragdolls)]
    for k, body in enumerate(bodies):
        position, rotation, _ = decompose(body.owner.world_matrix)
        place = f'pos="{numbers(position * CM)}" quat="{mj_quat(rotation)}"'
        geom = _geom(body, k, assets)
        if body.kind == "static":
            parts.append(f'<body name="b{k}" {place}>{geom}</body>')
        elif body.kind == "kinematic":
            parts.append(f'<body name="b{k}" mocap="true" {place}>{geom}</body>')
        else:
            parts.append(f'<body name="b{k}" {place}><freejoint name="j{k}"/>{geom}</body>')
    return (f'<mujoco model="scene"><option timestep="{step:.9g}" gravity="{numbers(np.asarray(gravity) * CM)}"/>'
            f'<asset>{"".join(assets)}</asset><worldbody>'
            f'<geom name="ground" type="plane" size="0 0 1" quat="{GROUND_TURN}" friction="0.8 0.005 0.0001"/>'
            f'{"".join(parts)}</worldbody></mujoco>')
