"""A scene file's physics: its props as static or dynamic bodies, its characters' capsules as kinematic ones.

A scene has physics when it has a ``kind = "dynamic"`` prop or a ``[physics]`` table (``gravity`` cm/s², Y up;
``step`` s). Then every prop becomes a body: boxes and steps static boxes, ramps static convex hulls (the wedge),
dynamic props boxes with their ``mass`` (kg) and ``friction``; every character with a controller carries an upright
kinematic capsule of its collision size, which its controller moves and which pushes the dynamic props. The
characters' own collision (steps, ramps, walls, each other) stays the :class:`~engine.gameplay.collision.CollisionWorld`'s;
the dynamic props are not in it (they move), so a character walks into a box and pushes it.
"""

from __future__ import annotations

import numpy as np

from engine.physics import Collider, PhysicsSystem, RigidBody
from engine.scene.game_object import GameObject


def has_physics(spec) -> bool:
    return "physics" in spec.tables or any(p.get("kind", "box") == "dynamic" for p in spec.tables.get("prop", []))


def physics_system(spec) -> PhysicsSystem:
    table = spec.tables.get("physics", {})
    return PhysicsSystem(table.get("gravity", (0.0, -981.0, 0.0)), float(table.get("step", 1.0 / 240.0)))


def ramp_points(size) -> np.ndarray:
    """The wedge of :func:`engine.rendering.shapes.ramp` about its box's centre: floor, and the high edge at +z."""
    h = np.asarray(size, float) / 2
    return np.array([[-h[0], -h[1], -h[2]], [h[0], -h[1], -h[2]], [h[0], -h[1], h[2]], [-h[0], -h[1], h[2]],
                     [-h[0], h[1], h[2]], [h[0], h[1], h[2]]])


def prop_bodies(scene, props: list[dict]) -> list[GameObject]:
    """A GameObject with a Collider and a RigidBody for each prop, under the scene's root, in the file's order."""
    out = []
    for k, prop in enumerate(props):
        kind = prop.get("kind", "box")
        body = GameObject(f"prop{k}")
        body.position = np.asarray(prop["center"], float)
        friction = float(prop.get("friction", 0.8))
        if kind == "ramp":
            body.add_component(Collider("hull", points=ramp_points(prop["size"]), friction=friction))
        else:
            body.add_component(Collider("box", size=prop["size"], friction=friction))
        body.add_component(RigidBody("dynamic" if kind == "dynamic" else "static", float(prop.get("mass", 1.0))))
        scene.add(body)
        out.append(body)
    return out


def carry_capsule(character, radius: float, height: float) -> None:
    """The character's kinematic capsule: its controller moves it; it pushes the dynamic props."""
    character.add_component(Collider("capsule", radius=radius, height=height))
    character.add_component(RigidBody("kinematic"))
