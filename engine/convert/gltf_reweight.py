"""A glTF/GLB with new skin weights: only each skinned primitive's JOINTS_n/WEIGHTS_n replaced, the rest as it was.

The weights are per vertex of the mesh :func:`engine.convert.gltf.convert` makes (its primitives' vertices one after
another, skinned nodes first), for the rig's joints (:func:`engine.convert.gltf_rig.build_rig`'s order, the
skeleton's). Each skinned primitive gets its slice, as indices into its own node's skin. Vertex order, nodes,
materials, animations and the skins themselves are unchanged; the old attribute accessors are left in the file,
unreferenced. The result is always a GLB (one binary buffer).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib

from engine.convert import gltf_reader as gr
from engine.convert.gltf import _primitives
from engine.convert.gltf_builder import ARRAY_BUFFER, FLOAT, USHORT, Builder
from engine.convert.gltf_rig import build_rig
from engine.errors import EngineError

SET = 4  # influences per JOINTS_n / WEIGHTS_n


def reweighted_glb(source: str | Path, table: np.ndarray, out: str | Path, max_influences: int = 4) -> Path:
    """Write ``source`` to ``out`` (.glb) with the (V,J) weights ``table`` in place of its skins' weights."""
    source, out = Path(source), Path(out)
    gltf = gr.load(source)
    skinned = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is not None]
    static = [i for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is None]
    rig = build_rig(gltf, skinned, source)
    prims = _primitives(gltf, skinned + static, source)
    total = sum(len(attrs["POSITION"]) for _, attrs, _, _ in prims)
    if table.shape != (total, len(rig.nodes)):
        raise EngineError(f"{source}: weights for {table.shape[0]} vertices and {table.shape[1]} joints, the file has "
                          f"{total} vertices and {len(rig.nodes)} joints")
    document = pygltflib.GLTF2().load(str(source))
    document.convert_buffers(pygltflib.BufferFormat.BINARYBLOB)
    builder = Builder()  # (over this document: new accessors appended to its one binary buffer)
    builder.gltf, builder.blob = document, bytearray(document.binary_blob() or b"")
    offset = 0
    meshes = {}  # (mesh index, primitive number) → the new attributes
    for node_index, attrs, _, _ in prims:
        count = len(attrs["POSITION"])
        node = gltf.nodes[node_index]
        if node.skin is not None:
            meshes.setdefault(node.mesh, []).append(_influences(table[offset:offset + count], rig.nodes,
                                                                gltf.skins[node.skin].joints, max_influences))
        offset += count
    for mesh_index, per_primitive in meshes.items():
        primitives = [p for p in document.meshes[mesh_index].primitives if p.attributes.POSITION is not None]
        for primitive, (joints, weights) in zip(primitives, per_primitive, strict=True):
            for k in range(joints.shape[1] // SET):
                columns = slice(SET * k, SET * (k + 1))
                setattr(primitive.attributes, f"JOINTS_{k}", builder.accessor(joints[:, columns], USHORT,
                                                                                 target=ARRAY_BUFFER))
                setattr(primitive.attributes, f"WEIGHTS_{k}", builder.accessor(weights[:, columns], FLOAT,
                                                                                  target=ARRAY_BUFFER))
            for k in range(joints.shape[1] // SET, 4):  # sets the new weights do not need
                setattr(primitive.attributes, f"JOINTS_{k}", None)
                setattr(primitive.attributes, f"WEIGHTS_{k}", None)
    return builder.save(out)


def _influences(table: np.ndarray, rig_nodes: list[int], skin_joints: list[int], most: int):
    """(V,K) joint indices into this skin and their weights (K a multiple of 4), the heaviest ``most``, renormalised;
    a rig joint the skin does not list (a made-up root) gives its weight to the others."""
    index = {node: k for k, node in enumerate(skin_joints)}
    usable = np.array([node in index for node in rig_nodes])
    to_skin = np.array([index.get(node, 0) for node in rig_nodes])
    weights = np.where(usable[None], table, 0.0)
    width = -(-min(most, weights.shape[1]) // SET) * SET
    order = np.argsort(-weights, axis=1, kind="stable")[:, :width]
    top = np.take_along_axis(weights, order, axis=1)
    if top.shape[1] < width:
        order = np.pad(order, ((0, 0), (0, width - top.shape[1])))
        top = np.pad(top, ((0, 0), (0, width - top.shape[1])))
    top[:, min(most, width):] = 0.0
    sums = top.sum(axis=1, keepdims=True)
    top = np.divide(top, sums, out=np.zeros_like(top), where=sums > 0)
    top[sums[:, 0] <= 0, 0] = 1.0  # (no usable joint: the first of the skin)
    return np.where(top > 0, to_skin[order], 0).astype(np.uint16), top.astype(np.float32)
