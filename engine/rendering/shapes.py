"""Simple shapes as interleaved (G,8) float32 vertex arrays (position, normal, uv) and triangle indices."""

from __future__ import annotations

import numpy as np

_FACES = [((1, 0, 0), (0, 0, -1)), ((-1, 0, 0), (0, 0, 1)), ((0, 1, 0), (1, 0, 0)), ((0, -1, 0), (1, 0, 0)),
          ((0, 0, 1), (1, 0, 0)), ((0, 0, -1), (-1, 0, 0))]


def box(centre, size) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box: 6 faces of 4 vertices each with their own normals."""
    centre, half = np.asarray(centre, float), np.asarray(size, float) / 2
    vertices, indices = [], []
    for k, (normal, tangent) in enumerate(_FACES):
        n, t = np.array(normal, float), np.array(tangent, float)
        b = np.cross(n, t)
        for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = centre + (n + t * u + b * v) * half
            vertices.append([*p, *n, (u + 1) / 2, (v + 1) / 2])
        indices += [[4 * k, 4 * k + 1, 4 * k + 2], [4 * k, 4 * k + 2, 4 * k + 3]]
    return np.array(vertices, np.float32), np.array(indices, np.uint32)


def ramp(centre, size) -> tuple[np.ndarray, np.ndarray]:
    """A wedge in the box ``centre``/``size``: its floor, its back wall at +z and the slope rising from -z to +z (the
    two triangular sides too), each face with its own normals."""
    c, h = np.asarray(centre, float), np.asarray(size, float) / 2
    lo, hi = c - h, c + h
    p = {name: np.array(v, float) for name, v in {
        "a": (lo[0], lo[1], lo[2]), "b": (hi[0], lo[1], lo[2]), "c": (hi[0], lo[1], hi[2]), "d": (lo[0], lo[1], hi[2]),
        "e": (lo[0], hi[1], hi[2]), "f": (hi[0], hi[1], hi[2])}.items()}
    faces = [("a", "b", "c", "d"), ("d", "c", "f", "e"), ("a", "e", "f", "b"), ("a", "d", "e"), ("b", "f", "c")]
    vertices, indices = [], []
    for face in faces:
        corners = [p[k] for k in face]
        normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
        normal /= np.linalg.norm(normal)
        if np.dot(normal, np.mean(corners, axis=0) - c) < 0:  # outwards
            normal = -normal
        first = len(vertices)
        vertices += [[*q, *normal, 0.0, 0.0] for q in corners]
        indices += [[first, first + k, first + k + 1] for k in range(1, len(corners) - 1)]
    return np.array(vertices, np.float32), np.array(indices, np.uint32)


def merge(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Several shapes as one vertex array and one index array."""
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    return (np.vstack([v for v, _ in parts]), np.vstack([i + o for (_, i), o in zip(parts, offsets, strict=True)]))


def disc_fan(centres: np.ndarray, radius: float, segments: int = 24, centre_alpha: float = 0.45,
             height: float = 0.3) -> np.ndarray:
    """Soft round shadows: for each centre (a character's feet: on the floor, a step or a ramp) a triangle fan
    (position, alpha) ``height`` above it, dark in the middle, clear at the rim."""
    angles = np.linspace(0, 2 * np.pi, segments + 1)
    ring = np.stack([np.cos(angles), np.zeros_like(angles), np.sin(angles)], 1) * radius
    out = np.zeros((len(centres), segments, 3, 4), np.float32)
    ground = np.array(centres, float) + [0, height, 0]
    out[:, :, 0, :3] = ground[:, None]
    out[:, :, 0, 3] = centre_alpha
    out[:, :, 1, :3] = ground[:, None] + ring[None, :-1]
    out[:, :, 2, :3] = ground[:, None] + ring[None, 1:]
    return out.reshape(-1, 4)
