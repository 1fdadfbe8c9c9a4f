"""Picking a joint under the pointer: the joint markers first, then the bones, as projected by the camera."""

from __future__ import annotations

import numpy as np


def project(view_projection: np.ndarray, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(N,3) world points to (N,3): window pixels (x right, y up, as pyglet's mouse) and the clip depth w."""
    p = np.column_stack([points, np.ones(len(points))]) @ view_projection.T
    w = p[:, 3:4]
    ndc = p[:, :3] / np.where(np.abs(w) < 1e-9, 1e-9, w)
    return np.column_stack([(ndc[:, 0] + 1) / 2 * size[0], (ndc[:, 1] + 1) / 2 * size[1], w[:, 0]])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-12), 0, 1)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def pick_joint(view_projection: np.ndarray, world: np.ndarray, parents: np.ndarray, size: tuple[int, int],
               x: float, y: float, radius: float = 10.0) -> int | None:
    """The joint whose marker is within ``radius`` pixels of (x, y) (the nearest, nearest the eye on a tie), else
    the child joint of the bone that passes within ``radius`` pixels, else None."""
    screen = project(view_projection, world[:, :3, 3], size)
    front = screen[:, 2] > 0
    d = np.hypot(screen[:, 0] - x, screen[:, 1] - y)
    d[~front] = np.inf
    if d.min() <= radius:
        close = np.flatnonzero(d <= d.min() + 1e-6)
        return int(close[np.argmin(screen[close, 2])])
    children = np.flatnonzero(parents >= 0)
    if not len(children):
        return None
    a, b = screen[parents[children], :2], screen[children, :2]
    bone = _segment_distance(np.array([[x, y]]), a, b)
    bone[~(front[children] & front[parents[children]])] = np.inf
    k = int(np.argmin(bone))
    return int(children[k]) if bone[k] <= radius else None
