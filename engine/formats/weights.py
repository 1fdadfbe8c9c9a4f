"""Maya ``deformerWeights`` XML (Deform > Export Weights Maps), read and written with lxml.

``SkinWeights.joints`` holds, per joint (``source``), the vertex indices it moves and their weights;
:meth:`SkinWeights.per_vertex` gives the same data per vertex, padded to the largest influence count.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
from lxml import etree

from engine.errors import FormatError
from engine.formats.files import atomic_write_bytes, read_bytes
from engine.formats.limits import MAX_COORDINATE, MAX_INDEX

BLEND_WEIGHTS = "blendWeights"  # the extra weights element: Maya's skinCluster attribute of that name


def influence_table(vertex: np.ndarray, joint: np.ndarray, weight: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n,K) joint indices (-1 padding) and weights (0 padding) per vertex, heaviest first, from (vertex,
    joint, weight) triples; K is the largest influence count (at least 1)."""
    order = np.lexsort((-weight, vertex))
    vertex, joint, weight = vertex[order], joint[order], weight[order]
    counts = np.bincount(vertex, minlength=n)
    k = max(int(counts.max()) if len(counts) else 1, 1)
    slot = np.arange(len(vertex)) - np.repeat(np.cumsum(counts) - counts, counts)
    joints = np.full((n, k), -1, np.int64)
    weights = np.zeros((n, k))
    joints[vertex, slot] = joint
    weights[vertex, slot] = weight
    return joints, weights


@dataclass
class JointWeights:
    """The vertices one joint influences: ``indices`` (n,) into the OBJ ``v`` lines and ``weights`` (n,)."""

    name: str
    indices: np.ndarray
    weights: np.ndarray
    layer: int = 0
    deformer: str = "skinCluster1"


@dataclass
class SkinWeights:
    """A weights file: the shape's bind points and one :class:`JointWeights` per joint, in file order."""

    joints: list[JointWeights]
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # per vertex, 0 linear blend to 1 dual quaternion (Maya's skinCluster.blendWeights), or None
    blend: np.ndarray | None = None
    shape_name: str = "shape"
    world_matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    file_name: str = ""
    path: Path | None = None

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def max_index(self) -> int:
        """The largest vertex index any joint names (-1 when there is none)."""
        return max((int(j.indices.max()) for j in self.joints if len(j.indices)), default=-1)

    def vertex_count(self) -> int:
        """Vertices covered: the shape's point count, or one past the largest index."""
        return max(len(self.points), self.max_index + 1)

    def referenced(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The vertex indices some joint names, with their influence counts and weight sums (sized by the file)."""
        vi = np.concatenate([j.indices for j in self.joints] or [np.zeros(0, np.int64)])
        wt = np.concatenate([j.weights for j in self.joints] or [np.zeros(0)])
        vertices, inverse, counts = np.unique(vi, return_inverse=True, return_counts=True)
        return vertices, counts, np.bincount(inverse.ravel(), wt, minlength=len(vertices))

    def per_vertex(self, num_vertices: int | None = None, max_influences: int | None = None):
        """(V,K) joint indices (into :attr:`joints`, -1 padding) and weights (0 padding), heaviest first."""
        n = self.vertex_count() if num_vertices is None else num_vertices
        vi = np.concatenate([j.indices for j in self.joints] or [np.zeros(0, np.int64)])
        ji = np.concatenate([np.full(len(j.indices), k, np.int64) for k, j in enumerate(self.joints)]
                            or [np.zeros(0, np.int64)])
        wt = np.concatenate([j.weights for j in self.joints] or [np.zeros(0)])
        keep = vi < n
        joints, weights = influence_table(vi[keep], ji[keep], wt[keep], n)
        if max_influences is not None and max_influences < joints.shape[1]:
            joints, weights = joints[:, :max_influences], weights[:, :max_influences]
        return joints, weights

    def influence_counts(self, num_vertices: int | None = None) -> np.ndarray:
        n = self.vertex_count() if num_vertices is None else num_vertices
        vi = np.concatenate([j.indices[j.indices < n] for j in self.joints] or [np.zeros(0, np.int64)])
        return np.bincount(vi, minlength=n)

    def sums(self, num_vertices: int | None = None) -> np.ndarray:
        """Sum of the weights of each vertex."""
        n = self.vertex_count() if num_vertices is None else num_vertices
        out = np.zeros(n)
        for j in self.joints:
            keep = j.indices < n
            np.add.at(out, j.indices[keep], j.weights[keep])
        return out


def _attr(path, el, name: str) -> str:
    value = el.get(name)
    if value is None:
        raise FormatError(path, f"line {el.sourceline} <{el.tag}>", f"missing attribute {name!r}")
    return value


def _indices(path, points, owner: str, limit: int = MAX_INDEX) -> np.ndarray:
    """The ``index`` attributes of ``points``: whole numbers from 0 to ``limit``, or the first bad one named."""
    raw = [p.get("index") for p in points]
    try:
        values = np.array(raw, dtype=np.int64) if raw else np.zeros(0, np.int64)
    except (TypeError, ValueError, OverflowError):
        values = None
    if values is not None and ((values >= 0) & (values <= limit)).all():
        return values
    for p, r in zip(points, raw, strict=True):
        try:
            value = int(r) if r is not None else -1
        except ValueError:
            value = -1
        if value < 0:
            raise FormatError(path, f"line {p.sourceline} <point> in {owner}",
                              f"index must be a non-negative integer, got {r!r}")
        if value > limit:
            expected = (f"the shape has {limit + 1} points (indices 0 to {limit})" if limit < MAX_INDEX
                        else f"at most {MAX_INDEX}")
            raise FormatError(path, f"line {p.sourceline} <point> in {owner}", f"index {r} is too large: {expected}")
    raise FormatError(path, owner, "unreadable point indices")


def _values(path, points, owner: str, width: int) -> np.ndarray:
    raw = [p.get("value") for p in points]
    out = None
    try:
        if None not in raw:
            out = np.array(" ".join(raw).split(), dtype=np.float64)
    except ValueError:
        out = None
    if out is not None and len(out) == width * len(raw) and np.isfinite(out).all():
        return out.reshape(len(raw), width) if width > 1 else out
    for p, r in zip(points, raw, strict=True):
        parts = (r or "").split()
        try:
            ok = len(parts) == width and all(np.isfinite(float(x)) for x in parts)
        except ValueError:
            ok = False
        if not ok:
            what = "a weight" if width == 1 else f"{width} numbers"
            raise FormatError(path, f"line {p.sourceline} <point> in {owner}",
                              f"value must be {what}, finite, got {r!r}")
    raise FormatError(path, owner, "unreadable point values")


def read_weights(path: str | PathLike) -> SkinWeights:
    """Read a Maya deformerWeights XML file."""
    path = Path(path)
    data = read_bytes(path)
    return parse_weights(data, path)


def parse_weights(data: bytes, path: str | PathLike | None = None) -> SkinWeights:
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else None
        raise FormatError(path, f"line {line}" if line else None, f"not well-formed XML ({exc.msg})") from None
    if root.tag != "deformerWeight":
        raise FormatError(path, f"line {root.sourceline} <{root.tag}>", "expected the root element <deformerWeight>")
    result = SkinWeights(joints=[], path=Path(path) if path is not None else None)
    header = root.find("headerInfo")
    if header is not None:
        result.file_name = header.get("fileName", "")
        matrix = header.get("worldMatrix")
        if matrix:
            try:
                values = np.array(matrix.split(), dtype=np.float64)
            except ValueError:
                values = np.zeros(0)
            if len(values) != 16:
                raise FormatError(path, f"line {header.sourceline} <headerInfo>", "worldMatrix must be 16 numbers")
            result.world_matrix = values.reshape(4, 4).T  # Maya writes row-vector matrices
    shape = root.find("shape")
    if shape is not None:
        result.shape_name = shape.get("name", "shape")
        points = shape.findall("point")
        owner = f"<shape name={result.shape_name!r}>"
        idx = _indices(path, points, owner, limit=len(points) - 1)  # Maya numbers the points 0..n-1
        xyz = _values(path, points, owner, 3)
        if len(np.unique(idx)) != len(idx):
            raise FormatError(path, f"line {shape.sourceline} {owner}", "a point index appears twice")
        if (np.abs(xyz) > MAX_COORDINATE).any():
            bad = points[int(np.argmax((np.abs(xyz) > MAX_COORDINATE).any(axis=1)))]
            raise FormatError(path, f"line {bad.sourceline} <point> in {owner}",
                              f"coordinates must be of magnitude at most {MAX_COORDINATE:g}")
        pts = np.zeros((len(idx), 3))
        pts[idx] = xyz
        size = shape.get("size")
        if size is not None and size.isdigit() and int(size) != len(points):
            raise FormatError(path, f"line {shape.sourceline} <shape>",
                              f"size={size} but the shape has {len(points)} points")
        result.points = pts
    for el in root.findall("weights"):
        name = _attr(path, el, "source")
        owner = f"<weights source={name!r}>"
        points = el.findall("point")
        idx = _indices(path, points, owner, limit=len(result.points) - 1 if shape is not None else MAX_INDEX)
        w = _values(path, points, owner, 1)
        if name == BLEND_WEIGHTS:  # not a joint: the per-vertex linear / dual-quaternion blend
            if ((w < 0) | (w > 1)).any():
                bad = points[int(np.argmax((w < 0) | (w > 1)))]
                raise FormatError(path, f"line {bad.sourceline} <point> in {owner}",
                                  f"a blend weight is from 0 (linear) to 1 (dual quaternion), got {bad.get('value')!r}")
            result.blend = np.zeros(max(len(result.points), int(idx.max()) + 1 if len(idx) else 0))
            result.blend[idx] = w
            continue
        if (w < 0).any():
            bad = points[int(np.argmax(w < 0))]
            raise FormatError(path, f"line {bad.sourceline} <point> in {owner}",
                              f"a weight must not be negative, got {bad.get('value')!r}")
        if len(np.unique(idx)) != len(idx):
            raise FormatError(path, f"line {el.sourceline} {owner}", "a vertex index appears twice for one joint")
        if name in result.joint_names:
            raise FormatError(path, f"line {el.sourceline} {owner}", f"joint {name!r} has two <weights> elements")
        layer = el.get("layer", "0")
        result.joints.append(JointWeights(name, idx, w, int(layer) if layer.isdigit() else 0,
                                          el.get("deformer", "skinCluster1")))
    if not result.joints:
        raise FormatError(path, f"line {root.sourceline} <deformerWeight>", "expected at least one <weights> element")
    return result


def write_weights(weights: SkinWeights, path: str | PathLike, decimals: int = 3) -> None:
    """Write Maya deformerWeights XML, as the exporter lays it out (Maya writes 3-decimal weights)."""
    root = etree.Element("deformerWeight")
    wm = " ".join(f"{v:.6f}" for v in np.asarray(weights.world_matrix).T.ravel()) + " "
    etree.SubElement(root, "headerInfo", fileName=weights.file_name or str(path), worldMatrix=wm)
    n = len(weights.points)
    shape = etree.SubElement(root, "shape", name=weights.shape_name, group="1", stride="3",
                             size=str(n), max=str(n))
    for i, p in enumerate(weights.points):
        etree.SubElement(shape, "point", index=str(i), value=" {:.6f} {:.6f} {:.6f}".format(*p))
    for layer, j in enumerate(weights.joints):
        el = etree.SubElement(root, "weights", deformer=j.deformer, source=j.name, shape=weights.shape_name,
                              layer=str(layer), defaultValue="0.000", size=str(len(j.indices)),
                              max=str(int(j.indices.max()) if len(j.indices) else 0))
        for i, w in zip(j.indices, j.weights, strict=True):
            etree.SubElement(el, "point", index=str(int(i)), value=f"{w:.{decimals}f}")
    if weights.blend is not None:
        blended = np.flatnonzero(weights.blend > 0)
        el = etree.SubElement(root, "weights", deformer="skinCluster1", source=BLEND_WEIGHTS, shape=weights.shape_name,
                              layer=str(len(weights.joints)), defaultValue="0.000", size=str(len(blended)),
                              max=str(int(blended.max()) if len(blended) else 0))
        for i in blended:
            etree.SubElement(el, "point", index=str(int(i)), value=f"{weights.blend[i]:.{decimals}f}")
    atomic_write_bytes(path, etree.tostring(root, xml_declaration=True, encoding="ASCII", pretty_print=True))
