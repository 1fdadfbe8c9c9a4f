"""``FollowCamera``: a third-person orbit camera on a spring arm that follows a target object.

The arm (``distance``) points from the aim, above the target, back to the eye at the orbit's yaw and pitch. With a
collision world, as Unreal's spring arm, it shortens at once so that the eye is never inside a prop or the floor,
and lengthens back smoothly once the way is clear. Characters do not shorten it (as a game camera's probe masks
them out): the arm passes through the space between, and where the eye itself would be inside a character, or
even a short arm has no room, the arm rises over it instead.
"""

from __future__ import annotations

import numpy as np

from engine.rendering.camera import OrbitCamera
from engine.scene.component import Component

MARGIN = 12.0       # cm the eye keeps from anything (its near plane is 1 cm)
SAMPLE = 2.0        # cm between the points tested along the arm
SHORTEST = 40.0     # cm of clear arm below which the arm rises instead
TOP = 89.5          # degrees: the highest the arm rises


class FollowCamera(Component):
    """Keeps ``camera`` aimed ``height`` cm above ``target`` (a GameObject), easing towards it.

    ``smoothing`` is the time constant in seconds (0: rigid). ``orbit``/``zoom`` come from the mouse and set the
    arm's wanted yaw, pitch and length; ``world`` (a :class:`~engine.gameplay.collision.CollisionWorld`) makes it a
    spring arm. ``camera.distance`` and ``camera.pitch`` are the arm as it is now.
    """

    def __init__(self, camera: OrbitCamera, target, height: float = 100.0, smoothing: float = 0.15,
                 behind: bool = False, world=None, return_time: float = 0.35):
        self.camera, self.target, self.height = camera, target, height
        self.smoothing, self.behind, self.world, self.return_time = smoothing, behind, world, return_time
        self.length, self.pitch = camera.distance, camera.pitch  # what the player asked for
        self.camera.target = self.aim()

    def aim(self) -> np.ndarray:
        return self.target.world_position + np.array([0.0, self.height, 0.0])

    def update(self, dt: float) -> None:
        k = 1.0 if self.smoothing <= 0 else 1.0 - np.exp(-dt / self.smoothing)
        self.camera.target = self.camera.target + (self.aim() - self.camera.target) * k
        if self.world is None:
            self.camera.distance, self.camera.pitch = self.length, self.pitch
            return
        back = 1.0 - np.exp(-dt / self.return_time) if dt > 0 else 0.0
        # every shape stands on the floor, so straight up (the last resort) is always clear
        for needed in [self.pitch, *np.arange(np.floor(self.pitch / 10.0) * 10.0 + 10.0, 85.0, 10.0), 85.0, TOP]:
            clear = self.clear_length(needed, self.length)
            if clear >= min(SHORTEST, self.length):
                break
        now = self.camera.pitch
        pitch = needed if needed >= now else now + (needed - now) * back  # rises at once, eases back down
        if pitch != needed:  # easing back down: the arm's room at the pitch it is at
            clear = self.clear_length(pitch, self.length)
        wanted = self.camera.distance + (self.length - self.camera.distance) * back
        self.camera.pitch = float(pitch)
        self.camera.distance = float(max(min(wanted, clear), 1.0))

    def clear_length(self, pitch: float, length: float) -> float:
        """How far the arm can reach at ``pitch`` before the eye would come within ``MARGIN`` of a prop or the floor.
        What holds the aim itself (the target's own capsule; a prop the lagging aim is in) and the characters do not
        stop the arm, but the eye may not end in any of them: then there is no room at this pitch (0)."""
        yaw, p = np.radians(self.camera.yaw), np.radians(pitch)
        direction = np.array([np.sin(yaw) * np.cos(p), np.sin(p), np.cos(yaw) * np.cos(p)])
        steps = np.arange(0.0, length + SAMPLE, SAMPLE)
        steps[-1] = length
        each = self.world.inside_each(self.camera.target + steps[:, None] * direction, MARGIN)
        holding = each[:, 0]
        static = np.arange(len(each)) <= len(self.world.shapes)  # the floor and the props, not the characters
        blocked = each[~holding & static].any(axis=0)
        hits = np.flatnonzero(blocked)
        reach = len(steps) - 1 if not len(hits) else int(hits[0]) - 1
        if reach < 0 or each[:, reach].any():  # no room, or the eye would still be in what holds the aim
            return 0.0
        return float(steps[reach])

    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        self.camera.yaw = (self.camera.yaw + d_yaw) % 360
        raised = self.world is not None and self.camera.pitch > self.pitch + 0.5  # the arm had risen over something
        self.pitch = float(np.clip(self.pitch + d_pitch, -85, 85))
        self.camera.pitch = max(self.camera.pitch, self.pitch) if raised else self.pitch

    def set_arm(self, pitch: float | None = None, length: float | None = None) -> None:
        """The arm's wanted pitch (degrees) and length (cm), taken at once."""
        if pitch is not None:
            self.pitch = self.camera.pitch = float(np.clip(pitch, -85, 85))
        if length is not None:
            self.length = self.camera.distance = float(length)

    def zoom(self, steps: float) -> None:
        self.length = float(np.clip(self.length * 0.9 ** steps, 10.0, 4000.0))
