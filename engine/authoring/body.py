"""The sample character's body: five tubes (torso with head, arms, legs) merged into one mesh, and its weights."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine.authoring.skeleton import NAMES, chain
from engine.authoring.texture import SHIRT, SHOE, SKIN, TROUSERS
from engine.authoring.tubes import Tube, profile, refine, tube_mesh
from engine.formats.obj import Material, OBJMesh, vertex_normals
from engine.formats.weights import JointWeights, SkinWeights


def body_tubes() -> list[Tube]:
    """Torso with neck and head, two arms, two legs: centre lines along the bones, radius profiles, uv bands."""
    tubes = []
    # torso, neck and head: from below the hips to the top of the head
    spine = np.array([[0, 89, 0], *chain(["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End"])])
    path, seg = refine(spine, 2.0)
    y = path[:, 1]
    radius = profile(y, [(89, 13, 8.5), (95, 15.5, 10.5), (105, 15, 10), (117, 15.5, 10.5), (130, 18, 11.5),
                          (140, 19, 11), (146, 10, 8), (148, 6, 6), (153, 6, 6), (156, 8.5, 9.5), (166, 9.5, 10.5),
                          (172, 7.5, 8.5), (175, 3, 3)])
    bones = ["Hips", "Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"]
    v = np.interp(y, [89, 99, 101, 146, 148, 175], [TROUSERS[0] + 0.2, TROUSERS[1], SHIRT[0], SHIRT[1], SKIN[0], SKIN[1]])
    tubes.append(Tube(path, radius, [bones[k] for k in seg[:-1]], v, np.array([0.0, 0.0, -1.0])))
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        arm = chain([f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand", f"{side}HandEnd"])
        arm[0] = arm[0] + [sx * 5, 0, 0]
        path, seg = refine(arm, 2.0)
        x = np.abs(path[:, 0])
        radius = profile(x, [(10, 6.5, 6.5), (17, 5.8, 5.8), (30, 5.0, 5.0), (45, 4.2, 4.2), (60, 3.6, 3.4),
                              (70, 3.0, 2.6), (74, 4.2, 2.2), (82, 3.8, 1.9), (86, 2.0, 1.2)])
        bones = [f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand"]
        v = np.interp(x, [10, 36, 38, 86], [SHIRT[0] + 0.15, SHIRT[1] - 0.02, SKIN[0], SKIN[0] + 0.08])
        tubes.append(Tube(path, radius, [bones[k] for k in seg[:-1]], v, np.array([0.0, 0.0, -1.0]), "Spine2"))
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        leg = chain([f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}ToeBase", f"{side}Toe_End"])
        leg = np.vstack([leg[0] + [0, 6, 0], leg])
        path, seg = refine(leg, 2.0)
        s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        knots = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(leg, axis=0), axis=1))])
        radius = profile(s, [(0, 8.5, 8.5), (knots[1], 8.2, 8.2), (knots[1] + 20, 6.5, 6.5), (knots[2], 5.0, 5.0),
                              (knots[2] + 20, 5.2, 5.5), (knots[3] - 3, 3.8, 4.0), (knots[3], 4.6, 4.8),
                              (knots[4], 4.8, 3.5), (knots[5], 3.0, 2.0)])
        bones = [f"{side}UpLeg", f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}ToeBase"]
        v = np.interp(s, [0, knots[3] - 4, knots[3] - 2, knots[5]], [TROUSERS[1] - 0.05, TROUSERS[0] + 0.01,
                                                                      SHOE[1] - 0.01, SHOE[0] + 0.01])
        tubes.append(Tube(path, radius, [bones[k] for k in seg[:-1]], v, np.array([sx, 0.0, 0.0]), "Hips"))
    return tubes


def build_mesh(name: str, around: int = 24) -> tuple[OBJMesh, dict[str, np.ndarray]]:
    """The merged body mesh (one piece per tube) and per-vertex weights of each joint."""
    positions, uvs, tri_v, tri_t, pieces = [], [], [], [], []
    weights: dict[str, list[np.ndarray]] = {n: [] for n in NAMES}
    nv = nt = ntri = 0
    pieces_names = ["body", "arm_L", "arm_R", "leg_L", "leg_R"]
    for piece, tube in zip(pieces_names, body_tubes(), strict=True):
        p, uv, tv, tt, w = tube_mesh(tube, around if piece == "body" else 16)
        pieces.append((piece, ntri))
        positions.append(p), uvs.append(uv), tri_v.append(tv + nv), tri_t.append(tt + nt)
        for n in NAMES:
            weights[n].append(w.get(n, np.zeros(len(p))))
        nv, nt, ntri = nv + len(p), nt + len(uv), ntri + len(tv)
    positions = np.vstack(positions)
    tri_v, tri_t = np.vstack(tri_v), np.vstack(tri_t)
    normals = vertex_normals(positions, tri_v)
    # GPU corners: (v, vt, vn = v); OBJMesh keeps the distinct triples
    triples = np.stack([tri_v, tri_t, tri_v], -1).reshape(-1, 3)
    unique, inverse = np.unique(triples, axis=0, return_inverse=True)
    mesh = OBJMesh(positions, np.vstack(uvs), normals, unique, inverse.reshape(-1, 3), pieces=pieces,
                   material_ranges=[(f"{name}_skin", 0)],
                   materials={f"{name}_skin": Material(f"{name}_skin", (0.62, 0.62, 0.64), Path(f"{name}.png"))})
    return mesh, {n: np.concatenate(w) for n, w in weights.items()}


def export_weights(per_joint: dict[str, np.ndarray], positions: np.ndarray, name: str,
                   max_influences: int = 4) -> SkinWeights:
    """Keep the 4 heaviest influences, round to Maya's 3 decimals, put the rounding rest on the heaviest."""
    w = np.stack([per_joint[n] for n in NAMES], axis=1)
    order = np.argsort(-w, axis=1, kind="stable")
    w[np.arange(len(w))[:, None], order[:, max_influences:]] = 0.0
    w /= w.sum(1, keepdims=True)
    w = np.round(w, 3)
    heaviest = order[:, 0]
    w[np.arange(len(w)), heaviest] += np.round(1.0 - w.sum(1), 3)
    joints = []
    for j, joint in enumerate(NAMES):
        idx = np.nonzero(w[:, j] > 0)[0]
        joints.append(JointWeights(joint, idx, w[idx, j], layer=j))
    return SkinWeights(joints, points=positions.copy(), shape_name=f"{name}Shape", file_name=f"{name}_weights.xml")
