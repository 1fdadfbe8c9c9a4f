"""A scene file's physics: its props as static or dynamic bodies, its characters' capsules as kinematic ones.

A scene has physics when it has a ``kind = "dynamic"`` prop or a ``[physics]`` table (``gravity`` cm/s², Y up;
``step`` s). Then every prop becomes a body: boxes and steps static boxes, ramps static convex hulls (the wedge),
dynamic props boxes with their ``mass`` (kg) and ``friction``; every character carries an upright kinematic capsule
of its collision size, which its controller (if it has one) moves and which pushes the dynamic props, and a ragdoll. The
characters' own collision (steps, ramps, walls, each other) stays the :class:`~engine.gameplay.collision.CollisionWorld`'s;
the dynamic props are not in it (they move), so a character walks into a box and pushes it.
"""

from __future__ import annotations

import numpy as np

from engine.errors import EngineError, listed
from engine.physics import Collider, PhysicsSystem, RigidBody
from engine.physics.ragdoll import Ragdoll
from engine.scene.component import Component
from engine.scene.game_object import GameObject

REACH = 110.0  # cm: how far in front of the player a jab lands
PUNCH = (0.0, 40.0, 160.0)  # cm/s a jab gives the one it knocks down: up, and along the player's facing
NUDGE = 80.0  # cm/s backwards that ragdoll NAME gives: a character balanced on its feet falls rather than teeters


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
    character.add_component(Collider("capsule", radius=min(radius, 0.45 * height), height=height))  # (a blob: a ball)
    character.add_component(RigidBody("kinematic"))


def carry_ragdoll(character) -> Ragdoll:
    """The character's ragdoll (its rig made once per model)."""
    return character.add_component(Ragdoll())


class Knockdowns(Component):
    """On the scene's root: ``ragdoll NAME`` from the input script (with a nudge backwards, :data:`NUDGE`), and the
    player's jab landing (its ``jab_hit`` event) on the nearest character in front of it within :data:`REACH`, knock
    a character down."""

    def __init__(self, state, game):
        self.state, self.game = state, game
        self.hits = 0
        if game.player is not None and game.player.animator is not None:
            game.player.animator.listeners.append(self._event)

    def _event(self, name: str) -> None:
        if name == "jab_hit":
            self.hits += 1

    def update(self, dt: float) -> None:
        by_name = {c.name: c for c in self.game.characters}
        while self.state.ragdolls:
            name, where = self.state.ragdolls.pop(0)
            if name not in by_name:
                raise EngineError(f"{where}: no character named {name!r}; the log names them "
                                  f"{listed(list(by_name))}")
            character = by_name[name]
            back = character.world_matrix[:3, :3] @ np.array([0.0, 0.0, -1.0])  # (a nudge: it falls, not teeters)
            character.get_component(Ragdoll).go_limp(NUDGE * back * [1, 0, 1])
        while self.hits:
            self.hits -= 1
            self._jab()

    def _jab(self) -> None:
        player = self.game.player
        facing = player.world_matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
        facing = facing * [1, 0, 1] / (np.linalg.norm(facing * [1, 0, 1]) or 1.0)
        best, gap = None, REACH
        for other in self.game.characters:
            if other is player or other.get_component(Ragdoll) is None:
                continue
            offset = (other.world_position - player.world_position) * [1, 0, 1]
            distance = float(np.linalg.norm(offset))
            if distance < gap and offset @ facing > 0.5 * distance:
                best, gap = other, distance
        if best is not None:
            best.get_component(Ragdoll).go_limp(PUNCH[1] * np.array([0.0, 1.0, 0.0]) + PUNCH[2] * facing)
            self.state.events.append(f"knocked_down {best.name}")
