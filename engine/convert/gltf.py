"""glTF/GLB → the lab's OBJ + Maya weights XML + one HTR per clip, consistent by construction.

The skeleton and clips come from :mod:`engine.convert.gltf_rig`; this module merges the meshes
(metres become centimetres), gathers the weights and the material, and writes the files.
"""

from __future__ import annotations

import io
import re
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pygltflib
from PIL import Image
from scipy import sparse

from engine.convert import gltf_reader as gr
from engine.convert.gltf_rig import M_TO_CM, Rig, build_rig, clip_htr, safe_name, to_cm
from engine.errors import FormatError
from engine.formats.files import atomic_write_bytes, staged_folder
from engine.formats.htr import HTRFile, write_htr
from engine.formats.limits import MAX_FRAMES
from engine.formats.obj import Material, OBJMesh, vertex_normals, write_obj
from engine.formats.weights import JointWeights, SkinWeights, write_weights
from engine.maths import invert_affine


@dataclass
class ConvertedCharacter:
    """The lab's three files, in memory."""

    name: str
    mesh: OBJMesh
    weights: SkinWeights
    clips: dict[str, HTRFile]
    texture_png: bytes | None = None
    notes: list[str] = field(default_factory=list)


def _triangles(gltf, prim, count: int, path) -> np.ndarray:
    idx = gr.accessor(gltf, prim.indices, "indices")[:, 0] if prim.indices is not None else np.arange(count)
    if len(idx) and not 0 <= idx.min() <= idx.max() < count:
        raise FormatError(path, f"accessors[{prim.indices}] (indices)", f"a triangle index reaches vertex "
                          f"{int(idx.max())}, but the primitive has {count} vertices")
    mode = 4 if prim.mode is None else prim.mode
    if mode == 4:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    if mode == 5:  # strip: flip every other triangle to keep the winding
        tris = np.stack([idx[:-2], idx[1:-1], idx[2:]], 1)
        tris[1::2] = tris[1::2][:, [1, 0, 2]]
        return tris
    if mode == 6:
        return np.stack([np.full(len(idx) - 2, idx[0]), idx[1:-1], idx[2:]], 1)
    raise FormatError(path, "mesh primitive", f"mode {mode} is not triangles (only modes 4, 5, 6 are meshes)")


def _welded_normals(positions: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Smooth normals, shared by vertices at the same position (glTF splits vertices at uv seams)."""
    _, weld = np.unique(np.round(positions, 6), axis=0, return_inverse=True)
    weld = weld.ravel()
    welded_pos = np.zeros((weld.max() + 1, 3))
    welded_pos[weld] = positions
    normals = vertex_normals(welded_pos, weld[tris])
    return normals[weld]


def _primitives(gltf, mesh_nodes, path):
    """Every triangle primitive of the given nodes: (node, attributes dict, triangles)."""
    out = []
    for node_index in mesh_nodes:
        mesh = gltf.meshes[gltf.nodes[node_index].mesh]
        for prim in mesh.primitives:
            a = prim.attributes
            if a.POSITION is None:
                continue
            if prim.extensions and any(e in gr.UNSUPPORTED for e in prim.extensions):
                ext = next(e for e in prim.extensions if e in gr.UNSUPPORTED)
                raise FormatError(path, f"mesh {mesh.name!r}", f"{gr.UNSUPPORTED[ext]} is not supported")
            attrs = {"POSITION": gr.accessor(gltf, a.POSITION, "POSITION")}
            for key in ("NORMAL", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0", "JOINTS_1", "WEIGHTS_1"):
                value = getattr(a, key, None)
                if value is not None:
                    attrs[key] = gr.accessor(gltf, value, key)
                    if len(attrs[key]) != len(attrs["POSITION"]):
                        raise FormatError(path, f"accessors[{value}] ({key})", f"{len(attrs[key])} values for "
                                          f"{len(attrs['POSITION'])} vertices: one per vertex expected")
            if prim.targets:
                warnings.warn(f"{path}: mesh {mesh.name!r} has morph targets; they are not converted (rest shape used)",
                              stacklevel=3)
            out.append((node_index, attrs, _triangles(gltf, prim, len(attrs["POSITION"]), path), prim.material))
    return out


def convert(path: str | Path, clips: list[str] | None = None, fps: float = 30.0) -> ConvertedCharacter:
    """Convert a glTF/GLB file in memory."""
    path = Path(path)
    if not 0 < fps <= 1000:
        raise FormatError(path, None, f"the sampling rate must be above 0 and at most 1000 fps, got {fps}")
    gltf = gr.load(path)
    if not gltf.meshes:
        raise FormatError(path, None, "the file has no mesh to convert")
    skinned = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is not None]
    static = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is None]
    name = re.sub(r"\W+", "_", path.stem).strip("_") or "model"
    notes: list[str] = []
    if not skinned:
        animated = {c.target.path for a in gltf.animations for c in a.channels}
        if animated and animated <= {"weights"}:
            raise FormatError(path, "animations", "the file animates morph targets only; morph animation is not "
                              "supported (only skins are)")
        notes.append("the file has no skin: converted as a static mesh bound to one joint")
    rig = build_rig(gltf, skinned, path)
    mesh, joints, weights, material = _mesh(gltf, rig, skinned + static, path, name)
    texture = _material(gltf, material, mesh, name)
    skin_weights = (_weights(joints, weights, rig.names, mesh.positions, name, path, notes) if skinned
                    else _weights(joints, weights, rig.names, mesh.positions, name, path, []))
    htr_clips: dict[str, HTRFile] = {}
    used: set[str] = set()
    for index, animation in _animations(gltf, clips, path) if skinned else [(None, None)]:
        if animation is None:
            times, clip_name = np.zeros(1), "rest"
        else:
            start, end = _time_range(gltf, animation)
            clip_name = safe_name(re.sub(r"\W+", "_", animation.name or f"clip{index}"), used)
            count = int(np.floor((end - start) * fps + 1e-6)) + 1
            if count > MAX_FRAMES:
                raise FormatError(path, f"animations[{index}] {clip_name!r}", f"{end - start:g} s at {fps:g} fps is "
                                  f"{count:,} frames; a clip may have at most {MAX_FRAMES:,} frames")
            times = start + np.arange(count) / fps
        world = gr.global_transforms(gltf, animation, times)
        joint_world = np.stack([world[:, n] if n >= 0 else np.tile(np.eye(4), (len(times), 1, 1)) for n in rig.nodes],
                               axis=1)
        htr_clips[clip_name] = clip_htr(rig, joint_world, fps, clip_name, path)
    return ConvertedCharacter(name, mesh, skin_weights, htr_clips, texture, notes + rig.notes)


def _animations(gltf, clips: list[str] | None, path) -> list[tuple[int, pygltflib.Animation]]:
    animations = list(enumerate(gltf.animations))
    if not clips:
        return animations
    known = [a.name or f"clip{i}" for i, a in animations]
    missing = set(clips) - set(known)
    if missing:
        raise FormatError(path, "animations", f"no clip named {sorted(missing)[0]!r}; the clips are {', '.join(known)}")
    return [(i, a) for i, a in animations if (a.name or f"clip{i}") in set(clips)]


def _mesh(gltf, rig: Rig, mesh_nodes: list[int], path, name: str):
    """The merged mesh (cm) and per-vertex influences (rig joint indices, weights), and the first material."""
    prims = _primitives(gltf, mesh_nodes, path)
    if not prims:
        raise FormatError(path, "meshes", "no mesh primitive has POSITION data")
    parent_of = gr.parents(gltf)
    rest_world = gr.global_transforms(gltf, None, np.zeros(1))[0]
    positions, normals, uvs, tris, joints, weights = [], [], [], [], [], []
    material, offset = None, 0
    has_normals = all("NORMAL" in a for _, a, _, _ in prims)
    has_uvs = all("TEXCOORD_0" in a for _, a, _, _ in prims)
    for node_index, attrs, tri, mat in prims:
        p, n = attrs["POSITION"] * M_TO_CM, attrs.get("NORMAL")
        count = len(p)
        node = gltf.nodes[node_index]
        if node.skin is not None:
            j, w = _skin_influences(gltf, rig, node, attrs, path)
        else:  # rigidly attached to its nearest joint ancestor (or to the root joint): into bind space
            k = max(rig.joint_ancestor(parent_of, node_index), 0)
            jn = rig.nodes[k]
            rel = (invert_affine(to_cm(rest_world[jn])) if jn >= 0 else np.eye(4)) @ to_cm(rest_world[node_index])
            m = rig.bind[k] @ rel
            p = p @ m[:3, :3].T + m[:3, 3]
            n = n @ np.linalg.inv(m[:3, :3]) if n is not None else None
            j, w = np.full((count, 1), k), np.ones((count, 1))
        positions.append(p)
        normals.append(n if n is not None else np.zeros((count, 3)))
        uv = attrs.get("TEXCOORD_0", np.zeros((count, 2)))
        uvs.append(np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]))  # glTF's v runs downwards, OBJ's upwards
        tris.append(tri + offset)
        joints.append(j)
        weights.append(w)
        material = material if material is not None else mat
        offset += count
    width = max(x.shape[1] for x in joints)
    joints = np.vstack([np.pad(x, ((0, 0), (0, width - x.shape[1]))) for x in joints])
    weights = np.vstack([np.pad(x, ((0, 0), (0, width - x.shape[1]))) for x in weights])
    positions, tris = np.vstack(positions), np.vstack(tris)
    normals = np.vstack(normals) if has_normals else _welded_normals(positions, tris)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    v = np.arange(len(positions))
    corners = np.stack([v, v if has_uvs else -np.ones_like(v), v], 1)
    mesh = OBJMesh(positions, np.vstack(uvs) if has_uvs else np.zeros((0, 2)), normals, corners, tris,
                   pieces=[(name, 0)], source=path)
    return mesh, joints, weights, material


def _skin_influences(gltf, rig: Rig, node, attrs, path) -> tuple[np.ndarray, np.ndarray]:
    """JOINTS_0/1 as rig joint indices with WEIGHTS_0/1."""
    to_rig = np.array([rig.index(n) for n in gltf.skins[node.skin].joints])
    js, ws = [], []
    for k in ("0", "1"):
        if f"JOINTS_{k}" in attrs and f"WEIGHTS_{k}" in attrs:
            joints = attrs[f"JOINTS_{k}"]
            if not 0 <= joints.min() <= joints.max() < len(to_rig):
                raise FormatError(path, f"mesh of node {node.name!r} JOINTS_{k}", f"joint {int(joints.max())} is "
                                  f"not in skin {node.skin}, which has {len(to_rig)} joints (0 to {len(to_rig) - 1})")
            js.append(to_rig[joints])
            ws.append(attrs[f"WEIGHTS_{k}"])
    if not js:
        raise FormatError(path, f"mesh of node {node.name!r}", "a skinned mesh needs JOINTS_0 and WEIGHTS_0")
    return np.hstack(js), np.hstack(ws)


def _material(gltf, index: int | None, mesh: OBJMesh, name: str) -> bytes | None:
    """The first material as an MTL material on ``mesh``; its base-colour texture as PNG bytes."""
    if index is None:
        return None
    pbr = gltf.materials[index].pbrMetallicRoughness
    colour = tuple(pbr.baseColorFactor[:3]) if pbr and pbr.baseColorFactor else (0.8, 0.8, 0.8)
    material = Material(f"{name}_material", colour)
    mesh.material_ranges = [(material.name, 0)]
    mesh.materials = {material.name: material}
    if pbr is None or pbr.baseColorTexture is None:
        return None
    source = gltf.textures[pbr.baseColorTexture.index].source
    data = gr.image_bytes(gltf, source) if source is not None else None
    if data is None:
        return None
    out = io.BytesIO()
    try:
        Image.open(io.BytesIO(data)).convert("RGB").save(out, format="PNG")
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise FormatError(gltf._path, f"images[{source}]", f"the base colour texture is not a readable image "
                          f"({type(exc).__name__})") from None
    material.texture = Path(f"{name}.png")
    return out.getvalue()


def _time_range(gltf, animation) -> tuple[float, float]:
    keys = [gr.accessor(gltf, s.input)[:, 0] for s in animation.samplers]
    return float(min(k.min() for k in keys)), float(max(k.max() for k in keys))


def _weights(joints: np.ndarray, weights: np.ndarray, names: list[str], positions: np.ndarray, name: str,
             path, notes: list[str]) -> SkinWeights:
    """Per-joint weights: a joint listed twice for a vertex is summed; each vertex's weights sum to 1.

    A mesh whose weights are all zero would stand still: refused. Vertices with no weight follow the
    character's root, with a note.
    """
    n = len(positions)
    rows = np.repeat(np.arange(n), joints.shape[1])
    keep = weights.ravel() > 0
    table = sparse.csr_matrix((weights.ravel()[keep], (rows[keep], joints.ravel()[keep])), shape=(n, len(names)))
    sums = np.asarray(table.sum(axis=1)).ravel()
    if not (sums > 0).any():
        raise FormatError(path, "WEIGHTS_0", "every skin weight is zero: no vertex would follow the skeleton")
    if (sums <= 0).any():
        notes.append(f"{int((sums <= 0).sum())} vertices have no skin weight; they follow the character's root")
    table = (sparse.diags(np.divide(1.0, sums, out=np.zeros_like(sums), where=sums > 0)) @ table).tocsc()
    table.sort_indices()
    result = [JointWeights(joint, table.indices[a:b].astype(np.int64), table.data[a:b].copy(), layer=k)
              for k, (joint, a, b) in enumerate(zip(names, table.indptr[:-1], table.indptr[1:], strict=True))]
    return SkinWeights(result, points=positions.copy(), shape_name=f"{name}Shape", file_name=f"{name}_weights.xml")


def convert_file(path: str | Path, out: str | Path, clips: list[str] | None = None, fps: float = 30.0) -> list[Path]:
    """Convert and write ``<name>.obj/.mtl/.png``, ``<name>_weights.xml`` and ``<name>_<clip>.htr`` into ``out``."""
    character = convert(path, clips, fps)
    for note in character.notes:
        print(f"note: {note}")
    with staged_folder(out) as stage:  # every file is written, then all move into ``out`` together
        if character.texture_png is not None:
            atomic_write_bytes(stage / f"{character.name}.png", character.texture_png)
        obj = stage / f"{character.name}.obj"
        write_obj(character.mesh, obj, header=f"{character.name}: converted from {Path(path).name} (units: centimeter)")
        write_weights(character.weights, stage / f"{character.name}_weights.xml", decimals=6)
        for clip, htr in character.clips.items():
            write_htr(htr, stage / f"{character.name}_{clip}.htr")
    return stage.written


def load_gltf_character(path: str | Path, fps: float = 30.0):
    """A playable SkinnedGameObject straight from a glTF/GLB file (the same conversion, in memory)."""
    from engine.animation.clip import AnimationClip, Skeleton
    from engine.skinning import SkinnedGameObject

    character = convert(path, None, fps)
    for note in character.notes:
        warnings.warn(f"{path}: {note}", stacklevel=2)
    if character.texture_png is not None:
        folder = Path(tempfile.mkdtemp(prefix="gltf_texture_"))
        texture = folder / f"{character.name}.png"
        texture.write_bytes(character.texture_png)
        for material in character.mesh.materials.values():
            material.texture = texture
    first = next(iter(character.clips.values()))
    clips = [AnimationClip.from_htr(h, name) for name, h in character.clips.items()]
    return SkinnedGameObject.from_data(character.mesh, character.weights, Skeleton.from_htr(first), clips,
                                       character.name)

