"""An independent, plain-numpy evaluation of glTF skinning, to check the converter against.

It shares no code with ``engine``: its own accessor reading, node TRS, samplers (LINEAR with
slerp, STEP, CUBICSPLINE), hierarchy walk, inverse bind matrices and the weighted sum.
"""

from __future__ import annotations

import numpy as np
import pygltflib

_TYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_NORM = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}


def read(g: pygltflib.GLTF2, blob: bytes, i: int) -> np.ndarray:
    a = g.accessors[i]
    v = g.bufferViews[a.bufferView]
    n = _SIZES[a.type]
    dt = np.dtype(_TYPES[a.componentType])
    start = (v.byteOffset or 0) + (a.byteOffset or 0)
    stride = v.byteStride or dt.itemsize * n
    rows = [np.frombuffer(blob, dt, count=n, offset=start + k * stride) for k in range(a.count)]
    out = np.array(rows, dtype=np.float64).reshape(a.count, n)
    if a.normalized and a.componentType in _NORM:
        out = out / _NORM[a.componentType]
    return out


def quat_matrix(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def trs(t, r, s):
    m = np.eye(4)
    m[:3, :3] = quat_matrix(np.asarray(r, float)) @ np.diag(s)
    m[:3, 3] = t
    return m


def slerp(a, b, u):
    d = np.dot(a, b)
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + u * (b - a)
    else:
        th = np.arccos(d)
        q = (np.sin((1 - u) * th) * a + np.sin(u * th) * b) / np.sin(th)
    return q / np.linalg.norm(q)


def sample(times, values, mode, t, rotation):
    if mode == "CUBICSPLINE":
        values = values.reshape(len(times), 3, -1)
    t = min(max(t, times[0]), times[-1])
    k = int(np.searchsorted(times, t, side="right") - 1)
    k = min(max(k, 0), len(times) - 1)
    if k == len(times) - 1:
        out = values[k, 1] if mode == "CUBICSPLINE" else values[k]
        return out / np.linalg.norm(out) if rotation else out
    t0, t1 = times[k], times[k + 1]
    u = (t - t0) / (t1 - t0)
    if mode == "STEP":
        return values[k]
    if mode == "CUBICSPLINE":
        d = t1 - t0
        p0, m0, p1, m1 = values[k, 1], values[k, 2] * d, values[k + 1, 1], values[k + 1, 0] * d
        out = (2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * m0 + (-2 * u**3 + 3 * u**2) * p1 + (u**3 - u**2) * m1
        return out / np.linalg.norm(out) if rotation else out
    if rotation:
        return slerp(values[k], values[k + 1], u)
    return values[k] + u * (values[k + 1] - values[k])


def node_globals(g, blob, animation, t):
    local = []
    for i, node in enumerate(g.nodes):
        if node.matrix is not None and not np.allclose(node.matrix, np.eye(4).ravel()):
            local.append(np.array(node.matrix, float).reshape(4, 4).T)
            continue
        parts = {"translation": np.array(node.translation or [0, 0, 0], float),
                 "rotation": np.array(node.rotation or [0, 0, 0, 1], float),
                 "scale": np.array(node.scale or [1, 1, 1], float)}
        if animation is not None:
            for ch in animation.channels:
                if ch.target.node == i and ch.target.path in parts:
                    s = animation.samplers[ch.sampler]
                    parts[ch.target.path] = sample(read(g, blob, s.input)[:, 0], read(g, blob, s.output),
                                                   s.interpolation or "LINEAR", t, ch.target.path == "rotation")
        local.append(trs(parts["translation"], parts["rotation"], parts["scale"]))
    parent = {c: i for i, n in enumerate(g.nodes) for c in (n.children or [])}
    out = {}

    def world(i):
        if i not in out:
            out[i] = local[i] if i not in parent else world(parent[i]) @ local[i]
        return out[i]

    return [world(i) for i in range(len(g.nodes))]


def morph_weights(g, blob, animation, node_index: int, t: float) -> np.ndarray:
    """A mesh node's morph target weights at time t: its animated ``weights``, else the node's, else the mesh's."""
    node = g.nodes[node_index]
    count = max((len(p.targets or []) for p in g.meshes[node.mesh].primitives), default=0)
    weights = np.array(getattr(node, "weights", None) or g.meshes[node.mesh].weights or [0.0] * count, float)
    for ch in animation.channels if animation is not None else []:
        if ch.target.node == node_index and ch.target.path == "weights":
            s = animation.samplers[ch.sampler]
            times = read(g, blob, s.input)[:, 0]
            values = read(g, blob, s.output).reshape(len(times) * (3 if s.interpolation == "CUBICSPLINE" else 1), count)
            weights = sample(times, values, s.interpolation or "LINEAR", t, False)
    return weights


def skinned_positions(path, animation_index: int | None, t: float) -> np.ndarray:
    """World positions (metres) of every vertex of every skinned primitive, in file order, at time t."""
    g = pygltflib.GLTF2().load(str(path))
    blob = g.binary_blob()
    animation = g.animations[animation_index] if animation_index is not None else None
    G = node_globals(g, blob, animation, t)
    out = []
    for node in g.nodes:
        if node.mesh is None or node.skin is None:
            continue
        skin = g.skins[node.skin]
        ibm = read(g, blob, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
        joint_mats = [G[j] @ ibm[k] for k, j in enumerate(skin.joints)]
        weights = morph_weights(g, blob, animation, g.nodes.index(node), t)
        for prim in g.meshes[node.mesh].primitives:
            p = read(g, blob, prim.attributes.POSITION)
            for k, target in enumerate(prim.targets or []):  # morph, then skin
                position = target.get("POSITION") if isinstance(target, dict) else target.POSITION
                if position is not None and weights[k] != 0:
                    p = p + weights[k] * read(g, blob, position)
            acc = np.zeros((len(p), 3))
            for js, ws in (("JOINTS_0", "WEIGHTS_0"), ("JOINTS_1", "WEIGHTS_1")):
                ji, wi = getattr(prim.attributes, js, None), getattr(prim.attributes, ws, None)
                if ji is None or wi is None:
                    continue
                J, W = read(g, blob, ji).astype(int), read(g, blob, wi)
                for v in range(len(p)):
                    for k in range(J.shape[1]):
                        if W[v, k] > 0:
                            m = joint_mats[J[v, k]]
                            acc[v] += W[v, k] * (m[:3, :3] @ p[v] + m[:3, 3])
            sums = np.zeros(len(p))
            for ws in ("WEIGHTS_0", "WEIGHTS_1"):
                wi = getattr(prim.attributes, ws, None)
                if wi is not None:
                    sums += read(g, blob, wi).sum(1)
            out.append(acc / sums[:, None])
    return np.vstack(out)


def clip_start(path, animation_index: int) -> float:
    g = pygltflib.GLTF2().load(str(path))
    blob = g.binary_blob()
    a = g.animations[animation_index]
    return min(read(g, blob, s.input)[:, 0].min() for s in a.samplers)
