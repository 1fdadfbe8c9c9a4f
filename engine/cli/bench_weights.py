"""``bench --only weights``: how long automatic weights take as the mesh grows (the sample, subdivided)."""

from __future__ import annotations

import time

import numpy as np


def subdivided(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle split in four at its edges' midpoints (shared edges share their midpoint)."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    middle = inverse.ravel().reshape(3, -1).T + len(points)
    a, b, c = faces.T
    ab, bc, ca = middle.T
    out = np.concatenate([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c], np.c_[ab, bc, ca]])
    return np.concatenate([points, (points[unique[:, 0]] + points[unique[:, 1]]) / 2]), out


def run_weights(levels: int = 2) -> None:
    from engine.animation.clip import Skeleton
    from engine.formats import read_htr, read_obj
    from engine.skinning.auto_weights import compute_weights
    from engine.skinning.sample import SAMPLE
    mesh = read_obj(SAMPLE["obj"])
    skeleton = Skeleton.from_htr(read_htr(SAMPLE["htr"][0]))
    points, faces = mesh.positions.astype(float), mesh.corners[:, 0][mesh.triangles]
    print("automatic weights (bone heat, robust Laplacian, 4 influences) on the sample, subdivided")
    print(f"{'vertices':>9} | {'faces':>9} | {'seconds':>8}")
    print("-" * 33)
    for level in range(levels + 1):
        if level:
            points, faces = subdivided(points, faces)
        start = time.perf_counter()
        compute_weights(points, faces, skeleton)
        print(f"{len(points):>9,} | {len(faces):>9,} | {time.perf_counter() - start:>8.2f}")
    print()
