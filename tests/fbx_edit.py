"""Test FBX files made by editing the shared ASCII FBX 6.1 sausage (a name-based text format), at test time.

- :func:`two_skins_two_materials`: a second copy of the skinned mesh beside the first (its vertices moved
  along x), with its own skin and clusters on the same bones and its own red material;
- :func:`animation_only`: the skeleton and its animation with the mesh, skin and material taken out, as
  Mixamo's "without skin" download is.
"""

from __future__ import annotations

import re

MESH, SKIN, CLUSTER, MATERIAL = 'Model::Skin"', "Deformer::Skin Skin", "SubDeformer::Cluster Skin ", "Material::unnamed"


def blocks(text: str, header: str, objects_only: bool = False) -> list[tuple[int, int]]:
    """(start, end) of every block one tab in whose header line starts with ``header`` (``objects_only``: in the
    Objects section, not the Relations that repeat the headers)."""
    limit = text.find("\nRelations:") if objects_only else -1
    out = []
    for m in re.finditer(r"^\t" + re.escape(header) + r".*\{\s*$", text, re.M):
        if limit >= 0 and m.start() > limit:
            break
        end = text.index("\n\t}", m.start()) + len("\n\t}\n")
        out.append((m.start(), end))
    return out


def _renamed(block: str) -> str:
    return (block.replace(MESH, 'Model::Skin2"').replace(SKIN, SKIN + "2").replace(CLUSTER, "SubDeformer::Cluster Skin2 ")
            .replace(MATERIAL, "Material::red"))


def two_skins_two_materials(text: str, shift: float = 3.0) -> str:
    mesh_start, mesh_end = blocks(text, 'Model: "Model::Skin", "Mesh"')[0]
    mesh = text[mesh_start:mesh_end]

    def moved(m: re.Match) -> str:  # the values run over several lines
        values = [float(v) for v in re.sub(r"\s+", "", m.group(1)).split(",") if v]
        values[0::3] = [v + shift for v in values[0::3]]
        return "Vertices: " + ",".join(f"{v:.6f}" for v in values)
    copy = re.sub(r"Vertices: ([-0-9.,e\s]+?)(?=\n\t\t[A-Za-z])", moved, _renamed(mesh))
    deformers = "".join(_renamed(text[a:b]) for a, b in blocks(text, 'Deformer: "', objects_only=True))
    material_start, material_end = blocks(text, 'Material: "Material::unnamed"')[0]
    material = _renamed(text[material_start:material_end])
    material = re.sub(r'"DiffuseColor", "ColorRGB", "",[0-9.]+,[0-9.]+,[0-9.]+', '"DiffuseColor", "ColorRGB", "",0.9,0.1,0.1',
                      material)
    material = re.sub(r'"DiffuseFactor", "double", "",[0-9.]+', '"DiffuseFactor", "double", "",1.0', material)
    text = text[:mesh_end] + copy + text[mesh_end:]
    material_start, material_end = blocks(text, 'Material: "Material::unnamed"')[0]
    text = text[:material_end] + material + deformers + text[material_end:]
    # the bind pose, the relations and the connections name the copies too
    pose_node = re.search(r'\t\tPoseNode:  \{\n\t\t\tNode: "Model::Skin"\n.*?\n\t\t\}\n', text, re.S)
    text = text[:pose_node.end()] + _renamed(pose_node.group(0)) + text[pose_node.end():]
    text = re.sub(r"NbPoseNodes: (\d+)", lambda m: f"NbPoseNodes: {int(m.group(1)) + 1}", text, count=1)
    out = []
    for line in text.split("\n"):
        out.append(line)
        stripped = line.strip()
        if stripped.startswith("Connect:") and any(k in stripped for k in (MESH, SKIN, CLUSTER, MATERIAL)):
            out.append(_renamed(line))  # the copy hangs from the same bones and the scene, in its own material
    return "\n".join(out)


def animation_only(text: str) -> str:
    for header in ('Model: "Model::Skin", "Mesh"', 'Deformer: "', 'Material: "Material::unnamed"'):
        for start, end in reversed(blocks(text, header)):
            text = text[:start] + text[end:]
    keep = [line for line in text.split("\n")
            if not (line.strip().startswith("Connect:") and any(k in line for k in (MESH, SKIN, CLUSTER, MATERIAL)))]
    text = "\n".join(keep)
    text = re.sub(r'\t\tPoseNode:  \{\n\t\t\tNode: "Model::Skin"\n.*?\n\t\t\}\n', "", text, flags=re.S)
    return text
