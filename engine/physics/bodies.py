"""Physics components: a ``RigidBody`` (how it moves) and a ``Collider`` (its shape), as Unity's and Godot's.

A body is ``static`` (never moves: props, the ground's steps and ramps), ``kinematic`` (moved by its owner, e.g. a
character's capsule driven by its controller: it pushes dynamic bodies and nothing pushes it) or ``dynamic`` (moved
by the simulation: it falls, is pushed, slides, tumbles). The shape is a box (``size``: full extents, cm), a sphere
(``radius``), an upright capsule (``radius``, ``height`` from the owner's origin at its foot) or the convex hull of
``points`` (cm, in the owner's frame: a ramp). A body's pose is its owner's world matrix; the
:class:`~engine.physics.physics_system.PhysicsSystem` steps them all at once and writes the dynamic ones back.
"""

from __future__ import annotations

import numpy as np

from engine.errors import EngineError
from engine.scene.component import Component

KINDS = ("static", "kinematic", "dynamic")
SHAPES = ("box", "sphere", "capsule", "hull")


class Collider(Component):
    """The shape a body collides with (see the module's doc), with its ``friction`` (sliding, Coulomb)."""

    def __init__(self, shape: str = "box", size=(100.0, 100.0, 100.0), radius: float = 50.0, height: float = 180.0,
                 points=None, friction: float = 0.8):
        if shape not in SHAPES:
            raise EngineError(f"a collider's shape is one of {', '.join(SHAPES)}, got {shape!r}")
        self.shape, self.friction = shape, float(friction)
        self.size = np.asarray(size, float).reshape(3)
        self.radius, self.height = float(radius), float(height)
        self.points = None if points is None else np.asarray(points, float).reshape(-1, 3)
        problem = self.problem()
        if problem:
            raise EngineError(f"a {shape} collider {problem}")

    def problem(self) -> str | None:
        """What makes this shape impossible (no size, no volume), or None."""
        if self.shape == "box" and not (np.isfinite(self.size).all() and (self.size > 0).all()):
            return f"needs a size of three positive numbers, got {self.size.tolist()}"
        if self.shape in ("sphere", "capsule") and not (np.isfinite(self.radius) and self.radius > 0):
            return f"needs a positive radius, got {self.radius:g}"
        if self.shape == "capsule" and not (np.isfinite(self.height) and self.height > 2 * self.radius):
            return f"needs a height above twice its radius ({2 * self.radius:g}), got {self.height:g}"
        if self.shape == "hull" and (self.points is None or len(self.points) < 4 or not np.isfinite(self.points).all()
                                     or np.linalg.matrix_rank(self.points - self.points.mean(axis=0)) < 3):
            return "needs at least four finite points that span a volume"
        if not (np.isfinite(self.friction) and self.friction >= 0):
            return f"needs a friction of 0 or more, got {self.friction:g}"
        return None


class RigidBody(Component):
    """How the owner moves under physics: ``kind`` (static, kinematic, dynamic) and, for a dynamic one, its ``mass``
    (kg). ``velocity`` and ``spin`` (cm/s, rad/s, world) are the simulation's, read back each step; setting them on a
    dynamic body gives it that motion from the next step (a throw, a hit)."""

    def __init__(self, kind: str = "dynamic", mass: float = 1.0):
        if kind not in KINDS:
            raise EngineError(f"a rigid body is one of {', '.join(KINDS)}, got {kind!r}")
        if kind == "dynamic" and not (np.isfinite(mass) and mass > 0):
            raise EngineError(f"a dynamic body needs a positive mass (kg), got {mass:g}")
        self.kind, self.mass = kind, float(mass)
        self.velocity, self.spin = np.zeros(3), np.zeros(3)
        self.pushed: tuple[np.ndarray, np.ndarray] | None = None  # a velocity and spin set from outside, to apply

    def set_motion(self, velocity, spin=(0.0, 0.0, 0.0)) -> None:
        """Give a dynamic body this velocity (cm/s) and spin (rad/s) from the next step."""
        self.pushed = (np.asarray(velocity, float).reshape(3), np.asarray(spin, float).reshape(3))

    @property
    def collider(self) -> Collider:
        """The owner's Collider (a body needs one)."""
        collider = self.owner.get_component(Collider) if self.owner is not None else None
        if collider is None:
            name = self.owner.name if self.owner is not None else "?"
            raise EngineError(f"{name}: a RigidBody needs a Collider on the same object (its shape)")
        return collider
