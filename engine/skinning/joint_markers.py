"""A mesh for a skeleton with no skin: a small diamond at every joint, each bound wholly to its joint.

It lets an HTR file be viewed alone (the lab student's first look at a mocap clip): the markers are
skinned by the same equation as any mesh, and the bones are drawn between them.
"""

from __future__ import annotations

import numpy as np

from engine.animation.clip import Skeleton
from engine.formats.obj import OBJMesh
from engine.formats.weights import JointWeights, SkinWeights

_CORNERS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
_FACES = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])


def joint_markers(skeleton: Skeleton, size: float | None = None) -> tuple[OBJMesh, SkinWeights]:
    """Diamonds of ``size`` (default 1.5% of the skeleton's extent) at the joints' bind positions."""
    centres = skeleton.bind_world[:, :3, 3]
    extent = float(np.ptp(centres, axis=0).max()) if len(centres) > 1 else 1.0
    size = size or max(extent * 0.015, 1e-3)
    n = len(centres)
    # three corners a face with the face's own normal, so the diamonds look faceted
    tris = (_FACES[None] + 6 * np.arange(n)[:, None, None]).reshape(-1, 3)
    positions = (centres[:, None] + _CORNERS[None] * size).reshape(-1, 3)
    face_normals = np.cross(_CORNERS[_FACES[:, 1]] - _CORNERS[_FACES[:, 0]], _CORNERS[_FACES[:, 2]] - _CORNERS[_FACES[:, 0]])
    face_normals /= np.linalg.norm(face_normals, axis=1, keepdims=True)
    corners = np.stack([tris.ravel(), -np.ones(tris.size, np.int64), np.tile(np.arange(8), n).repeat(3)], 1)
    mesh = OBJMesh(positions, np.zeros((0, 2)), face_normals, corners, np.arange(tris.size).reshape(-1, 3),
                   pieces=[("joints", 0)])
    weights = SkinWeights([JointWeights(name, np.arange(6 * j, 6 * j + 6), np.ones(6))
                           for j, name in enumerate(skeleton.names)], points=positions.copy())
    return mesh, weights
