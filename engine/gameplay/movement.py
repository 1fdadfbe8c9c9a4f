"""``MovementSystem``: every character controller of a scene's collision world, stepped at once.

Each step it first lets every :class:`~engine.gameplay.wander.WanderingController` think (the quiet ones, with
nothing to decide, in a few numpy lines over all of them; the others through their own
:meth:`~engine.gameplay.wander.WanderingController.think`), then moves every controller in one compiled call
(:func:`~engine.gameplay.movement_kernels.step_controllers`): velocity, turn, and the swept move against the
props and the other capsules, which are looked up in a grid, not compared pair by pair. The controllers' numbers
live in the system's :class:`~engine.scene.rows.Rows`; each stays a component one can read and write.

The reference (``Scene.batched = False``) is the same two passes one controller at a time: every ``think``, then
every ``move``. A subclass of a controller (a user's own) is not claimed: it updates on its own object.
"""

from __future__ import annotations

import numpy as np

from engine.gameplay.collision import BODY_CHANGES, CollisionWorld
from engine.gameplay.controller import CharacterController, clip_speeds
from engine.gameplay.movement_kernels import step_controllers
from engine.gameplay.wander import ARRIVE, GREET, GREETS, LOOK_AHEAD, PROGRESS, STUCK_AFTER, WanderingController
from engine.maths.rotation import axis_quat
from engine.scene.component import STRUCTURE
from engine.scene.game_object import MOVES, PlacedRows, Placer
from engine.scene.rows import Rows, row_spec, rows_for
from engine.scene.system import System

CLOSE_MARGIN = 30.0  # cm a capsule's centre may be pushed beyond its own move before its sweep is made again with every
# neighbour and prop (pushes out of props and capsules are a few cm; only a squeeze goes farther)
GRID_MARGIN = 100.0  # cm the grid's cells allow beyond what a capsule reaches: half for each of two moving bodies


class MovementSystem(System):
    """Thinks for and moves every :class:`CharacterController` and :class:`WanderingController` in ``world``."""

    kind = CharacterController
    name = "movement"

    def __init__(self, world: CollisionWorld):
        super().__init__()
        self.world = world
        self.rows = Rows(row_spec(WanderingController))
        self.close_margin = CLOSE_MARGIN  # (a test sets it to nothing: every sweep then made again with everything)
        self._forget()

    def claims(self, component) -> bool:
        return type(component) in (CharacterController, WanderingController) and component.world is self.world

    def adopt(self, members: list) -> None:
        from engine.animation.animator import Animator
        rows = rows_for(members, self.members, row_spec(WanderingController))
        for controller in members:
            if controller.animator is None:
                controller.animator = controller.owner.get_component(Animator)
        self.rows, self.members = rows, members
        self.placer = Placer([controller.owner for controller in members])
        self.wander = np.array([isinstance(c, WanderingController) for c in members], bool)
        self._bodies_known = -1
        self._forget()

    def _know_bodies(self) -> None:
        """Each member's body's index in the world, and the bodies' sizes (again when bodies came or went)."""
        bodies = self.world.bodies
        index = {id(b): k for k, b in enumerate(bodies)}
        self.body = np.array([index[id(c.body)] for c in self.members], np.int64)
        self.radius = np.array([b.radius for b in bodies], float)
        self.height = np.array([b.height for b in bodies], float)
        self.cell = max(LOOK_AHEAD, 2.0 * float(self.radius.max(initial=0.0))) + GRID_MARGIN
        self._bodies_known = len(bodies)
        self._forget()

    def _forget(self) -> None:
        """No positions, body states or greeters kept from a step (the bodies or members changed)."""
        self._greet_key: tuple = (-1, -1)
        self._speeds_at = -1
        self._speeds_alone: list[int] = []
        self._placed: np.ndarray | None = None
        self._kept_states: tuple = (None, -1)
        self._subset: tuple | None = None  # (the enabled members, which of the members they are, their Placer)

    def _positions(self, bodies: list) -> np.ndarray:
        """(B,3) every body's owner's position: as this system placed them last step if nothing moved since and
        every body is a member's (no pass over the owners), else read from each."""
        if self._placed is not None and self.placer.generation == MOVES[0] and len(self.body) == len(bodies):
            pos = np.empty((len(bodies), 3))
            pos[self.body] = self._placed
            return pos
        return np.array([b.owner._position for b in bodies], float).reshape(-1, 3)

    def _states(self, bodies: list) -> tuple[np.ndarray, ...]:
        """Every body's grounded, vertical speed, whether it rested and where: this system's own arrays of last step
        if no body's state was set since (:data:`~engine.gameplay.collision.BODY_CHANGES`), else read from each."""
        kept, at = self._kept_states
        if kept is not None and at == BODY_CHANGES[0] and len(kept[0]) == len(bodies):
            return kept
        grounded = np.array([b.grounded for b in bodies], bool)
        vspeed = np.array([b.vertical_speed for b in bodies], float)
        rested_set = np.array([b._rested is not None for b in bodies], bool)
        rested = np.array([b._rested if b._rested is not None else (0.0, 0.0, 0.0) for b in bodies], float)
        return grounded, vspeed, rested_set, rested

    def step_each(self, members: list, dt: float) -> None:
        for controller in members:
            controller.think(dt)
        for controller in members:
            controller.move(dt)

    def _active(self, members: list) -> tuple[np.ndarray | None, Placer]:
        """Which of the members are enabled (None: all of them) and the Placer of their owners: made again when the
        enabled list changes (a limp or disabled character stays where it is, an obstacle to the others)."""
        if len(members) == len(self.members):
            return None, self.placer
        if self._subset is None or self._subset[0] is not members:
            enabled = {id(c) for c in members}
            active = np.array([id(c) in enabled for c in self.members], bool)
            self._subset = (members, active, Placer([c.owner for c in members]))
        return self._subset[1], self._subset[2]

    def step_batch(self, members: list, dt: float) -> None:
        if self._bodies_known != len(self.world.bodies):
            self._know_bodies()
        active, placer = self._active(members)
        bodies = self.world.bodies
        pos = self._positions(bodies)
        self._think(dt, pos[self.body], active)
        rows, count = self.rows, len(self.members)
        desired, walk_to = np.zeros((count, 3)), np.zeros(count, bool)
        for m in np.flatnonzero(~self.wander if active is None else ~self.wander & active):
            controller = self.members[m]
            desired[m] = controller.desired_velocity()
            walk_to[m] = controller.walking_to()
        grounded, vspeed, rested_set, rested = self._states(bodies)
        before = grounded.copy(), vspeed.copy(), rested_set.copy(), rested.copy()
        world = self.world
        lo, hi, ramp, walkable, depth = world._arrays()[:5]  # (empty arrays for a world with no shapes)
        fields = [rows.velocity, rows.heading, rows.walk_speed, rows.acceleration, rows.turn_rate, rows.covered_speed,
                  self.wander, rows.goal, rows.goal_set, desired, walk_to]
        written = (0, 1, 5)  # (what the kernel writes: velocity, heading, covered speed)
        stepped = fields if active is None else [array[active] for array in fields]  # (the enabled members' rows)
        step_controllers(dt, self.body if active is None else self.body[active], *stepped,
                         pos, self.radius, self.height, grounded, vspeed, rested, rested_set, self.cell,
                         lo, hi, ramp, walkable, depth, float(world.step_height), float(world.half_size[0]),
                         float(world.half_size[1]), float(world.gravity), LOOK_AHEAD, ARRIVE,
                         GRID_MARGIN / 2, self.close_margin)
        if active is not None:  # (put back)
            for k in written:
                fields[k][active] = stepped[k]
        heading = rows.heading if active is None else rows.heading[active]
        turned = axis_quat(1, np.radians(heading))  # as show_move turns each, the rotation setter's unit length
        turned /= np.linalg.norm(turned, axis=1, keepdims=True)
        # the bodies whose state changed (most walk on, grounded, or stand where they rested), then every owner's place
        # and turn (their matrices composed at once) and its Animator's speed
        changed = (grounded != before[0]) | (vspeed != before[1]) | (rested_set != before[2]) | \
            (rested_set & (rested != before[3]).any(axis=1))
        for k in np.flatnonzero(changed):
            body = bodies[k]
            body.grounded, body.vertical_speed = bool(grounded[k]), float(vspeed[k])
            body._rested = pos[k].copy() if rested_set[k] else None
        self._kept_states = (grounded, vspeed, rested_set, rested), BODY_CHANGES[0]
        speeds = np.asarray(clip_speeds(rows.covered_speed))
        if active is None:
            placed = pos[self.body]
            placer.place(placed, turned)  # (rows of this step's own)
            self._placed = placed
        else:  # (the owners' places read from each of them next step: not all are this system's to place)
            placer.place(pos[self.body[active]], turned)
            self._placed = None
        for array, at, which in self._speed_rows():  # (the batches' rows that hold their Animators' speeds)
            if active is None:
                array[at] = speeds[which]
            else:
                on = active[which]
                array[at[on]] = speeds[which[on]]
        for m in self._speeds_alone:
            if active is None or active[m]:
                self.members[m].animator.parameters["speed"] = float(speeds[m])

    def _speed_rows(self) -> list[tuple]:
        """Where the members' Animators keep their speed parameters: for each batch array that holds some, (the
        array, their rows in it, the members); the others (their own) in ``_speeds_alone``. Found again when the
        scene's structure changes (the batches are made again only then)."""
        if self._speeds_at != STRUCTURE[0]:
            by_array: dict[int, tuple] = {}
            alone = []
            for m, controller in enumerate(self.members):
                animator = controller.animator
                kept = animator.parameters.kept if animator is not None else None
                if kept is None:
                    if animator is not None:
                        alone.append(m)
                    continue
                entry = by_array.setdefault(id(kept[0]), (kept[0], [], []))
                entry[1].append(kept[1])
                entry[2].append(m)
            self._speed_lists = [(array, np.array(rows, np.int64), np.array(which, np.int64))
                                 for array, rows, which in by_array.values()]
            self._speeds_alone, self._speeds_at = alone, STRUCTURE[0]
        return self._speed_lists

    def _greeters(self) -> tuple[np.ndarray, PlacedRows]:
        """Which members are wanderers that greet someone and have an Animator to wave with, and whom they greet:
        listed again when a ``greet`` is set or the scene's structure changes."""
        key = (GREETS[0], STRUCTURE[0])
        if self._greet_key != key:
            members = self.members
            greeters = self.wander & np.array([getattr(c, "greet", None) is not None and c.animator is not None
                                               for c in members], bool)
            self._greet_lists = greeters, PlacedRows([members[m].greet for m in np.flatnonzero(greeters)])
            self._greet_key = key
        return self._greet_lists

    def _think(self, dt: float, here: np.ndarray, active: np.ndarray | None = None) -> None:
        """Every (enabled, ``active``) wanderer's :meth:`~WanderingController.think`: in numpy for those with nothing
        to decide this step (timers counted, progress noted), through ``think`` itself for the others."""
        rows, members = self.rows, self.members
        wander = self.wander if active is None else self.wander & active
        if not wander.any():
            return
        greet_wait = rows.greet_wait - dt
        greeting = np.zeros(len(members), bool)
        greeters, whom = self._greeters()
        due = greeters & (greet_wait <= 0) & wander
        if due.any():  # (whom each greets, read at once: the player, for all)
            greeting[due] = np.linalg.norm((whom.world_positions()[due[greeters]] - here[due])[:, [0, 2]],
                                           axis=1) < GREET
        goal_set = rows.goal_set
        flat = np.array([1.0, 0.0, 1.0])
        reached = goal_set & (np.linalg.norm((rows.goal - here) * flat, axis=1) < ARRIVE)
        progressed = goal_set & ~reached & (np.linalg.norm((here - rows.where) * flat, axis=1) > PROGRESS)
        since = rows.since + dt
        stuck = goal_set & ~reached & ~progressed & (since > STUCK_AFTER)
        wait = rows.wait - dt
        ready = ~goal_set & (wait <= 0)
        deciding = wander & (greeting | reached | stuck | ready)
        quiet = wander & ~deciding
        rows.greet_wait[quiet] = greet_wait[quiet]
        renewed = quiet & progressed
        rows.since[renewed], rows.where[renewed] = 0.0, here[renewed]
        going = quiet & goal_set & ~progressed
        rows.since[going] = since[going]
        waiting = quiet & ~goal_set
        rows.wait[waiting] = wait[waiting]
        for m in np.flatnonzero(deciding):
            members[m].think(dt)
