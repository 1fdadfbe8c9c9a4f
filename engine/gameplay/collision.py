"""The playable scene's collision world: characters are upright capsules, props are boxes, the ground has ramps and
steps.

As Unity's ``CharacterController`` or Godot's ``move_and_slide``, :meth:`CollisionWorld.move` sweeps a capsule by
a motion in short sub-steps and pushes it out of what it enters, so that it stops at a wall and slides along it.
Every shape stands upright on the floor (``y = 0``), so the geometry is circles against rectangles in x/z plus a
height: a shape whose top at the point of contact is at most ``step_height`` above the feet is stood on (a step
is climbed, a ramp walked up), a higher one is a wall, and a ramp steeper than ``max_slope`` is a wall all round.
No library fits this better than these few lines of numpy: the physics engines for Python (pybullet, pymunk) are
a rigid-body simulation to tame, not a character controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

KINDS = ("box", "step", "ramp")


@dataclass
class Shape:
    """An upright box (``kind`` box or step) or a wedge rising from ``lo.z`` to ``hi.z`` (ramp), in world cm."""

    kind: str
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of(cls, kind: str, center, size) -> Shape:
        c, h = np.asarray(center, float), np.asarray(size, float) / 2
        return cls(kind, c - h, c + h)

    @property
    def slope(self) -> float:
        """A ramp's slope in degrees (0 for boxes and steps)."""
        if self.kind != "ramp":
            return 0.0
        return float(np.degrees(np.arctan2(self.hi[1] - self.lo[1], self.hi[2] - self.lo[2])))

    def top(self, x: float, z: float) -> float:
        """The height of the shape's top above (x, z), taken at the nearest point of its footprint."""
        if self.kind != "ramp":
            return float(self.hi[1])
        t = (min(max(z, self.lo[2]), self.hi[2]) - self.lo[2]) / max(self.hi[2] - self.lo[2], 1e-9)
        return float(self.lo[1] + t * (self.hi[1] - self.lo[1]))

    def contains_xz(self, x: float, z: float, margin: float = 0.0) -> bool:
        return bool(self.lo[0] - margin <= x <= self.hi[0] + margin and self.lo[2] - margin <= z <= self.hi[2] + margin)

    def inside(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(N,) whether each point (N,3) is within ``margin`` of the solid."""
        p = np.asarray(points, float)
        within = np.all((p >= self.lo - margin) & (p <= self.hi + margin), axis=1)
        if self.kind == "ramp":
            t = (np.clip(p[:, 2], self.lo[2], self.hi[2]) - self.lo[2]) / max(self.hi[2] - self.lo[2], 1e-9)
            within &= p[:, 1] <= self.lo[1] + t * (self.hi[1] - self.lo[1]) + margin
        return within

    def record(self) -> dict:
        return {"kind": self.kind, "min": [round(float(v), 3) for v in self.lo],
                "max": [round(float(v), 3) for v in self.hi]}


@dataclass
class Body:
    """A character's capsule: ``radius`` and ``height`` in cm, standing on its owner's position (the feet)."""

    owner: object
    radius: float
    height: float
    vertical_speed: float = 0.0
    grounded: bool = True

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.owner.position, float)


def capsule_of(data, scale: float = 1.0) -> tuple[float, float]:
    """A rig's capsule (radius, height) in cm: the bind mesh's height, and the horizontal reach of its vertices
    between 30% and 70% of that height (the hips, thighs and torso: a T-pose's arms are above it), 98th
    percentile, at least a tenth of the height."""
    v = np.asarray(data.vertices[:, :3], float) * scale
    low, high = float(v[:, 1].min()), float(v[:, 1].max())
    height = high - low
    band = v[(v[:, 1] > low + 0.3 * height) & (v[:, 1] < low + 0.7 * height)]
    reach = float(np.percentile(np.hypot(band[:, 0], band[:, 2]), 98)) if len(band) else 0.0
    return max(reach, 0.1 * height), height


@dataclass
class CollisionWorld:
    """Shapes and bodies. ``half_size``: the ground's half extent in x and z (a wall at its edge)."""

    shapes: list[Shape] = field(default_factory=list)
    bodies: list[Body] = field(default_factory=list)
    half_size: tuple[float, float] = (1600.0, 1600.0)
    step_height: float = 25.0
    max_slope: float = 40.0
    gravity: float = 981.0

    def add_body(self, owner, radius: float, height: float) -> Body:
        body = Body(owner, float(radius), float(height))
        self.bodies.append(body)
        return body

    def props(self) -> list[Shape]:
        return [s for s in self.shapes if s.kind == "box"]

    def ground_shapes(self) -> list[Shape]:
        return [s for s in self.shapes if s.kind != "box"]

    # -- the ground ---------------------------------------------------------------------------------
    def _walkable(self, shape: Shape) -> bool:
        return shape.kind != "ramp" or shape.slope <= self.max_slope

    def ground_height(self, x: float, z: float, feet: float | None = None) -> float:
        """The height of what is stood on at (x, z): the highest top there that is within a step of ``feet`` (any
        top, if ``feet`` is None), else the floor (0)."""
        best = 0.0
        for shape in self.shapes:
            if shape.contains_xz(x, z) and self._walkable(shape):
                top = shape.top(x, z)
                if (feet is None or top <= feet + self.step_height) and top > best:
                    best = top
        return best

    # -- moving a capsule ---------------------------------------------------------------------------
    def _blocks(self, shape: Shape, body: Body, c: np.ndarray, feet: float) -> bool:
        if shape.lo[1] >= feet + body.height:
            return False
        top = shape.top(*c) if self._walkable(shape) else float(shape.hi[1])
        return top > feet + self.step_height

    def _push_out_of_shapes(self, body: Body, c: np.ndarray, feet: float) -> np.ndarray:
        r = body.radius
        for _ in range(3):
            moved = False
            for shape in self.shapes:
                lo, hi = shape.lo[[0, 2]], shape.hi[[0, 2]]
                nearest = np.clip(c, lo, hi)
                if not self._blocks(shape, body, nearest, feet):
                    continue
                d = c - nearest
                distance = float(np.hypot(*d))
                if distance >= r:
                    continue
                if distance > 1e-9:
                    c = c + d / distance * (r - distance)
                else:  # the centre is inside: out through the nearest side
                    exits = np.array([c[0] - lo[0], hi[0] - c[0], c[1] - lo[1], hi[1] - c[1]])
                    k = int(np.argmin(exits))
                    c = c.copy()
                    c[k // 2] += (-1 if k % 2 == 0 else 1) * (exits[k] + r)
                moved = True
            limit = np.array(self.half_size) - r
            c = np.clip(c, -limit, limit)
            if not moved:
                break
        return c

    def _push_out_of_bodies(self, body: Body, c: np.ndarray, feet: float) -> np.ndarray:
        for other in self.bodies:
            if other is body:
                continue
            p = other.position
            if p[1] >= feet + body.height or feet >= p[1] + other.height:
                continue
            d = c - p[[0, 2]]
            distance = float(np.hypot(*d))
            gap = body.radius + other.radius
            if distance < gap:
                away = d / distance if distance > 1e-9 else np.array([1.0, 0.0])
                c = p[[0, 2]] + away * gap
        return c

    def resolve(self, body: Body, c: np.ndarray, feet: float) -> np.ndarray:
        """``c`` (x, z) moved out of the shapes that block the capsule and out of the other capsules."""
        for _ in range(3):
            c = self._push_out_of_bodies(body, self._push_out_of_shapes(body, c, feet), feet)
            c = self._push_out_of_shapes(body, c, feet)
            if not self.overlaps(body, c, feet):
                break
        return c

    def overlaps(self, body: Body, c: np.ndarray, feet: float, tolerance: float = 1e-6) -> bool:
        for other in self.bodies:
            if other is not body:
                p = other.position
                if not (p[1] >= feet + body.height or feet >= p[1] + other.height) and \
                        np.hypot(*(c - p[[0, 2]])) < body.radius + other.radius - tolerance:
                    return True
        return False

    def move(self, body: Body, motion: np.ndarray, dt: float) -> np.ndarray:
        """Sweep the body by ``motion`` (x, z cm) and slide; then stand it on the ground, climb a step or fall.
        Returns the new feet position (it is not written to the owner)."""
        start = body.position
        c, feet = start[[0, 2]].astype(float), float(start[1])
        motion = np.asarray(motion, float)[[0, 2]] if len(motion) == 3 else np.asarray(motion, float)
        steps = max(1, int(np.ceil(np.hypot(*motion) / (0.4 * body.radius))))
        for _ in range(steps):
            c = self.resolve(body, c + motion / steps, feet)
            feet = max(feet, self.ground_height(c[0], c[1], feet))  # a step or a ramp is climbed at once
        ground = self.ground_height(c[0], c[1], feet)
        if feet - ground <= self.step_height and body.grounded:
            feet, body.vertical_speed = ground, 0.0  # down a step or a ramp: stay on the ground
        else:  # off an edge: fall
            body.vertical_speed -= self.gravity * dt
            feet = max(ground, feet + body.vertical_speed * dt)
        body.grounded = feet <= ground + 1e-6
        if body.grounded:
            body.vertical_speed = 0.0
        return np.array([c[0], feet, c[1]])

    # -- what the camera and the NPCs ask -----------------------------------------------------------
    def inside_each(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(K, N): for the floor, then each shape, then each capsule, whether each point is within ``margin`` of it
        (the floor: below ``margin``)."""
        p = np.atleast_2d(np.asarray(points, float))
        rows = [p[:, 1] < margin] + [shape.inside(p, margin) for shape in self.shapes]
        rows += [capsule_distance(p, b.position, b.radius, b.height) <= margin for b in self.bodies]
        return np.array(rows)

    def inside(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(N,) whether each point is within ``margin`` of a shape, a capsule or below the floor."""
        return self.inside_each(points, margin).any(axis=0)

    def segment_clear(self, a: np.ndarray, b: np.ndarray, radius: float, feet: float = 0.0) -> bool:
        """Whether a capsule of ``radius`` can go straight from ``a`` to ``b`` (x, z) past every shape that would
        block it at floor height."""
        a, b = np.asarray(a, float)[[0, 2]], np.asarray(b, float)[[0, 2]]
        samples = a + np.linspace(0.0, 1.0, max(2, int(np.hypot(*(b - a)) / 10.0) + 2))[:, None] * (b - a)
        for shape in self.shapes:
            if shape.top(*np.clip(a, shape.lo[[0, 2]], shape.hi[[0, 2]])) <= feet + self.step_height and \
                    self._walkable(shape):
                continue
            lo, hi = shape.lo[[0, 2]] - radius, shape.hi[[0, 2]] + radius
            if np.any(np.all((samples >= lo) & (samples <= hi), axis=1)):
                return False
        return True


def capsule_distance(points: np.ndarray, feet: np.ndarray, radius: float, height: float) -> np.ndarray:
    """(N,) distance from each point to an upright capsule's surface (negative inside)."""
    p = np.atleast_2d(np.asarray(points, float))
    low = float(feet[1]) + radius
    high = max(low, float(feet[1]) + height - radius)
    axis_y = np.clip(p[:, 1], low, high)
    return np.sqrt((p[:, 0] - feet[0]) ** 2 + (p[:, 1] - axis_y) ** 2 + (p[:, 2] - feet[2]) ** 2) - radius
