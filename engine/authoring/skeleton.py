"""The sample character's skeleton: Mixamo joint names, parents and T-pose positions (cm, y up, facing +z)."""

from __future__ import annotations

import numpy as np

# joint, parent, T-pose world position (cm; the character's left is +x)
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


def chain(names: list[str]) -> np.ndarray:
    """T-pose positions of the named joints."""
    return WORLD[[INDEX[n] for n in names]]
