"""How far one set of skin weights poses a mesh from another's: the vertex distance over a clip, as a share of the
character's height (how automatic weights are judged against an artist's)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.fk import world_matrices
from engine.formats.weights import SkinWeights


@dataclass
class WeightsError:
    """Vertex distances over the posed frames, in % of the height: mean, 95th percentile, largest."""

    mean: float
    p95: float
    max: float
    frames: int

    def line(self) -> str:
        return f"mean {self.mean:.2f}%, p95 {self.p95:.2f}%, max {self.max:.1f}% of the height over {self.frames} frames"


def weight_table(weights: SkinWeights, skeleton: Skeleton, count: int) -> np.ndarray:
    """(V,J) weights of ``count`` vertices by the skeleton's joints (a row of zeros for an unweighted vertex)."""
    table = np.zeros((count, len(skeleton)))
    for joint in weights.joints:
        if joint.name in skeleton:
            np.add.at(table[:, skeleton.index(joint.name)], joint.indices, joint.weights)
    sums = table.sum(axis=1, keepdims=True)
    return np.divide(table, sums, out=np.zeros_like(table), where=sums > 0)


def posed(points: np.ndarray, table: np.ndarray, skeleton: Skeleton, clip: AnimationClip, frame: float) -> np.ndarray:
    """The points linear-blend skinned with ``table`` at ``frame`` of ``clip``; unweighted points stay put."""
    skin = world_matrices(clip.local_matrices(frame, loop=False), skeleton.parents) @ skeleton.inverse_bind
    moved = np.einsum("jab,vb->vja", skin[:, :3], np.c_[points, np.ones(len(points))])
    out = np.einsum("vj,vja->va", table, moved)
    still = table.sum(axis=1) == 0
    out[still] = points[still]
    return out


def weights_error(points: np.ndarray, ours: np.ndarray, theirs: np.ndarray, skeleton: Skeleton,
                  clips: list[AnimationClip], frames: int = 8) -> WeightsError:
    """``ours`` against ``theirs`` ((V,J) tables), posed at ``frames`` frames spread over each clip."""
    height = float(np.ptp(points[:, 1])) or float(np.ptp(points, axis=0).max()) or 1.0
    errors, count = [], 0
    for clip in clips:
        for frame in np.linspace(0, clip.num_frames - 1, min(frames, clip.num_frames)):
            a = posed(points, ours, skeleton, clip, float(frame))
            b = posed(points, theirs, skeleton, clip, float(frame))
            errors.append(np.linalg.norm(a - b, axis=1) / height * 100)
            count += 1
    e = np.concatenate(errors) if errors else np.zeros(1)
    return WeightsError(float(e.mean()), float(np.percentile(e, 95)), float(e.max()), count)
