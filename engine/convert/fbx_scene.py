"""An FBX file as plain arrays: :mod:`engine.convert.fbx_reader` run in a child process, its answer loaded.

A crash of the ufbx binding, a hang or a runaway allocation ends only the child; here it becomes one
:class:`FormatError` naming the file.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from engine.convert.fbx_reader import EXIT_REFUSED
from engine.errors import FormatError
from engine.formats.limits import MAX_COORDINATE

TIMEOUT = 300.0
MEMORY_LIMIT = 4 << 30  # address space of the child


@dataclass
class Cluster:
    bone: int                   # node index
    vertices: np.ndarray
    weights: np.ndarray
    geometry_to_bone: np.ndarray
    geometry_to_world: np.ndarray


@dataclass
class BlendShape:
    full_weight: float          # the channel weight at which it is whole (1; an in-between's other)
    vertices: np.ndarray        # (n,) control points it moves
    positions: np.ndarray       # (n,3) their offsets, geometry space, metres
    normals: np.ndarray | None  # (n,3) their normal offsets, or None


@dataclass
class BlendChannel:
    name: str
    weight: float               # at rest, 0..1
    id: int                     # the scene's blend channel index (a column of a stack's ``blend``)
    shapes: list[BlendShape]


@dataclass
class FbxMesh:
    name: str
    node: int
    positions: np.ndarray       # (V,3) control points, geometry space, metres
    corner_v: np.ndarray        # (C,) control point of each face corner
    faces: np.ndarray           # (F,2) first corner and corner count
    face_material: np.ndarray   # (F,) index into ``materials`` (may be empty)
    materials: list[int]        # scene material indices
    uv: tuple[np.ndarray, np.ndarray] | None       # values, index per corner
    normal: tuple[np.ndarray, np.ndarray] | None
    geometry_to_world: np.ndarray
    clusters: list[Cluster]
    skinning_method: int | None  # ufbx: 0 linear, 1 rigid, 2 dual quaternion, 3 blended; None: no skin
    dq_vertices: np.ndarray
    dq_weights: np.ndarray
    instances: list[int] = field(default_factory=list)  # every node the mesh hangs from (``node`` is the first)
    instance_geometry_to_world: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    blend_channels: list[BlendChannel] = field(default_factory=list)


@dataclass
class FbxStack:
    name: str
    begin: float
    end: float
    world: np.ndarray           # (F,N,4,4) node world matrices sampled at the scene's ``fps``
    blend: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (F,C) every blend channel's weight


@dataclass
class FbxScene:
    path: Path
    node_names: list[str]
    node_parents: np.ndarray
    node_is_bone: np.ndarray
    node_rest_world: np.ndarray
    conversion: np.ndarray      # the file's own space → this scene's (Y up, metres)
    materials: list[dict]
    textures: dict[int, bytes]  # embedded texture content by material index
    meshes: list[FbxMesh]
    stacks: list[FbxStack]
    fps: float
    unit_meters: float
    orphans: list[dict] = field(default_factory=list)  # geometry on no node: {name, vertices, skinned}


def fbx_header(head: bytes) -> bool:
    """Whether a file's first bytes are FBX's: binary ("Kaydara FBX Binary") or ASCII ("; FBX", or its header
    block further down)."""
    return head.startswith(b"Kaydara FBX Binary") or head.lstrip().startswith(b"; FBX") or b"FBXHeaderExtension" in head


def file_head(path: Path, size: int = 4096) -> bytes:
    """The first ``size`` bytes of a file, or a FormatError naming it."""
    try:
        with open(path, "rb") as handle:
            return handle.read(size)
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the file ({exc.strerror or exc})") from None


def load_fbx(path: str | Path, fps: float = 30.0) -> FbxScene:
    """Read ``path`` in a child process (ufbx) and return its scene, or raise FormatError naming the file."""
    path = Path(path)
    if not fbx_header(file_head(path)):  # a missing or unreadable file is reported here too, by name
        raise FormatError(path, None, "not an FBX file: expected binary FBX ('Kaydara FBX Binary') or ASCII FBX")
    with tempfile.TemporaryDirectory(prefix="fbx_") as tmp:
        out = Path(tmp) / "scene.npz"
        try:
            run = subprocess.run([sys.executable, "-m", "engine.convert.fbx_reader", str(path), str(out), "--fps",
                                  repr(float(fps))], capture_output=True, text=True, timeout=TIMEOUT,
                                 preexec_fn=_limit_memory)
        except subprocess.TimeoutExpired:
            raise FormatError(path, None, f"the FBX reader took more than {TIMEOUT:.0f} s on this file") from None
        if run.returncode == EXIT_REFUSED:
            message = json.loads(run.stdout.strip().splitlines()[-1]).get("error", "unreadable")
            raise FormatError(path, None, f"not a readable FBX file (ufbx: {message})")
        if run.returncode != 0 or not out.exists():
            how = f"signal {-run.returncode}" if run.returncode < 0 else f"exit {run.returncode}"
            raise FormatError(path, None, f"the FBX reader crashed on this file ({how}); it may be corrupt")
        with np.load(out) as data:
            return _scene(path, {k: data[k] for k in data.files})


def _limit_memory() -> None:
    """The child's address space at most :data:`MEMORY_LIMIT`, or the tighter limit this process already has (a
    limit cannot be raised past the hard one)."""
    import resource
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = MEMORY_LIMIT if hard == resource.RLIM_INFINITY else min(MEMORY_LIMIT, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _scene(path: Path, a: dict[str, np.ndarray]) -> FbxScene:
    info = json.loads(bytes(a["info"]))
    meshes = []
    for m in info["meshes"]:
        k = m["index"]

        def pair(key, k=k):
            return (a[f"mesh{k}_{key}_values"], a[f"mesh{k}_{key}_indices"]) if f"mesh{k}_{key}_values" in a else None
        clusters = [Cluster(c["bone"], a[f"mesh{k}_cluster{c['index']}_vertices"], a[f"mesh{k}_cluster{c['index']}_weights"],
                            a[f"mesh{k}_cluster{c['index']}_geometry_to_bone"],
                            a[f"mesh{k}_cluster{c['index']}_geometry_to_world"]) for c in m["clusters"]]
        meshes.append(FbxMesh(m["name"], m["node"], a[f"mesh{k}_positions"], a[f"mesh{k}_corner_v"], a[f"mesh{k}_faces"],
                              a[f"mesh{k}_face_material"], m["materials"], pair("uv"), pair("normal"),
                              a[f"mesh{k}_geometry_to_world"], clusters, m["skinning_method"],
                              a.get(f"mesh{k}_dq_vertices", np.zeros(0, np.int64)),
                              a.get(f"mesh{k}_dq_weights", np.zeros(0)), m.get("instances", [m["node"]]),
                              a.get(f"mesh{k}_instance_geometry_to_world", a[f"mesh{k}_geometry_to_world"][None]),
                              _channels(a, k, m.get("blend", []))))
    stacks = [FbxStack(s["name"], s["begin"], s["end"], a[f"stack{k}_world"], a.get(f"stack{k}_blend", np.zeros((0, 0))))
              for k, s in enumerate(info["stacks"])]
    textures = {k: bytes(a[f"texture_{k}"]) for k in range(len(info["materials"])) if f"texture_{k}" in a}
    scene = FbxScene(path, info["nodes"], a["node_parents"], a["node_is_bone"], a["node_rest_world"], a["conversion"],
                     info["materials"], textures, meshes, stacks, info["fps"], info["unit_meters"])
    scene.orphans = info.get("orphans", [])
    check_numbers(scene)
    return scene


def _channels(a: dict, k: int, channels: list[dict]) -> list[BlendChannel]:
    def shape(s: dict) -> BlendShape:
        normals = a[f"mesh{k}_shape{s['index']}_normals"]
        return BlendShape(s["full_weight"], a[f"mesh{k}_shape{s['index']}_vertices"],
                          a[f"mesh{k}_shape{s['index']}_positions"], normals if len(normals) else None)
    return [BlendChannel(c["name"], c["weight"], c["id"], [shape(s) for s in c["shapes"]]) for c in channels]


LIMIT_M = MAX_COORDINATE / 100.0  # metres: the OBJ and HTR written from them are in cm and mm


def _sane(path: Path, where: str, values: np.ndarray, what: str = "values") -> None:
    """A FormatError naming ``where`` unless every value is finite and of sane magnitude."""
    values = np.asarray(values, dtype=np.float64)
    bad = ~(np.abs(values) <= LIMIT_M)  # NaN too
    if bad.any():
        first = values.ravel()[int(np.argmax(bad.ravel()))]
        raise FormatError(path, where, f"{what} must be finite numbers of magnitude at most {LIMIT_M:g}, got {float(first):g} "
                          f"({int(bad.sum())} such)")


def check_numbers(scene: FbxScene) -> None:
    """Every number the converter uses is finite and sane: control points, normals, uvs, skin weights, the nodes'
    rest and animated transforms, and the clusters' bind matrices (the boundary: nothing past it computes NaN)."""
    path = scene.path
    _sane(path, "nodes", scene.node_rest_world, "node transforms")
    for mesh in scene.meshes:
        where = f"mesh {mesh.name!r}"
        _sane(path, f"{where} control points", mesh.positions, "vertex positions")
        _sane(path, f"{where} placement", mesh.geometry_to_world, "the mesh's transform")
        for key, pair in (("normals", mesh.normal), ("uvs", mesh.uv)):
            if pair is not None:
                _sane(path, f"{where} {key}", pair[0])
        for c in mesh.clusters:
            bone = scene.node_names[c.bone] if 0 <= c.bone < len(scene.node_names) else c.bone
            _sane(path, f"{where} skin cluster of bone {bone!r}", c.weights, "weights")
            _sane(path, f"{where} skin cluster of bone {bone!r}", c.geometry_to_bone, "the bind matrix")
    for stack in scene.stacks:
        bad = ~(np.abs(stack.world) <= LIMIT_M)  # NaN too
        if bad.any():
            frame, node = (int(x[0]) for x in np.nonzero(bad.any(axis=(2, 3))))
            raise FormatError(path, f"animation stack {stack.name!r}", f"node {scene.node_names[node]!r} at frame "
                              f"{frame} is not a finite transform of sane magnitude (its animation curves hold NaN, "
                              f"infinity or numbers beyond {LIMIT_M:g})")
