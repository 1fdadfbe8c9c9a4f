"""How far the lab's files that ``convert`` wrote are from the file's own pose, over every frame of every clip.

An HTR holds one scale per joint and frame and no shear, and its numbers are text: a file whose joints
scale unevenly, or inherit scale their own way (FBX ``InheritType``, Maya's segment scale compensate),
cannot be written exactly. :func:`measure` poses the written files (read back from disk) and the exact
clips side by side at every frame and reports the worst vertex, in cm and as a share of the height, with
the joints whose vertices are off. Above :data:`WARN_SHARE` of the height that is a warning pointing at the
direct path (``--fbx``/``--gltf``), which plays the exact clips.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.convert.converted import ConvertedCharacter
from engine.errors import listed

WARN_SHARE = 1e-3


@dataclass
class Approximation:
    """The worst vertex error (cm), its share of the mesh's height, where it is, and the joints that carry it."""

    worst_cm: float
    share: float
    clip: str
    frame: int
    joints: list[str]
    frames: int

    def line(self, flag: str) -> str:
        """One line: a note when the files are as good as exact, a warning naming ``flag`` when they are not."""
        where = f"at frame {self.frame} of {self.clip!r}" + (f", on {listed(self.joints, 4)}" if self.joints else "")
        if self.share <= WARN_SHARE:
            return (f"the written files pose within {self.worst_cm:.2g} cm ({self.share:.1e} of the height) of the "
                    f"file's own pose over all {self.frames} frames")
        return (f"warning: the lab's HTR cannot hold this file's joint scale: the written files pose up to "
                f"{self.worst_cm:.3g} cm ({self.share:.1e} of the height) off the file's own pose, {where}; "
                f"{flag} plays the file exactly (pose, game view)")


def measure(character: ConvertedCharacter, written_files: dict[str, object]) -> Approximation | None:
    """Pose the HTR files as written (read back: file name → :class:`HTRFile`) and the character's exact clips at
    every frame; None when there is nothing to compare (no mesh, or no exact clips)."""
    from engine.skinning import SkinnedGameObject

    if character.mesh is None or character.skeleton is None or not character.exact:
        return None
    names = list(character.exact)
    htrs = [written_files[f"{character.name}_{name}.htr"] for name in names]
    with warnings.catch_warnings():  # what the weights lack, the converter's notes have said already
        warnings.simplefilter("ignore")
        written = SkinnedGameObject.from_data(character.mesh, character.weights, Skeleton.from_htr(htrs[0]),
                                              [AnimationClip.from_htr(h, n) for h, n in zip(htrs, names, strict=True)])
    exact = SkinnedGameObject.instance(replace(written.data, skeleton=character.skeleton, clips=[
        c.reordered(character.skeleton.names) for c in character.exact.values()]))
    height = float(np.ptp(character.mesh.positions, axis=0).max()) or 1.0

    def errors(k: int, frame: int) -> np.ndarray:
        return np.linalg.norm(_skinned(written, k, frame) - _skinned(exact, k, frame), axis=1)

    worst, clip, at = -1.0, 0, 0
    frames = 0
    for k in range(len(names)):
        for frame in range(len(htrs[k].frame_numbers)):
            error = float(errors(k, frame).max())
            frames += 1
            if error > worst:
                worst, clip, at = error, k, frame
    off = errors(clip, at) > max(WARN_SHARE * height, 0.5 * worst)  # the vertices that make the error
    heaviest = np.bincount(written.data.joints[off, 0], minlength=len(written.skeleton) + 1)[: len(written.skeleton)]
    joints = [written.skeleton.names[j] for j in np.argsort(-heaviest, kind="stable") if heaviest[j] > 0]
    return Approximation(max(worst, 0.0), max(worst, 0.0) / height, names[clip], at, joints, frames)


def _skinned(character, clip: int, frame: int) -> np.ndarray:
    """The character's skinned positions (per GPU vertex) at a whole frame of a clip, by the lab's tree path (plain
    numpy: a file converted once does not wait for the palette blend to compile)."""
    if character.animator.clip_index != clip:
        character.animator.set_clip(clip)
    character.animator.seek(frame)
    character.skinning_path = "tree"
    character.draw()
    return character.vertices[:, :3].astype(np.float64)
