"""Morph targets (blend shapes): a mesh's weighted vertex deltas, applied before the skin.

``v'_i = sum_j w_ji · T_j^W · (T_j^Bind)^-1 · (v_i + sum_k m_k Δ_ki)``.

A :class:`MorphTargets` holds, on the OBJ's ``v`` lines (cm), named **channels** (what a weight is set by: a glTF
target, a Blender shape key, a Maya blend shape channel, a 3ds Max morpher slot) and their **shapes**. A channel has
one shape reached at weight 1, or several: in-betweens, each reached whole at its own weight (Maya's in-between
targets), the weight passing from one to the next linearly (:meth:`MorphTargets.shape_weights`). Each shape is
sparse: the ``v`` lines it moves and their position deltas, and normal deltas when the file has them (none: they
are made from the positions, :meth:`MorphTargets.normal_deltas`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.errors import FormatError
from engine.formats.limits import MAX_COORDINATE


@dataclass
class MorphShape:
    """One shape of a channel: reached whole at channel weight ``full_weight`` (1, or an in-between's less)."""

    channel: int
    full_weight: float
    indices: np.ndarray            # (n,) the v lines it moves
    positions: np.ndarray          # (n,3) position deltas, cm
    normals: np.ndarray | None = None  # (n,3) normal deltas, or None (made from the positions)


@dataclass
class MorphTargets:
    """Every morph of one mesh: channel ``names`` (with their rest ``defaults``) and their ``shapes``."""

    names: list[str]
    shapes: list[MorphShape]
    defaults: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        if len(self.defaults) != len(self.names):
            self.defaults = np.zeros(len(self.names))
        self._plan()

    def __len__(self) -> int:
        return len(self.names)

    def _plan(self) -> None:
        """Channels whose shapes are all reached at one weight map weight to shape by a division; channels with
        in-betweens by their ranges. (Two meshes' shapes of one channel, merged, are one level.)"""
        levels: dict[int, dict[float, list[int]]] = {}
        for s, shape in enumerate(self.shapes):
            levels.setdefault(shape.channel, {}).setdefault(float(shape.full_weight), []).append(s)
        single = [(c, s, full) for c, by in levels.items() if len(by) == 1 for full, shapes in by.items()
                  for s in shapes]
        self._single_channel = np.array([c for c, _, _ in single], np.int64)
        self._single_shape = np.array([s for _, s, _ in single], np.int64)
        self._single_full = np.array([full for _, _, full in single], np.float64)
        self._inbetween = [(c, sorted(by.items())) for c, by in levels.items() if len(by) > 1]
        self._one_to_one = (not self._inbetween and np.array_equal(self._single_shape, np.arange(len(self.shapes)))
                            and np.array_equal(self._single_channel, np.arange(len(self.names)))
                            and bool((self._single_full == 1.0).all()))  # (shape k is channel k, whole at 1)

    @property
    def one_to_one(self) -> bool:
        """Whether shape k is channel k, whole at weight 1 (no in-betweens): the channel weights are the shapes'."""
        return self._one_to_one

    def shape_weights(self, channel_weights: np.ndarray) -> np.ndarray:
        """(S,) float32: how much of each shape a set of (C,) channel weights applies, as Maya and ufbx evaluate
        in-betweens: the base mesh is reached at weight 0 and each shape at its own full weight; a weight between two
        of these passes from one to the other linearly, and one beyond them all carries on along the nearest two (a
        channel of one shape: ``w / t``). Where shape k is channel k, the channel weights themselves (to read, not to
        write)."""
        if self._one_to_one:
            return np.asarray(channel_weights, np.float32)
        out = np.zeros(len(self.shapes), np.float32)
        if len(self._single_shape):
            out[self._single_shape] = channel_weights[self._single_channel] / self._single_full
        for channel, by_level in self._inbetween:
            w = float(channel_weights[channel])
            levels = sorted(by_level + ([] if any(t == 0 for t, _ in by_level) else [(0.0, [])]))  # (the base: 0)
            full = np.array([t for t, _ in levels])
            k = int(np.clip(np.searchsorted(full, w, side="right"), 1, len(full) - 1))  # full[k-1] <= w < full[k]
            t = (w - full[k - 1]) / (full[k] - full[k - 1])
            out[levels[k - 1][1]] = 1.0 - t
            out[levels[k][1]] = t
        return out

    def dense(self, shape: int, vertex_count: int, normals: bool = False) -> np.ndarray:
        """(V,3) one shape's position (or normal) deltas on every v line."""
        s = self.shapes[shape]
        out = np.zeros((vertex_count, 3))
        values = s.normals if normals else s.positions
        if values is not None:
            out[s.indices] = values
        return out

    def morphed_positions(self, positions: np.ndarray, channel_weights: np.ndarray) -> np.ndarray:
        """(V,3) the bind positions with every shape applied at these channel weights (the plain reference)."""
        out = np.array(positions, dtype=np.float64)
        for s, weight in enumerate(self.shape_weights(np.asarray(channel_weights, np.float64))):
            if weight != 0.0:
                shape = self.shapes[s]
                out[shape.indices] += weight * shape.positions
        return out

    def index(self, name: str) -> int:
        """The channel named ``name``, or a KeyError listing the names."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no morph target named {name!r}; the targets are {', '.join(self.names) or 'none'}") \
                from None

    def check(self, vertex_count: int, path, mesh: str) -> None:
        """A FormatError naming the file, the mesh and the target unless every shape fits a mesh of
        ``vertex_count`` v lines with finite deltas of sane magnitude."""
        for shape in self.shapes:
            where = f"mesh {mesh!r} morph target {self.names[shape.channel]!r}"
            if len(shape.indices) and not 0 <= shape.indices.min() <= shape.indices.max() < vertex_count:
                raise FormatError(path, where, f"moves vertex {int(shape.indices.max())}, but the mesh has "
                                  f"{vertex_count} vertices: a target needs the vertex count of its mesh")
            for what, values in (("position", shape.positions), ("normal", shape.normals)):
                if values is None:
                    continue
                if values.shape != (len(shape.indices), 3):
                    raise FormatError(path, where, f"{len(values)} {what} deltas for {len(shape.indices)} vertices: a "
                                      "target needs the vertex count of its mesh")
                bad = ~(np.abs(values) <= MAX_COORDINATE)  # NaN too
                if bad.any():
                    raise FormatError(path, where, f"{what} deltas must be finite numbers of magnitude at most "
                                      f"{MAX_COORDINATE:g}; {int(bad.any(axis=1).sum())} are not")
            if not np.isfinite(shape.full_weight) or shape.full_weight == 0:
                raise FormatError(path, where, f"an in-between's full weight must be a finite non-zero number, got "
                                  f"{shape.full_weight:g}")

    def normal_deltas(self, positions: np.ndarray, triangles: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each shape's (v lines, normal deltas): the file's, or (none in the file) the smooth normals of the mesh
        with the shape whole minus those without, on the v lines of every triangle it moves (a recompute at weight
        1, linear between)."""
        from engine.formats.obj import vertex_normals
        base = None
        out = []
        for s, shape in enumerate(self.shapes):
            if shape.normals is not None:
                out.append((shape.indices, shape.normals))
                continue
            if base is None:
                base = vertex_normals(positions, triangles)
            moved = vertex_normals(positions + self.dense(s, len(positions)), triangles)
            touched = np.unique(triangles[np.isin(triangles, shape.indices).any(axis=1)])
            out.append((touched, moved[touched] - base[touched]))
        return out


def merged(parts: list[tuple[MorphTargets | None, int]], vertex_count: int) -> MorphTargets | None:
    """The morphs of meshes merged into one (each part's v lines from ``offset``); channels of the same name are one.
    None when no part has any."""
    names: list[str] = []
    defaults: list[float] = []
    shapes: list[MorphShape] = []
    for targets, offset in parts:
        if targets is None:
            continue
        for shape in targets.shapes:
            name = targets.names[shape.channel]
            if name not in names:
                names.append(name)
                defaults.append(float(targets.defaults[shape.channel]))
            shapes.append(MorphShape(names.index(name), shape.full_weight, shape.indices + offset, shape.positions,
                                     shape.normals))
    return MorphTargets(names, shapes, np.array(defaults)) if shapes else None
