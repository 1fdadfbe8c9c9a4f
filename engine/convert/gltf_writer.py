"""The lab's files (OBJ + weights XML + HTR clips) as one rigged, animated GLB: for raylib, Blender, three.js.

glTF is in metres with the mesh in bind space; the joints are nodes carrying the HTR base pose as TRS,
the skin's inverse bind matrices are the skeleton's ``(T_j^Bind)^-1``, and each clip becomes an
animation with one LINEAR key per HTR frame (at ``frame / fps`` s). The skin's first joint is an extra
one, the character's root, that never moves: the skeleton's roots hang from it (so that every joint comes
after its parent, as raylib wants), and so do the vertices no joint moves.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pygltflib as g
from PIL import Image

from engine.convert.gltf_builder import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, UINT, USHORT, Builder
from engine.maths import decompose
from engine.skinning.skin_data import SkinData

CM_TO_M = 0.01
INFLUENCES_PER_SET = 4  # JOINTS_n / WEIGHTS_n hold four each


def export_glb(data: SkinData, path: str | Path, name: str = "character") -> Path:
    """Write ``data`` (bind mesh, weights, skeleton, clips) as a GLB file."""
    b = Builder()
    skeleton, drawn = data.skeleton, data.drawn
    n_joints = len(skeleton)
    v = data.vertices[:drawn]
    attrs = {"POSITION": b.accessor(v[:, :3] * CM_TO_M, target=ARRAY_BUFFER),
             "NORMAL": b.accessor(v[:, 3:6], target=ARRAY_BUFFER),
             "TEXCOORD_0": b.accessor(np.column_stack([v[:, 6], 1.0 - v[:, 7]]), target=ARRAY_BUFFER)}
    # skin joint 0 is the character's root (the palette's last slot), joint j of the skeleton is j + 1
    joints, weights = (data.joints[:drawn] + 1) % (n_joints + 1), data.weights[:drawn]
    sets = -(-joints.shape[1] // INFLUENCES_PER_SET)
    width = sets * INFLUENCES_PER_SET
    joints = np.pad(joints, ((0, 0), (0, width - joints.shape[1])))
    weights = np.pad(weights, ((0, 0), (0, width - weights.shape[1])))
    for k in range(sets):
        cols = slice(INFLUENCES_PER_SET * k, INFLUENCES_PER_SET * (k + 1))
        attrs[f"JOINTS_{k}"] = b.accessor(joints[:, cols], USHORT, target=ARRAY_BUFFER)
        attrs[f"WEIGHTS_{k}"] = b.accessor(weights[:, cols], target=ARRAY_BUFFER)
    primitive = g.Primitive(attributes=g.Attributes(**attrs),
                            indices=b.accessor(data.indices, USHORT if drawn < 65536 else UINT,
                                               target=ELEMENT_ARRAY_BUFFER),
                            material=_material(b, data))
    mesh = g.Mesh(name=name, primitives=[primitive])
    b.gltf.meshes.append(mesh)
    morphs = data.morphs
    if morphs is not None:
        _targets(b, morphs, drawn, primitive, mesh)
    # joints: the skeleton's nodes under one extra root node (the skin's last joint: unweighted vertices)
    t, q, s = decompose(skeleton.bind_local)
    nodes = [b.node(joint, translation=(t[j] * CM_TO_M).tolist(), rotation=q[j].tolist(), scale=s[j].tolist())
             for j, joint in enumerate(skeleton.names)]
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            b.gltf.nodes[nodes[p]].children.append(nodes[j])
    root = b.node(f"{name}_root", [nodes[j] for j in np.nonzero(skeleton.parents < 0)[0]])
    inverse_bind = np.concatenate([np.eye(4)[None], skeleton.inverse_bind])
    inverse_bind[:, :3, 3] *= CM_TO_M
    b.gltf.skins.append(g.Skin(name=name, joints=[root] + nodes, skeleton=root, inverseBindMatrices=b.accessor(
        inverse_bind.transpose(0, 2, 1).reshape(-1, 16))))  # glTF matrices are column-major
    mesh_node = b.node(name, mesh=0, skin=0)
    b.gltf.scenes[0].nodes = [root, mesh_node]
    for clip in data.clips:
        _animation(b, clip, nodes, mesh_node if morphs is not None else None,
                   None if morphs is None else morphs.targets.defaults)
    return b.save(path)


def _targets(b: Builder, morphs, drawn: int, primitive, mesh) -> None:
    """One glTF morph target per channel (position and normal deltas per vertex, metres), their names in
    ``extras.targetNames`` and their rest weights in ``weights``. glTF has no in-betweens: a channel of several
    shapes is refused."""
    targets = morphs.targets
    if len(targets.shapes) != len(targets.names):
        from engine.errors import EngineError
        raise EngineError("glTF holds one shape per morph target: this mesh's in-between shapes cannot be written")
    order = sorted(range(len(targets.shapes)), key=lambda s: targets.shapes[s].channel)
    primitive.targets = []
    for s in order:
        a, z = morphs.offsets[s], morphs.offsets[s + 1]
        rows = morphs.rows[a:z]
        keep = rows < drawn
        dense = np.zeros((drawn, 6))
        dense[rows[keep]] = morphs.deltas[a:z][keep]
        primitive.targets.append(g.Attributes(POSITION=b.accessor(dense[:, :3] * CM_TO_M / targets.shapes[s].full_weight,
                                                                  target=ARRAY_BUFFER),
                                              NORMAL=b.accessor(dense[:, 3:] / targets.shapes[s].full_weight,
                                                                target=ARRAY_BUFFER)))
    mesh.weights = [float(w) for w in targets.defaults]
    mesh.extras = {"targetNames": list(targets.names)}


def _animation(b: Builder, clip, nodes: list[int], mesh_node: int | None = None, defaults=None) -> None:
    times = b.accessor(np.arange(clip.num_frames) / clip.fps)
    samplers, channels = [], []
    scales = np.repeat(clip.scales[..., None], 3, axis=-1)
    tracks = (("translation", clip.translations * CM_TO_M), ("rotation", clip.rotations), ("scale", scales))
    for j, node in enumerate(nodes):
        for path, values in tracks:
            samplers.append(g.AnimationSampler(input=times, output=b.accessor(values[:, j]), interpolation="LINEAR"))
            channels.append(g.AnimationChannel(sampler=len(samplers) - 1,
                                               target=g.AnimationChannelTarget(node=node, path=path)))
    if mesh_node is not None and clip.morph_weights is not None:  # the weights, every target's at each key
        weights = np.where(np.isnan(clip.morph_weights), defaults[None], clip.morph_weights)
        samplers.append(g.AnimationSampler(input=times, output=b.accessor(weights.ravel()), interpolation="LINEAR"))
        channels.append(g.AnimationChannel(sampler=len(samplers) - 1,
                                           target=g.AnimationChannelTarget(node=mesh_node, path="weights")))
    b.gltf.animations.append(g.Animation(name=clip.name, samplers=samplers, channels=channels))


def _material(b: Builder, data: SkinData) -> int | None:
    """The bind mesh's first material: its colour and, embedded as PNG, its texture when it can be read."""
    mesh = data.mesh
    names = [n for n, _ in mesh.material_ranges] or list(mesh.materials)
    material = next((mesh.materials[n] for n in names if n in mesh.materials), None)
    if material is None:
        return None
    pbr = g.PbrMetallicRoughness(baseColorFactor=[*map(float, material.diffuse), 1.0], metallicFactor=0.0,
                                 roughnessFactor=0.9)
    if material.texture is not None and Path(material.texture).is_file():
        out = io.BytesIO()
        with Image.open(material.texture) as image:
            image.convert("RGBA").save(out, format="PNG")
        b.gltf.images = [g.Image(bufferView=b.buffer_view(out.getvalue()), mimeType="image/png")]
        b.gltf.samplers = [g.Sampler(magFilter=9729, minFilter=9987)]
        b.gltf.textures = [g.Texture(source=0, sampler=0)]
        pbr.baseColorTexture = g.TextureInfo(index=0)
        pbr.baseColorFactor = [1.0, 1.0, 1.0, 1.0]
    b.gltf.materials = [g.Material(name=material.name, pbrMetallicRoughness=pbr)]
    return 0
