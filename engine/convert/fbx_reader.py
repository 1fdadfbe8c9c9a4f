"""Every ``ufbx`` call of the project, run in a child process: an FBX scene into plain arrays and strings.

``python -m engine.convert.fbx_reader MODEL.fbx OUT.npz --fps F`` loads the file with ufbx (Y up, metres),
copies out the nodes, meshes, skin clusters, materials and every animation stack's node world matrices
sampled at ``--fps``, writes them to ``OUT.npz`` and ends the process without tearing anything down.

The ufbx 0.0.5 binding has crash bugs (``../shared/fbx/README.md``), hence the child process and these rules:
every list property is read once into a Python list, and no binding object is ever freed: each one read is
kept (:func:`keep`; freeing a temporary list or element can leave others pointing at freed memory), the
garbage collector is off (collecting binding objects crashes) and the process ends with ``os._exit``.
A file ufbx refuses prints one JSON line ``{"error": ...}``
and exits 3; the parent (:mod:`engine.convert.fbx_scene`) turns both that and a crash into one clear error.
"""

from __future__ import annotations

import gc
import json
import os
import sys

import numpy as np

EXIT_REFUSED = 3
MAX_FRAMES = 100_000
KEPT: list = []


def keep(value):
    """``value``, never to be freed (see the module's doc)."""
    KEPT.append(value)
    return value


def items(owner, name: str) -> list:
    """A list property of a binding object, read once, its elements kept."""
    values = keep(list(keep(getattr(owner, name))))
    KEPT.extend(values)
    return values


def matrix(m) -> list[list[float]]:
    """A ufbx affine matrix (columns c0..c3) as 4x4 rows."""
    return [[m.c0.x, m.c1.x, m.c2.x, m.c3.x], [m.c0.y, m.c1.y, m.c2.y, m.c3.y],
            [m.c0.z, m.c1.z, m.c2.z, m.c3.z], [0.0, 0.0, 0.0, 1.0]]


def vec3_array(values) -> np.ndarray:
    return np.array(np.frombuffer(values, np.float64).reshape(-1, 3)) if len(values) else np.zeros((0, 3))


def vec2_array(values) -> np.ndarray:
    return np.array(np.frombuffer(values, np.float64).reshape(-1, 2)) if len(values) else np.zeros((0, 2))


def uint_array(values) -> np.ndarray:
    return np.array(keep(list(values)), np.int64)


def colour(fbx_map) -> list[float]:
    v = keep(fbx_map.value_vec4)
    return [v.x, v.y, v.z]


def read(path: str, fps: float) -> tuple[dict[str, np.ndarray], dict]:
    """The scene as arrays (for ``np.savez``) and a JSON-able description (names, materials, stacks)."""
    import ufbx

    scene = ufbx.load_file(path, target_axes=ufbx.axes_right_handed_y_up, target_unit_meters=1.0)
    arrays: dict[str, np.ndarray] = {}
    nodes = items(scene, "nodes")
    names = [n.name for n in nodes]
    parents = []
    for n in nodes:
        parent = keep(n.parent)
        parents.append(-1 if parent is None else parent.typed_id)
    is_bone = [keep(n.bone) is not None for n in nodes]
    arrays["node_parents"] = np.array(parents, np.int64)
    arrays["node_is_bone"] = np.array(is_bone, bool)
    arrays["node_rest_world"] = np.array([matrix(keep(n.node_to_world)) for n in nodes])
    arrays["conversion"] = np.array(matrix(keep(keep(scene.root_node).node_to_world)))
    materials = []
    for material in items(scene, "materials"):
        fbx = keep(material.fbx)
        diffuse = keep(fbx.diffuse_color)
        texture = keep(diffuse.texture)
        file_name, content = None, None
        if texture is not None:
            file_name = texture.absolute_filename or texture.filename or None
            data = keep(texture.content)
            content = bytes(data) if data is not None and len(data) else None
        factor_map = keep(fbx.diffuse_factor)
        factor = keep(factor_map.value_vec4).x if factor_map.has_value else 1.0
        # ufbx's PBR view resolves the exporters' transparency conventions (Maya writes factor 1 with a black
        # transparent colour, which means opaque)
        opacity_map = keep(keep(material.pbr).opacity)
        opacity = keep(opacity_map.value_vec4).x if opacity_map.has_value else 1.0
        materials.append({"name": material.name, "id": material.typed_id, "diffuse": [c * factor for c in colour(diffuse)],
                          "texture": file_name, "opacity": float(opacity)})
        if content is not None:
            arrays[f"texture_{len(materials) - 1}"] = np.frombuffer(content, np.uint8)
    meshes = []
    orphans = []  # geometry that hangs from no node: its object was deleted, its connections kept
    for k, mesh in enumerate(items(scene, "meshes")):
        instances = items(mesh, "instances")
        if not instances:
            orphans.append({"name": mesh.name, "vertices": int(mesh.num_vertices),
                            "skinned": bool(items(mesh, "skin_deformers"))})
            continue
        node = instances[0]
        faces = items(mesh, "faces")
        arrays[f"mesh{k}_positions"] = vec3_array(keep(mesh.vertices))
        arrays[f"mesh{k}_corner_v"] = uint_array(keep(mesh.vertex_indices))
        arrays[f"mesh{k}_faces"] = np.array([(f.index_begin, f.num_indices) for f in faces], np.int64).reshape(-1, 2)
        arrays[f"mesh{k}_face_material"] = uint_array(keep(mesh.face_material))
        for key, attr in (("uv", keep(mesh.vertex_uv)), ("normal", keep(mesh.vertex_normal))):
            if attr.exists:
                arrays[f"mesh{k}_{key}_values"] = (vec2_array if key == "uv" else vec3_array)(keep(attr.values))
                arrays[f"mesh{k}_{key}_indices"] = uint_array(keep(attr.indices))
        arrays[f"mesh{k}_geometry_to_world"] = np.array(matrix(keep(node.geometry_to_world)))
        arrays[f"mesh{k}_instance_geometry_to_world"] = np.array([matrix(keep(i.geometry_to_world)) for i in instances])
        mesh_materials = [m.typed_id for m in items(mesh, "materials")]
        clusters = []
        skins = items(mesh, "skin_deformers")
        method = None
        for skin in skins[:1]:  # one skin deforms a mesh
            for c, cluster in enumerate(items(skin, "clusters")):
                # the bone is the connected node (``cluster.bone_node`` crashes on files with two skins); its id
                # is read at once: a binding object kept across other reads may point at freed memory
                sources = [keep(d.src) for d in items(cluster, "connections_dst")]
                bones = [src.typed_id for src in sources if type(src).__name__ == "Node"]
                if not bones:
                    continue
                arrays[f"mesh{k}_cluster{c}_vertices"] = uint_array(keep(cluster.vertices))
                arrays[f"mesh{k}_cluster{c}_weights"] = np.array(items(cluster, "weights"), np.float64)
                arrays[f"mesh{k}_cluster{c}_geometry_to_bone"] = np.array(matrix(keep(cluster.geometry_to_bone)))
                arrays[f"mesh{k}_cluster{c}_geometry_to_world"] = np.array(matrix(keep(cluster.geometry_to_world)))
                clusters.append({"index": c, "bone": bones[0]})
            method = int(skin.skinning_method)
            arrays[f"mesh{k}_dq_vertices"] = uint_array(keep(skin.dq_vertices))
            arrays[f"mesh{k}_dq_weights"] = np.array(items(skin, "dq_weights"), np.float64)
        meshes.append({"index": k, "name": mesh.name or node.name, "node": node.typed_id,
                       "instances": [i.typed_id for i in instances], "materials": mesh_materials,
                       "clusters": clusters, "skinning_method": method, "blend": _blend_shapes(mesh, k, arrays)})
    stacks = []
    channel_count = len(items(scene, "blend_channels"))
    anim_stacks = [(st.name, float(st.time_begin), float(st.time_end), keep(st.anim)) for st in items(scene, "anim_stacks")]
    for s, (name, begin, end, anim) in enumerate(anim_stacks):
        count = int(np.floor((end - begin) * fps + 1e-6)) + 1
        if not np.isfinite(count) or count > MAX_FRAMES:
            raise ValueError(f"animation stack {name!r}: {end - begin:g} s at {fps:g} fps is more than "
                             f"{MAX_FRAMES:,} frames")
        worlds = np.zeros((count, len(nodes), 4, 4))
        blend = np.zeros((count, channel_count))
        for f in range(count):
            evaluated = keep(ufbx.evaluate_scene(scene, anim, begin + f / fps))
            worlds[f] = [matrix(keep(n.node_to_world)) for n in items(evaluated, "nodes")]
            if channel_count:
                blend[f] = [c.weight for c in items(evaluated, "blend_channels")]
        arrays[f"stack{s}_world"] = worlds
        arrays[f"stack{s}_blend"] = blend
        stacks.append({"name": name, "begin": begin, "end": end})
    settings = keep(scene.settings)
    info = {"nodes": names, "orphans": orphans, "materials": materials, "meshes": meshes, "stacks": stacks,
            "unit_meters": float(settings.unit_meters), "frames_per_second": float(settings.frames_per_second),
            "fps": fps}
    return arrays, info


def _blend_shapes(mesh, k: int, arrays: dict) -> list[dict]:
    """The mesh's blend shape channels (name, rest weight 0..1, scene channel id) and each channel's shapes (its
    keyframes: full weight, the control points it moves, their position and normal offsets into ``arrays``)."""
    channels = []
    n = 0
    for deformer in items(mesh, "blend_deformers"):
        for channel in items(deformer, "channels"):
            shapes = []
            for keyframe in items(channel, "keyframes"):
                shape = keep(keyframe.shape)
                if shape is None:
                    continue
                vertices = uint_array(keep(shape.offset_vertices))
                positions = vec3_array(keep(shape.position_offsets))
                normals = vec3_array(keep(shape.normal_offsets))
                weights = np.array(items(shape, "offset_weights"), np.float64)  # a shape key's vertex group
                if len(weights) == len(vertices):
                    positions = positions * weights[:, None]
                    normals = normals * weights[:, None] if len(normals) == len(vertices) else normals
                arrays[f"mesh{k}_shape{n}_vertices"] = vertices
                arrays[f"mesh{k}_shape{n}_positions"] = positions
                arrays[f"mesh{k}_shape{n}_normals"] = normals
                shapes.append({"index": n, "full_weight": float(keyframe.target_weight), "name": shape.name})
                n += 1
            channels.append({"name": channel.name, "weight": float(channel.weight), "id": channel.typed_id,
                             "shapes": shapes})
    return channels


def main(argv: list[str]) -> None:
    gc.disable()  # collecting ufbx objects crashes the 0.0.5 binding
    path, out, fps = argv[0], argv[1], float(argv[argv.index("--fps") + 1]) if "--fps" in argv else 30.0
    try:
        arrays, info = read(path, fps)
    except Exception as exc:  # ufbx raises its own error kinds for files it cannot read
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}), flush=True)
        os._exit(EXIT_REFUSED)
    arrays["info"] = np.frombuffer(json.dumps(info).encode(), np.uint8)
    with open(out, "wb") as handle:
        np.savez(handle, **arrays)
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main(sys.argv[1:])
