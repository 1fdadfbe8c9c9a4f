"""glTF/GLB → the lab's OBJ + Maya weights XML + one HTR per clip, consistent by construction.

The bind pose comes from the skin's ``inverseBindMatrices``: joint j's bind world transform is
``A_j = inverse(IBM_j)``; the HTR ``[BasePosition]`` holds ``inverse(parent bind) · bind``. Each frame
holds the joint's transform relative to its nearest joint ancestor (nodes between, and above the
skeleton, are folded in), so that the HTR reproduces the glTF's own skinning ``sum w · G_j · IBM_j · v``.
Metres become centimetres (the HTR is written in mm).
"""

from __future__ import annotations

import io
import re
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from engine.convert import gltf_reader as gr
from engine.errors import FormatError
from engine.formats.htr import HTRFile, write_htr
from engine.formats.obj import Material, OBJMesh, vertex_normals, write_obj
from engine.formats.weights import JointWeights, SkinWeights, write_weights
from engine.maths import compose, decompose, invert_affine, matrix_to_euler, quat_multiply, quat_to_matrix

M_TO_CM = 100.0
ORDER = "ZYX"


@dataclass
class ConvertedCharacter:
    """The lab's three files, in memory."""

    name: str
    mesh: OBJMesh
    weights: SkinWeights
    clips: dict[str, HTRFile]
    texture_png: bytes | None = None
    notes: list[str] = field(default_factory=list)


def _safe_name(name: str, used: set[str]) -> str:
    base = re.sub(r"\s+", "_", name.strip()) or "joint"
    if base.upper() == "GLOBAL":
        base = base + "_"
    out, k = base, 1
    while out in used:
        k += 1
        out = f"{base}_{k}"
    used.add(out)
    return out


def _cm(m: np.ndarray) -> np.ndarray:
    """Express a transform in centimetres: conjugation by a uniform scale only scales the translation."""
    m = np.array(m, dtype=np.float64)
    m[..., :3, 3] *= M_TO_CM
    return m


def _triangles(gltf, prim, count: int, path) -> np.ndarray:
    idx = gr.accessor(gltf, prim.indices)[:, 0] if prim.indices is not None else np.arange(count)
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
            attrs = {"POSITION": gr.accessor(gltf, a.POSITION)}
            for key in ("NORMAL", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0", "JOINTS_1", "WEIGHTS_1"):
                value = getattr(a, key, None)
                if value is not None:
                    attrs[key] = gr.accessor(gltf, value)
            if prim.targets:
                warnings.warn(f"{path}: mesh {mesh.name!r} has morph targets; they are not converted (rest shape used)",
                              stacklevel=3)
            out.append((node_index, attrs, _triangles(gltf, prim, len(attrs["POSITION"]), path), prim.material))
    return out


def convert(path: str | Path, clips: list[str] | None = None, fps: float = 30.0) -> ConvertedCharacter:
    """Convert a glTF/GLB file in memory."""
    path = Path(path)
    gltf = gr.load(path)
    if not gltf.meshes:
        raise FormatError(path, None, "the file has no mesh to convert")
    parent = gr.parents(gltf)
    rest_world = gr.global_transforms(gltf, None, np.zeros(1))[0]
    skinned = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is not None]
    static_nodes = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is None]
    name = re.sub(r"\W+", "_", path.stem).strip("_") or "model"
    notes: list[str] = []
    if not skinned:
        animated = {c.target.path for a in gltf.animations for c in a.channels}
        if animated and animated <= {"weights"}:
            raise FormatError(path, "animations", "the file animates morph targets only; morph animation is not "
                              "supported (only skins are)")
        notes.append("the file has no skin: converted as a static mesh bound to one joint")
    # -- skeleton: the union of the skins' joints, in skin order -----------------------------------------
    joint_nodes: list[int] = []
    ibm: dict[int, np.ndarray] = {}
    for skin_index in sorted({gltf.nodes[i].skin for i in skinned}):
        skin = gltf.skins[skin_index]
        mats = (gr.accessor(gltf, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
                if skin.inverseBindMatrices is not None else np.tile(np.eye(4), (len(skin.joints), 1, 1)))
        for node, m in zip(skin.joints, mats, strict=True):
            if node in ibm:
                if not np.allclose(ibm[node], m, atol=1e-5):
                    raise FormatError(path, f"skin {skin_index}", f"joint node {node} has two different inverse bind "
                                      "matrices in two skins; merge the skins first")
                continue
            ibm[node] = m
            joint_nodes.append(node)
    if not joint_nodes:  # static: one joint at the origin carries everything
        joint_nodes = [-1]
        ibm[-1] = np.eye(4)
    joint_of = {n: k for k, n in enumerate(joint_nodes)}
    used: set[str] = set()
    names = [_safe_name(gltf.nodes[n].name or f"joint{n}" if n >= 0 else "Root", used) for n in joint_nodes]

    def joint_parent(node: int) -> int:
        p = parent[node] if node >= 0 else -1
        while p >= 0 and p not in joint_of:
            p = parent[p]
        return joint_of[p] if p >= 0 else -1

    jparent = np.array([joint_parent(n) for n in joint_nodes])
    order = gr.topological(jparent)  # parents before children for the HTR
    joint_nodes = [joint_nodes[k] for k in order]
    names = [names[k] for k in order]
    remap = {old: new for new, old in enumerate(order)}
    jparent = np.array([remap[jparent[k]] if jparent[k] >= 0 else -1 for k in order])
    joint_of = {n: k for k, n in enumerate(joint_nodes)}
    bind = np.array([invert_affine(_cm(ibm[n])) for n in joint_nodes])  # A_j
    t_bind, q_bind, s_bind = decompose(bind)
    if (np.abs(s_bind - s_bind.mean(axis=1, keepdims=True)) > 1e-4 * np.abs(s_bind).max()).any():
        notes.append("some bind matrices have non-uniform scale; HTR carries uniform scale only (approximated)")
    s_uniform = s_bind.mean(axis=1)
    rigid_bind = compose(t_bind, q_bind, 1.0)  # B_j = A_j · S_j^-1
    base_local = np.array([rigid_bind[j] if jparent[j] < 0 else invert_affine(rigid_bind[jparent[j]]) @ rigid_bind[j]
                           for j in range(len(joint_nodes))])
    base_t, base_q, _ = decompose(base_local)
    base_euler = matrix_to_euler(quat_to_matrix(base_q), ORDER)
    # -- mesh and weights -------------------------------------------------------------------------------
    prims = _primitives(gltf, skinned + static_nodes, path)
    if not prims:
        raise FormatError(path, "meshes", "no mesh primitive has POSITION data")
    positions, normals, uvs, tris, infl_j, infl_w = [], [], [], [], [], []
    material_index = None
    offset = 0
    has_normals = all("NORMAL" in a for _, a, _, _ in prims)
    has_uvs = all("TEXCOORD_0" in a for _, a, _, _ in prims)
    for node_index, attrs, tri, mat in prims:
        p = attrs["POSITION"] * M_TO_CM
        n = attrs.get("NORMAL")
        count = len(p)
        node = gltf.nodes[node_index]
        if node.skin is not None:
            skin_joints = gltf.skins[node.skin].joints
            js, ws = [], []
            for set_ in ("0", "1"):
                if f"JOINTS_{set_}" in attrs and f"WEIGHTS_{set_}" in attrs:
                    local = attrs[f"JOINTS_{set_}"]
                    js.append(np.array([joint_of[skin_joints[x]] for x in range(len(skin_joints))])[local])
                    ws.append(attrs[f"WEIGHTS_{set_}"])
            if not js:
                raise FormatError(path, f"mesh of node {node.name!r}", "a skinned mesh needs JOINTS_0 and WEIGHTS_0")
            j, w = np.hstack(js), np.hstack(ws)
        else:  # rigidly attached to its nearest joint ancestor (or to the root joint)
            k = joint_parent(node_index) if skinned else 0
            k = max(k, 0)
            jn = joint_nodes[k]
            rel = (invert_affine(_cm(rest_world[jn])) if jn >= 0 else np.eye(4)) @ _cm(rest_world[node_index])
            m = bind[k] @ rel
            p = p @ m[:3, :3].T + m[:3, 3]
            if n is not None:
                n = n @ np.linalg.inv(m[:3, :3])
            j, w = np.full((count, 1), k), np.ones((count, 1))
        positions.append(p)
        normals.append(n if n is not None else np.zeros((count, 3)))
        uv = attrs.get("TEXCOORD_0", np.zeros((count, 2)))
        uvs.append(np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]))
        tris.append(tri + offset)
        infl_j.append(j)
        infl_w.append(w)
        if material_index is None and mat is not None:
            material_index = mat
        offset += count
    width = max(x.shape[1] for x in infl_j)
    infl_j = np.vstack([np.pad(x, ((0, 0), (0, width - x.shape[1]))) for x in infl_j])
    infl_w = np.vstack([np.pad(x, ((0, 0), (0, width - x.shape[1]))) for x in infl_w])
    positions, tris = np.vstack(positions), np.vstack(tris)
    normals = np.vstack(normals) if has_normals else _welded_normals(positions, tris)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    v = np.arange(len(positions))
    corners = np.stack([v, v if has_uvs else -np.ones_like(v), v], 1)
    mesh = OBJMesh(positions, np.vstack(uvs) if has_uvs else np.zeros((0, 2)), normals, corners, tris,
                   pieces=[(name, 0)], source=path)
    weights = _weights(infl_j, infl_w, names, positions, name)
    texture = None
    if material_index is not None:
        mesh.material_ranges = [(f"{name}_material", 0)]
        material = gltf.materials[material_index]
        pbr = material.pbrMetallicRoughness
        colour = tuple(pbr.baseColorFactor[:3]) if pbr and pbr.baseColorFactor else (0.8, 0.8, 0.8)
        mat = Material(f"{name}_material", colour)
        if pbr and pbr.baseColorTexture is not None:
            source = gltf.textures[pbr.baseColorTexture.index].source
            data = gr.image_bytes(gltf, source) if source is not None else None
            if data is not None:
                out = io.BytesIO()
                Image.open(io.BytesIO(data)).convert("RGB").save(out, format="PNG")
                texture = out.getvalue()
                mat.texture = Path(f"{name}.png")
        mesh.materials = {mat.name: mat}
    # -- clips ------------------------------------------------------------------------------------------
    animations = list(enumerate(gltf.animations)) if skinned else []
    if clips:
        wanted = set(clips)
        known = [a.name or f"clip{i}" for i, a in animations]
        missing = wanted - set(known)
        if missing:
            raise FormatError(path, "animations", f"no clip named {sorted(missing)[0]!r}; the clips are {', '.join(known)}")
        animations = [(i, a) for i, a in animations if (a.name or f"clip{i}") in wanted]
    htr_clips: dict[str, HTRFile] = {}
    used_clip: set[str] = set()
    header = {"FileType": "htr", "DataType": "HTRS", "FileVersion": "1", "DataFrameRate": f"{fps:g}",
              "EulerRotationOrder": ORDER, "CalibrationUnits": "mm", "RotationUnits": "Degrees",
              "GlobalAxisofGravity": "Y", "BoneLengthAxis": "Y", "ScaleFactor": "1.00"}
    sources = animations or [(None, None)]
    for i, animation in sources:
        if animation is not None:
            start, end = _time_range(gltf, animation)
            times = start + np.arange(int(np.floor((end - start) * fps + 1e-6)) + 1) / fps
            clip_name = _safe_name(re.sub(r"\W+", "_", animation.name or f"clip{i}"), used_clip)
        else:
            times, clip_name = np.zeros(1), "rest"
        world = gr.global_transforms(gltf, animation, times)
        g = np.stack([_cm(world[:, n]) if n >= 0 else np.tile(np.eye(4), (len(times), 1, 1)) for n in joint_nodes],
                     axis=1)
        # W_j = G_j · S_j^-1: the bind's scale moves from the bind pose into the joint's world transform
        unscale = np.concatenate([np.repeat(1.0 / s_uniform[:, None], 3, 1), np.ones((len(s_uniform), 1))], axis=1)
        w_htr = g * unscale[None, :, None, :]
        local = w_htr.copy()
        for j in range(len(joint_nodes)):
            if jparent[j] >= 0:
                local[:, j] = invert_affine(w_htr[:, jparent[j]]) @ w_htr[:, j]
        lt, lq, ls = decompose(local)
        if (np.abs(ls - ls.mean(axis=2, keepdims=True)) > 1e-4 * max(np.abs(ls).max(), 1e-12)).any():
            notes.append(f"clip {clip_name}: non-uniform joint scale approximated by its mean (HTR has one scale)")
        frame_q = quat_multiply(base_q[None] * np.array([-1, -1, -1, 1]), lq)  # R(base)^-1 · R(local)
        data = np.zeros((len(joint_nodes), len(times), 7))
        data[..., :3] = np.swapaxes(lt - base_t[None], 0, 1) * 10.0
        data[..., 3:6] = np.swapaxes(matrix_to_euler(quat_to_matrix(frame_q), ORDER), 0, 1)
        data[..., 6] = np.swapaxes(ls.mean(axis=2), 0, 1)
        base = np.zeros((len(joint_nodes), 7))
        base[:, :3] = base_t * 10.0
        base[:, 3:6] = base_euler
        base[:, 6] = np.linalg.norm(base_t, axis=1) * 10.0
        htr = HTRFile(names, [names[p] if p >= 0 else None for p in jparent], base, data, np.arange(len(times)),
                      dict(header))
        htr_clips[clip_name] = htr
    return ConvertedCharacter(name, mesh, weights, htr_clips, texture, notes)


def _time_range(gltf, animation) -> tuple[float, float]:
    keys = [gr.accessor(gltf, s.input)[:, 0] for s in animation.samplers]
    return float(min(k.min() for k in keys)), float(max(k.max() for k in keys))


def _weights(joints: np.ndarray, weights: np.ndarray, names: list[str], positions: np.ndarray, name: str) -> SkinWeights:
    n = len(positions)
    rows = np.repeat(np.arange(n), joints.shape[1])
    cols, vals = joints.ravel(), weights.ravel()
    keep = vals > 0
    dense_key = rows[keep] * len(names) + cols[keep]
    total = np.bincount(dense_key, weights=vals[keep], minlength=n * len(names)).reshape(n, len(names))
    sums = total.sum(axis=1, keepdims=True)
    total = np.divide(total, sums, out=np.zeros_like(total), where=sums > 0)
    result = []
    for k, joint in enumerate(names):
        idx = np.nonzero(total[:, k] > 0)[0]
        result.append(JointWeights(joint, idx, total[idx, k], layer=k))
    return SkinWeights(result, points=positions.copy(), shape_name=f"{name}Shape", file_name=f"{name}_weights.xml")


def convert_file(path: str | Path, out: str | Path, clips: list[str] | None = None, fps: float = 30.0) -> list[Path]:
    """Convert and write ``<name>.obj/.mtl/.png``, ``<name>_weights.xml`` and ``<name>_<clip>.htr`` into ``out``."""
    character = convert(path, clips, fps)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for note in character.notes:
        print(f"note: {note}")
    written = []
    if character.texture_png is not None:
        (out / f"{character.name}.png").write_bytes(character.texture_png)
        written.append(out / f"{character.name}.png")
    obj = out / f"{character.name}.obj"
    write_obj(character.mesh, obj, header=f"{character.name}: converted from {Path(path).name} (units: centimeter)")
    written.append(obj)
    if character.mesh.materials:
        written.append(obj.with_suffix(".mtl"))
    write_weights(character.weights, out / f"{character.name}_weights.xml", decimals=6)
    written.append(out / f"{character.name}_weights.xml")
    for clip, htr in character.clips.items():
        target = out / f"{character.name}_{clip}.htr"
        write_htr(htr, target)
        written.append(target)
    return written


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

