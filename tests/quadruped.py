"""A four-legged character made at test time as the lab's three files (boxes on a body and four legs, weights,
a walk whose diagonal legs swing together), for the scene's leg finding: its joints are named as no rig names
them, so its legs can be found only from the rig."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine.formats import write_htr, write_obj, write_weights
from engine.formats.htr import HTRFile
from engine.formats.obj import OBJMesh
from engine.formats.weights import JointWeights, SkinWeights

CORNERS = {"fl": (15.0, 25.0), "fr": (-15.0, 25.0), "bl": (15.0, -25.0), "br": (-15.0, -25.0)}


def _box(low, high) -> tuple[np.ndarray, np.ndarray]:
    (x0, y0, z0), (x1, y1, z1) = low, high
    v = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], float)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return v, np.array([t for a, b, c, d in faces for t in ((a, b, c), (a, c, d))])


def quadruped(folder: Path, frames: int = 30) -> Path:
    """Write ``quad.obj``, ``quad_weights.xml`` and ``quad_walk.htr`` into ``folder``; returns the OBJ."""
    names, parents, offsets = ["torso", "neck"], [None, "torso"], [(0, 60, 0), (0, 0, 30)]
    for leg, (x, z) in CORNERS.items():
        top = "neck" if leg.startswith("f") else "torso"
        names += [f"{leg}_a", f"{leg}_b", f"{leg}_c"]
        parents += [top, f"{leg}_a", f"{leg}_b"]
        offsets += [(x, 0, z - (30 if top == "neck" else 0)), (0, -27, 0), (0, -28, 0)]
    world = {}
    for n, p, o in zip(names, parents, offsets, strict=True):
        world[n] = np.asarray(o, float) + (world[p] if p else 0)
    pieces = [("torso", _box((-18, 52, -32), (18, 68, 32))), ("neck", _box((-6, 60, 30), (6, 80, 40)))]
    for leg in CORNERS:
        for upper, lower in ((f"{leg}_a", f"{leg}_b"), (f"{leg}_b", f"{leg}_c")):
            a, b = world[upper], world[lower]
            pieces.append((upper, _box(np.minimum(a, b) - [3, 0, 3], np.maximum(a, b) + [3, 0, 3])))
        c = world[f"{leg}_c"]
        pieces.append((f"{leg}_c", _box(c - [4, 5, 4], c + [4, 2, 6])))
    positions, tris, owner = [], [], []
    for joint, (v, t) in pieces:
        tris.append(t + sum(len(p) for p in positions))
        positions.append(v)
        owner += [joint] * len(v)
    positions, tris = np.concatenate(positions), np.concatenate(tris)
    normals = positions - positions.mean(axis=0)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    n = len(positions)
    corners = np.stack([np.arange(n), -np.ones(n, int), np.arange(n)], axis=1)
    mesh = OBJMesh(positions, np.zeros((0, 2)), normals, corners, tris)
    owner = np.array(owner)
    weights = SkinWeights([JointWeights(j, np.flatnonzero(owner == j), np.ones(int((owner == j).sum())))
                           for j in names if (owner == j).any()], points=positions.copy())
    base = np.zeros((len(names), 7))
    base[:, :3] = np.asarray(offsets) * 10  # mm
    base[:, 6] = 1
    motion = np.zeros((len(names), frames, 7))
    motion[..., 6] = 1
    phase = 2 * np.pi * np.arange(frames) / frames
    for leg in CORNERS:
        own = phase + (0 if leg in ("fl", "br") else np.pi)  # diagonal pairs together
        motion[names.index(f"{leg}_a"), :, 3] = 20 * np.sin(own)  # about x: the leg swings fore and aft
        motion[names.index(f"{leg}_b"), :, 3] = -40 * np.maximum(0.0, -np.cos(own))  # the knee lifts the foot forward
    htr = HTRFile(names, parents, base, motion, np.arange(frames),
                  {"EulerRotationOrder": "ZYX", "CalibrationUnits": "mm", "RotationUnits": "Degrees",
                   "DataFrameRate": "30"})
    obj = folder / "quad.obj"
    write_obj(mesh, obj)
    write_weights(weights, folder / "quad_weights.xml")
    write_htr(htr, folder / "quad_walk.htr")
    return obj
