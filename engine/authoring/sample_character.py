"""The project's sample character, written in exactly the lab's formats.

``python -m engine.authoring.sample_character --out assets/`` writes ``guy.obj`` + ``.mtl`` + ``.png``,
``guy_weights.xml`` (Maya deformerWeights) and the clips ``guy_idle.htr``, ``guy_walk.htr``,
``guy_jab.htr``, ``guy_wave.htr`` (ZYX, mm, Degrees, 30 fps), bound in the T-pose that every clip's
``[BasePosition]`` holds. Deterministic: the same bytes on every run.

The body is made of closed tubes swept along the bones (torso and head, two arms, two legs), each a
smooth generalised cylinder with rounded caps; weights blend neighbouring bones along each tube.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from engine.formats.htr import HTRFile, write_htr
from engine.formats.obj import Material, OBJMesh, vertex_normals, write_obj
from engine.formats.weights import JointWeights, SkinWeights, write_weights
from engine.maths import euler_to_matrix, matrix_to_euler

NAME = "guy"
FPS = 30

# joint, parent, T-pose world position (cm; y up, facing +z, the character's left is +x)
JOINTS: list[tuple[str, str | None, tuple[float, float, float]]] = [
    ("Hips", None, (0, 95, 0)),
    ("Spine", "Hips", (0, 105, 0)),
    ("Spine1", "Spine", (0, 117, 0)),
    ("Spine2", "Spine1", (0, 130, 0)),
    ("Neck", "Spine2", (0, 148, 0)),
    ("Head", "Neck", (0, 156, 0)),
    ("HeadTop_End", "Head", (0, 175, 0)),
]
for side, sx in (("Left", 1.0), ("Right", -1.0)):
    JOINTS += [
        (f"{side}Shoulder", "Spine2", (sx * 5, 142, 0)),
        (f"{side}Arm", f"{side}Shoulder", (sx * 17, 142, 0)),
        (f"{side}ForeArm", f"{side}Arm", (sx * 45, 142, 0)),
        (f"{side}Hand", f"{side}ForeArm", (sx * 70, 142, 0)),
        (f"{side}HandEnd", f"{side}Hand", (sx * 86, 142, 0)),
    ]
for side, sx in (("Left", 1.0), ("Right", -1.0)):
    JOINTS += [
        (f"{side}UpLeg", "Hips", (sx * 9, 91, 0)),
        (f"{side}Leg", f"{side}UpLeg", (sx * 9, 50, 0)),
        (f"{side}Foot", f"{side}Leg", (sx * 9, 8, -1)),
        (f"{side}ToeBase", f"{side}Foot", (sx * 9, 3, 11)),
        (f"{side}Toe_End", f"{side}ToeBase", (sx * 9, 3, 19)),
    ]
NAMES = [j[0] for j in JOINTS]
INDEX = {n: i for i, n in enumerate(NAMES)}
WORLD = np.array([j[2] for j in JOINTS], dtype=float)

# texture bands (v ranges) of the atlas
SHOE, TROUSERS, SHIRT, SKIN = (0.0, 0.12), (0.12, 0.45), (0.45, 0.75), (0.75, 1.0)


@dataclass
class Tube:
    """A closed tube swept along ``path`` (cm) with radii ``(rx, rz)`` per path point, bound to bones."""

    path: np.ndarray          # (P,3) centre line
    radius: np.ndarray        # (P,2) half-widths across (side, front)
    bones: list[str]          # bone driving each path segment (P-1)
    v_band: np.ndarray        # (P,) texture v at each path point
    up_hint: np.ndarray       # a direction that is never along the path: fixes the ring's orientation
    start_bone: str | None = None  # a bone the first ring blends into (tube ends inside the torso)


def _chain(names: list[str]) -> np.ndarray:
    return WORLD[[INDEX[n] for n in names]]


def _refine(points: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` cm along a polyline, and the segment each belongs to."""
    out, seg = [], []
    for k in range(len(points) - 1):
        n = max(int(np.ceil(np.linalg.norm(points[k + 1] - points[k]) / step)), 1)
        for i in range(n):
            out.append(points[k] + (points[k + 1] - points[k]) * i / n)
            seg.append(k)
    out.append(points[-1])
    seg.append(len(points) - 2)
    return np.array(out), np.array(seg)


def _profile(s: np.ndarray, keys: list[tuple[float, float, float]]) -> np.ndarray:
    """Radii (rx, rz) along ``s`` from (s, rx, rz) keys, smoothly interpolated."""
    ks = np.array(keys)
    return np.stack([np.interp(s, ks[:, 0], ks[:, 1]), np.interp(s, ks[:, 0], ks[:, 2])], axis=1)


def body_tubes() -> list[Tube]:
    tubes = []
    # torso, neck and head: from below the hips to the top of the head
    spine = np.array([[0, 89, 0], *_chain(["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End"])])
    path, seg = _refine(spine, 2.0)
    y = path[:, 1]
    radius = _profile(y, [(89, 13, 8.5), (95, 15.5, 10.5), (105, 15, 10), (117, 15.5, 10.5), (130, 18, 11.5),
                          (140, 19, 11), (146, 10, 8), (148, 6, 6), (153, 6, 6), (156, 8.5, 9.5), (166, 9.5, 10.5),
                          (172, 7.5, 8.5), (175, 3, 3)])
    bones = ["Hips", "Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"]
    v = np.interp(y, [89, 99, 101, 146, 148, 175], [TROUSERS[0] + 0.2, TROUSERS[1], SHIRT[0], SHIRT[1], SKIN[0], SKIN[1]])
    tubes.append(Tube(path, radius, [bones[k] for k in seg[:-1]], v, np.array([0.0, 0.0, -1.0])))
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        arm = _chain([f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand", f"{side}HandEnd"])
        arm[0] = arm[0] + [sx * 5, 0, 0]
        path, seg = _refine(arm, 2.0)
        x = np.abs(path[:, 0])
        radius = _profile(x, [(10, 6.5, 6.5), (17, 5.8, 5.8), (30, 5.0, 5.0), (45, 4.2, 4.2), (60, 3.6, 3.4),
                              (70, 3.0, 2.6), (74, 4.2, 2.2), (82, 3.8, 1.9), (86, 2.0, 1.2)])
        bones = [f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand"]
        v = np.interp(x, [10, 36, 38, 86], [SHIRT[0] + 0.15, SHIRT[1] - 0.02, SKIN[0], SKIN[0] + 0.08])
        tubes.append(Tube(path, radius, [bones[k] for k in seg[:-1]], v, np.array([0.0, 0.0, -1.0]), "Spine2"))
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        leg = _chain([f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}ToeBase", f"{side}Toe_End"])
        leg = np.vstack([leg[0] + [0, 6, 0], leg])
        path, seg = _refine(leg, 2.0)
        s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        knots = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(leg, axis=0), axis=1))])
        radius = _profile(s, [(0, 8.5, 8.5), (knots[1], 8.2, 8.2), (knots[1] + 20, 6.5, 6.5), (knots[2], 5.0, 5.0),
                              (knots[2] + 20, 5.2, 5.5), (knots[3] - 3, 3.8, 4.0), (knots[3], 4.6, 4.8),
                              (knots[4], 4.8, 3.5), (knots[5], 3.0, 2.0)])
        bones = [f"{side}UpLeg", f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}ToeBase"]
        v = np.interp(s, [0, knots[3] - 4, knots[3] - 2, knots[5]], [TROUSERS[1] - 0.05, TROUSERS[0] + 0.01,
                                                                      SHOE[1] - 0.01, SHOE[0] + 0.01])
        tubes.append(Tube(path, radius, [bones[k] for k in seg[:-1]], v, np.array([sx, 0.0, 0.0]), "Hips"))
    return tubes


def _frames(path: np.ndarray, hint: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth tangents and two normals per path point (rotation-minimising, seeded by ``hint``)."""
    d = np.diff(path, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tangent = np.vstack([d[0], d[:-1] + d[1:], d[-1]])
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    a = np.zeros_like(path)
    a0 = hint - tangent[0] * (hint @ tangent[0])
    a[0] = a0 / np.linalg.norm(a0)
    for i in range(1, len(path)):  # parallel transport (a few hundred points, once, at authoring time)
        prev = a[i - 1] - tangent[i] * (a[i - 1] @ tangent[i])
        a[i] = prev / np.linalg.norm(prev)
    b = np.cross(tangent, a)
    return tangent, a, b


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def tube_mesh(tube: Tube, around: int, cap_rings: int = 4):
    """Positions, uvs, triangle corners (v, vt) and per-vertex bone weights of one closed tube."""
    tangent, a, b = _frames(tube.path, tube.up_hint)
    theta = np.linspace(0, 2 * np.pi, around, endpoint=False)
    # ring k: centre + rx cos(theta) a + rz sin(theta) b ; theta = 0 faces the hint (the back for vertical
    # parts), so u = 0.5 is the front
    rings_c, rings_r, rings_t, rings_a, rings_b, rings_v, rings_s = [], [], [], [], [], [], []
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(tube.path, axis=0), axis=1))])

    def add(c, r, t, aa, bb, v, ss):
        rings_c.append(c), rings_r.append(r), rings_t.append(t), rings_a.append(aa), rings_b.append(bb)
        rings_v.append(v), rings_s.append(ss)

    for k in range(cap_rings, 0, -1):  # start cap: shrinking rings behind the first point
        phi = np.pi / 2 * k / (cap_rings + 1)
        r0 = tube.radius[0]
        add(tube.path[0] - tangent[0] * np.sin(phi) * r0.min(), r0 * np.cos(phi), tangent[0], a[0], b[0],
            tube.v_band[0], s[0])
    for i in range(len(tube.path)):
        add(tube.path[i], tube.radius[i], tangent[i], a[i], b[i], tube.v_band[i], s[i])
    for k in range(1, cap_rings + 1):  # end cap
        phi = np.pi / 2 * k / (cap_rings + 1)
        r1 = tube.radius[-1]
        add(tube.path[-1] + tangent[-1] * np.sin(phi) * r1.min(), r1 * np.cos(phi), tangent[-1], a[-1], b[-1],
            tube.v_band[-1], s[-1])
    c, r = np.array(rings_c), np.array(rings_r)
    aa, bb = np.array(rings_a), np.array(rings_b)
    n_rings = len(c)
    ring_pos = (c[:, None, :] + r[:, None, :1] * np.cos(theta)[None, :, None] * aa[:, None, :]
                + r[:, None, 1:] * np.sin(theta)[None, :, None] * bb[:, None, :])
    start_pole = c[0] - rings_t[0] * tube.radius[0].min() * (1 - np.sin(np.pi / 2 * cap_rings / (cap_rings + 1)))
    end_pole = c[-1] + rings_t[-1] * tube.radius[-1].min() * (1 - np.sin(np.pi / 2 * cap_rings / (cap_rings + 1)))
    positions = np.vstack([ring_pos.reshape(-1, 3), start_pole, end_pole])
    # uvs: one extra column closes the seam (u = 1 has its own vt on the same v)
    u = np.linspace(0, 1, around + 1)
    v = np.array(rings_v)
    uvs = np.vstack([np.stack(np.broadcast_arrays(u[None, :], v[:, None]), -1).reshape(-1, 2),
                     [[0.5, v[0]], [0.5, v[-1]]]])
    vid = np.arange(n_rings * around).reshape(n_rings, around)
    vid = np.hstack([vid, vid[:, :1]])  # seam column reuses the v, not the vt
    tid = np.arange(n_rings * (around + 1)).reshape(n_rings, around + 1)
    q00, q01, q10, q11 = (slice(None, -1), slice(None, -1)), (slice(None, -1), slice(1, None)), \
        (slice(1, None), slice(None, -1)), (slice(1, None), slice(1, None))
    quads_v = np.stack([vid[q00], vid[q10], vid[q11], vid[q01]], -1).reshape(-1, 4)
    quads_t = np.stack([tid[q00], tid[q10], tid[q11], tid[q01]], -1).reshape(-1, 4)
    tri_v = np.vstack([quads_v[:, [0, 1, 2]], quads_v[:, [0, 2, 3]]])
    tri_t = np.vstack([quads_t[:, [0, 1, 2]], quads_t[:, [0, 2, 3]]])
    sp, ep = n_rings * around, n_rings * around + 1
    spt, ept = n_rings * (around + 1), n_rings * (around + 1) + 1
    k = np.arange(around)
    cap_v = np.vstack([np.stack([np.full(around, sp), vid[0, k + 1], vid[0, k]], 1),
                       np.stack([np.full(around, ep), vid[-1, k], vid[-1, k + 1]], 1)])
    cap_t = np.vstack([np.stack([np.full(around, spt), tid[0, k + 1], tid[0, k]], 1),
                       np.stack([np.full(around, ept), tid[-1, k], tid[-1, k + 1]], 1)])
    tri_v, tri_t = np.vstack([tri_v, cap_v]), np.vstack([tri_t, cap_t])
    # orientation: make the triangles face outwards (normal away from the centre line)
    p = positions[tri_v]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    if np.mean(np.sum(nrm * (p.mean(1) - positions.mean(0)), axis=1)) < 0:
        tri_v, tri_t = tri_v[:, ::-1], tri_t[:, ::-1]
    ring_s = np.concatenate([np.repeat(np.array(rings_s), around), [rings_s[0], rings_s[-1]]])
    return positions, uvs, tri_v, tri_t, _tube_weights(tube, s, ring_s)


def _tube_weights(tube: Tube, s_points: np.ndarray, s: np.ndarray) -> dict[str, np.ndarray]:
    """Per-vertex weights by arc length: each bone owns its segment; neighbours blend across each joint."""
    knots, bones = [0.0], [tube.bones[0]]
    for i, bone in enumerate(tube.bones[1:], 1):
        if bone != bones[-1]:
            knots.append(s_points[i])
            bones.append(bone)
    weights = {bone: np.zeros(len(s)) for bone in bones}
    owner = np.searchsorted(np.array(knots), s, side="right") - 1
    for k, bone in enumerate(bones):
        weights[bone][owner == k] = 1.0
    blend = 3.0  # cm either side of a joint
    for k in range(1, len(bones)):
        t = _smoothstep((s - (knots[k] - blend)) / (2 * blend))
        zone = np.abs(s - knots[k]) < blend
        weights[bones[k - 1]][zone] = 1 - t[zone]
        weights[bones[k]][zone] = t[zone]
    if tube.start_bone is not None:  # the root end of a limb sinks into the torso: blend into its bone
        t = _smoothstep(s / 6.0)
        for bone in bones:
            weights[bone] *= t
        weights[tube.start_bone] = weights.get(tube.start_bone, np.zeros(len(s))) + (1 - t)
    return weights


def build_mesh(around: int = 24) -> tuple[OBJMesh, dict[str, np.ndarray]]:
    """The merged body mesh (one piece per tube) and per-vertex weights of each joint."""
    positions, uvs, tri_v, tri_t, pieces = [], [], [], [], []
    weights: dict[str, list[np.ndarray]] = {n: [] for n in NAMES}
    nv = nt = ntri = 0
    names = ["body", "arm_L", "arm_R", "leg_L", "leg_R"]
    for name, tube in zip(names, body_tubes(), strict=True):
        p, uv, tv, tt, w = tube_mesh(tube, around if name == "body" else 16)
        pieces.append((name, ntri))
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
                   material_ranges=[("guy_skin", 0)], materials={"guy_skin": Material("guy_skin", (1, 1, 1),
                                                                                      Path(f"{NAME}.png"))})
    return mesh, {n: np.concatenate(w) for n, w in weights.items()}


def export_weights(per_joint: dict[str, np.ndarray], positions: np.ndarray, max_influences: int = 4) -> SkinWeights:
    """Keep the 4 heaviest influences, round to Maya's 3 decimals, put the rounding rest on the heaviest."""
    w = np.stack([per_joint[n] for n in NAMES], axis=1)
    order = np.argsort(-w, axis=1, kind="stable")
    w[np.arange(len(w))[:, None], order[:, max_influences:]] = 0.0
    w /= w.sum(1, keepdims=True)
    w = np.round(w, 3)
    heaviest = order[:, 0]
    w[np.arange(len(w)), heaviest] += np.round(1.0 - w.sum(1), 3)
    joints = []
    for j, name in enumerate(NAMES):
        idx = np.nonzero(w[:, j] > 0)[0]
        joints.append(JointWeights(name, idx, w[idx, j], layer=j))
    return SkinWeights(joints, points=positions.copy(), shape_name=f"{NAME}Shape", file_name=f"{NAME}_weights.xml")


# -- animation --------------------------------------------------------------------------------------------

def _rot(x=0.0, y=0.0, z=0.0) -> np.ndarray:
    return euler_to_matrix([x, y, z], "ZYX")


def _clip(frames: int, pose) -> tuple[np.ndarray, np.ndarray]:
    """Local rotation matrices (F,J,3,3) and root offsets (F,3) from ``pose(phase) -> ({joint: R}, offset)``."""
    rotations = np.tile(np.eye(3), (frames, len(NAMES), 1, 1))
    offsets = np.zeros((frames, 3))
    for f in range(frames):
        joints, offset = pose(f / frames)
        for name, r in joints.items():
            rotations[f, INDEX[name]] = r
        offsets[f] = offset
    return rotations, offsets


def idle(p: float):
    b = np.sin(2 * np.pi * p)
    return {"Spine1": _rot(x=-1.5 * b), "Spine2": _rot(x=-2.0 * b), "Neck": _rot(x=1.5 * b),
            "LeftArm": _rot(z=-72 + 2 * b), "RightArm": _rot(z=72 - 2 * b),
            "LeftForeArm": _rot(y=8), "RightForeArm": _rot(y=-8),
            "LeftShoulder": _rot(z=1.5 * b), "RightShoulder": _rot(z=-1.5 * b)}, (0, 0.4 * b, 0)


def walk(p: float):
    s, c = np.sin(2 * np.pi * p), np.cos(2 * np.pi * p)
    knee_l = 30 * max(0.0, np.sin(2 * np.pi * p + 1.2)) + 4
    knee_r = 30 * max(0.0, np.sin(2 * np.pi * p + 1.2 + np.pi)) + 4
    return {"LeftUpLeg": _rot(x=-24 * s), "RightUpLeg": _rot(x=24 * s),
            "LeftLeg": _rot(x=knee_l), "RightLeg": _rot(x=knee_r),
            "LeftFoot": _rot(x=-8 * s), "RightFoot": _rot(x=8 * s),
            "LeftArm": _rot(x=20 * s) @ _rot(z=-72), "RightArm": _rot(x=-20 * s) @ _rot(z=72),
            "LeftForeArm": _rot(y=12 + 8 * max(0.0, s)), "RightForeArm": _rot(y=-12 - 8 * max(0.0, -s)),
            "Spine": _rot(y=5 * s), "Spine2": _rot(y=-7 * s), "Hips": _rot(z=2 * s)}, (0, 1.5 * abs(c) - 1.5, 0)


def _ease(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3 - 2 * x)


def jab(p: float):
    t = p * 1.5  # seconds
    out = _ease((t - 0.35) / 0.15) * (1 - _ease((t - 0.75) / 0.3))  # 0 guard .. 1 extended
    guard_arm_r, guard_fore_r = _rot(y=90) @ _rot(z=50), _rot(z=-110)
    reach_arm_r, reach_fore_r = _rot(y=88) @ _rot(z=-4), _rot(z=-6)
    arm_r = _blend(guard_arm_r, reach_arm_r, out)
    fore_r = _blend(guard_fore_r, reach_fore_r, out)
    return {"RightArm": arm_r, "RightForeArm": fore_r,
            "LeftArm": _rot(y=-80) @ _rot(z=-55), "LeftForeArm": _rot(z=115),
            "Spine1": _rot(y=-6 * out), "Spine2": _rot(y=-14 * out, x=6),
            "LeftUpLeg": _rot(x=-15, z=4), "RightUpLeg": _rot(x=10, z=-4), "LeftLeg": _rot(x=18), "RightLeg": _rot(x=12),
            "LeftFoot": _rot(x=-3), "RightFoot": _rot(x=-2)}, (0, -2.0, 3.0 * out)


def wave(p: float):
    s = np.sin(2 * np.pi * p * 3)  # three waves a clip
    raise_up = _ease(p * 6) * (1 - _ease((p - 0.85) * 6.6))
    arm = _blend(_rot(z=72), _rot(z=-40), raise_up)
    fore = _blend(_rot(y=-8), _rot(z=-60 + 25 * s), raise_up)
    return {"RightArm": arm, "RightForeArm": fore, "RightHand": _rot(z=-10 * s * raise_up),
            "LeftArm": _rot(z=-72), "LeftForeArm": _rot(y=8), "Head": _rot(z=4 * raise_up, y=-8 * raise_up)}, (0, 0, 0)


def _blend(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    from engine.maths import matrix_to_quat, quat_to_matrix, slerp
    return quat_to_matrix(slerp(matrix_to_quat(a), matrix_to_quat(b), t))


CLIPS = {"idle": (60, idle), "walk": (32, walk), "jab": (45, jab), "wave": (90, wave)}


def build_htr(frames: int, pose) -> HTRFile:
    parents = [j[1] for j in JOINTS]
    base = np.zeros((len(NAMES), 7))
    for i, (_, parent, pos) in enumerate(JOINTS):
        offset = np.array(pos) - (WORLD[INDEX[parent]] if parent else 0)
        base[i, :3] = offset * 10.0  # mm
        base[i, 6] = np.linalg.norm(offset) * 10.0
    rotations, offsets = _clip(frames, pose)
    data = np.zeros((len(NAMES), frames, 7))
    data[..., 3:6] = np.swapaxes(matrix_to_euler(rotations, "ZYX"), 0, 1)
    data[INDEX["Hips"], :, :3] = offsets * 10.0
    data[..., 6] = 1.0
    data = np.round(data, 6) + 0.0  # no "-0.000000" in the file
    header = {"FileType": "htr", "DataType": "HTRS", "FileVersion": "1", "DataFrameRate": str(FPS),
              "EulerRotationOrder": "ZYX", "CalibrationUnits": "mm", "RotationUnits": "Degrees",
              "GlobalAxisofGravity": "Y", "BoneLengthAxis": "Y", "ScaleFactor": "1.00"}
    return HTRFile(NAMES, parents, np.round(base, 6) + 0.0, data, np.arange(frames), header)


def draw_texture(size: int = 512) -> Image.Image:
    """The atlas: shoes, trousers, shirt and skin bands (v up), a face on the head's front."""
    img = Image.new("RGB", (size, size))
    d = ImageDraw.Draw(img)

    def band(v_range, colour):
        top, bottom = int((1 - v_range[1]) * size), int((1 - v_range[0]) * size)
        d.rectangle([0, top, size, bottom], fill=colour)
        return top, bottom

    band(SHOE, (60, 38, 24))
    t, b = band(TROUSERS, (44, 72, 140))
    for x in range(0, size, 16):
        d.line([x, t, x, b], fill=(38, 62, 122))
    t, b = band(SHIRT, (196, 48, 44))
    for y in range(t + 10, b, 24):
        d.rectangle([0, y, size, y + 5], fill=(230, 200, 60))
    band(SKIN, (236, 188, 150))
    # the torso tube maps y 148..175 cm (neck to crown) to v 0.75..1.0; its front (+z) is u = 0.5
    def at(u, y_cm):
        return int(u * size), int((1 - (SKIN[0] + (y_cm - 148) / 27 * (SKIN[1] - SKIN[0]))) * size)

    hair = (70, 44, 26)
    d.rectangle([0, at(0, 175.5)[1], size, at(0, 171)[1]], fill=hair)
    d.rectangle([0, at(0, 175.5)[1], int(0.32 * size), at(0, 163)[1]], fill=hair)
    d.rectangle([int(0.68 * size), at(0, 175.5)[1], size, at(0, 163)[1]], fill=hair)
    for u in (0.46, 0.54):
        x, y = at(u, 166.5)
        d.ellipse([x - 8, y - 6, x + 8, y + 6], fill=(255, 255, 255))
        d.ellipse([x - 4, y - 4, x + 4, y + 4], fill=(40, 30, 70))
    x0, y0 = at(0.47, 160.5)
    x1, y1 = at(0.53, 159.5)
    d.rectangle([x0, y0, x1, y1], fill=(160, 50, 50))
    return img


def write_character(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    mesh, per_joint = build_mesh()
    weights = export_weights(per_joint, mesh.positions)
    obj = out / f"{NAME}.obj"
    write_obj(mesh, obj, header=f"{NAME}: the skinning engine's sample character (units: centimeter)")
    write_weights(weights, out / f"{NAME}_weights.xml")
    draw_texture().save(out / f"{NAME}.png", optimize=False)
    written = [obj, obj.with_suffix(".mtl"), out / f"{NAME}.png", out / f"{NAME}_weights.xml"]
    for clip, (frames, pose) in CLIPS.items():
        path = out / f"{NAME}_{clip}.htr"
        write_htr(build_htr(frames, pose), path)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("assets"))
    args = parser.parse_args(argv)
    for path in write_character(args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
