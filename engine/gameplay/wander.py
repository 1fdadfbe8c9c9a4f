"""``WanderingController``: an NPC that idles, wanders between points near its home, and now and then waves.

In a collision world it picks only goals it can reach (on open floor, inside the ground, with a straight way
there that no wall blocks), steers around the capsules ahead of it, and gives a goal up when it stops making
progress (someone stands there), so that it never pushes forever.

Its brain (:meth:`WanderingController.think`) runs before any controller moves; its state (home, goal, timers) lives
in rows, so that :class:`~engine.gameplay.movement.MovementSystem` thinks for the quiet ones all at once and calls
``think`` only for those with something to decide.
"""

from __future__ import annotations

import numpy as np

from engine.gameplay.controller import CharacterController
from engine.gameplay.input import InputState
from engine.gameplay.movement_kernels import open_way
from engine.scene.rows import OptionalVector, RowField
from engine.scene.told import counted, told_property

GREET = 250.0        # cm: an NPC waves at the player this near (then not again for GREET_EVERY s)
GREET_EVERY = 8.0
LOOK_AHEAD = 150.0   # cm: capsules closer than this ahead are steered around
STUCK_AFTER = 2.0    # s without PROGRESS cm of progress: the goal is given up
PROGRESS = 20.0
ARRIVE = 20.0        # cm: a goal this near is reached


GREETS = [0]  # counts every ``greet`` set on any wanderer (a system lists whom they greet again)


class WanderingController(CharacterController):
    """A controller whose move stick is a little brain: idle a while, walk to a point, sometimes wave."""

    home = RowField((3,))
    radius = RowField()
    goal = OptionalVector()  # where it walks to (world cm), or None
    wait = RowField()  # s before it picks a goal (with none)
    greet_wait = RowField()  # s before it may wave at ``greet`` again
    since = RowField()  # s since it last made 20 cm of progress towards its goal
    where = RowField((3,))  # where it was then

    def __init__(self, home: np.ndarray, rng: np.random.Generator, walk_speed: float, run_speed: float,
                 radius: float = 250.0):
        super().__init__(InputState(), lambda: 0.0, walk_speed, run_speed, turn_rate=240.0)
        self.home, self.rng, self.radius = np.asarray(home, float), rng, radius
        self.wait = float(rng.uniform(0.5, 3.0))
        self.waves = 0
        self.greet = None

    greet = told_property("greet", "Whom it waves at when they come near (a GameObject: the player), or None.",
                          counted(GREETS))

    def walking_to(self) -> bool:
        return False

    def reachable(self, point: np.ndarray) -> bool:
        """Open floor inside the ground, with a straight way from here that no wall blocks (always, with no world)."""
        world = self.world
        if world is None:
            return True
        here = self.owner.position
        lo, hi, ramp, walkable, depth = world._arrays()[:5]  # (empty arrays for a world with no shapes)
        return bool(open_way(float(point[0]), float(point[2]), float(here[0]), float(here[2]), float(here[1]),
                             float(self.body.radius), float(world.half_size[0]), float(world.half_size[1]), lo, hi,
                             ramp, walkable, depth, float(world.step_height)))

    def pick_goal(self) -> np.ndarray | None:
        for _ in range(16):
            angle, r = self.rng.uniform(0, 2 * np.pi), self.radius * np.sqrt(self.rng.uniform(0.1, 1.0))
            goal = self.home + np.array([np.cos(angle) * r, 0.0, np.sin(angle) * r])
            if self.reachable(goal):
                return goal
        return None

    def avoidance(self, direction: np.ndarray) -> np.ndarray:
        """A sideways push away from the capsules ahead (nearer: stronger), on the side each one is not."""
        if self.world is None:
            return np.zeros(3)
        push = np.zeros(3)
        here = np.asarray(self.owner.position, float)
        for other in self.world.bodies:
            if other is self.body:
                continue
            offset = (other.position - here) * [1, 0, 1]
            distance = float(np.linalg.norm(offset))
            ahead = float(np.dot(offset, direction))
            if distance < 1e-6 or distance > LOOK_AHEAD or ahead <= 0:
                continue
            side = np.array([direction[2], 0.0, -direction[0]])
            sign = -1.0 if float(np.dot(offset, side)) > 0 else 1.0
            push += side * sign * (1.0 - distance / LOOK_AHEAD) * 1.5
        return push

    def desired_velocity(self) -> np.ndarray:
        if self.goal is None:
            return np.zeros(3)
        offset = (self.goal - self.owner.position) * [1, 0, 1]
        distance = float(np.linalg.norm(offset))
        if distance < ARRIVE:
            return np.zeros(3)
        direction = offset / distance
        steer = direction + self.avoidance(direction)
        steer /= max(float(np.linalg.norm(steer)), 1e-9)
        return steer * self.walk_speed * min(1.0, distance / 60.0 + 0.3)

    def _wave(self) -> None:
        """Wave on the upper-body layer (a rig without that layer, or without a wave, only stops)."""
        if self.animator.find_layer("upper") is not None and "wave" in self.animator.clips:
            self.animator.trigger("upper", "wave")
            self.waves += 1

    def think(self, dt: float) -> None:
        """Wave at ``greet`` when it comes near; give up a goal reached or blocked; pick a new one after a wait."""
        here = np.asarray(self.owner.position, float)
        self.greet_wait -= dt
        if self.greet is not None and self.greet_wait <= 0 and self.animator is not None and \
                np.linalg.norm((self.greet.world_position - here)[[0, 2]]) < GREET:
            self._wave()
            self.greet_wait, self.goal, self.wait = GREET_EVERY, None, float(self.rng.uniform(1.5, 3.0))
        if self.goal is not None and np.linalg.norm((self.goal - here) * [1, 0, 1]) < ARRIVE:
            self.goal, self.wait = None, float(self.rng.uniform(1.0, 4.0))
            if self.rng.random() < 0.5 and self.animator is not None:
                self._wave()
        elif self.goal is not None:
            if np.linalg.norm((here - self.where) * [1, 0, 1]) > PROGRESS:
                self.since, self.where = 0.0, here
            elif self.since + dt > STUCK_AFTER:  # blocked: give the goal up and think again
                self.goal, self.wait = None, float(self.rng.uniform(0.5, 1.5))
            else:
                self.since = self.since + dt
        elif self.goal is None:
            self.wait -= dt
            if self.wait <= 0:
                self.goal = self.pick_goal()
                self.wait = float(self.rng.uniform(0.5, 1.5)) if self.goal is None else 0.0
                self.since, self.where = 0.0, here
