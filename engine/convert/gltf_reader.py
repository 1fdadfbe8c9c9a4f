"""Reading glTF 2.0 data with pygltflib: accessors as numpy arrays, node transforms, animation sampling."""

from __future__ import annotations

import base64
import binascii
from pathlib import Path

import numpy as np
import pygltflib

from engine.convert.gltf_checks import Checker
from engine.errors import FormatError
from engine.formats.limits import MAX_COORDINATE
from engine.maths import compose, slerp

_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_NORMALISE = {np.int8: 127.0, np.uint8: 255.0, np.int16: 32767.0, np.uint16: 65535.0}
UNSUPPORTED = {"KHR_draco_mesh_compression": "Draco mesh compression",
               "EXT_meshopt_compression": "meshopt compression",
               "KHR_mesh_quantization": "quantized vertex attributes"}


def document(path: str | Path) -> pygltflib.GLTF2:
    """The glTF document (JSON) of a .gltf or .glb file, its buffers not yet read or checked."""
    path = Path(path)
    try:
        head = path.read_bytes()[:4]
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the file ({exc.strerror})") from None
    if head != b"glTF" and not head.lstrip().startswith(b"{"):
        raise FormatError(path, None, "not a glTF file: expected a .glb (starting 'glTF') or a .gltf JSON file")
    try:
        gltf = pygltflib.GLTF2().load(str(path))
    except Exception as exc:  # pygltflib raises several kinds on broken files
        raise FormatError(path, None, f"not a readable glTF 2.0 file ({type(exc).__name__}: {exc})") from None
    if gltf is None:
        raise FormatError(path, None, "not a readable glTF 2.0 file")
    return gltf


def unsupported(gltf: pygltflib.GLTF2) -> list[str]:
    """The extensions the file requires that the engine cannot read."""
    return [ext for ext in gltf.extensionsRequired or [] if ext in UNSUPPORTED]


def load(path: str | Path) -> pygltflib.GLTF2:
    """Load a .gltf or .glb file, with every buffer's bytes available through :func:`accessor`."""
    path = Path(path)
    gltf = document(path)
    for ext in gltf.extensionsRequired or []:
        if ext in UNSUPPORTED:
            raise FormatError(path, f"extensionsRequired {ext}", f"{UNSUPPORTED[ext]} is not supported; "
                              "re-export without it (e.g. gltf-transform decompress/dequantize)")
    checker = Checker(gltf, [], path)
    checker.objects()  # before the buffers are read: they are elements too
    blobs = []
    for k, b in enumerate(gltf.buffers or []):
        if b.uri and b.uri.startswith("data:"):
            blobs.append(_data_uri(path, f"buffers[{k}]", b.uri))
        elif b.uri:
            try:
                blobs.append((path.parent / b.uri).read_bytes())
            except OSError:
                raise FormatError(path, f"buffers[{k}] {b.uri!r}", "the buffer file is missing") from None
        else:  # the GLB's own binary chunk belongs to the first buffer
            blobs.append((gltf.binary_blob() or b"") if k == 0 else b"")
    gltf._blobs = blobs  # type: ignore[attr-defined]
    gltf._path = path  # type: ignore[attr-defined]
    checker.blobs = blobs
    checker.references()
    return gltf


def node_weights(gltf: pygltflib.GLTF2) -> dict[int, list[float]]:
    """Each node's own morph target ``weights`` (pygltflib does not keep them): read from the file's JSON."""
    import json
    import struct
    raw = Path(gltf._path).read_bytes()  # type: ignore[attr-defined]
    if raw[:4] == b"glTF":
        length = struct.unpack_from("<I", raw, 12)[0]
        raw = raw[20:20 + length]
    try:
        nodes = json.loads(raw).get("nodes") or []
    except (ValueError, AttributeError):
        return {}
    return {k: [float(w) for w in n["weights"]] for k, n in enumerate(nodes)
            if isinstance(n, dict) and isinstance(n.get("weights"), list)}


def _data_uri(path: Path, where: str, uri: str) -> bytes:
    """The bytes of a base64 ``data:`` URI, or a FormatError saying it is not one."""
    head, _, payload = uri.partition(",")
    if not head.endswith(";base64"):
        raise FormatError(path, where, "a data: URI must be base64 (data:...;base64,...)")
    try:
        return base64.b64decode(payload, validate=True)
    except (binascii.Error, ValueError):
        raise FormatError(path, where, "the data: URI is not valid base64") from None


def buffer_view_bytes(gltf: pygltflib.GLTF2, index: int) -> bytes:
    view = gltf.bufferViews[index]
    blob = gltf._blobs[view.buffer]  # type: ignore[attr-defined]
    start = view.byteOffset or 0
    return blob[start:start + view.byteLength]


def accessor(gltf: pygltflib.GLTF2, index: int, what: str = "") -> np.ndarray:
    """The data of accessor ``index`` as float64 (normalised integers scaled) or int64, shape (count, width).

    Bounds were checked at load (:class:`~engine.convert.gltf_checks.Checker`); float values must be finite and within
    ``MAX_COORDINATE / 100`` (metres), or a FormatError names the accessor and ``what`` it is.
    """
    acc = gltf.accessors[index]
    dtype = np.dtype(_COMPONENTS[acc.componentType]).newbyteorder("<")
    width = _WIDTH[acc.type]
    if acc.bufferView is None:
        out = np.zeros((acc.count, width), dtype)
    else:
        view = gltf.bufferViews[acc.bufferView]
        data = buffer_view_bytes(gltf, acc.bufferView)
        item = dtype.itemsize * width
        stride = view.byteStride or item
        offset = acc.byteOffset or 0
        if stride == item:
            out = np.frombuffer(data, dtype, count=acc.count * width, offset=offset).reshape(acc.count, width)
        else:
            rows = np.lib.stride_tricks.as_strided(
                np.frombuffer(data, np.uint8, offset=offset), shape=(acc.count, item), strides=(stride, 1))
            out = np.ascontiguousarray(rows).view(dtype).reshape(acc.count, width)
        out = out.copy()
    if acc.sparse is not None:
        s = acc.sparse
        idx_dtype = np.dtype(_COMPONENTS[s.indices.componentType]).newbyteorder("<")
        idx = np.frombuffer(buffer_view_bytes(gltf, s.indices.bufferView), idx_dtype, count=s.count,
                            offset=s.indices.byteOffset or 0)
        vals = np.frombuffer(buffer_view_bytes(gltf, s.values.bufferView), dtype, count=s.count * width,
                             offset=s.values.byteOffset or 0).reshape(s.count, width)
        if (idx >= acc.count).any():
            raise FormatError(gltf._path, f"accessors[{index}].sparse", f"an index reaches past count {acc.count}")
        out[idx] = vals
    if acc.normalized and dtype.type in _NORMALISE:
        return np.maximum(out.astype(np.float64) / _NORMALISE[dtype.type], -1.0)
    if dtype.kind != "f":
        return out.astype(np.int64)
    out = out.astype(np.float64)
    if not (np.abs(out) <= MAX_COORDINATE / 100).all():  # NaN fails too
        where = f"accessors[{index}]" + (f" ({what})" if what else "")
        raise FormatError(gltf._path, where, f"values must be finite numbers of magnitude at most {MAX_COORDINATE / 100:g}")
    return out


def node_trs(node: pygltflib.Node) -> tuple[np.ndarray, np.ndarray, np.ndarray] | np.ndarray:
    """A node's rest transform: its matrix (4x4), or (translation, rotation xyzw, scale)."""
    if node.matrix is not None and list(node.matrix) != [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]:
        return np.array(node.matrix, dtype=np.float64).reshape(4, 4).T  # glTF stores column-major
    t = np.array(node.translation if node.translation is not None else [0, 0, 0], dtype=np.float64)
    r = np.array(node.rotation if node.rotation is not None else [0, 0, 0, 1], dtype=np.float64)
    s = np.array(node.scale if node.scale is not None else [1, 1, 1], dtype=np.float64)
    return t, r, s


def parents(gltf: pygltflib.GLTF2) -> np.ndarray:
    out = np.full(len(gltf.nodes), -1, np.int64)
    for i, node in enumerate(gltf.nodes):
        for c in node.children or []:
            out[c] = i
    return out


def topological(parent: np.ndarray) -> list[int]:
    """Indices with every parent before its children (the hierarchy is acyclic: checked at load)."""
    order, done = [], np.zeros(len(parent), bool)
    for i in range(len(parent)):
        chain = []
        while i >= 0 and not done[i]:
            chain.append(i)
            i = int(parent[i])
        for j in reversed(chain):
            done[j] = True
            order.append(j)
    return order


def channel_keys(gltf: pygltflib.GLTF2, animation: pygltflib.Animation, channel,
                 width: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A channel's key times and values, checked: times increasing, one value (three for CUBICSPLINE) per
    time, of the target's width (``width``: a ``weights`` channel's, its mesh's target count; its values are
    scalars, ``width`` to a key), and no rotation key of zero length."""
    where = f"animation {animation.name or ''!r} samplers[{channel.sampler}]"
    sampler = animation.samplers[channel.sampler]
    times = accessor(gltf, sampler.input, f"{where} input")
    values = accessor(gltf, sampler.output, f"{where} output")
    if width is not None and values.size % width == 0:
        values = values.reshape(-1, width)
    if times.shape[1] != 1:
        raise FormatError(gltf._path, f"{where} input", "key times must be SCALAR")  # type: ignore[attr-defined]
    times = times[:, 0]
    if (np.diff(times) <= 0).any():
        raise FormatError(gltf._path, f"{where} input", "key times must be increasing")  # type: ignore[attr-defined]
    cubic = sampler.interpolation == "CUBICSPLINE"
    width = width or (4 if channel.target.path == "rotation" else 3)
    if values.shape != (len(times) * (3 if cubic else 1), width):
        raise FormatError(gltf._path, f"{where} output",  # type: ignore[attr-defined]
                          f"expected {len(times) * (3 if cubic else 1)} values of {width} number{'s' * (width != 1)} for "
                          f"{len(times)} key times, got {values.shape[0]} of {values.shape[1]}")
    if channel.target.path == "rotation":
        keys = values.reshape(len(times), 3, 4)[:, 1] if cubic else values
        if (np.linalg.norm(keys, axis=1) < 1e-6).any():
            raise FormatError(gltf._path, f"{where} output",  # type: ignore[attr-defined]
                              "a rotation key is a zero-length quaternion")
    return times, values


def sample_channel(times: np.ndarray, values: np.ndarray, interpolation: str, t: np.ndarray,
                   is_rotation: bool) -> np.ndarray:
    """Evaluate one sampler at times ``t`` (clamped to its keys)."""
    t = np.clip(t, times[0], times[-1])
    if interpolation == "CUBICSPLINE":
        values = values.reshape(len(times), 3, -1)  # in-tangent, value, out-tangent
        keys = values[:, 1]
    else:
        keys = values
    if len(times) == 1:
        out = np.repeat(keys[:1], len(t), axis=0)
        return out / np.linalg.norm(out, axis=1, keepdims=True) if is_rotation else out
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    dt = times[k + 1] - times[k]
    u = np.where(dt > 0, (t - times[k]) / np.where(dt > 0, dt, 1.0), 0.0)
    if interpolation == "STEP":
        out = np.where((t >= times[k + 1])[:, None], keys[k + 1], keys[k])
    elif interpolation == "CUBICSPLINE":
        u2, u3 = u * u, u * u * u
        p0, m0 = keys[k], values[k, 2] * dt[:, None]
        p1, m1 = keys[k + 1], values[k + 1, 0] * dt[:, None]
        out = ((2 * u3 - 3 * u2 + 1)[:, None] * p0 + (u3 - 2 * u2 + u)[:, None] * m0
               + (-2 * u3 + 3 * u2)[:, None] * p1 + (u3 - u2)[:, None] * m1)
    elif is_rotation:
        out = slerp(keys[k], keys[k + 1], u)
    else:
        out = keys[k] + (keys[k + 1] - keys[k]) * u[:, None]
    if is_rotation:
        out = out / np.linalg.norm(out, axis=1, keepdims=True)
    return out


def global_transforms(gltf: pygltflib.GLTF2, animation: pygltflib.Animation | None, t: np.ndarray) -> np.ndarray:
    """(T, N, 4, 4) world matrices of every node at times ``t`` (rest pose where a node is not animated)."""
    n = len(gltf.nodes)
    trs = [node_trs(node) for node in gltf.nodes]
    tracks: dict[tuple[int, str], np.ndarray] = {}
    if animation is not None:
        for channel in animation.channels:
            if channel.target.node is None or channel.target.path not in ("translation", "rotation", "scale"):
                continue
            sampler = animation.samplers[channel.sampler]
            times, values = channel_keys(gltf, animation, channel)
            tracks[(channel.target.node, channel.target.path)] = sample_channel(
                times, values, sampler.interpolation or "LINEAR", t, channel.target.path == "rotation")
    local = np.empty((len(t), n, 4, 4))
    for i, rest in enumerate(trs):
        if isinstance(rest, np.ndarray):
            local[:, i] = rest
            continue
        parts = [tracks.get((i, name), np.broadcast_to(rest[k], (len(t), len(rest[k]))))
                 for k, name in enumerate(("translation", "rotation", "scale"))]
        local[:, i] = compose(parts[0], parts[1], parts[2])
    parent = parents(gltf)
    world = np.empty_like(local)
    for i in topological(parent):
        world[:, i] = local[:, i] if parent[i] < 0 else world[:, parent[i]] @ local[:, i]
    return world


def image_bytes(gltf: pygltflib.GLTF2, image_index: int) -> bytes | None:
    image = gltf.images[image_index]
    if image.bufferView is not None:
        return buffer_view_bytes(gltf, image.bufferView)
    if image.uri:
        if image.uri.startswith("data:"):
            return _data_uri(gltf._path, f"images[{image_index}]", image.uri)  # type: ignore[attr-defined]
        path = gltf._path.parent / image.uri  # type: ignore[attr-defined]
        return path.read_bytes() if path.exists() else None
    return None


