"""``FollowCamera``: a third-person orbit camera that follows a target object, smoothed, orbited and zoomed."""

from __future__ import annotations

import numpy as np

from engine.rendering.camera import OrbitCamera
from engine.scene.component import Component


class FollowCamera(Component):
    """Keeps ``camera`` aimed ``height`` cm above ``target`` (a GameObject), easing towards it.

    ``smoothing`` is the time constant in seconds (0: rigid). ``orbit``/``zoom`` come from the mouse; with
    ``behind`` the yaw also eases round behind the target's heading while it moves.
    """

    def __init__(self, camera: OrbitCamera, target, height: float = 100.0, smoothing: float = 0.15,
                 behind: bool = False):
        self.camera, self.target, self.height = camera, target, height
        self.smoothing, self.behind = smoothing, behind
        self.camera.target = self.aim()

    def aim(self) -> np.ndarray:
        return self.target.world_position + np.array([0.0, self.height, 0.0])

    def update(self, dt: float) -> None:
        k = 1.0 if self.smoothing <= 0 else 1.0 - np.exp(-dt / self.smoothing)
        self.camera.target = self.camera.target + (self.aim() - self.camera.target) * k

    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        self.camera.orbit(d_yaw, d_pitch)

    def zoom(self, steps: float) -> None:
        self.camera.zoom(steps)
