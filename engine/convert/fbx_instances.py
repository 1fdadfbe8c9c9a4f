"""Every instance of an FBX mesh (one geometry hanging from several nodes) as a piece of its own.

An unskinned instance is the mesh again at its own node. A skinned one is drawn as Maya draws an instanced
skinned shape: the first instance's deformed shape, placed by the other node, ``C_k(t) = G_k(t) · G_1(t)^-1``
(``G`` the instances' geometry-to-world). The lab's equation reaches that with a copy of the skin's bones for
the instance, each carried by ``C_k``: bone ``b'`` has world ``C_k · W_b`` and the inverse bind that goes with
it, so ``W_b' · B_b'^-1 · (C_k v) = C_k · W_b · B_b^-1 · v``. The copies are added to the scene as extra nodes
named ``<bone>_<instance node>``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from engine.convert.fbx_scene import FbxMesh, FbxScene
from engine.maths import invert_affine


def expand_instances(scene: FbxScene, meshes: list[FbxMesh]) -> list[FbxMesh]:
    """``meshes`` with one piece per instance; ``scene`` gains the bone copies that skinned instances need."""
    out: list[FbxMesh] = []
    for mesh in meshes:
        out.append(mesh)
        for node, to_world in zip(mesh.instances[1:], mesh.instance_geometry_to_world[1:], strict=True):
            piece = replace(mesh, name=f"{mesh.name}_{scene.node_names[node]}", node=node, geometry_to_world=to_world,
                            instances=[node], instance_geometry_to_world=to_world[None])
            if mesh.clusters:
                bones = _copy_bones(scene, mesh, node, to_world)
                piece.clusters = [replace(c, bone=bones[c.bone]) for c in mesh.clusters]
            out.append(piece)
    return out


def _copy_bones(scene: FbxScene, mesh: FbxMesh, node: int, to_world: np.ndarray) -> dict[int, int]:
    """Copies of the mesh's cluster bones carried by the instance's placement; returns bone → its copy."""
    first = mesh.node
    geometric = invert_affine(scene.node_rest_world[node]) @ to_world  # each instance's own geometric transform
    first_geometric = invert_affine(scene.node_rest_world[first]) @ mesh.geometry_to_world
    between = geometric @ invert_affine(first_geometric)

    def carried(world_of_node: np.ndarray, world_of_first: np.ndarray) -> np.ndarray:  # C_k
        return world_of_node @ between @ invert_affine(world_of_first)

    bones = list(dict.fromkeys(c.bone for c in mesh.clusters))
    copies = {b: len(scene.node_names) + k for k, b in enumerate(bones)}
    suffix = scene.node_names[node] or f"node{node}"
    parents = []
    for b in bones:
        above = scene.node_parents[b]
        while above >= 0 and above not in copies:
            above = scene.node_parents[above]
        parents.append(copies[above] if above >= 0 else -1)
    rest = carried(scene.node_rest_world[node], scene.node_rest_world[first])
    scene.node_names = scene.node_names + [f"{scene.node_names[b]}_{suffix}" for b in bones]
    scene.node_parents = np.concatenate([scene.node_parents, np.array(parents, np.int64)])
    scene.node_is_bone = np.concatenate([scene.node_is_bone, np.ones(len(bones), bool)])
    scene.node_rest_world = np.concatenate([scene.node_rest_world, rest @ scene.node_rest_world[bones]])
    for stack in scene.stacks:
        offset = carried(stack.world[:, node], stack.world[:, first])  # (F,4,4)
        stack.world = np.concatenate([stack.world, offset[:, None] @ stack.world[:, bones]], axis=1)
    return copies
