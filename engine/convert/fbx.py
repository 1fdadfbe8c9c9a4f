"""FBX (Mixamo, Maya, Blender, 3ds Max) → the lab's OBJ + Maya weights XML + one HTR per animation stack.

The scene comes from :mod:`engine.convert.fbx_scene` (ufbx, in a child process), in metres with Y up. A
skin cluster maps its mesh's geometry space to its bone (``geometry_to_bone``); each mesh's vertices are
put in the bind-time world space and each joint gets the inverse bind matrix that takes them back, so the
lab's equation ``W_j · B_j^-1 · v`` equals the FBX's ``W_j(t) · geometry_to_bone · v``. Pieces are merged
into one mesh (the lab's instruction), one MTL material per FBX material. The rig and the clips are made
as for glTF (:mod:`engine.convert.gltf_rig`).
"""

from __future__ import annotations

import io
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image

from engine.animation.clip import AnimationClip
from engine.convert.converted import ConvertedCharacter, playable, skin_weights, write_character
from engine.convert.fbx_instances import expand_instances
from engine.convert.fbx_scene import FbxMesh, FbxScene, load_fbx
from engine.convert.gltf_rig import M_TO_CM, Rig, clip_htr, exact_clip, rig_from_joints, rig_skeleton, safe_name, to_cm
from engine.errors import FormatError
from engine.formats.htr import HTRFile
from engine.formats.limits import MAX_FPS, MIN_FPS
from engine.formats.morph_targets import MorphShape, MorphTargets, merged
from engine.formats.obj import Material, OBJMesh, vertex_normals
from engine.maths import invert_affine

LINEAR, RIGID, DUAL_QUATERNION, BLENDED = 0, 1, 2, 3  # ufbx's skinning methods
STILL = 1e-7  # metres: a stack whose joints move less than this is still; one that also holds the bind pose
# (Mixamo's "Take 001" beside the real clip) says nothing and is dropped


def strip(name: str) -> str:
    """``mixamorig:Hips`` → ``Hips``."""
    return name.rsplit(":", 1)[-1]


def convert_fbx(path: str | Path, clips: list[str] | None = None, fps: float = 30.0,
                strip_namespace: bool = False, joint_names: list[str] | None = None) -> ConvertedCharacter:
    """Convert an FBX file in memory (no mesh: an animation-only file, clips alone).

    ``joint_names``: take the clips for these joints only (a character's, for an animation-only file), the
    nodes between them folded in as for any rig; a name the file does not have is an error.
    """
    path = Path(path)
    if not MIN_FPS <= fps <= MAX_FPS:
        raise FormatError(path, None, f"the sampling rate must be from {MIN_FPS:g} to {MAX_FPS:g} fps, got {fps}")
    scene = load_fbx(path, fps)
    name = re.sub(r"\W+", "_", path.stem).strip("_") or "model"
    notes: list[str] = []
    for orphan in scene.orphans:
        label = f"mesh {orphan['name']!r}" if orphan["name"] else "a mesh"
        notes.append(f"warning: {label} ({orphan['vertices']} control points{', skinned' if orphan['skinned'] else ''}) "
                     "hangs from no node (its object was deleted, its geometry kept): it is not converted")
    polygons = [m for m in scene.meshes if len(m.faces) and (m.faces[:, 1] >= 3).any()]
    if not polygons and any(len(m.faces) for m in scene.meshes):
        empty = next(m for m in scene.meshes if len(m.faces))
        raise FormatError(path, f"mesh {empty.name!r} PolygonVertexIndex", f"{len(empty.faces)} faces, none with 3 or "
                          "more corners (every index a terminator?): there is no surface to convert")
    meshes = expand_instances(scene, polygons)  # (may add nodes: before the names)
    skinned = [m for m in meshes if m.clusters]
    node_names = [strip(n) if strip_namespace else n for n in scene.node_names]
    node_names = [n or f"node{k}" for k, n in enumerate(node_names)]
    if joint_names is not None:
        joints, ibm = _named_joints(scene, node_names, joint_names, path)
        meshes = skinned = []
    else:
        joints, ibm = _joints(scene, skinned, notes) if meshes else _animation_joints(scene)
        carried = _moving_rigid_nodes(scene, [m for m in meshes if not m.clusters], joints)
        for node in carried:
            joints.append(node)
            ibm[node] = invert_affine(scene.node_rest_world[node])
        if carried:
            notes.append(f"{len(carried)} unskinned meshes move with their own nodes: each such node became a joint "
                         "that carries its mesh")
        elif meshes and not skinned:
            notes.append("the file has no skin and its meshes do not move: converted as a static mesh bound to one joint")
    rig = rig_from_joints(joints, ibm, scene.node_parents, node_names)
    mesh = weights_file = None
    textures: dict[str, bytes] = {}
    morphs, columns = None, []
    if meshes:
        mesh, joints_of, weights_of, blend, morphs, columns = _merged_mesh(scene, rig, meshes, ibm, name, notes)
        textures = _materials(scene, mesh, name, notes)
        weights_file = skin_weights(joints_of, weights_of, rig.names, mesh.positions, name, path,
                                    notes if skinned else [])
        if blend.any():  # the skin's dual-quaternion mode travels as Maya's blendWeights
            weights_file.blend = blend
            notes.append("the skin uses dual-quaternion skinning: its per-vertex blend is in the weights file "
                         "(blendWeights); pose and the demo use it unless told --method/--skinning linear")
    htr_clips, exact = _clips(scene, rig, clips, fps, notes, morphs, columns)
    return ConvertedCharacter(name, mesh, weights_file, htr_clips, textures, notes + rig.notes, rig_skeleton(rig), exact,
                              morphs)


def _joints(scene: FbxScene, skinned: list[FbxMesh], notes: list[str]) -> tuple[list[int], dict[int, np.ndarray]]:
    """The clusters' bones, each with the inverse bind matrix ``geometry_to_bone · geometry_to_world^-1`` of
    its mesh (the mesh's vertices are placed where its node puts them; the clusters' own bind-time matrices
    disagree with each other in real files)."""
    joints: list[int] = []
    ibm: dict[int, np.ndarray] = {}
    for mesh in skinned:
        for c in mesh.clusters:
            m = c.geometry_to_bone @ invert_affine(mesh.geometry_to_world)
            if c.bone in ibm:
                if not np.allclose(ibm[c.bone], m, atol=1e-5 * max(1.0, np.abs(m[:3, 3]).max())):
                    notes.append(f"mesh {mesh.name!r}: joint {scene.node_names[c.bone]!r} has another bind pose "
                                 "than in an earlier mesh; the first is used")
                continue
            ibm[c.bone] = m
            joints.append(c.bone)
    return joints, ibm


def _moving_rigid_nodes(scene: FbxScene, rigid: list[FbxMesh], joints: list[int]) -> list[int]:
    """The nodes of unskinned meshes that move, in some animation stack, against their nearest joint ancestor (the
    world, when they have none): each becomes a joint that carries its mesh rigidly, as a 3ds Max file of animated
    parts needs. A piece that only rides along with a joint stays that joint's."""
    moving: list[int] = []
    for node in dict.fromkeys(m.node for m in rigid):
        if node in joints:
            continue
        above = scene.node_parents[node]
        while above >= 0 and above not in joints:
            above = scene.node_parents[above]
        for stack in scene.stacks:
            world = stack.world[:, node]
            relative = world if above < 0 else invert_affine(stack.world[:, above]) @ world
            rest = scene.node_rest_world[node] if above < 0 else \
                invert_affine(scene.node_rest_world[above]) @ scene.node_rest_world[node]
            if np.abs(relative - rest[None]).max() > STILL * max(1.0, float(np.abs(rest[:3, 3]).max())):
                moving.append(node)
                break
    return moving


def _named_joints(scene: FbxScene, node_names: list[str], wanted: list[str], path) -> tuple[list[int], dict]:
    """The nodes named ``wanted`` (their rest pose as bind), or a MismatchError listing those not in the file."""
    from engine.errors import MismatchError, listed
    index = {n: k for k, n in reversed(list(enumerate(node_names)))}
    missing = [n for n in wanted if n not in index]
    if missing:
        raise MismatchError(f"{path}: the file has no joint named {listed(missing)} ({len(missing)} of the character's "
                            f"{len(wanted)} joints)")
    nodes = [index[n] for n in wanted]
    return nodes, {k: invert_affine(scene.node_rest_world[k]) for k in nodes}


def _animation_joints(scene: FbxScene) -> tuple[list[int], dict[int, np.ndarray]]:
    """An animation-only file: its bone nodes (all non-root nodes when none is marked a bone), rest as bind."""
    nodes = [k for k in range(len(scene.node_names)) if scene.node_is_bone[k]]
    if not nodes:
        nodes = [k for k in range(len(scene.node_names)) if scene.node_parents[k] >= 0]
    return nodes, {k: invert_affine(scene.node_rest_world[k]) for k in nodes}


def _merged_mesh(scene: FbxScene, rig: Rig, meshes: list[FbxMesh], ibm: dict[int, np.ndarray], name: str,
                 notes: list[str]):
    """One mesh of every piece (cm, bind pose), its corners and triangles grouped by material, and per-vertex
    influences (rig joint indices and weights)."""
    positions, uvs, normals, corner_rows, tris, tri_material, joints, weights = [], [], [], [], [], [], [], []
    blends, morph_parts = [], []
    v_offset = uv_offset = n_offset = corner_offset = 0
    for mesh in meshes:
        to_world = _to_bind_world(scene, rig, mesh, ibm)
        p = mesh.positions @ to_world[:3, :3].T + to_world[:3, 3]
        positions.append(p * M_TO_CM)
        count = len(p)
        j, w = _influences(scene, rig, mesh, count)
        joints.append(j)
        weights.append(w)
        blends.append(_dq_blend(mesh, count))
        morph_parts.append((_blend_shapes(scene, mesh, to_world, count), v_offset))
        corners = len(mesh.corner_v)
        uv_index = -np.ones(corners, np.int64)
        if mesh.uv is not None:
            uvs.append(mesh.uv[0])
            uv_index = mesh.uv[1] + uv_offset
            uv_offset += len(mesh.uv[0])
        n_index = -np.ones(corners, np.int64)
        if mesh.normal is not None:
            rotation = np.linalg.inv(to_world[:3, :3]).T
            n = mesh.normal[0] @ rotation.T
            normals.append(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12))
            n_index = mesh.normal[1] + n_offset
            n_offset += len(mesh.normal[0])
        corner_rows.append(np.stack([mesh.corner_v + v_offset, uv_index, n_index], 1))
        fan, face_of = _fan(mesh.faces)
        tris.append(fan + corner_offset)
        local = mesh.face_material[face_of] if len(mesh.face_material) else np.zeros(len(fan), np.int64)
        scene_material = np.array(mesh.materials + [-1])[np.clip(local, 0, len(mesh.materials))] \
            if mesh.materials else np.full(len(fan), -1)
        tri_material.append(scene_material)
        v_offset += count
        corner_offset += corners
    rows = np.vstack(corner_rows)
    if normals and any(m.normal is None for m in meshes):
        notes.append("some pieces have no normals: smooth normals were made for the whole mesh")
        normals = []
    tris, tri_material = np.vstack(tris), np.concatenate(tri_material)
    order = np.argsort(tri_material, kind="stable")  # one usemtl group per material
    tris, tri_material = tris[order], tri_material[order]
    positions = np.vstack(positions)
    if not normals:
        smooth = vertex_normals(positions, rows[:, 0][tris])
        normals, rows[:, 2] = [smooth], rows[:, 0]
    unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    mesh = OBJMesh(positions, np.vstack(uvs) if uvs else np.zeros((0, 2)), np.vstack(normals), unique,
                   inverse.ravel()[tris], pieces=[(name, 0)], source=scene.path)
    starts = np.flatnonzero(np.r_[True, np.diff(tri_material) != 0])
    mesh.material_ranges = [(int(tri_material[s]), int(s)) for s in starts]  # names filled in by _materials
    width = max(x.shape[1] for x in joints)
    joints = np.vstack([np.pad(x, ((0, 0), (0, width - x.shape[1]))) for x in joints])
    weights = np.vstack([np.pad(x, ((0, 0), (0, width - x.shape[1]))) for x in weights])
    morphs = merged(morph_parts, len(positions))
    columns = []  # each channel's column in the stacks' weights (they are merged by scene channel, "#id")
    if morphs is not None:
        columns = [int(n[1:]) for n in morphs.names]
        morphs = replace(morphs, names=_channel_names(scene, morphs))
        morphs.check(len(positions), scene.path, name)
    return mesh, joints, weights, np.concatenate(blends), morphs, columns


def _blend_shapes(scene: FbxScene, mesh: FbxMesh, to_world: np.ndarray, count: int) -> MorphTargets | None:
    """A piece's blend shapes as morph targets in the bind space (cm): one channel per FBX blend channel, named by
    its scene channel id (the clips' weight columns; :func:`_channel_names` names them), each keyframe a shape."""
    if not mesh.blend_channels:
        return None
    rotation, normal_rotation = to_world[:3, :3], np.linalg.inv(to_world[:3, :3])
    shapes = []
    for c, channel in enumerate(mesh.blend_channels):
        for shape in channel.shapes:
            keep = shape.vertices < count
            if not keep.all():
                raise FormatError(scene.path, f"mesh {mesh.name!r} blend shape channel {channel.name!r}",
                                  f"moves control point {int(shape.vertices.max())}, but the mesh has {count}")
            normals = None if shape.normals is None or len(shape.normals) != len(shape.vertices) else \
                shape.normals @ normal_rotation
            shapes.append(MorphShape(c, shape.full_weight, shape.vertices, shape.positions @ rotation.T * M_TO_CM,
                                     normals))
    names = [f"#{channel.id}" for channel in mesh.blend_channels]
    return MorphTargets(names, shapes, np.array([channel.weight for channel in mesh.blend_channels]))


def _channel_names(scene: FbxScene, morphs: MorphTargets) -> list[str]:
    """Each channel's name: the FBX channel's, without its deformer's prefix (``blendShape1.Smile`` → ``Smile``) where
    that is unique."""
    full = {f"#{c.id}": c.name for m in scene.meshes for c in m.blend_channels}
    names = [full[n] for n in morphs.names]
    short = [n.rsplit(".", 1)[-1] or n for n in names]
    return [s if short.count(s) == 1 else n for s, n in zip(short, names, strict=True)]


def _dq_blend(mesh: FbxMesh, count: int) -> np.ndarray:
    """Per vertex 0 (linear) to 1 (dual quaternion): the skin's mode, or its per-vertex blend weights."""
    blend = np.zeros(count)
    if mesh.skinning_method == DUAL_QUATERNION:
        blend[:] = 1.0
    elif mesh.skinning_method == BLENDED and len(mesh.dq_vertices):
        keep = mesh.dq_vertices < count
        blend[mesh.dq_vertices[keep]] = np.clip(mesh.dq_weights[keep], 0.0, 1.0)
    return blend


def _to_bind_world(scene: FbxScene, rig: Rig, mesh: FbxMesh, ibm: dict[int, np.ndarray]) -> np.ndarray:
    """The matrix taking this mesh's geometry into the bind pose the rig's joints were given."""
    if mesh.clusters or mesh.node in rig.nodes:  # skinned, or carried by its own node's joint
        return mesh.geometry_to_world
    k = max(rig.joint_ancestor(scene.node_parents, mesh.node), 0)  # a rigid piece: follows its nearest joint
    jn = rig.nodes[k]
    rel = (invert_affine(scene.node_rest_world[jn]) if jn >= 0 else np.eye(4)) @ mesh.geometry_to_world
    return invert_affine(ibm[jn]) @ rel if jn >= 0 else rel


def _influences(scene: FbxScene, rig: Rig, mesh: FbxMesh, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(V,K) rig joint indices and weights of a piece, from its clusters (a rigid piece: its joint)."""
    if not mesh.clusters:  # its own node's joint, else the nearest joint above it (or the made-up root)
        j = rig.index(mesh.node) if mesh.node in rig.nodes else max(rig.joint_ancestor(scene.node_parents, mesh.node), 0)
        return np.full((count, 1), j, np.int64), np.ones((count, 1))
    vertex = np.concatenate([c.vertices for c in mesh.clusters])
    joint = np.concatenate([np.full(len(c.vertices), rig.index(c.bone)) for c in mesh.clusters])
    weight = np.concatenate([c.weights for c in mesh.clusters])
    if len(vertex) and not 0 <= vertex.min() <= vertex.max() < count:
        c = next(c for c in mesh.clusters if len(c.vertices) and not 0 <= c.vertices.min() <= c.vertices.max() < count)
        bad = int(c.vertices.max() if c.vertices.max() >= count else c.vertices.min())
        raise FormatError(scene.path, f"mesh {mesh.name!r} skin cluster of bone {scene.node_names[c.bone]!r}",
                          f"names vertex {bad}, but the mesh has {count} control points (0..{count - 1})")
    slots = np.bincount(vertex, minlength=count)
    width = max(int(slots.max()) if len(slots) else 1, 1)
    order = np.argsort(vertex, kind="stable")
    vertex, joint, weight = vertex[order], joint[order], weight[order]
    slot = np.arange(len(vertex)) - np.repeat(np.cumsum(slots) - slots, slots)
    j, w = np.zeros((count, width), np.int64), np.zeros((count, width))
    j[vertex, slot], w[vertex, slot] = joint, weight
    return j, w


def _fan(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangles (indices of face corners) of polygons given as (first corner, corner count)."""
    faces = faces[faces[:, 1] >= 3]
    n_tris = faces[:, 1] - 2
    face = np.repeat(np.arange(len(faces)), n_tris)
    k = np.arange(n_tris.sum()) - np.repeat(np.cumsum(n_tris) - n_tris, n_tris)
    base = faces[face, 0]
    return np.stack([base, base + k + 1, base + k + 2], 1), face


def _materials(scene: FbxScene, mesh: OBJMesh, name: str, notes: list[str]) -> dict[str, bytes]:
    """MTL materials for the FBX materials the triangles use (diffuse colour, opacity, texture as PNG)."""
    textures: dict[str, bytes] = {}
    names: dict[int, str] = {}
    for index, _ in mesh.material_ranges:
        if index in names:
            continue
        source = scene.materials[index] if index >= 0 else {"name": "default", "diffuse": [0.8, 0.8, 0.8], "opacity": 1.0}
        label = re.sub(r"\W+", "_", strip(source["name"]) or f"material{index}").strip("_") or f"material{index}"
        material = Material(f"{name}_{label}", tuple(float(c) for c in source["diffuse"]),
                            opacity=float(min(max(source.get("opacity", 1.0), 0.0), 1.0)))
        while material.name in mesh.materials:
            material.name += "_"
        png = _texture_png(scene, index, source, notes) if index >= 0 else None
        if png is not None:
            textures[f"{material.name}.png"] = png
            material.texture = Path(f"{material.name}.png")
        mesh.materials[material.name] = material
        names[index] = material.name
    mesh.material_ranges = [(names[index], first) for index, first in mesh.material_ranges]
    return textures


def _texture_png(scene: FbxScene, index: int, source: dict, notes: list[str]) -> bytes | None:
    data = scene.textures.get(index)
    file_name = source.get("texture")
    if data is None and file_name:
        for candidate in (Path(file_name), scene.path.parent / Path(file_name).name):
            if candidate.is_file():
                data = candidate.read_bytes()
                break
        else:
            notes.append(f"material {source['name']!r}: texture {Path(file_name).name!r} is not beside the file "
                         "(drawn in its colour)")
    if data is None:
        return None
    out = io.BytesIO()
    try:
        Image.open(io.BytesIO(data)).convert("RGB").save(out, format="PNG")
    except (OSError, ValueError, Image.DecompressionBombError):
        notes.append(f"material {source['name']!r}: its texture is not a readable image (drawn in its colour)")
        return None
    return out.getvalue()


def _clips(scene: FbxScene, rig: Rig, clips: list[str] | None, fps: float, notes: list[str],
           morphs: MorphTargets | None = None, columns: list[int] | None = None
           ) -> tuple[dict[str, HTRFile], dict[str, AnimationClip]]:
    """One HTR and one exact clip per animation stack (still or empty stacks dropped with a note); none: the rest
    pose. With ``morphs``, each exact clip carries its stack's blend channel weights (``columns``: each channel's)
    as weight tracks."""
    stacks = scene.stacks
    if clips:
        known = [s.name for s in stacks]
        missing = [c for c in clips if c not in known]
        if missing:
            raise FormatError(scene.path, "animation stacks", f"no stack named {missing[0]!r}; the stacks are "
                              f"{', '.join(known) or 'none'}")
        stacks = [s for s in stacks if s.name in clips]
    out: dict[str, HTRFile] = {}
    exact: dict[str, AnimationClip] = {}
    used: set[str] = set()
    rest = np.stack([scene.node_rest_world[n] if n >= 0 else np.eye(4) for n in rig.nodes])
    for stack in stacks:
        joint_world = np.stack([stack.world[:, n] if n >= 0 else np.tile(np.eye(4), (len(stack.world), 1, 1))
                                for n in rig.nodes], axis=1)
        still = np.ptp(joint_world, axis=0).max() < STILL
        weights = stack.blend[:, columns] if columns and stack.blend.shape[1] else None
        morphing = weights is not None and np.ptp(weights, axis=0).max() > 0
        if still and not morphing and np.abs(to_cm(joint_world[0]) - rig.bind).max() < STILL * 1e3:
            notes.append(f"animation stack {stack.name!r} holds the bind pose and does not move: dropped")
            continue
        clip_name = safe_name(re.sub(r"\W+", "_", stack.name).strip("_") or "clip", used)
        out[clip_name] = clip_htr(rig, joint_world, fps, clip_name, scene.path)
        exact[clip_name] = exact_clip(rig, joint_world, fps, clip_name, scene.path)
        if weights is not None:
            exact[clip_name].morph_names, exact[clip_name].morph_weights = list(morphs.names), weights
    if not out:
        out["rest"] = clip_htr(rig, rest[None], fps, "rest", scene.path)
        exact["rest"] = exact_clip(rig, rest[None], fps, "rest", scene.path)
    return out, exact


def convert_fbx_file(path: str | Path, out: str | Path, clips: list[str] | None = None, fps: float = 30.0,
                     strip_namespace: bool = False) -> list[Path]:
    """Convert and write the lab's files into ``out`` (an animation-only file: its HTR files alone)."""
    return write_character(convert_fbx(path, clips, fps, strip_namespace), out, Path(path).name, f"--fbx {path}")


def load_fbx_character(path: str | Path, fps: float = 30.0, strip_namespace: bool = True):
    """A playable SkinnedGameObject straight from an FBX file (the same conversion, in memory)."""
    return playable(convert_fbx(path, None, fps, strip_namespace), path)

