"""``CharacterController``: input actions to a velocity relative to the camera, limited, and the body turned.

The desired velocity points where the move stick points as seen from the camera, at walk or run speed
(the clips' own stride speeds); the velocity approaches it with limited acceleration, the body turns towards
its motion at a limited rate, and the Animator's ``speed`` parameter is the resulting ground speed. With a
:class:`~engine.gameplay.collision.Body` in a :class:`~engine.gameplay.collision.CollisionWorld` (``body``), the
move is swept and slid there (walls stop it, steps and ramps lift it, edges drop it), and the speed is what the
character really covered. ``InputState.goal`` (``walk-to``/``run-to``) steers it to a point on the ground instead.

Its numbers live in :class:`~engine.scene.rows.Rows` (``velocity``, ``heading``, the speeds and rates): a
:class:`~engine.gameplay.movement.MovementSystem` steps every controller of a scene at once over them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from engine.gameplay.input import InputState
from engine.maths.rotation import axis_quat
from engine.rendering.camera import ground_axes
from engine.scene.component import Component
from engine.scene.rows import RowComponent, RowField

ARRIVED = 10.0  # cm: a walk-to goal is reached (the issue asks for 20)


def clip_speed(covered: float) -> float:
    """The Animator's ``speed`` for a move that covered ``covered`` cm/s: standing below 1 cm/s."""
    return covered if covered > 1.0 else 0.0


def clip_speeds(covered: np.ndarray) -> list[float]:
    """:func:`clip_speed` of each of many moves at once."""
    return np.where(covered > 1.0, covered, 0.0).tolist()


class CharacterController(RowComponent, Component):
    """Moves its owner (a character's root) on the ground; ``heading`` is the facing in degrees about +y."""

    velocity = RowField((3,))
    heading = RowField()
    walk_speed = RowField()
    run_speed = RowField()
    acceleration = RowField()
    turn_rate = RowField()
    covered_speed = RowField()  # the ground speed the last move covered (cm/s): the clips play at it

    def __init__(self, state: InputState, camera_yaw: Callable[[], float], walk_speed: float, run_speed: float,
                 acceleration: float = 500.0, turn_rate: float = 540.0):
        self._own_rows()
        self.state, self.camera_yaw = state, camera_yaw
        self.walk_speed, self.run_speed = walk_speed, run_speed
        self.acceleration, self.turn_rate = acceleration, turn_rate
        self.animator = None
        self.world, self.body = None, None

    def use_world(self, world, radius: float, height: float) -> None:
        """Collide in ``world`` as a capsule of ``radius`` and ``height`` (cm)."""
        self.world, self.body = world, world.add_body(self.owner, radius, height)

    def steer_to_goal(self) -> np.ndarray:
        """Towards ``state.goal`` (x, z), slowing in the last 60 cm; the goal is reached within ``ARRIVED`` cm."""
        goal = self.state.goal
        offset = np.array([goal[0] - self.owner.position[0], 0.0, goal[1] - self.owner.position[2]])
        distance = float(np.linalg.norm(offset))
        if distance < ARRIVED:
            self.state.goal, self.state.arrived = None, True
            return np.zeros(3)
        speed = self.run_speed if self.state.goal_run else self.walk_speed
        return offset / distance * speed * min(1.0, 0.25 + distance / 80.0)

    def desired_velocity(self) -> np.ndarray:
        if self.state.goal is not None:
            return self.steer_to_goal()
        right, forward = self.state.move()
        f, r = ground_axes(self.camera_yaw())
        direction = f * forward + r * right
        norm = float(np.linalg.norm(direction))
        if norm == 0:
            return np.zeros(3)
        speed = self.run_speed if "run" in self.state.held else self.walk_speed
        return direction / norm * speed

    def update(self, dt: float) -> None:
        """Think (an NPC's brain; nothing for the player), then move."""
        self.think(dt)
        self.move(dt)

    def think(self, dt: float) -> None:
        """Decide where to go this step (a subclass's brain), before any controller moves."""

    def walking_to(self) -> bool:
        """Whether a walk-to goal steers the move (near it, the body turns on the spot before it moves)."""
        return self.state.goal is not None and self.world is not None

    def move(self, dt: float) -> None:
        """The desired velocity, reached with limited acceleration; the body turned; the move swept and slid."""
        change = self.desired_velocity() - self.velocity
        limit = self.acceleration * dt
        size = float(np.linalg.norm(change))
        self.velocity = self.velocity + (change if size <= limit else change / size * limit)
        speed = float(np.linalg.norm(self.velocity))
        if speed > 1.0:
            target = float(np.degrees(np.arctan2(self.velocity[0], self.velocity[2])))  # +z faces heading 0
            turn = (target - self.heading + 180.0) % 360.0 - 180.0
            step = self.turn_rate * dt
            self.heading = (self.heading + float(np.clip(turn, -step, step))) % 360.0
            # move along the facing, so the body never slides sideways while it turns
            facing = np.array([np.sin(np.radians(self.heading)), 0.0, np.cos(np.radians(self.heading))])
            # near a goal, move straight at it (turning on the spot), so that the last centimetres are not circled
            if self.walking_to():
                facing = facing if abs(turn) < 60 else np.zeros(3)
            motion = facing * speed * dt
        else:
            motion = np.zeros(3)
        if self.world is not None:
            before = np.asarray(self.owner.position, float)
            after = self.world.move(self.body, motion, dt)
            self.owner.position = after
            covered = (after - before) * [1, 0, 1]  # what the walls left of the motion: the clips play at that speed
            speed = float(np.linalg.norm(covered)) / dt if dt > 0 else 0.0
        elif speed > 1.0:
            self.owner.position = self.owner.position + motion
        self.covered_speed = speed
        self.show_move()

    def show_move(self) -> None:
        """The owner turned to ``heading``; the Animator's ``speed`` set to the covered speed."""
        self.owner.rotation = axis_quat(1, np.radians(self.heading))
        if self.animator is None:
            from engine.animation.animator import Animator
            self.animator = self.owner.get_component(Animator)
        if self.animator is not None:
            self.animator.parameters["speed"] = clip_speed(self.covered_speed)
