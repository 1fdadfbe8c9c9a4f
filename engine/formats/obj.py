"""Wavefront OBJ (+ MTL) as Maya writes it, read with numpy: ``OBJMesh``.

The mesh keeps ``positions`` in ``v`` order (the skin weights index them) and, for the GPU, one vertex
per distinct ``v/vt/vn`` corner with ``corner_v`` naming the ``v`` line each GPU vertex came from.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np

from engine.errors import FormatError
from engine.formats import obj_lines
from engine.formats.files import atomic_write_files, atomic_write_text, read_bytes, without_bom
from engine.formats.limits import MAX_COORDINATE
from engine.formats.obj_lines import LineIndex


@dataclass
class Material:
    """The parts of an MTL material the engine uses."""

    name: str
    diffuse: tuple[float, float, float] = (0.8, 0.8, 0.8)
    texture: Path | None = None
    opacity: float = 1.0  # MTL ``d``: 1 opaque


@dataclass
class OBJMesh:
    """A triangle mesh: OBJ data plus the GPU arrays built from it.

    ``positions`` (V,3), ``uvs`` (T,2), ``normals`` (N,3) are the ``v``/``vt``/``vn`` lines;
    ``corners`` (G,3) are the distinct (v, vt, vn) index triples (-1 where absent), one GPU vertex each;
    ``triangles`` (F,3) index ``corners``. ``pieces`` are the ``o``/``g`` names with the first triangle
    of each; ``material_ranges`` the ``usemtl`` names with their first triangle.
    """

    positions: np.ndarray
    uvs: np.ndarray
    normals: np.ndarray
    corners: np.ndarray
    triangles: np.ndarray
    pieces: list[tuple[str, int]] = field(default_factory=list)
    material_ranges: list[tuple[str, int]] = field(default_factory=list)
    mtllib: list[str] = field(default_factory=list)
    materials: dict[str, Material] = field(default_factory=dict)
    source: Path | None = None

    @property
    def corner_v(self) -> np.ndarray:
        """For each GPU vertex, the index of the ``v`` line it came from."""
        return self.corners[:, 0]

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    def copy(self) -> OBJMesh:
        return OBJMesh(self.positions.copy(), self.uvs.copy(), self.normals.copy(), self.corners.copy(),
                       self.triangles.copy(), list(self.pieces), list(self.material_ranges),
                       list(self.mtllib), dict(self.materials), self.source)

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        if len(self.positions) == 0:
            return np.zeros(3), np.zeros(3)
        return self.positions.min(axis=0), self.positions.max(axis=0)

    @property
    def texture_path(self) -> Path | None:
        """The ``map_Kd`` of the first material that has one."""
        for name, _ in self.material_ranges or [(n, 0) for n in self.materials]:
            material = self.materials.get(name)
            if material is not None and material.texture is not None:
                return material.texture
        return None

    def ensure_normals(self) -> None:
        """Give every corner a normal: where any corner has none, area-weighted smooth normals per ``v`` for all."""
        if len(self.corners) and (self.corners[:, 2] >= 0).all():
            return
        self.normals = vertex_normals(self.positions, self.corners[self.triangles][..., 0])
        self.corners = self.corners.copy()
        self.corners[:, 2] = self.corners[:, 0]

    def update(self) -> dict[str, np.ndarray]:
        """Build the GPU arrays (the lab's ``OBJMesh::Update``): per-GPU-vertex position, normal, uv, and indices."""
        c = self.corners
        return {"position": _gather(self.positions, c[:, 0], 3), "normal": _gather(self.normals, c[:, 2], 3),
                "uv": _gather(self.uvs, c[:, 1], 2), "indices": self.triangles.astype(np.uint32).ravel()}


def _gather(values: np.ndarray, index: np.ndarray, width: int) -> np.ndarray:
    """float32 ``values[index]``, zero where the index is -1 (absent)."""
    if len(values) == 0:
        return np.zeros((len(index), width), np.float32)
    out = values.astype(np.float32, copy=False)[index]
    if index.min(initial=0) < 0:
        out[index < 0] = 0.0
    return out


def vertex_normals(positions: np.ndarray, tri_v: np.ndarray) -> np.ndarray:
    """Area-weighted unit normals per position for triangles given as (F,3) position indices."""
    p = positions[tri_v]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    corner = tri_v.ravel()
    face3 = np.repeat(face, 3, axis=0)  # each triangle's normal, once per corner
    acc = np.stack([np.bincount(corner, weights=face3[:, d], minlength=len(positions)) for d in range(3)], axis=1)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.divide(acc, length, out=np.zeros_like(acc), where=length > 0)


# -- reading ---------------------------------------------------------------------------------------------

def _line_of(data: bytes, pos: int) -> int:
    return data.count(b"\n", 0, pos) + 1


def _floats(path, data: bytes, keyword: bytes, width: int) -> np.ndarray:
    """The careful scan of the ``keyword`` lines, one at a time, naming the first line that is wrong.

    Used where the one-pass numpy scan cannot read a file (indented lines, bad data); extra columns
    such as a ``w`` or vertex colours are dropped.
    """
    pattern = re.compile(rb"^[ \t]*" + keyword + rb"[ \t]+([^\r\n#]*)", re.M)
    name = keyword.decode()
    rows = []
    for m in pattern.finditer(data):
        parts = m.group(1).split()
        try:
            values = [float(p) for p in parts[:width]]
        except ValueError:
            values = None
        if values is None or len(parts) < width or not (np.abs(values) <= MAX_COORDINATE).all():
            where = f"line {_line_of(data, m.start())}"
            if len(parts) < width:
                raise FormatError(path, where, f"'{name}' needs {width} numbers, got {len(parts)}")
            if values is None:
                raise FormatError(path, where, f"'{name}' values must be numbers, got "
                                  f"{m.group(1).decode(errors='replace').strip()!r}")
            raise FormatError(path, where, f"'{name}' values must be finite numbers of magnitude at most "
                              f"{MAX_COORDINATE:g}")
        rows.append(values)
    return np.array(rows, dtype=np.float64).reshape(-1, width)


def _refuse_bare_lines(path, data: bytes, lines: LineIndex) -> None:
    """A ``v``, ``vt``, ``vn`` or ``f`` line with nothing after it would silently shift every later index."""
    for keyword, what in ((b"v", "3 numbers"), (b"vt", "2 numbers"), (b"vn", "3 numbers"), (b"f", "3 corners")):
        bare = lines.bare(keyword)
        if lines.indented and not len(bare):
            match = re.search(rb"^[ \t]*" + keyword + rb"[ \t]*\r?$", data, re.M)
            bare = [data.count(b"\n", 0, match.start())] if match else []
        if len(bare):
            raise FormatError(path, f"line {int(bare[0]) + 1}", f"'{keyword.decode()}' needs {what}, got none")


def _face_corners(path, data: bytes):
    """Raw corner triples as written (0 where absent), corners per face, byte start of each face line."""
    pattern = re.compile(rb"^[ \t]*f[ \t]+([^\r\n#]*)", re.M)
    matches = list(pattern.finditer(data))
    if not matches:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    bodies = [m.group(1) for m in matches]
    starts = np.fromiter((m.start() for m in matches), count=len(matches), dtype=np.int64)
    tokens_by_face = [b.split() for b in bodies]
    n_corners = np.fromiter((len(t) for t in tokens_by_face), count=len(bodies), dtype=np.int64)
    if (n_corners < 3).any():
        bad = int(np.argmax(n_corners < 3))
        raise FormatError(path, f"line {_line_of(data, starts[bad])}",
                          f"a face needs at least 3 corners, got {n_corners[bad]}")
    tokens = np.array([t for face in tokens_by_face for t in face])
    slashes = np.char.count(tokens, b"/")
    fixed = np.char.replace(tokens, b"//", b"/0/")
    corners = np.zeros((len(tokens), 3), dtype=np.int64)
    for n_slash in np.unique(slashes):
        sel = np.nonzero(slashes == n_slash)[0]
        if n_slash > 2:
            _bad_corner(path, data, starts, n_corners, sel[0], "at most two '/' in a face corner")
        text = b" ".join(fixed[sel].tolist()).replace(b"/", b" ")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                values = np.array(text.split(), dtype=np.int64)
        except (ValueError, DeprecationWarning):
            values = None
        if values is None or len(values) != len(sel) * (n_slash + 1):
            for i in sel:
                try:
                    [int(x) for x in fixed[i].split(b"/")]
                except ValueError:
                    got = tokens[i].decode(errors="replace")
                    _bad_corner(path, data, starts, n_corners, i,
                                f"face corners are integers v, v/vt, v//vn or v/vt/vn; got {got!r}")
            raise FormatError(path, None, "unreadable face corners")
        corners[sel, : n_slash + 1] = values.reshape(len(sel), n_slash + 1)
    return corners, n_corners, starts


def _resolve_corners(path, data: bytes, corners: np.ndarray, n_corners: np.ndarray, starts: np.ndarray,
                     counts: dict[bytes, int], lines: LineIndex | None) -> np.ndarray:
    """0-based (v, vt, vn) per corner, -1 where absent: negative indices resolved, ranges checked."""
    corners = corners.copy()
    if (corners[:, 0] == 0).any():
        _bad_corner(path, data, starts, n_corners, int(np.argmax(corners[:, 0] == 0)),
                    "OBJ indices start at 1 (0 is not a vertex)")
    # Negative indices count back from the element lines seen so far.
    if (corners < 0).any():
        for col, key in enumerate((b"v", b"vt", b"vn")):
            neg = corners[:, col] < 0
            if neg.any():
                if lines is not None:
                    line_starts = lines.starts[lines.select(key)]
                else:
                    line_starts = np.fromiter((m.start() for m in re.finditer(rb"^[ \t]*" + key + rb"[ \t]", data,
                                                                              re.M)), dtype=np.int64)
                face_of_corner = np.repeat(np.arange(len(n_corners)), n_corners)
                seen = np.searchsorted(line_starts, starts[face_of_corner[neg]])
                corners[neg, col] = seen + corners[neg, col] + 1
                bad = neg.copy()
                bad[neg] = corners[neg, col] <= 0
                if bad.any():
                    _bad_corner(path, data, starts, n_corners, int(np.argmax(bad)),
                                f"a negative {key.decode()} index reaches before the first {key.decode()} line")
    corners -= 1  # now 0-based, absent -> -1
    for col, key in enumerate((b"v", b"vt", b"vn")):
        bad = corners[:, col] >= counts[key]
        if bad.any():
            i = int(np.argmax(bad))
            written = corners[i, col] + 1
            shown = f"{written}" if written < np.iinfo(np.int64).max else "beyond 2^63"
            _bad_corner(path, data, starts, n_corners, i,
                        f"{key.decode()} index {shown} out of range: the file has {counts[key]} '{key.decode()}' lines")
    if (corners[:, 0] < 0).any():
        _bad_corner(path, data, starts, n_corners, int(np.argmax(corners[:, 0] < 0)), "a corner needs a v index")
    return corners


def _bad_corner(path, data, starts, n_corners, corner: int, expected: str):
    face = int(np.searchsorted(np.cumsum(n_corners), corner, side="right"))
    raise FormatError(path, f"line {_line_of(data, starts[face])}", expected)


def _triangulate(n_corners: np.ndarray) -> np.ndarray:
    """Fan triangulation of polygons given their corner counts: (F,3) indices into the corner list."""
    first = np.concatenate([[0], np.cumsum(n_corners)[:-1]])
    n_tris = n_corners - 2
    face = np.repeat(np.arange(len(n_corners)), n_tris)
    k = np.arange(n_tris.sum()) - np.repeat(np.cumsum(n_tris) - n_tris, n_tris)
    base = first[face]
    return np.stack([base, base + k + 1, base + k + 2], axis=1)


def _markers(lines: LineIndex | None, data: bytes, keyword: bytes, face_starts: np.ndarray,
             n_corners: np.ndarray) -> list[tuple[str, int]]:
    """(name, first triangle) for each ``o``/``g``/``usemtl``/``mtllib`` line."""
    tri_before = np.concatenate([[0], np.cumsum(n_corners - 2)])
    if lines is not None:
        found = [(int(lines.starts[i]), lines.text(i, len(word) + 1))
                 for word in keyword.split(b"|") for i in lines.select(word)]
    else:
        pattern = rb"^[ \t]*(?:" + keyword + rb")[ \t]+([^\r\n]*)"
        found = [(m.start(), m.group(1).decode("utf-8", "replace").strip()) for m in re.finditer(pattern, data, re.M)]
    return [(name, int(tri_before[np.searchsorted(face_starts, pos)])) for pos, name in sorted(found)]


def read_obj(path: str | PathLike, load_materials: bool = True) -> OBJMesh:
    """Read an OBJ file (and its MTL libraries) into an :class:`OBJMesh`."""
    path = Path(path)
    data = read_bytes(path)
    return parse_obj(data, path, load_materials)


def parse_obj(data: bytes, path: str | PathLike | None = None, load_materials: bool = True) -> OBJMesh:
    """Parse OBJ bytes; ``path`` names the file in errors and locates MTL files."""
    data = without_bom(data)
    if b"\0" in data:
        raise FormatError(path, None, "an OBJ file is text; this one has NUL bytes")
    lines = LineIndex(data)
    _refuse_bare_lines(path, data, lines)
    fast = not lines.indented  # indented keywords are rare: the regex scan handles them
    positions, uvs, normals = ((obj_lines.floats(lines, key, width) if fast else None) for key, width in
                               ((b"v", 3), (b"vt", 2), (b"vn", 3)))
    positions = positions if positions is not None else _floats(path, data, b"v", 3)
    uvs = uvs if uvs is not None else _floats(path, data, b"vt", 2)
    normals = normals if normals is not None else _floats(path, data, b"vn", 3)
    counts = {b"v": len(positions), b"vt": len(uvs), b"vn": len(normals)}
    raw = obj_lines.face_corners(lines) if fast else None
    raw_corners, n_corners, face_starts = raw if raw is not None else _face_corners(path, data)
    if len(raw_corners) == 0:
        raise FormatError(path, None, "expected at least one face ('f' line)")
    marker_lines = lines if fast else None
    corners = _resolve_corners(path, data, raw_corners, n_corners, face_starts, counts, marker_lines)
    key = (corners[:, 0] * (counts[b"vt"] + 1) + (corners[:, 1] + 1)) * (counts[b"vn"] + 1) + (corners[:, 2] + 1)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    # number GPU vertices in order of first appearance, so the arrays follow the file
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    unique_corners = corners[first[order]]
    triangles = rank[inverse.ravel()][_triangulate(n_corners)]
    mesh = OBJMesh(positions, uvs, normals, unique_corners, triangles,
                   pieces=_markers(marker_lines, data, b"o|g", face_starts, n_corners),
                   material_ranges=_markers(marker_lines, data, b"usemtl", face_starts, n_corners),
                   mtllib=[name for name, _ in _markers(marker_lines, data, b"mtllib", face_starts, n_corners)],
                   source=Path(path) if path is not None else None)
    if load_materials and path is not None:
        for lib in mesh.mtllib:
            mtl_path = Path(path).parent / lib
            if mtl_path.is_dir():
                raise FormatError(path, f"mtllib {lib}", "the material library is a folder, not an MTL file")
            if mtl_path.exists():
                mesh.materials.update(read_mtl(mtl_path))
            else:
                warnings.warn(f"{path}: material library {lib!r} not found next to the OBJ", stacklevel=2)
    return mesh


def read_mtl(path: str | PathLike) -> dict[str, Material]:
    """Materials of an MTL file: ``Kd`` and ``map_Kd`` (relative to the MTL file)."""
    path = Path(path)
    materials: dict[str, Material] = {}
    current: Material | None = None
    text = without_bom(read_bytes(path)).decode("utf-8", "replace")
    for number, raw in enumerate(text.splitlines(), 1):
        parts = raw.split("#", 1)[0].split()
        if not parts:
            continue
        if parts[0] == "newmtl":
            current = materials.setdefault(" ".join(parts[1:]), Material(" ".join(parts[1:])))
        elif current is None:
            continue
        elif parts[0] == "Kd":
            try:
                values = [float(x) for x in parts[1:4]]
            except ValueError:
                values = []
            if len(values) not in (1, 3) or not np.isfinite(values).all():
                raise FormatError(path, f"line {number}", "Kd takes three finite numbers (or one, for a grey)")
            current.diffuse = tuple(values * 3 if len(values) == 1 else values)  # type: ignore[assignment]
        elif parts[0] in ("d", "Tr"):
            try:
                value = float(parts[1]) if len(parts) > 1 else float("nan")
            except ValueError:
                value = float("nan")
            if not 0.0 <= value <= 1.0:
                raise FormatError(path, f"line {number}", f"{parts[0]} takes one number from 0 to 1")
            current.opacity = value if parts[0] == "d" else 1.0 - value
        elif parts[0] == "map_Kd" and len(parts) > 1:
            current.texture = path.parent / parts[-1]
    return materials


# -- writing ---------------------------------------------------------------------------------------------

def _block(keyword: str, rows: np.ndarray, fmt: str) -> str:
    if len(rows) == 0:
        return ""
    line = keyword + (" " + fmt) * rows.shape[1] + "\n"
    return (line * len(rows)) % tuple(rows.ravel())


def write_obj(mesh: OBJMesh, path: str | PathLike, header: str | None = None, write_mtl: bool = True) -> None:
    """Write ``mesh`` as OBJ text, keeping the ``v`` order, the pieces and the materials."""
    path = Path(path)
    out = [f"# {line}\n" for line in (header or "written by skinning-engine").splitlines()]
    if write_mtl and mesh.materials:
        out.append(f"mtllib {path.with_suffix('.mtl').name}\n")
    elif mesh.mtllib:
        out.extend(f"mtllib {lib}\n" for lib in mesh.mtllib)
    out.append(_block("v", mesh.positions, "%.6f"))
    out.append(_block("vt", mesh.uvs, "%.6f"))
    out.append(_block("vn", mesh.normals, "%.6f"))
    faces = _face_lines(mesh.corners[mesh.triangles] + 1)  # 1-based, 0 means absent
    markers = sorted([(tri, 0, "g", name) for name, tri in mesh.pieces]
                     + [(tri, 1, "usemtl", name) for name, tri in mesh.material_ranges])
    bounds = sorted({0, len(faces), *[m[0] for m in markers]})
    marker_i = 0
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=False):
        while marker_i < len(markers) and markers[marker_i][0] <= lo:
            out.append(f"{markers[marker_i][2]} {markers[marker_i][3]}\n")
            marker_i += 1
        out.extend(faces[lo:hi])
    mtl = mtl_text(mesh.materials, path.with_suffix(".mtl")) if write_mtl and mesh.materials else None
    files = {path.with_suffix(".mtl"): mtl.encode("utf-8")} if mtl is not None else {}  # the library first, so that a
    atomic_write_files({**files, path: "".join(out).encode("utf-8")})  # written OBJ never names a missing one


_CORNER_FORMS = {(True, True): ("%d/%d/%d", [0, 1, 2]), (False, True): ("%d//%d", [0, 2]),
                 (True, False): ("%d/%d", [0, 1]), (False, False): ("%d", [0])}


def _face_lines(c: np.ndarray) -> list[str]:
    """``f`` lines for (F,3,3) 1-based corner triples, each face in the corner form its data allows."""
    lines = np.empty(len(c), dtype=object)
    has_vt, has_vn = (c[..., 1] > 0).all(axis=1), (c[..., 2] > 0).all(axis=1)
    for (vt, vn), (fmt, cols) in _CORNER_FORMS.items():
        sel = np.nonzero((has_vt == vt) & (has_vn == vn))[0]
        if len(sel):
            line = "f " + " ".join([fmt] * 3) + "\n"
            lines[sel] = ((line * len(sel)) % tuple(c[sel][..., cols].ravel())).splitlines(keepends=True)
    return lines.tolist()


def write_mtl_file(materials: dict[str, Material], path: str | PathLike) -> None:
    atomic_write_text(path, mtl_text(materials, path))


def mtl_text(materials: dict[str, Material], path: str | PathLike) -> str:
    """The MTL file for ``materials``, with texture paths relative to ``path``'s folder where they can be."""
    path = Path(path)
    lines = []
    for m in materials.values():
        lines += [f"newmtl {m.name}", "Ka 0 0 0", "Kd {:.6f} {:.6f} {:.6f}".format(*m.diffuse), "Ks 0 0 0"]
        if m.opacity < 1.0:
            lines.append(f"d {m.opacity:.6f}")
        if m.texture is not None:
            tex = Path(m.texture)
            lines.append(f"map_Kd {tex.name if tex.parent == path.parent else tex}")
        lines.append("")
    return "\n".join(lines)
