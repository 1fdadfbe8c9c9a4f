"""An orbit camera (yaw, pitch, distance around a target) with pyrr's projection and look-at."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pyrr


def ground_axes(yaw_degrees: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward and right on the ground of an orbit camera at ``yaw`` (it looks from its eye to its target)."""
    yaw = np.radians(yaw_degrees)
    return -np.array([np.sin(yaw), 0.0, np.cos(yaw)]), np.array([np.cos(yaw), 0.0, -np.sin(yaw)])


@dataclass
class OrbitCamera:
    """A camera on a sphere around ``target``: ``yaw`` and ``pitch`` in degrees, ``distance`` in cm; its view and
    projection matrices (column vectors) from pyrr."""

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

    def units_per_pixel(self, viewport_height: int) -> float:
        """World units one pixel spans at the target's distance."""
        return 2.0 * self.distance * np.tan(np.radians(self.fov) / 2) / max(viewport_height, 1)

    def pan(self, dx: float, dy: float, viewport_height: int = 600) -> None:
        """Move the target by (dx, dy) pixels of a ``viewport_height``-pixel view (the scene follows the cursor
        when the caller passes the cursor's motion negated)."""
        _, right = ground_axes(self.yaw)
        up = np.array([0.0, 1.0, 0.0])
        self.target = self.target + (right * dx + up * dy) * self.units_per_pixel(viewport_height)

    def zoom(self, steps: float) -> None:
        self.distance = float(np.clip(self.distance * 0.9 ** steps, 10.0, 4000.0))

    def move(self, forward: float, right: float, up: float) -> None:
        """Move target and eye together (the lab's W A S D Q E camera)."""
        f, r = ground_axes(self.yaw)
        self.target = self.target + f * forward + r * right + np.array([0.0, up, 0.0])

    def frame(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Aim at a bounding box and back off until its bounding sphere fits, across and up and down."""
        self.target = (lo + hi) / 2
        radius = float(np.linalg.norm(hi - lo)) / 2
        half_v = np.radians(self.fov) / 2
        half_h = np.arctan(np.tan(half_v) * self.aspect)
        self.distance = radius / np.sin(min(half_v, half_h)) * 1.05
