"""glTF/GLB → the lab's OBJ + Maya weights XML + one HTR per clip, consistent by construction.

The skeleton and clips come from :mod:`engine.convert.gltf_rig`; this module merges the meshes
(metres become centimetres), gathers the weights and the material, and writes the files.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pygltflib
from PIL import Image

from engine.animation.clip import AnimationClip
from engine.convert import gltf_reader as gr
from engine.convert.converted import ConvertedCharacter, playable, skin_weights, write_character
from engine.convert.gltf_rig import M_TO_CM, Rig, build_rig, clip_htr, exact_clip, rig_skeleton, safe_name, to_cm
from engine.errors import FormatError
from engine.formats.htr import HTRFile
from engine.formats.limits import MAX_FPS, MAX_FRAMES, MIN_FPS
from engine.formats.morph_targets import MorphShape, MorphTargets, merged
from engine.formats.obj import Material, OBJMesh, vertex_normals
from engine.maths import invert_affine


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
            attrs["targets"] = _targets(gltf, prim, mesh, len(attrs["POSITION"]), path)
            out.append((node_index, attrs, _triangles(gltf, prim, len(attrs["POSITION"]), path), prim.material))
    return out


def _targets(gltf, prim, mesh, count: int, path) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """A primitive's morph targets: (position deltas, normal deltas or None) per target, metres, one per vertex."""
    out = []
    for k, target in enumerate(prim.targets or []):
        deltas = {}
        for key in ("POSITION", "NORMAL"):
            index = target.get(key) if isinstance(target, dict) else getattr(target, key, None)  # (pygltflib: either)
            if index is None:
                continue
            values = gr.accessor(gltf, index, f"mesh {mesh.name!r} targets[{k}] {key}")
            if values.shape != (count, 3):
                raise FormatError(path, f"mesh {mesh.name!r} morph target {_target_names(mesh)[k]!r} {key}",
                                  f"{len(values)} deltas for {count} vertices: a target needs the vertex count of its "
                                  "mesh")
            deltas[key] = values
        out.append((deltas.get("POSITION", np.zeros((count, 3))), deltas.get("NORMAL")))
    return out


def _target_names(mesh) -> list[str]:
    """The mesh's target names (``extras.targetNames``, the common convention), or ``target0``, ``target1``, …"""
    count = max((len(p.targets or []) for p in mesh.primitives), default=0)
    extras = mesh.extras if isinstance(mesh.extras, dict) else {}
    names = extras.get("targetNames") if isinstance(extras.get("targetNames"), list) else []
    names = [str(n) for n in names[:count]]
    return names + [f"target{k}" for k in range(len(names), count)]


def convert(path: str | Path, clips: list[str] | None = None, fps: float = 30.0) -> ConvertedCharacter:
    """Convert a glTF/GLB file in memory."""
    path = Path(path)
    if not MIN_FPS <= fps <= MAX_FPS:
        raise FormatError(path, None, f"the sampling rate must be from {MIN_FPS:g} to {MAX_FPS:g} fps, got {fps}")
    gltf = gr.load(path)
    if not gltf.meshes:
        raise FormatError(path, None, "the file has no mesh to convert")
    skinned = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is not None]
    static = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is None]
    name = re.sub(r"\W+", "_", path.stem).strip("_") or "model"
    notes: list[str] = []
    morphing = {c.target.node for a in gltf.animations for c in a.channels if c.target.path == "weights"}
    if not skinned:
        notes.append("the file has no skin: converted as a static mesh bound to one joint" +
                     (" whose morph targets are animated" if morphing else ""))
    rig = build_rig(gltf, skinned, path)
    mesh, joints, weights, ranges, morphs, channel_of = _mesh(gltf, rig, skinned + static, path, name)
    stray = next((n for n in morphing if n not in channel_of), None)
    if stray is not None or None in morphing:
        label = gltf.nodes[stray].name if stray is not None and 0 <= stray < len(gltf.nodes) else stray
        raise FormatError(path, f"animations: a weights channel of node {label!r}", "animates morph target weights, "
                          "but the node has no mesh with morph targets")
    textures = _materials(gltf, ranges, mesh, name)
    weights_file = skin_weights(joints, weights, rig.names, mesh.positions, name, path, notes if skinned else [])
    htr_clips: dict[str, HTRFile] = {}
    exact: dict[str, AnimationClip] = {}
    used: set[str] = set()
    for index, animation in _animations(gltf, clips, path) if skinned or morphing else [(None, None)]:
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
        exact[clip_name] = exact_clip(rig, joint_world, fps, clip_name, path)
        if morphs is not None:
            exact[clip_name].morph_names = list(morphs.names)
            exact[clip_name].morph_weights = _weight_tracks(gltf, animation, times, morphs, channel_of)
    return ConvertedCharacter(name, mesh, weights_file, htr_clips, textures, notes + rig.notes, rig_skeleton(rig), exact,
                              morphs)


def _weight_tracks(gltf, animation, times: np.ndarray, morphs: MorphTargets, channel_of: dict) -> np.ndarray:
    """(F,C) every channel's weight at ``times``: its node's animated ``weights`` (LINEAR, STEP, CUBICSPLINE), NaN
    where the animation leaves a node's weights alone (they stay at their rest values, :attr:`MorphTargets.defaults`)."""
    out = np.full((len(times), len(morphs)), np.nan)
    for channel in animation.channels if animation is not None else []:
        node = channel.target.node
        if channel.target.path != "weights":
            continue
        columns = channel_of[node]
        keys, values = gr.channel_keys(gltf, animation, channel, width=len(columns))
        sampled = gr.sample_channel(keys, values, animation.samplers[channel.sampler].interpolation or "LINEAR", times,
                                    False)
        out[:, columns] = sampled
    return out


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
    """The merged mesh (cm), per-vertex influences (rig joint indices, weights), and each primitive's glTF
    material with its first triangle."""
    prims = _primitives(gltf, mesh_nodes, path)
    if not prims:
        raise FormatError(path, "meshes", "no mesh primitive has POSITION data")
    parent_of = gr.parents(gltf)
    rest_world = gr.global_transforms(gltf, None, np.zeros(1))[0]
    positions, normals, uvs, tris, joints, weights = [], [], [], [], [], []
    ranges, offset, first_tri = [], 0, 0
    morph_parts: list = []
    channel_of: dict[int, list[int]] = {}  # mesh node → its targets' channels
    morph_names: list[str] = []
    prefixed = len({gltf.nodes[n].mesh for n, a, _, _ in prims if a["targets"]}) > 1
    own_weights = gr.node_weights(gltf) if any(a["targets"] for _, a, _, _ in prims) else {}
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
            attrs["targets"] = [(d @ m[:3, :3].T, None if dn is None else dn @ np.linalg.inv(m[:3, :3]))
                                for d, dn in attrs["targets"]]
        if attrs["targets"]:
            source = gltf.meshes[node.mesh]
            names = [f"{source.name or 'mesh'}.{t}" if prefixed else t for t in _target_names(source)]
            for t in names:
                if t not in morph_names:
                    morph_names.append(t)
            channel_of[node_index] = [morph_names.index(t) for t in names]
            defaults = own_weights.get(node_index) or source.weights
            morph_parts.append((MorphTargets(names, [
                MorphShape(k, 1.0, np.arange(count) + offset, d * M_TO_CM, dn) for k, (d, dn)
                in enumerate(attrs["targets"])], np.array(defaults or [], float)), 0))
        positions.append(p)
        normals.append(n if n is not None else np.zeros((count, 3)))
        uv = attrs.get("TEXCOORD_0", np.zeros((count, 2)))
        uvs.append(np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]))  # glTF's v runs downwards, OBJ's upwards
        tris.append(tri + offset)
        joints.append(j)
        weights.append(w)
        ranges.append((mat, first_tri))
        first_tri += len(tri)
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
    morphs = merged(morph_parts, len(positions))
    if morphs is not None:
        morphs = _sparse(_ordered(morphs, morph_names))
        morphs.check(len(positions), path, name)
    return mesh, joints, weights, ranges, morphs, channel_of


def _ordered(morphs: MorphTargets, names: list[str]) -> MorphTargets:
    """The same targets, their channels in the order ``names`` (the files' first-seen order)."""
    order = [morphs.names.index(n) for n in names]
    shapes = [MorphShape(order.index(s.channel), s.full_weight, s.indices, s.positions, s.normals)
              for s in morphs.shapes]
    return MorphTargets(names, shapes, morphs.defaults[order])


def _sparse(morphs: MorphTargets) -> MorphTargets:
    """Each shape on the vertices it moves (glTF stores every vertex's delta, most of them zero)."""
    shapes = []
    for s in morphs.shapes:
        moved = (s.positions != 0).any(axis=1) | ((s.normals != 0).any(axis=1) if s.normals is not None else False)
        shapes.append(MorphShape(s.channel, s.full_weight, s.indices[moved], s.positions[moved],
                                 None if s.normals is None else s.normals[moved]))
    return MorphTargets(morphs.names, shapes, morphs.defaults)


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


def _materials(gltf, ranges: list[tuple[int | None, int]], mesh: OBJMesh, name: str) -> dict[str, bytes]:
    """One MTL material per glTF material the primitives use (base colour factor and alpha, base-colour
    texture as PNG), a ``usemtl`` range per primitive; returns the textures, file name → PNG bytes."""
    textures: dict[str, bytes] = {}
    materials: dict[str, Material] = {}
    names: dict[int | None, str] = {}
    for index, _ in ranges:
        if index in names:
            continue
        source = gltf.materials[index] if index is not None else None
        label = re.sub(r"\W+", "_", source.name or f"material{index}").strip("_") if source is not None else "default"
        material_name = f"{name}_{label}"
        while material_name in materials:
            material_name += "_"
        names[index] = material_name
        pbr = source.pbrMetallicRoughness if source is not None else None
        factor = list(pbr.baseColorFactor) if pbr is not None and pbr.baseColorFactor else [0.8, 0.8, 0.8, 1.0]
        material = Material(material_name, tuple(float(c) for c in factor[:3]), opacity=float(factor[3]))
        materials[material_name] = material
        png = _texture_png(gltf, pbr) if pbr is not None else None
        if png is not None:
            file_name = f"{material_name}.png"
            textures[file_name] = png
            material.texture = Path(file_name)
    mesh.materials = materials
    mesh.material_ranges = [(names[index], first) for index, first in ranges]
    return textures


def _texture_png(gltf, pbr) -> bytes | None:
    """The base-colour texture as PNG bytes (None when there is none)."""
    if pbr.baseColorTexture is None:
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
    return out.getvalue()


def _time_range(gltf, animation) -> tuple[float, float]:
    keys = [gr.accessor(gltf, s.input)[:, 0] for s in animation.samplers]
    return float(min(k.min() for k in keys)), float(max(k.max() for k in keys))


def convert_file(path: str | Path, out: str | Path, clips: list[str] | None = None, fps: float = 30.0) -> list[Path]:
    """Convert and write ``<name>.obj/.mtl/.png``, ``<name>_weights.xml`` and ``<name>_<clip>.htr`` into ``out``."""
    return write_character(convert(path, clips, fps), out, Path(path).name, f"--gltf {path}")


def load_gltf_character(path: str | Path, fps: float = 30.0):
    """A playable SkinnedGameObject straight from a glTF/GLB file (the same conversion, in memory)."""
    return playable(convert(path, None, fps), path)
