"""The playable scene's collision world: characters are upright capsules, props are boxes, the ground has ramps and
steps.

As Unity's ``CharacterController`` or Godot's ``move_and_slide``, :meth:`CollisionWorld.move` sweeps a capsule by
a motion in short sub-steps and pushes it out of what it enters, so that it stops at a wall and slides along it.
Every shape stands upright on the floor (``y = 0``), so the geometry is circles against rectangles in x/z plus a
height: a shape whose top at the point of contact is at most ``step_height`` above the feet is stood on (a step
is climbed, a ramp walked up), a higher one is a wall, and a ramp steeper than ``max_slope`` is a wall all round.
The scene's physics engine (MuJoCo, ``engine/physics``) simulates the props and ragdolls and carries each character
as a kinematic capsule that pushes them; these queries stay compiled numpy beside it because they are asked for a
whole crowd at once (every ankle's ground, every capsule's sweep), and MuJoCo answers its ray and distance queries
one point per Python call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from engine.scene.component import STRUCTURE
from engine.scene.game_object import PlacedRows
from engine.scene.told import counted, told_property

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


BODY_CHANGES = [0]  # counts every change of any body's state (a system's copy of the states holds while it does not)
BODY_SIZES = [0]  # counts every change of any body's radius or height


class Body:
    """A character's capsule: ``radius`` and ``height`` in cm, standing on its owner's position (the feet)."""

    radius = told_property("radius", "cm.", counted(BODY_SIZES))
    height = told_property("height", "cm, from its feet up.", counted(BODY_SIZES))
    vertical_speed = told_property("vertical_speed", "cm/s, up (falling: below zero).", counted(BODY_CHANGES))
    grounded = told_property("grounded", "Whether it stands on the ground.", counted(BODY_CHANGES))
    _rested = told_property("rested_at", "Where it last stood still (a still body is not swept again), or None.",
                            counted(BODY_CHANGES))

    def __init__(self, owner, radius: float, height: float, vertical_speed: float = 0.0, grounded: bool = True):
        self.owner, self.radius, self.height = owner, radius, height
        self.vertical_speed, self.grounded, self._rested = vertical_speed, grounded, None

    def __repr__(self) -> str:
        return f"Body({getattr(self.owner, 'name', self.owner)!r}, radius={self.radius}, height={self.height})"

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
    _kept: tuple | None = field(default=None, repr=False, compare=False)  # (what it was for, the bodies' sizes, feet)

    def add_body(self, owner, radius: float, height: float) -> Body:
        body = Body(owner, float(radius), float(height))
        self.bodies.append(body)
        return body

    def props(self) -> list[Shape]:
        return [s for s in self.shapes if s.kind == "box"]

    def ground_shapes(self) -> list[Shape]:
        return [s for s in self.shapes if s.kind != "box"]

    # -- the shapes as arrays (made once: a scene's shapes do not move) ---------------------------------
    def _arrays(self):
        if getattr(self, "_cache", None) is None or self._cache[0] != len(self.shapes):
            lo = np.array([s.lo for s in self.shapes]).reshape(-1, 3)
            hi = np.array([s.hi for s in self.shapes]).reshape(-1, 3)
            ramp = np.array([s.kind == "ramp" for s in self.shapes], bool)
            walkable = np.array([s.kind != "ramp" or s.slope <= self.max_slope for s in self.shapes], bool)
            self._cache = (len(self.shapes), lo, hi, ramp, walkable, np.maximum(hi[:, 2] - lo[:, 2], 1e-9),
                           np.ascontiguousarray(lo[:, [0, 2]]), np.ascontiguousarray(hi[:, [0, 2]]))
        return self._cache[1:]

    def _tops(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(S,) each shape's top above (x, z) (each its own point), taken at the nearest point of its footprint; a
        ramp too steep to walk is its full height."""
        lo, hi, ramp, walkable, depth = self._arrays()[:5]
        t = (np.clip(z, lo[:, 2], hi[:, 2]) - lo[:, 2]) / depth
        sloped = lo[:, 1] + t * (hi[:, 1] - lo[:, 1])
        return np.where(ramp & walkable, sloped, hi[:, 1])

    # -- the ground ---------------------------------------------------------------------------------
    def ground_height(self, x: float, z: float, feet: float | None = None) -> float:
        """The height of what is stood on at (x, z): the highest top there that is within a step of ``feet`` (any
        top, if ``feet`` is None), else the floor (0)."""
        if not self.shapes:
            return 0.0
        lo, hi, ramp, walkable = self._arrays()[:4]
        tops = self._tops(x, z)
        under = (lo[:, 0] <= x) & (x <= hi[:, 0]) & (lo[:, 2] <= z) & (z <= hi[:, 2]) & walkable
        if feet is not None:
            under &= tops <= feet + self.step_height
        return float(max(0.0, tops[under].max())) if under.any() else 0.0

    def ground_heights(self, x: np.ndarray, z: np.ndarray, feet: np.ndarray) -> np.ndarray:
        """:meth:`ground_height` at many points at once, each with its own ``feet`` (compiled)."""
        from engine.gameplay.movement_kernels import ground_heights
        x, z, feet = (np.ascontiguousarray(v, dtype=float) for v in (x, z, feet))
        if not self.shapes:
            return np.zeros(len(x))
        lo, hi, ramp, walkable, depth = self._arrays()[:5]
        return ground_heights(x, z, feet, lo, hi, ramp, walkable, depth, float(self.step_height))

    # -- moving a capsule ---------------------------------------------------------------------------
    def _push_out_of_shapes(self, body: Body, c: np.ndarray, feet: float) -> np.ndarray:
        if not self.shapes:
            return c
        r = body.radius
        lo, hi, _, _, _, lo_xz, hi_xz = self._arrays()
        tall = lo[:, 1] < feet + body.height
        for _ in range(3):
            nearest = np.clip(c, lo_xz, hi_xz)
            d = c - nearest
            distance = np.hypot(d[:, 0], d[:, 1])
            touching = (distance < r) & tall
            if touching.any():
                touching &= self._tops(nearest[:, 0], nearest[:, 1]) > feet + self.step_height
            touching = np.flatnonzero(touching)
            if not len(touching):
                break
            for k in touching:  # the few it touches, one by one
                gap = c - np.clip(c, lo_xz[k], hi_xz[k])
                size = math.hypot(gap[0], gap[1])
                if size >= r:
                    continue
                if size > 1e-9:
                    c = c + gap / size * (r - size)
                else:  # the centre is inside: out through the nearest side
                    exits = np.array([c[0] - lo_xz[k, 0], hi_xz[k, 0] - c[0], c[1] - lo_xz[k, 1], hi_xz[k, 1] - c[1]])
                    j = int(np.argmin(exits))
                    c = c.copy()
                    c[j // 2] += (-1 if j % 2 == 0 else 1) * (exits[j] + r)
        limit = np.array(self.half_size) - r
        return np.clip(c, -limit, limit)

    def _others(self, body: Body) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The other capsules' feet (K,3), radii and heights, as arrays."""
        others = [b for b in self.bodies if b is not body]
        if not others:
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0)
        return (np.array([b.position for b in others]), np.array([b.radius for b in others]),
                np.array([b.height for b in others]))

    def _push_out_of_bodies(self, c: np.ndarray, feet: float, body: Body, others) -> np.ndarray:
        where, radii, heights = others
        if not len(radii):
            return c
        level = (where[:, 1] < feet + body.height) & (feet < where[:, 1] + heights)
        for k in np.flatnonzero(level):
            d = c - where[k, [0, 2]]
            distance = math.hypot(d[0], d[1])
            gap = body.radius + radii[k]
            if distance < gap:
                away = d / distance if distance > 1e-9 else np.array([1.0, 0.0])
                c = where[k, [0, 2]] + away * gap
        return c

    def _overlap(self, c: np.ndarray, feet: float, body: Body, others, tolerance: float = 1e-6) -> bool:
        where, radii, heights = others
        if not len(radii):
            return False
        level = (where[:, 1] < feet + body.height) & (feet < where[:, 1] + heights)
        distance = np.hypot(c[0] - where[:, 0], c[1] - where[:, 2])
        return bool(np.any(level & (distance < body.radius + radii - tolerance)))

    def resolve(self, body: Body, c: np.ndarray, feet: float, others=None) -> np.ndarray:
        """``c`` (x, z) moved out of the shapes that block the capsule and out of the other capsules."""
        others = self._others(body) if others is None else others
        for _ in range(3):
            c = self._push_out_of_bodies(self._push_out_of_shapes(body, c, feet), feet, body, others)
            c = self._push_out_of_shapes(body, c, feet)
            if not self._overlap(c, feet, body, others):
                break
        return c

    def move(self, body: Body, motion: np.ndarray, dt: float) -> np.ndarray:
        """Sweep the body by ``motion`` (x, z cm) and slide; then stand it on the ground, climb a step or fall.
        Returns the new feet position (it is not written to the owner)."""
        start = body.position
        c, feet = start[[0, 2]].astype(float), float(start[1])
        motion = np.asarray(motion, float)[[0, 2]] if len(motion) == 3 else np.asarray(motion, float)
        if body.grounded and not motion.any() and body._rested is not None and \
                np.array_equal(body._rested, start):
            return start  # standing still where it stood still: nothing to sweep (others keep out of its way)
        steps = max(1, int(np.ceil(math.hypot(*motion) / (0.4 * body.radius))))
        others = self._others(body)
        for _ in range(steps):
            c = self.resolve(body, c + motion / steps, feet, others)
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
        end = np.array([c[0], feet, c[1]])
        body._rested = end if not motion.any() and body.grounded else None
        return end

    # -- what the camera and the NPCs ask -----------------------------------------------------------
    def inside_each(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(K, N): for the floor, then each shape, then each capsule, whether each point is within ``margin`` of it
        (the floor: below ``margin``)."""
        p = np.atleast_2d(np.asarray(points, float))
        rows = [p[:, 1] < margin] + [shape.inside(p, margin) for shape in self.shapes]
        if not self.bodies:
            return np.array(rows)
        feet, radius, height = self._capsules()
        if len(feet) <= 16:  # (few: all of them at once costs less than choosing)
            capsules = capsules_distance(p, feet, radius, height) <= margin
        else:
            capsules = np.zeros((len(self.bodies), len(p)), bool)
            reach = radius + margin  # a capsule beside the points' box by more than its reach holds none of them
            near = np.all((feet[:, [0, 2]] >= p[:, [0, 2]].min(axis=0) - reach[:, None]) &
                          (feet[:, [0, 2]] <= p[:, [0, 2]].max(axis=0) + reach[:, None]), axis=1)
            capsules[near] = capsules_distance(p, feet[near], radius[near], height[near]) <= margin
        return np.concatenate([np.array(rows).reshape(-1, len(p)), capsules])

    def _capsules(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every body's feet (B,3), radius and height: the sizes kept until one is set or bodies come or go, the
        feet read at once from the Placer that placed their owners, while its matrices hold (PlacedRows)."""
        bodies = self.bodies
        if len(bodies) <= 16:  # (a few: read from each, as quick as keeping them)
            return (np.array([b.owner._position for b in bodies]), np.array([b.radius for b in bodies]),
                    np.array([b.height for b in bodies]))
        key = (len(bodies), BODY_SIZES[0], STRUCTURE[0])
        if self._kept is None or self._kept[0] != key:
            self._kept = (key, np.array([b.radius for b in bodies]), np.array([b.height for b in bodies]),
                          PlacedRows([b.owner for b in bodies]))
        _, radius, height, owners = self._kept
        return owners.world_positions(), radius, height

    def inside(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(N,) whether each point is within ``margin`` of a shape, a capsule or below the floor."""
        return self.inside_each(points, margin).any(axis=0)

    def segment_clear(self, a: np.ndarray, b: np.ndarray, radius: float, feet: float = 0.0) -> bool:
        """Whether a capsule of ``radius`` can go straight from ``a`` to ``b`` (x, z) past every shape that would
        block it (those it could not step onto from ``a``)."""
        if not self.shapes:
            return True
        a, b = np.asarray(a, float)[[0, 2]], np.asarray(b, float)[[0, 2]]
        lo, hi = self._arrays()[:2]
        near = np.clip(a, lo[:, [0, 2]], hi[:, [0, 2]])
        walls = self._tops(near[:, 0], near[:, 1]) > feet + self.step_height
        if not walls.any():
            return True
        samples = a + np.linspace(0.0, 1.0, max(2, int(np.hypot(*(b - a)) / 10.0) + 2))[:, None] * (b - a)
        low, high = lo[walls][:, [0, 2]] - radius, hi[walls][:, [0, 2]] + radius
        inside = np.all((samples[:, None] >= low[None]) & (samples[:, None] <= high[None]), axis=2)
        return not inside.any()


def capsules_distance(points: np.ndarray, feet: np.ndarray, radius: np.ndarray, height: np.ndarray) -> np.ndarray:
    """(K, N) distance from each point (N,3) to each of K upright capsules (feet (K,3)), as :func:`capsule_distance`."""
    low = feet[:, 1:2] + radius[:, None]
    high = np.maximum(low, feet[:, 1:2] + height[:, None] - radius[:, None])
    axis_y = np.clip(points[None, :, 1], low, high)
    return np.sqrt((points[None, :, 0] - feet[:, 0:1]) ** 2 + (points[None, :, 1] - axis_y) ** 2
                   + (points[None, :, 2] - feet[:, 2:3]) ** 2) - radius[:, None]


def capsule_distance(points: np.ndarray, feet: np.ndarray, radius: float, height: float) -> np.ndarray:
    """(N,) distance from each point to an upright capsule's surface (negative inside)."""
    p = np.atleast_2d(np.asarray(points, float))
    low = float(feet[1]) + radius
    high = max(low, float(feet[1]) + height - radius)
    axis_y = np.clip(p[:, 1], low, high)
    return np.sqrt((p[:, 0] - feet[0]) ** 2 + (p[:, 1] - axis_y) ** 2 + (p[:, 2] - feet[2]) ** 2) - radius
