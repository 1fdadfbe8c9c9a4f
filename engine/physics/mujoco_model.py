"""The scene's bodies as a MuJoCo model (MJCF text): metres inside MuJoCo, centimetres outside, Y up on both sides.

Each :class:`~engine.physics.bodies.RigidBody` becomes, by its kind, a geom of the world (static), a mocap body
(kinematic: MuJoCo moves nothing that pushes it, and it pushes what it meets) or a body with a free joint (dynamic),
named ``b<k>`` by its place in the list. The ground is a plane through y = 0, its normal +Y (MuJoCo's plane faces
its local +Z: it is turned by -90° about X).
"""

from __future__ import annotations

import numpy as np

from engine.maths import decompose
from engine.physics.bodies import RigidBody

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


def mjcf(bodies: list[RigidBody], gravity, step: float) -> str:
    """The model of these bodies (each placed where its owner's world matrix puts it) under ``gravity`` (cm/s²),
    stepped every ``step`` seconds."""
    assets: list[str] = []
    parts: list[str] = []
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
