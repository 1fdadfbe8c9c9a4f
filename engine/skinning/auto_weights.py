"""Skin weights computed for a mesh and a skeleton: bone heat (Baran & Popović 2007) on a robust Laplacian.

Each bone (a joint's segments to its children) heats the mesh; a vertex's weight for a joint is the equilibrium
temperature of ``(L + M H) w_j = M H p_j``, with ``L`` and ``M`` the weak Laplacian and lumped mass of the surface,
``H`` each vertex's heat ``c / d²`` from its nearest bone at distance ``d``, and ``p_j`` 1 where joint ``j`` is the
nearest. ``c`` is :data:`HEAT`, 8 rather than the paper's 1: against the artists' weights of the sample and six shared
characters, 8 is nearer on every one, and nearer than Blender's own bone heat (``bench --only weights --peer
blender``). The Laplacian is `robust-laplacian`'s (Sharp & Crane 2020): it holds on non-manifold and open meshes and
on point clouds, and since every vertex is heated by its nearest bone, every island of the mesh (a loose hat, a
sword, a doubled shell) has its own well-posed solve: no part is left unweighted, as Blender's bone heat leaves
parts it "failed to find a solution" for. One sparse factorisation serves every joint. The result is scale free
(``L`` is, and ``M H`` is), so a 0.2 m character and a 500-unit one are weighted alike.

End sites, IK controls and joints away from the mesh get nothing, and so does a root whose bones lie
mostly outside the mesh (an exporter's root on the floor, whose bone runs up between the legs: a generalised winding
number says which points are inside); each vertex keeps its ``max_influences`` heaviest joints, renormalised to sum
to 1.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

from engine.animation.clip import Skeleton
from engine.errors import MismatchError
from engine.formats.weights import JointWeights, SkinWeights

PRUNE = 1e-3  # weights below this are dropped before the renormalisation
HEAT = 8.0  # c of the heat c / d²: measured against artists' weights on seven characters (docs/converting.md)


@dataclass
class Bones:
    """The skeleton's bones: segment ends (S,2,3) and the joint (S,) each belongs to."""

    ends: np.ndarray
    joint: np.ndarray


END_SITE = re.compile(r"(end|nub|site)$|socket", re.I)  # a bone's tip (a socket on it): its parent's bone runs to it
CONTROL = re.compile(r"(target|ik|ctrl|control|pole)$|^(root|armature|scene)$"
                     r"|(^|[_\W])(ik|ctrl|control|pole|attach)([_\W]|$)", re.I)
# (IK targets and controls: Unreal's ik_hand_r and ik_foot_root, hand_IK, attach_R; no bone runs to them)
LEAF_TAIL = 0.5  # a leaf joint's bone runs from it for this share of its parent's bone's length
ROOT_INSIDE = 0.5  # the share of its bones inside the mesh for the skeleton's root to deform (an exporter's root on
# the floor, whose bone runs up between the legs to the hips, is outside: it would take the inner knees)
HELD = 0.75  # the share of the other deforming joints inside the mesh for it to say what is outside


BONE_AXIS_SHARE = 0.8  # the share of the joints with one child that point it along one local axis, for the rig to
BONE_AXIS_COS = np.cos(np.radians(25.0))  # have a bone axis (within this angle)
AXES = np.vstack([np.eye(3), -np.eye(3)])


def bone_axis(skeleton: Skeleton) -> np.ndarray | None:
    """The local axis the rig's bones run along (Blender's +Y; Maya's and 3ds Max's +X), where at least
    :data:`BONE_AXIS_SHARE` of the joints with one child (two or more of them) have it pointing at that child; None
    where they agree on none (an HTR's joints, turned as the world is)."""
    parents = np.asarray(skeleton.parents)
    world = skeleton.bind_world
    kids = np.bincount(parents[parents >= 0], minlength=len(parents))
    only = np.flatnonzero((parents >= 0) & (kids[np.maximum(parents, 0)] == 1))  # (each its parent's one child)
    joint = parents[only]
    offset = world[only, :3, 3] - world[joint, :3, 3]
    length, scales = np.linalg.norm(offset, axis=1), np.linalg.norm(world[joint, :3, :3], axis=1)
    keep = (length >= 1e-9) & (scales.min(axis=1) >= 1e-12)  # (a bone, from a joint not scaled to nothing)
    rotation = world[joint[keep], :3, :3] / scales[keep][:, None, :]
    local = np.einsum("jik,ji->jk", rotation, offset[keep]) / length[keep][:, None]  # (rotation.T @ offset)
    counts = (local @ AXES.T > BONE_AXIS_COS).sum(axis=0)
    best = int(np.argmax(counts))
    return AXES[best] if keep.sum() >= 2 and counts[best] >= BONE_AXIS_SHARE * keep.sum() else None


def _main_tree(skeleton: Skeleton) -> np.ndarray:
    """Whether each joint is in the largest tree of the skeleton (IK controls and sockets often hang from roots
    of their own)."""
    parents = np.asarray(skeleton.parents)
    root = np.arange(len(parents))
    for j in range(len(parents)):  # parents come first
        if parents[j] >= 0:
            root[j] = root[parents[j]]
    return root == np.bincount(root).argmax()


def winding_numbers(queries: np.ndarray, corners: np.ndarray, chunk: int = 1 << 18) -> np.ndarray:
    """The generalised winding number (Jacobson et al. 2013) of each query point for the triangles ``corners``
    (T,3,3): 1 inside a closed mesh, 0 outside, in between near the holes of an open one (``chunk`` point-triangle
    pairs at a time: a few MB)."""
    total = np.zeros(len(queries))
    step = max(1, chunk // max(len(queries), 1))
    for start in range(0, len(corners), step):
        a, b, c = (corners[None, start:start + step, k] - queries[:, None] for k in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("qti,qti->qt", a, np.cross(b, c))
        dots = (np.einsum("qti,qti->qt", a, b) * lc + np.einsum("qti,qti->qt", b, c) * la +
                np.einsum("qti,qti->qt", c, a) * lb)
        total += 2 * np.arctan2(det, la * lb * lc + dots).sum(axis=1)
    return total / (4 * np.pi)


def _root_outside(skeleton: Skeleton, deforms: np.ndarray, main: np.ndarray, corners: np.ndarray) -> int | None:
    """The skeleton's root when less than :data:`ROOT_INSIDE` of its bones lies inside the mesh (``corners``, its
    triangles), else None; only where the mesh holds most of the other deforming joints (an open mesh, a shirt
    alone, says little of inside and outside)."""
    parents = np.asarray(skeleton.parents)
    roots = np.flatnonzero(main & (parents < 0) & deforms)
    children = np.flatnonzero(np.isin(parents, roots) & main)
    others = np.flatnonzero(deforms & (parents >= 0))
    if len(roots) != 1 or not len(children) or not len(corners) or not len(others):
        return None
    world = skeleton.bind_world[:, :3, 3]
    t = (np.arange(8) + 0.5)[:, None, None] / 8
    samples = (world[roots[0]] + t * (world[children] - world[roots[0]])[None]).reshape(-1, 3)
    inside = np.abs(winding_numbers(np.vstack([samples, world[others]]), corners)) > 0.5  # (inward faces: -1)
    if inside[len(samples):].mean() < HELD:
        return None
    return int(roots[0]) if inside[:len(samples)].mean() < ROOT_INSIDE else None


def bones_of(skeleton: Skeleton, corners: np.ndarray | None = None) -> Bones:
    """The bones that may deform: in the skeleton's largest tree, one segment from each joint to each child that is
    no control (an IK target or control), and for a leaf joint that is no end site (``…_End``, ``…Nub``, a socket)
    a segment along its own bone axis where the rig has one (:func:`bone_axis`), else on along its parent's bone;
    a skeleton of one joint is one point. With the mesh's triangles
    ``corners`` (T,3,3), a root whose bones lie mostly outside the mesh deforms nothing."""
    world = skeleton.bind_world[:, :3, 3]
    parents = np.asarray(skeleton.parents)
    main = _main_tree(skeleton)
    control = np.array([bool(CONTROL.search(name)) for name in skeleton.names])
    deforms = main & ~control & np.array([not END_SITE.search(name) for name in skeleton.names])
    if corners is not None and len(parents) > 2:
        outside = _root_outside(skeleton, deforms, main, corners)
        if outside is not None:
            deforms[outside] = False
    bone_tip = main & ~control  # (a child a bone runs to: a deforming joint or an end site)
    has_child = np.zeros(len(parents), bool)
    has_child[parents[bone_tip & (parents >= 0)]] = True
    ends, owner = [], []
    for child, parent in enumerate(parents):
        if parent >= 0 and deforms[parent] and bone_tip[child]:
            ends.append((world[parent], world[child]))
            owner.append(int(parent))
    axis = bone_axis(skeleton)
    for joint in np.flatnonzero(deforms & ~has_child):
        parent = parents[joint]
        step = world[joint] - world[parent] if parent >= 0 else np.zeros(3)
        direction = skeleton.bind_world[joint, :3, :3] @ axis if axis is not None else np.zeros(3)
        if np.linalg.norm(direction) > 1e-12:  # (along the leaf's own bone axis: a hand or a leg off a body's centre)
            step = direction / np.linalg.norm(direction) * np.linalg.norm(step)
        ends.append((world[joint], world[joint] + LEAF_TAIL * step))
        owner.append(int(joint))
    if not ends:
        return Bones(np.repeat(world[:1, None], 2, axis=1), np.array([0]))
    return Bones(np.array(ends, float), np.array(owner))


def segment_distances(points: np.ndarray, ends: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """(V,S) distance from every point to every segment."""
    a, b = ends[:, 0], ends[:, 1]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    out = np.empty((len(points), len(ends)))
    for start in range(0, len(points), chunk):
        p = points[start:start + chunk, None, :] - a[None]
        t = np.clip((p * ab[None]).sum(axis=2) / length2[None], 0.0, 1.0)
        out[start:start + chunk] = np.linalg.norm(p - t[..., None] * ab[None], axis=2)
    return out


def check_overlap(points: np.ndarray, skeleton: Skeleton, where: str) -> None:
    """Refuse a mesh and a skeleton that do not overlap (other units, other places), giving both boxes and the
    scale that would fit them."""
    joints = skeleton.bind_world[:, :3, 3]
    low, high = points.min(axis=0), points.max(axis=0)
    j_low, j_high = joints.min(axis=0), joints.max(axis=0)
    size, j_size = float(np.ptp(points, axis=0).max()), float(np.ptp(joints, axis=0).max())
    margin = 0.25 * size
    inside = np.all((joints >= low - margin) & (joints <= high + margin), axis=1).mean()
    if inside >= 0.5 and (len(joints) < 2 or 0.2 <= j_size / max(size, 1e-300) <= 2.0):
        return
    scale = size / j_size if j_size > 0 else float("nan")

    def box(lo, hi):
        return "(" + ", ".join(f"{v:.3g}" for v in lo) + ") to (" + ", ".join(f"{v:.3g}" for v in hi) + ")"
    raise MismatchError(f"{where}: the mesh and the skeleton do not overlap: the mesh spans {box(low, high)}, the "
                        f"skeleton {box(j_low, j_high)} ({inside:.0%} of its joints inside the mesh's box); a scale "
                        f"of {scale:.3g} would match their sizes: are they in the same units and place?")


def _welded(points: np.ndarray, faces: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Points that stand on one spot made one (a doubled shell, a seam's split vertices): the unique points, the
    faces on them, and each original point's unique index."""
    size = float(np.ptp(points, axis=0).max()) or 1.0
    keys = np.round(points / (size * 1e-6)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    if faces is None:
        return points[first], None, inverse
    welded = inverse[faces]
    keep = (welded[:, 0] != welded[:, 1]) & (welded[:, 1] != welded[:, 2]) & (welded[:, 0] != welded[:, 2])
    return points[first], welded[keep], inverse


def laplacian(points: np.ndarray, faces: np.ndarray | None) -> tuple[sparse.csr_matrix, sparse.dia_matrix]:
    """The weak Laplacian and lumped mass of the surface (of the point cloud when there are no faces)."""
    import robust_laplacian
    if faces is None or not len(faces):
        return robust_laplacian.point_cloud_laplacian(points)
    return robust_laplacian.mesh_laplacian(points, faces)


def compute_weights(points: np.ndarray, faces: np.ndarray | None, skeleton: Skeleton, max_influences: int = 4,
                    where: str = "mesh") -> np.ndarray:
    """(V,J) weights of every vertex for every joint: each row sums to 1, at most ``max_influences`` nonzero."""
    points = np.asarray(points, float)
    if len(skeleton) == 1:
        return np.ones((len(points), 1))
    check_overlap(points, skeleton, where)
    if faces is None or not len(faces):
        warnings.warn(f"{where}: the mesh has no faces: weighted on its points as a cloud", stacklevel=2)
    unique, welded_faces, back = _welded(points, None if faces is None else np.asarray(faces, np.int64))
    bones = bones_of(skeleton, None if welded_faces is None or not len(welded_faces) else unique[welded_faces])
    distance = segment_distances(unique, bones.ends)
    joints = len(skeleton)
    per_joint = np.full((len(unique), joints), np.inf)
    np.minimum.at(per_joint.T, bones.joint, distance.T)  # each joint's nearest segment
    nearest = per_joint.min(axis=1)
    size = float(np.ptp(unique, axis=0).max()) or 1.0
    nearest = np.maximum(nearest, 1e-4 * size)
    heat = HEAT / nearest**2
    closest = per_joint <= per_joint.min(axis=1, keepdims=True) * (1 + 1e-9)  # ties share
    target = closest / closest.sum(axis=1, keepdims=True)
    if len(unique) < 4:
        solved = target
    else:
        lap, mass = laplacian(unique, welded_faces)
        mh = sparse.diags(mass.diagonal() * heat)
        system = (lap + mh).tocsc()
        used = np.flatnonzero(target.any(axis=0))
        solved = np.zeros((len(unique), joints))
        solved[:, used] = splu(system).solve(np.asarray(mh @ target[:, used]))
    solved = np.clip(solved, 0.0, 1.0)
    return _limited(solved, max_influences)[back]


def _limited(weights: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` heaviest weights of each row (and none below :data:`PRUNE`), renormalised to sum to 1."""
    out = np.zeros_like(weights)
    rows = np.arange(len(weights))[:, None]
    top = np.argsort(-weights, axis=1)[:, :count]
    kept = weights[rows, top]
    kept = np.where(kept >= PRUNE, kept, 0.0)
    empty = kept.sum(axis=1) == 0
    kept[empty, 0] = 1.0  # (cannot happen with heat from the nearest bone; kept for safety)
    out[rows, top] = kept / kept.sum(axis=1, keepdims=True)
    return out


def skin_weights(points: np.ndarray, faces: np.ndarray | None, skeleton: Skeleton, max_influences: int = 4,
                 where: str = "mesh") -> SkinWeights:
    """The weights as the lab's file holds them: one ``<weights>`` per joint that moves a vertex, with the
    ``<points>`` (the mesh's positions) as Maya writes them."""
    return weights_file(compute_weights(points, faces, skeleton, max_influences, where), skeleton, points)


def weights_file(table: np.ndarray, skeleton: Skeleton, points: np.ndarray) -> SkinWeights:
    """A (V,J) weight table as the lab's file holds it (the joints that move no vertex left out)."""
    joints = [JointWeights(name, np.flatnonzero(table[:, j] > 0), table[table[:, j] > 0, j])
              for j, name in enumerate(skeleton.names) if (table[:, j] > 0).any()]
    return SkinWeights(joints, points=np.asarray(points, float).copy())
