"""Closed tubes swept along a polyline (generalised cylinders with rounded caps), with weights by arc length."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BLEND = 14.0  # cm at most either side of a joint over which its two bones' weights blend
SHARE = 0.5  # at most this share of either bone is in a joint's blend (two blends may meet, never overlap)
SINK = 16.0  # cm from a limb's root end over which it blends into the bone it sinks into


@dataclass
class Tube:
    """A closed tube swept along ``path`` (cm) with radii ``(rx, rz)`` per path point, bound to bones."""

    path: np.ndarray          # (P,3) centre line
    radius: np.ndarray        # (P,2) half-widths across (side, front)
    bones: list[str]          # bone driving each path segment (P-1)
    v_band: np.ndarray        # (P,) texture v at each path point
    up_hint: np.ndarray       # a direction that is never along the path: fixes the ring's orientation
    start_bone: str | None = None  # a bone the first ring blends into (tube ends inside the torso)


def refine(points: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` cm along a polyline, and the segment each belongs to."""
    out, seg = [], []
    for k in range(len(points) - 1):
        n = max(int(np.ceil(np.linalg.norm(points[k + 1] - points[k]) / step)), 1)
        for i in range(n):
            out.append(points[k] + (points[k + 1] - points[k]) * i / n)
            seg.append(k)
    out.append(points[-1])
    seg.append(len(points) - 2)
    return np.array(out), np.array(seg)


def profile(s: np.ndarray, keys: list[tuple[float, float, float]]) -> np.ndarray:
    """Radii (rx, rz) along ``s`` from (s, rx, rz) keys, smoothly interpolated."""
    ks = np.array(keys)
    return np.stack([np.interp(s, ks[:, 0], ks[:, 1]), np.interp(s, ks[:, 0], ks[:, 2])], axis=1)


def _frames(path: np.ndarray, hint: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth tangents and two normals per path point (rotation-minimising, seeded by ``hint``)."""
    d = np.diff(path, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tangent = np.vstack([d[0], d[:-1] + d[1:], d[-1]])
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    a = np.zeros_like(path)
    a0 = hint - tangent[0] * (hint @ tangent[0])
    a[0] = a0 / np.linalg.norm(a0)
    for i in range(1, len(path)):  # parallel transport (a few hundred points, once, at authoring time)
        prev = a[i - 1] - tangent[i] * (a[i - 1] @ tangent[i])
        a[i] = prev / np.linalg.norm(prev)
    b = np.cross(tangent, a)
    return tangent, a, b


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def tube_mesh(tube: Tube, around: int, cap_rings: int = 4):
    """Positions, uvs, triangle corners (v, vt) and per-vertex bone weights of one closed tube."""
    tangent, a, b = _frames(tube.path, tube.up_hint)
    theta = np.linspace(0, 2 * np.pi, around, endpoint=False)
    # ring k: centre + rx cos(theta) a + rz sin(theta) b ; theta = 0 faces the hint (the back for vertical
    # parts), so u = 0.5 is the front
    rings_c, rings_r, rings_t, rings_a, rings_b, rings_v, rings_s = [], [], [], [], [], [], []
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(tube.path, axis=0), axis=1))])

    def add(c, r, t, aa, bb, v, ss):
        rings_c.append(c), rings_r.append(r), rings_t.append(t), rings_a.append(aa), rings_b.append(bb)
        rings_v.append(v), rings_s.append(ss)

    for k in range(cap_rings, 0, -1):  # start cap: shrinking rings behind the first point
        phi = np.pi / 2 * k / (cap_rings + 1)
        r0 = tube.radius[0]
        add(tube.path[0] - tangent[0] * np.sin(phi) * r0.min(), r0 * np.cos(phi), tangent[0], a[0], b[0],
            tube.v_band[0], s[0])
    for i in range(len(tube.path)):
        add(tube.path[i], tube.radius[i], tangent[i], a[i], b[i], tube.v_band[i], s[i])
    for k in range(1, cap_rings + 1):  # end cap
        phi = np.pi / 2 * k / (cap_rings + 1)
        r1 = tube.radius[-1]
        add(tube.path[-1] + tangent[-1] * np.sin(phi) * r1.min(), r1 * np.cos(phi), tangent[-1], a[-1], b[-1],
            tube.v_band[-1], s[-1])
    c, r = np.array(rings_c), np.array(rings_r)
    aa, bb = np.array(rings_a), np.array(rings_b)
    n_rings = len(c)
    ring_pos = (c[:, None, :] + r[:, None, :1] * np.cos(theta)[None, :, None] * aa[:, None, :]
                + r[:, None, 1:] * np.sin(theta)[None, :, None] * bb[:, None, :])
    start_pole = c[0] - rings_t[0] * tube.radius[0].min() * (1 - np.sin(np.pi / 2 * cap_rings / (cap_rings + 1)))
    end_pole = c[-1] + rings_t[-1] * tube.radius[-1].min() * (1 - np.sin(np.pi / 2 * cap_rings / (cap_rings + 1)))
    positions = np.vstack([ring_pos.reshape(-1, 3), start_pole, end_pole])
    # uvs: one extra column closes the seam (u = 1 has its own vt on the same v)
    u = np.linspace(0, 1, around + 1)
    v = np.array(rings_v)
    uvs = np.vstack([np.stack(np.broadcast_arrays(u[None, :], v[:, None]), -1).reshape(-1, 2),
                     [[0.5, v[0]], [0.5, v[-1]]]])
    vid = np.arange(n_rings * around).reshape(n_rings, around)
    vid = np.hstack([vid, vid[:, :1]])  # seam column reuses the v, not the vt
    tid = np.arange(n_rings * (around + 1)).reshape(n_rings, around + 1)
    q00, q01, q10, q11 = (slice(None, -1), slice(None, -1)), (slice(None, -1), slice(1, None)), \
        (slice(1, None), slice(None, -1)), (slice(1, None), slice(1, None))
    quads_v = np.stack([vid[q00], vid[q10], vid[q11], vid[q01]], -1).reshape(-1, 4)
    quads_t = np.stack([tid[q00], tid[q10], tid[q11], tid[q01]], -1).reshape(-1, 4)
    tri_v = np.vstack([quads_v[:, [0, 1, 2]], quads_v[:, [0, 2, 3]]])
    tri_t = np.vstack([quads_t[:, [0, 1, 2]], quads_t[:, [0, 2, 3]]])
    sp, ep = n_rings * around, n_rings * around + 1
    spt, ept = n_rings * (around + 1), n_rings * (around + 1) + 1
    k = np.arange(around)
    cap_v = np.vstack([np.stack([np.full(around, sp), vid[0, k + 1], vid[0, k]], 1),
                       np.stack([np.full(around, ep), vid[-1, k], vid[-1, k + 1]], 1)])
    cap_t = np.vstack([np.stack([np.full(around, spt), tid[0, k + 1], tid[0, k]], 1),
                       np.stack([np.full(around, ept), tid[-1, k], tid[-1, k + 1]], 1)])
    tri_v, tri_t = np.vstack([tri_v, cap_v]), np.vstack([tri_t, cap_t])
    # orientation: make the triangles face outwards (normal away from the centre line)
    p = positions[tri_v]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    if np.mean(np.sum(nrm * (p.mean(1) - positions.mean(0)), axis=1)) < 0:
        tri_v, tri_t = tri_v[:, ::-1], tri_t[:, ::-1]
    ring_s = np.concatenate([np.repeat(np.array(rings_s), around), [rings_s[0], rings_s[-1]]])
    return positions, uvs, tri_v, tri_t, _tube_weights(tube, s, ring_s)


def _tube_weights(tube: Tube, s_points: np.ndarray, s: np.ndarray) -> dict[str, np.ndarray]:
    """Per-vertex weights by arc length: each bone owns its segment; neighbours blend across each joint."""
    knots, bones = [0.0], [tube.bones[0]]
    for i, bone in enumerate(tube.bones[1:], 1):
        if bone != bones[-1]:
            knots.append(s_points[i])
            bones.append(bone)
    weights = {bone: np.zeros(len(s)) for bone in bones}
    owner = np.searchsorted(np.array(knots), s, side="right") - 1
    for k, bone in enumerate(bones):
        weights[bone][owner == k] = 1.0
    ends = [*knots, float(s_points[-1])]
    for k in range(1, len(bones)):  # each side of a joint blends over a share of its own bone (no two zones overlap)
        lo = knots[k] - min(BLEND, SHARE * (knots[k] - knots[k - 1]))
        hi = knots[k] + min(BLEND, SHARE * (ends[k + 1] - knots[k]))
        t = _smoothstep((s - lo) / (hi - lo))
        zone = (s > lo) & (s < hi)
        weights[bones[k - 1]][zone] = 1 - t[zone]
        weights[bones[k]][zone] = t[zone]
    if tube.start_bone is not None:  # the root end of a limb sinks into the torso: blend into its bone
        t = _smoothstep(s / SINK)
        for bone in bones:
            weights[bone] *= t
        weights[tube.start_bone] = weights.get(tube.start_bone, np.zeros(len(s))) + (1 - t)
    return weights
