"""``python -m engine info FILE [--json]``: what an OBJ, HTR, weights, FBX, glTF, MTL or image file holds."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from engine.convert.fbx_scene import fbx_header, file_head
from engine.formats import read_htr, read_obj, read_weights


def add_parser(sub) -> None:
    p = sub.add_parser("info", help="summarise an OBJ, HTR, weights XML, FBX, glTF, MTL or image file")
    p.add_argument("file", type=Path, help="the file to describe")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--joints", action="store_true",
                   help="list the joint tree of an HTR, FBX, glTF or the lab's OBJ (with its HTR beside it) instead: "
                        "each joint under its parent, with its bind-pose position in cm and its humanoid part (Unreal's thigh_l "
                        "= LeftUpLeg), as a retarget map needs them")
    p.set_defaults(run=run)


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".gif", ".tif", ".tiff", ".webp")
IMAGE_MAGIC = (b"\x89PNG", b"\xff\xd8\xff", b"BM", b"GIF8", b"II*\x00", b"MM\x00*", b"RIFF")


def kind_of(path: Path) -> str:
    """obj, htr, xml, fbx, gltf, mtl or image: by the name's suffix, else by the first bytes."""
    suffix = path.suffix.lower()
    if suffix in (".obj", ".htr", ".xml", ".fbx", ".mtl"):
        return suffix[1:]
    if suffix in (".glb", ".gltf"):
        return "gltf"
    if suffix in IMAGE_SUFFIXES:
        return "image"
    head = file_head(path, 512)
    if head.startswith(IMAGE_MAGIC):
        return "image"
    head = head.lstrip()
    if head.startswith(b"newmtl") or b"\nnewmtl" in head:
        return "mtl"
    if fbx_header(head):
        return "fbx"
    if head.startswith(b"glTF") or (head.startswith(b"{") and b'"asset"' in head):
        return "gltf"
    if head.startswith(b"<"):
        return "xml"
    if b"[Header]" in head:
        return "htr"
    return "obj"


def summarise(path: Path) -> dict:
    kind = kind_of(path)
    if kind == "fbx":
        return summarise_fbx(path)
    if kind == "gltf":
        return summarise_gltf(path)
    if kind == "image":
        return summarise_image(path)
    if kind == "mtl":
        from engine.formats.obj import read_mtl
        materials = read_mtl(path)
        return {"kind": "MTL", "materials": {m.name: {"diffuse": [round(c, 4) for c in m.diffuse], "opacity": m.opacity,
                                                      "texture": str(m.texture) if m.texture is not None else None}
                                             for m in materials.values()}}
    if kind == "obj":
        m = read_obj(path)
        lo, hi = m.bounding_box()
        return {"kind": "OBJ", "vertices": m.vertex_count, "normals": len(m.normals), "uvs": len(m.uvs),
                "faces": len(m.triangles), "gpu_vertices": len(m.corners),
                "pieces": [name for name, _ in m.pieces], "materials": [n for n, _ in m.material_ranges],
                "bbox_min": lo.round(4).tolist(), "bbox_max": hi.round(4).tolist()}
    if kind == "htr":
        h = read_htr(path)
        return {"kind": "HTR", "segments": len(h.segments), "root": h.root, "frames": h.num_frames,
                "first_frame": int(h.frame_numbers[0]) if h.num_frames else None, "fps": h.fps,
                "rotation_order": h.rotation_order, "units": h.units,
                "rotation_units": "degrees" if h.degrees else "radians", "scale_factor": h.scale_factor}
    w = read_weights(path)
    _, counts, sums = w.referenced()
    weighted = sums[sums > 0]
    return {"kind": "weights", "shape": w.shape_name, "shape_points": len(w.points), "joints": len(w.joints),
            "largest_index": w.max_index, "max_influences": int(counts.max()) if len(counts) else 0,
            "sum_min": float(np.round(weighted.min(), 6)) if len(weighted) else None,
            "sum_max": float(np.round(weighted.max(), 6)) if len(weighted) else None,
            "unweighted_vertices": w.vertex_count() - len(weighted)}


def summarise_fbx(path: Path) -> dict:
    from engine.convert.fbx_scene import load_fbx
    scene = load_fbx(path)
    bones = {c.bone for m in scene.meshes for c in m.clusters} or {k for k, b in enumerate(scene.node_is_bone) if b}
    return {"kind": "FBX", "meshes": [m.name for m in scene.meshes],
            "vertices": int(sum(len(m.positions) for m in scene.meshes)),
            "faces": int(sum(len(m.faces) for m in scene.meshes)),
            "skins": sum(1 for m in scene.meshes if m.clusters), "joints": len(bones),
            "materials": [m["name"] for m in scene.materials],
            "stacks": {s.name: round(s.end - s.begin, 4) for s in scene.stacks},
            "unit_meters": scene.unit_meters}


def summarise_image(path: Path) -> dict:
    """An image: its format, size and mode (a texture for --texture, or an MTL's map_Kd)."""
    from PIL import Image, UnidentifiedImageError

    from engine.errors import FormatError
    try:
        with Image.open(path) as image:
            return {"kind": "image", "format": image.format, "size": list(image.size), "mode": image.mode,
                    "use": "a texture: give it to the demo with --texture, or name it in an MTL file (map_Kd)"}
    except (OSError, UnidentifiedImageError, Image.DecompressionBombError) as exc:
        raise FormatError(path, None, f"not a readable image ({exc})") from None


def summarise_gltf(path: Path) -> dict:
    from engine.convert import gltf_reader as gr
    document = gr.document(path)
    missing = gr.unsupported(document)
    if missing:  # what the document says, without reading the compressed buffers
        return {"kind": "glTF", "meshes": [m.name or f"mesh{k}" for k, m in enumerate(document.meshes)],
                "vertices": int(sum(document.accessors[p.attributes.POSITION].count for m in document.meshes
                                    for p in m.primitives if p.attributes.POSITION is not None)),
                "skins": len(document.skins), "joints": len({j for s in document.skins for j in s.joints}),
                "materials": [m.name or f"material{k}" for k, m in enumerate(document.materials)],
                "animations": [a.name or f"clip{k}" for k, a in enumerate(document.animations)],
                "unsupported": [f"{gr.UNSUPPORTED[e]} ({e}): not supported, so the engine cannot convert or show "
                                "this file; re-export without it (e.g. gltf-transform decompress/dequantize)"
                                for e in missing]}
    gltf = gr.load(path)
    vertices = sum(gltf.accessors[p.attributes.POSITION].count for m in gltf.meshes for p in m.primitives
                   if p.attributes.POSITION is not None)
    durations = {}
    for k, animation in enumerate(gltf.animations):
        keys = [gr.accessor(gltf, s.input)[:, 0] for s in animation.samplers]
        durations[animation.name or f"clip{k}"] = round(float(max(x.max() for x in keys) - min(x.min() for x in keys)), 4)
    return {"kind": "glTF", "meshes": [m.name or f"mesh{k}" for k, m in enumerate(gltf.meshes)], "vertices": int(vertices),
            "skins": len(gltf.skins), "joints": len({j for s in gltf.skins for j in s.joints}),
            "materials": [m.name or f"material{k}" for k, m in enumerate(gltf.materials)], "animations": durations}


def joint_tree(path: Path) -> list[dict]:
    """Every joint of the rig in ``path``: name, parent, depth, bind-pose world position (cm) and humanoid part (by
    name, or ``by_shape`` where the names say little), parents first."""
    from engine.animation.clip import joint_depths
    from engine.animation.humanoid_structure import humanoid_parts
    from engine.convert.rig_files import load_bind_skeleton
    skeleton = load_bind_skeleton(path)
    depth = [int(d) for d in joint_depths(skeleton.parents)]
    parts, shaped = humanoid_parts(skeleton.names, skeleton)
    part = {j: name for name, j in parts.items()}
    return [{"name": name, "parent": skeleton.names[p] if p >= 0 else None, "depth": d,
             "position": [round(float(x), 3) for x in skeleton.bind_world[j, :3, 3]], "humanoid": part.get(j),
             **({"by_shape": True} if part.get(j) in shaped else {})}
            for j, (name, p, d) in enumerate(zip(skeleton.names, skeleton.parents, depth, strict=True))]


def run(args) -> int:
    if args.joints:
        joints = joint_tree(args.file)
        if args.json:
            print(json.dumps({"joints": joints}, indent=2))
            return 0
        parts = sum(1 for joint in joints if joint["humanoid"])
        print(f"{args.file}: {len(joints)} joint{'s' if len(joints) != 1 else ''}, {parts} of them humanoid parts "
              "(matched by part when retargeting: no map needed for those)")
        for joint in joints:
            x, y, z = joint["position"]
            part = f"  = {joint['humanoid']}" if joint["humanoid"] and joint["humanoid"] != joint["name"] else ""
            part += " (by its place in the rig)" if joint.get("by_shape") else ""
            print(f"  {'  ' * joint['depth']}{joint['name']}  ({x:.1f}, {y:.1f}, {z:.1f}){part}")
        return 0
    summary = summarise(args.file)
    if args.json:
        print(json.dumps(_finite(summary), indent=2, allow_nan=False))
    else:
        print(f"{args.file}")
        for key, value in summary.items():
            print(f"  {key:>20}: {value}")
    return 0


def _finite(value):
    """``value`` with every NaN or infinity replaced by None: JSON has no such numbers."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
