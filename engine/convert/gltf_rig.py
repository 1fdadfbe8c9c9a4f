"""The skeleton of a glTF, as the lab's HTR sees it: joints, their HTR parents, bind pose and clip tracks.

Joint j's bind world transform is ``A_j = inverse(IBM_j)``. HTR base poses carry no scale, so ``A_j`` is
split (polar decomposition) into a rigid ``B_j`` and a symmetric stretch ``K_j``, ``A_j = B_j · K_j``; at time t
the joint's world transform is ``W_j = G_j · K_j^-1`` (``G_j`` the file's joint world transform), which makes the
lab's equation ``W_j · B_j^-1 · v`` equal the file's ``G_j · IBM_j · v``. Each joint's HTR parent is its nearest
joint ancestor; nodes in between, and above the skeleton, are folded into the local transforms
``W_parent^-1 · W_j``.

Those local transforms are exact as :class:`~engine.animation.clip.AnimationClip` tracks with a stretch
(:func:`exact_clip`: what ``--fbx``/``--gltf`` play). An HTR holds one scale per joint and frame, so
:func:`clip_htr` keeps the mean of a non-uniform scale and drops shear; ``convert`` measures what that costs.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
import pygltflib

from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.htr_export import clip_to_htr
from engine.convert import gltf_reader as gr
from engine.errors import FormatError, listed
from engine.formats.htr import HTRFile
from engine.maths import (
    compose,
    decompose,
    invert_affine,
    polar,
    unpack_stretch,
)

M_TO_CM = 100.0


def to_cm(m: np.ndarray) -> np.ndarray:
    """A transform in centimetres: conjugating by a uniform scale only scales the translation."""
    m = np.array(m, dtype=np.float64)
    m[..., :3, 3] *= M_TO_CM
    return m


RESERVED = {"global", "header", "segmentnames&hierarchy", "baseposition", "endoffile"}  # HTR's own words


def safe_name(name: str, used: set[str]) -> str:
    """An HTR-safe name, unique whatever the case (HTR sections are found by name, case aside): no white space or
    brackets, not starting with ``#``, not one of the format's own words (GLOBAL, the section names)."""
    base = re.sub(r"[\s\[\]]+", "_", name.strip()).lstrip("#") or "joint"
    if base.lower() in RESERVED:
        base = base + "_"
    out, k = base, 1
    while out.lower() in used:
        k += 1
        out = f"{base}_{k}"
    used.add(out.lower())
    return out


@dataclass
class Rig:
    """Joints in HTR order (parents first): glTF node per joint (-1: a made-up root), names, parents, bind."""

    nodes: list[int]
    names: list[str]
    parents: np.ndarray
    bind: np.ndarray            # A_j, (J,4,4) cm
    stretch: np.ndarray         # K_j, (J,3,3) the bind's scale/shear (identity for most rigs)
    base_t: np.ndarray          # HTR [BasePosition] translation (cm) and rotation of each joint
    base_q: np.ndarray
    notes: list[str] = field(default_factory=list)

    def index(self, node: int) -> int:
        return self.nodes.index(node)

    def joint_ancestor(self, parent_of: np.ndarray, node: int) -> int:
        """The rig index of the nearest joint strictly above ``node``, or -1."""
        p = parent_of[node] if node >= 0 else -1
        while p >= 0 and p not in self.nodes:
            p = parent_of[p]
        return self.nodes.index(p) if p >= 0 else -1


def build_rig(gltf: pygltflib.GLTF2, skinned_nodes: list[int], path) -> Rig:
    """The union of the skins' joints of ``skinned_nodes`` (one made-up root joint when there are none)."""
    nodes: list[int] = []
    ibm: dict[int, np.ndarray] = {}
    for skin_index in sorted({gltf.nodes[i].skin for i in skinned_nodes}):
        skin = gltf.skins[skin_index]
        mats = (gr.accessor(gltf, skin.inverseBindMatrices, "inverseBindMatrices").reshape(-1, 4, 4).transpose(0, 2, 1)
                if skin.inverseBindMatrices is not None else np.tile(np.eye(4), (len(skin.joints), 1, 1)))
        mats = mats[:len(skin.joints)]
        singular = np.abs(np.linalg.det(mats[:, :3, :3])) < 1e-12
        if singular.any():
            raise FormatError(path, f"skins[{skin_index}] inverseBindMatrices", f"the inverse bind matrix of joint "
                              f"node {skin.joints[int(np.argmax(singular))]} is singular (it cannot be inverted)")
        for node, m in zip(skin.joints, mats, strict=True):
            if node in ibm:
                if not np.allclose(ibm[node], m, atol=1e-5):
                    raise FormatError(path, f"skin {skin_index}", f"joint node {node} has two different inverse bind "
                                      "matrices in two skins; merge the skins first")
                continue
            ibm[node] = m
            nodes.append(node)
    names = [gltf.nodes[n].name or f"joint{n}" for n in range(len(gltf.nodes))]
    return rig_from_joints(nodes, ibm, gr.parents(gltf), names)


def rig_from_joints(nodes: list[int], ibm: dict[int, np.ndarray], parent_of: np.ndarray, node_names: list[str]) -> Rig:
    """The rig of joint nodes (indices into a node tree with ``parent_of``) and their inverse bind matrices
    (metres): HTR parents by nearest joint ancestor, parents first, safe names, bind pose split into a rigid
    part and a uniform scale. No joints: one made-up root joint."""
    if not nodes:
        nodes, ibm = [-1], {-1: np.eye(4)}
    rig = Rig(nodes, [], np.zeros(0, np.int64), np.zeros((0, 4, 4)), np.zeros((0, 3, 3)), np.zeros((0, 3)),
              np.zeros((0, 4)))
    parents = np.array([rig.joint_ancestor(parent_of, n) for n in nodes])
    order = gr.topological(parents)  # parents before children, as the HTR lists them
    remap = {old: new for new, old in enumerate(order)}
    rig.nodes = [nodes[k] for k in order]
    rig.parents = np.array([remap[parents[k]] if parents[k] >= 0 else -1 for k in order])
    used: set[str] = set()
    rig.names = [safe_name(node_names[n], used) if n >= 0 else "Root" for n in rig.nodes]
    renamed = [f"{node_names[n]!r} → {new!r}" for n, new in zip(rig.nodes, rig.names, strict=True)
               if n >= 0 and node_names[n] != new]
    if renamed:
        rig.notes.append(f"{len(renamed)} joint names an HTR cannot hold (white space, brackets, its own words, or "
                         f"the same name twice) were renamed: {listed(renamed, 6)}")
    rig.bind = np.array([invert_affine(to_cm(ibm[n])) for n in rig.nodes])
    t, q, stretch = polar(rig.bind)
    rig.stretch = unpack_stretch(stretch)
    rigid = compose(t, q, 1.0)  # B_j
    base = np.array([rigid[j] if p < 0 else invert_affine(rigid[p]) @ rigid[j] for j, p in enumerate(rig.parents)])
    rig.base_t, rig.base_q, _ = decompose(base)
    return rig


def rig_locals(rig: Rig, joint_world: np.ndarray, name: str, path=None) -> np.ndarray:
    """(F,J,4,4) local transforms ``W_parent^-1 · W_j`` (cm) of joint world transforms (F,J,4,4, metres)."""
    g = to_cm(joint_world)
    flat = np.abs(np.linalg.det(g[..., :3, :3])) < 1e-12
    if flat.any():
        frame, joint = (int(x[0]) for x in np.nonzero(flat))
        raise FormatError(path, f"animation {name!r}", f"joint {rig.names[joint]!r} is scaled to nothing at frame "
                          f"{frame}; a joint needs a scale above 0")
    unbind = np.tile(np.eye(4), (len(rig.nodes), 1, 1))
    unbind[:, :3, :3] = np.linalg.inv(rig.stretch)
    w = g @ unbind[None]  # W_j = G_j · K_j^-1
    local = w.copy()
    for j, p in enumerate(rig.parents):
        if p >= 0:
            local[:, j] = invert_affine(w[:, p]) @ w[:, j]
    return local


def rig_skeleton(rig: Rig) -> Skeleton:
    """The rig's skeleton with its exact bind pose (what an HTR of it holds, before rounding to text)."""
    return Skeleton(list(rig.names), rig.parents.copy(), compose(rig.base_t, rig.base_q, 1.0))


def exact_clip(rig: Rig, joint_world: np.ndarray, fps: float, name: str, path=None) -> AnimationClip:
    """The clip of joint world transforms (F,J,4,4, metres) with every joint's local scale and shear kept."""
    t, q, stretch = polar(rig_locals(rig, joint_world, name, path))
    return AnimationClip(name, fps, t, q, stretch[..., :3].mean(axis=-1), list(rig.names), stretch)


def clip_htr(rig: Rig, joint_world: np.ndarray, fps: float, name: str, path=None) -> HTRFile:
    """An HTR of the rig for joint world transforms ``joint_world`` (F,J,4,4, metres) sampled at ``fps``: one
    scale per joint and frame (the mean of a non-uniform one)."""
    lt, lq, ls = decompose(rig_locals(rig, joint_world, name, path))
    return clip_to_htr(rig_skeleton(rig), AnimationClip(name, fps, lt, lq, ls.mean(axis=2), list(rig.names)))
