"""The sample character's clips (idle, walk, run, jab, wave), posed by functions of the phase, written as HTR."""

from __future__ import annotations

import numpy as np

from engine.authoring.gait import RUN, WALK, Gait, hips_offset, leg_angles
from engine.authoring.skeleton import INDEX, JOINTS, NAMES, WORLD
from engine.formats.htr import HTRFile
from engine.maths import euler_to_matrix, matrix_to_euler, matrix_to_quat, quat_to_matrix, slerp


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


def locomotion(gait: Gait):
    """A walk or run pose function: planted legs from :mod:`engine.authoring.gait`, arms and spine swinging."""
    def pose(p: float):
        s = np.sin(2 * np.pi * p)
        joints = {}
        for side, offset in (("Left", 0.0), ("Right", 0.5)):
            thigh, knee, foot = leg_angles(gait, p + offset)
            joints.update({f"{side}UpLeg": _rot(x=thigh), f"{side}Leg": _rot(x=knee), f"{side}Foot": _rot(x=foot)})
        # the left leg is in stance first (swinging back), so the left arm swings forwards (-x) with it
        a, e = gait.arm_swing, gait.elbow
        joints.update({"LeftArm": _rot(x=-a * s) @ _rot(z=-72), "RightArm": _rot(x=a * s) @ _rot(z=72),
                       "LeftForeArm": _rot(y=e + 8 * max(0.0, -s)), "RightForeArm": _rot(y=-e - 8 * max(0.0, s)),
                       "Spine": _rot(y=-5 * s, x=gait.crouch * 0.6), "Spine2": _rot(y=7 * s)})
        return joints, (0, hips_offset(gait, p), 0)
    return pose


walk, run = locomotion(WALK), locomotion(RUN)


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
    return quat_to_matrix(slerp(matrix_to_quat(a), matrix_to_quat(b), t))


CLIPS = {"idle": (60, idle), "walk": (WALK.frames, walk), "run": (RUN.frames, run), "jab": (45, jab),
         "wave": (90, wave)}


def build_htr(frames: int, pose, fps: int) -> HTRFile:
    """The HTR of one clip: T-pose base (mm), per-frame local rotations (ZYX degrees), hips offsets."""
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
    header = {"FileType": "htr", "DataType": "HTRS", "FileVersion": "1", "DataFrameRate": str(fps),
              "EulerRotationOrder": "ZYX", "CalibrationUnits": "mm", "RotationUnits": "Degrees",
              "GlobalAxisofGravity": "Y", "BoneLengthAxis": "Y", "ScaleFactor": "1.00"}
    return HTRFile(NAMES, parents, np.round(base, 6) + 0.0, data, np.arange(frames), header)
