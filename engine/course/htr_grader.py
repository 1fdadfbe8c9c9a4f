"""The HTR lab's grader (last week's lab): a segment's frames into local TRS, local matrices, world matrices.

As :mod:`engine.course.skinning_grader` does for the skinning lab: each of ``engine.animation.fk``'s functions on
fixed inputs against the project's own results, wrong answers compared with the usual mistakes, then the whole
skeleton (the sample's clips loaded and posed by the student's code) at a few frames. Rotations are compared as
matrices (a quaternion and its negative are the same turn).
"""

from __future__ import annotations

import re

import numpy as np

from engine.course import skinning_grader
from engine.course.skinning_grader import Check, _answer, _close, _judge, _student, signature_checks

MODULE = "engine.animation.fk"
__all__ = ["reference_data", "run_checks", "make_reference", "load_reference", "signature_checks"]


KEYS = ("base", "frames", "order", "degrees", "to_cm", "trs_t", "trs_r", "trs_s", "local_t", "local_q", "local_s",
        "local", "parents", "world", "skeleton_frames", "clip_names")


def load_reference(path):
    """The handout's stored reference results (a broken file is said to be the handout's)."""
    return skinning_grader.load_reference(path, KEYS, "htr")


def reference_data() -> dict[str, np.ndarray]:
    """Inputs and the project's own results for every check (made by this engine)."""
    from engine.animation import fk
    from engine.maths import euler_to_quat
    from engine.skinning.sample import SAMPLE
    rng = np.random.default_rng(7)
    base, frames = np.zeros((10, 7)), np.zeros((5, 10, 7))  # turned bases (the sample's are not), an XYZ file in mm
    base[:, :3], base[:, 3:6], base[:, 6] = rng.normal(0, 200, (10, 3)), rng.uniform(-90, 90, (10, 3)), 100.0
    frames[..., :3], frames[..., 3:6] = rng.normal(0, 50, (5, 10, 3)), rng.uniform(-60, 60, (5, 10, 3))
    frames[..., 6] = rng.uniform(0.8, 1.2, (5, 10))
    order, degrees, to_cm = "XYZ", True, 0.1
    t, q, s = fk.segment_trs(base, frames, order, degrees, to_cm)
    lt, lq, ls = rng.normal(0, 20, (12, 3)), euler_to_quat(rng.uniform(-180, 180, (12, 3)), "ZYX"), rng.uniform(0.5, 2, 12)
    parents = np.array([-1, 0, 1, 2, 1, 4, 0, 6, 7, -1, 9, 10])
    local = fk.local_matrices(lt, lq, ls)
    data = {"base": base, "frames": frames, "order": np.array(order), "degrees": np.array(degrees),
            "to_cm": np.array(to_cm), "trs_t": t, "trs_r": _matrices(q), "trs_s": s,
            "local_t": lt, "local_q": lq, "local_s": ls, "local": local, "parents": parents,
            "world": fk.world_matrices(local, parents)}
    from engine.animation.clip import AnimationClip
    shots = []
    for clip in range(len(SAMPLE["htr"])):
        skeleton, loaded = AnimationClip.load(SAMPLE["htr"][clip])
        for frame in (0, loaded.num_frames // 2):
            world = fk.world_matrices(fk.local_matrices(loaded.translations[frame], loaded.rotations[frame],
                                                        loaded.scales[frame]), skeleton.parents)
            data[f"skeleton_{clip}_{frame}"] = world[:, :3, 3]
            shots.append((clip, frame))
    data["skeleton_frames"] = np.array(shots)
    data["clip_names"] = np.array([p.stem for p in SAMPLE["htr"]])
    return data


def make_reference(out) -> None:
    np.savez_compressed(out, **reference_data())


def _matrices(q: np.ndarray) -> np.ndarray:
    from engine.maths import quat_to_matrix
    return quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))


def check_segment_trs(student, ref) -> Check:
    check = Check("segment_trs", "5 frames of 10 turned segments, XYZ, mm")
    options = {"order": str(ref["order"]), "degrees": bool(ref["degrees"]), "to_cm": float(ref["to_cm"])}
    from engine.course.sandbox import StudentFailure
    try:
        kind, arrays = student.call("segment_trs", np.array(ref["base"]), np.array(ref["frames"]), module=MODULE,
                                    keywords=options)
    except StudentFailure as exc:
        check.message = str(exc)
        return check
    parts = [arrays.get(f"result_{k}") for k in range(3)]
    if kind != "tuple" or any(p is None for p in parts):
        check.message = f"segment_trs returned {kind}, expected (translation, rotation, scale)"
        return check
    t, q, s = (np.asarray(p, dtype=np.float64) for p in parts)
    if t.shape != ref["trs_t"].shape or q.shape[:-1] != ref["trs_t"].shape[:-1] or q.shape[-1] != 4:
        check.message = f"segment_trs gave shapes {t.shape}, {q.shape}, expected {ref['trs_t'].shape} and (..., 4)"
        return check
    if not (np.isfinite(t).all() and np.isfinite(q).all() and np.isfinite(s).all()):
        check.message = "segment_trs returned NaN or infinity"
        return check
    from engine.maths import euler_to_quat, quat_multiply
    base, frames = ref["base"], ref["frames"]
    order, deg = options["order"], options["degrees"]
    frame_first = quat_multiply(euler_to_quat(frames[..., 3:6], order, deg), euler_to_quat(base[None, :, 3:6], order, deg))
    mistakes_t = {"translations are not in cm: multiply by the unit's factor (mm × 0.1)":
                  base[None, :, :3] + frames[..., :3],
                  "the base translation is missing: a segment's translation is base T + frame T":
                  frames[..., :3] * options["to_cm"]}
    mistakes_r = {"the rotations are multiplied the wrong way round: R(base) · R(frame), base first":
                  _matrices(frame_first),
                  "the base rotation is missing: a segment's rotation is R(base) · R(frame)":
                  _matrices(euler_to_quat(frames[..., 3:6], order, deg))}
    if not _close(t, ref["trs_t"]):
        return _judge(check, t, ref["trs_t"], mistakes_t)
    rotations = _matrices(q)
    if not _close(rotations, ref["trs_r"]):
        return _judge(check, rotations, ref["trs_r"], mistakes_r)
    return _judge(check, s, ref["trs_s"], {"the scale is not the frame's BoneScaleFactor": np.ones_like(ref["trs_s"])})


def check_local_matrices(student, ref) -> Check:
    check = Check("local_matrices", "12 random T, R, S")
    got = _answer(check, student, "local_matrices", ref["local_t"], ref["local_q"], ref["local_s"],
                  expect="(12, 4, 4) matrices", module=MODULE)
    if got is None:
        return check
    from engine.animation.fk import local_matrices
    rotated = local_matrices(np.zeros_like(ref["local_t"]), ref["local_q"], ref["local_s"])
    rotated[:, :3, 3] = np.einsum("kij,kj->ki", rotated[:, :3, :3], ref["local_t"])
    transposed = ref["local"].copy()
    transposed[:, :3, :3] = np.swapaxes(transposed[:, :3, :3], 1, 2)
    mistakes = {"the translation is rotated: T · R · S puts T last (outside), not R · T": rotated,
                "the rotation is transposed (row-vector convention): the engine uses column vectors": transposed}
    return _judge(check, got, ref["local"], mistakes)


def check_world_matrices(student, ref) -> Check:
    check = Check("world_matrices", "12 joints in two trees")
    got = _answer(check, student, "world_matrices", ref["local"], ref["parents"], expect="(12, 4, 4) matrices",
                  module=MODULE)
    if got is None:
        return check
    backwards = np.empty_like(ref["local"])
    for j, p in enumerate(ref["parents"]):
        backwards[j] = ref["local"][j] if p < 0 else ref["local"][j] @ backwards[p]
    mistakes = {"the product is the wrong way round: world = parent's world · local (parent first)": backwards,
                "the parents are left out: world matrices multiply down the hierarchy": ref["local"]}
    return _judge(check, got, ref["world"], mistakes)


def check_skeleton(ref, student) -> list[Check]:
    """The sample's clips, loaded and posed by the student's code, against the project's joint positions."""
    names = [str(n) for n in ref["clip_names"]]
    checks = []
    for clip, frame in ref["skeleton_frames"]:
        check = Check("whole skeleton", f"{names[int(clip)]} frame {frame}")
        checks.append(check)
        got = _answer(check, student, "skeleton", expect="joint positions", frame=(int(clip), int(frame)))
        if got is None:
            piece = re.search(r"\.py (\w+):", check.message)
            if check.message.startswith("not implemented yet") and piece:
                check.message = f"waits for {piece.group(1)}"
            continue
        expected = ref[f"skeleton_{clip}_{frame}"]
        if got.shape != expected.shape:
            check.message = f"{got.shape[0]} joints, expected {expected.shape[0]}"
        elif not _close(got, expected):
            check.message = f"the joints are off by up to {float(np.abs(got - expected).max()):.3g} cm"
        else:
            check.passed = True
    return checks


def run_checks(ref: dict[str, np.ndarray], student=None) -> list[Check]:
    """Every check of the HTR lab on ``student`` (default: this copy's own ``engine.animation.fk``, called here)."""
    if student is None:
        from engine.animation import fk
        student = fk
    student = _student(student)
    return [check_segment_trs(student, ref), check_local_matrices(student, ref), check_world_matrices(student, ref),
            *check_skeleton(ref, student)]
