"""Walk and run cycles whose feet are planted: ankle paths on the ground, legs solved by two-bone IK.

A gait is in place (the root does not travel): while a foot is in stance its ankle slides backwards at a
constant speed on the ground, so a character moved forwards at that speed keeps the foot still in the
world (no foot skate). In swing the ankle arcs forwards. The hips stay unrotated, so each leg is solved in
its own sagittal plane (rotations about x): the thigh and shin angles that put the ankle on its path,
then the foot kept flat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.authoring.skeleton import WORLD, chain

HIP, KNEE, ANKLE = (chain([f"Left{n}"]) [0] for n in ("UpLeg", "Leg", "Foot"))
THIGH = float(np.linalg.norm(KNEE - HIP))
SHIN_REST = KNEE - ANKLE  # the shin's rest vector (knee above ankle), in the y-z plane
SHIN = float(np.linalg.norm(SHIN_REST))
SHIN_REST_ANGLE = float(np.arctan2(-(ANKLE - KNEE)[2], -(ANKLE - KNEE)[1]))  # the rest shin's lean (about x)
HIPS_HEIGHT = float(WORLD[0][1])


@dataclass(frozen=True)
class Gait:
    """One cycle: ``frames`` long; stance for ``stance`` of it, the ankle sweeping ``stride`` cm backwards;
    hips lowered by ``crouch`` and bobbing by ``bob``; swing lifts the ankle ``lift`` cm."""

    frames: int
    stance: float
    stride: float
    crouch: float
    bob: float
    lift: float
    arm_swing: float
    elbow: float

    def speed(self, fps: float) -> float:
        """The body speed (cm/s) at which the stance foot stays still: stride over stance time."""
        return self.stride / (self.stance * self.frames / fps)


WALK = Gait(frames=32, stance=0.6, stride=48.0, crouch=6.0, bob=1.5, lift=9.0, arm_swing=20.0, elbow=12.0)
RUN = Gait(frames=20, stance=0.38, stride=48.0, crouch=9.0, bob=3.0, lift=18.0, arm_swing=40.0, elbow=80.0)


def _smooth(x: float) -> float:
    return x * x * (3 - 2 * x)


def ankle_path(gait: Gait, phase: float) -> tuple[float, float]:
    """The ankle's (forward z, height above its rest) relative to the hip joint's ground point, at ``phase``.

    Stance starts at phase 0 with the foot ahead (+z, the character faces +z) and ends behind."""
    p = phase % 1.0
    half = gait.stride / 2
    if p < gait.stance:
        u = p / gait.stance
        return half - gait.stride * u, 0.0
    u = (p - gait.stance) / (1 - gait.stance)
    return -half + gait.stride * _smooth(u), gait.lift * np.sin(np.pi * u)


def hips_offset(gait: Gait, phase: float) -> float:
    """Hips height offset (cm): lowered by ``crouch``, lowest twice a cycle at mid-stance."""
    return -gait.crouch + gait.bob * np.cos(4 * np.pi * phase)


def leg_angles(gait: Gait, phase: float) -> tuple[float, float, float]:
    """Thigh, knee and foot rotations about x (degrees) that put the ankle on its path; the foot is flat in
    stance and relaxes towards the shin's line in mid-swing (which spares the ankle's skin a sharp fold)."""
    z, lift = ankle_path(gait, phase)
    hip_y = HIP[1] + hips_offset(gait, phase)
    dy, dz = ANKLE[1] + lift - hip_y, ANKLE[2] - HIP[2] + z  # hip → ankle target (dy < 0)
    reach = min(float(np.hypot(dy, dz)), THIGH + SHIN - 1e-3)
    cos_knee = (reach ** 2 - THIGH ** 2 - SHIN ** 2) / (2 * THIGH * SHIN)
    bend = float(np.arccos(np.clip(cos_knee, -1.0, 1.0)))  # 0: straight
    toward = float(np.arctan2(-dz, -dy))  # rotation about x that points the leg at the target
    thigh = toward - float(np.arctan2(SHIN * np.sin(bend), THIGH + SHIN * np.cos(bend)))
    knee = bend - SHIN_REST_ANGLE
    p = phase % 1.0
    swing = (p - gait.stance) / (1 - gait.stance) if p >= gait.stance else -1.0
    flat = 1.0 - 0.7 * np.sin(np.pi * swing) if swing >= 0 else 1.0
    return np.degrees(thigh), np.degrees(knee), -np.degrees(thigh + knee) * flat
