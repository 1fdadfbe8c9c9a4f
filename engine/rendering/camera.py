"""An orbit camera (yaw, pitch, distance around a target) with pyrr's projection and look-at."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pyrr


@dataclass
class OrbitCamera:
    target: np.ndarray = field(default_factory=lambda: np.array([0.0, 90.0, 0.0]))
    yaw: float = 25.0     # degrees about +y; 0 looks at the character's front (+z side)
    pitch: float = 10.0   # degrees above the horizon
    distance: float = 320.0
    fov: float = 40.0
    aspect: float = 4 / 3
    near: float = 1.0
    far: float = 5000.0

    @property
    def eye(self) -> np.ndarray:
        yaw, pitch = np.radians(self.yaw), np.radians(self.pitch)
        offset = np.array([np.sin(yaw) * np.cos(pitch), np.sin(pitch), np.cos(yaw) * np.cos(pitch)])
        return self.target + self.distance * offset

    def view_projection(self) -> np.ndarray:
        """Column-vector view-projection matrix (apply as ``M @ p``)."""
        view = pyrr.matrix44.create_look_at(self.eye, self.target, [0.0, 1.0, 0.0])
        proj = pyrr.matrix44.create_perspective_projection(self.fov, self.aspect, self.near, self.far)
        return (view @ proj).T  # pyrr's matrices are for row vectors

    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        self.yaw = (self.yaw + d_yaw) % 360
        self.pitch = float(np.clip(self.pitch + d_pitch, -85, 85))

    def pan(self, dx: float, dy: float) -> None:
        yaw = np.radians(self.yaw)
        right = np.array([np.cos(yaw), 0.0, -np.sin(yaw)])
        self.target = self.target + (right * dx + np.array([0.0, 1.0, 0.0]) * dy) * self.distance * 0.002

    def zoom(self, steps: float) -> None:
        self.distance = float(np.clip(self.distance * 0.9 ** steps, 10.0, 4000.0))

    def move(self, forward: float, right: float, up: float) -> None:
        """Move target and eye together (the lab's W A S D Q E camera)."""
        yaw = np.radians(self.yaw)
        f = -np.array([np.sin(yaw), 0.0, np.cos(yaw)])
        r = np.array([np.cos(yaw), 0.0, -np.sin(yaw)])
        self.target = self.target + f * forward + r * right + np.array([0.0, up, 0.0])

    def frame(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Aim at a bounding box and back off until it fits."""
        self.target = (lo + hi) / 2
        radius = float(np.linalg.norm(hi - lo)) / 2
        self.distance = radius / np.sin(np.radians(self.fov) / 2) * 1.05
