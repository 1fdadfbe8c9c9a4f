"""The skinning lab's grader: the student's four functions against reference results, mistakes named.

Each check runs one of ``engine.skinning.equation``'s lab functions on stored inputs and compares with the
project's own results (``lab_reference.npz``, written with the handout). A wrong answer is compared with
the usual mistakes, computed here from the same inputs, so the message says what went wrong. The whole
character is checked too: the sample's vertices through the tree path at several frames of its clips.

``python -m engine.course.skinning_grader [--json] [DIR]`` grades the copy in DIR (default: here).
"""

from __future__ import annotations

import json
import re
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

TOLERANCE = 1e-4
SIGNATURE = re.compile(r"#.*name\s*:.*\S", re.I), re.compile(r"#.*student\s*(number|no\.?|id)\s*:.*\S", re.I)


@dataclass
class Check:
    piece: str
    case: str
    passed: bool = False
    message: str = ""


def rigid(rng, count: int, scale: float | None = None) -> np.ndarray:
    """Random joint matrices (rotation, translation, and a uniform scale if given)."""
    from engine.maths import compose, euler_to_quat
    s = 1.0 if scale is None else np.full(count, scale)
    return compose(rng.normal(0, 20, (count, 3)), euler_to_quat(rng.uniform(-180, 180, (count, 3)), "ZYX"), s)


def make_reference(out: Path) -> None:
    """Inputs and the project's own results for every check, written to ``out`` (an .npz)."""
    from engine.skinning import equation
    from engine.skinning.sample import load_sample
    rng = np.random.default_rng(2024)
    world, bind = rigid(rng, 6), rigid(rng, 6)
    skins = rigid(rng, 6, scale=1.7)
    weights = rng.uniform(0.1, 0.9, 40).astype(np.float32)
    v, n = rng.normal(0, 10, (40, 3)), rng.normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    rows = np.hstack([v * weights[:, None], weights[:, None], n * weights[:, None]]).astype(np.float32)
    terms = np.zeros((6, 40, 6), np.float32)
    for k in range(6):
        equation.joint_term(skins[k, :3].astype(np.float32), equation.normal_matrix(skins[k]).astype(np.float32),
                            rows, terms[k])
    raw = rng.normal(0, 3, (40, 3)).astype(np.float32)
    raw[3] = 0.0
    data = {"world": world, "bind": bind, "skinning_matrix": np.array([equation.skinning_matrix(w, b)
                                                                         for w, b in zip(world, bind, strict=True)]),
            "skins": skins, "normal_matrix": equation.normal_matrix(skins), "rows": rows, "joint_term": terms,
            "raw": raw, "normalize_rows": equation.normalize_rows(raw.copy())}
    frames = []
    character = load_sample()
    character.lab_functions, character.skinning_path, character.skinning_method = True, "tree", "linear"
    for clip in range(len(character.clips)):
        character.set_clip(clip)
        for frame in (0, character.clip.num_frames // 3):
            frames.append((clip, frame))
            character.playback.seek_frame(frame)
            character.apply_pose()
            character.draw()
            data[f"character_{clip}_{frame}"] = character.vertices[:, :6].copy()
    data["character_frames"] = np.array(frames)
    np.savez_compressed(out, **data)


def load_reference(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _call(check: Check, function, *args):
    """``function(*args)``, or None with the check failed and a message for what it raised."""
    try:
        return function(*args)
    except NotImplementedError as exc:
        check.message = f"not implemented yet: {exc}"
    except Exception as exc:  # noqa: BLE001 - the student's code may raise anything: report it
        check.message = f"raised {type(exc).__name__}: {exc}"
    return None


def _close(a, b) -> bool:
    a = np.asarray(a, dtype=np.float64)
    return a.shape == np.shape(b) and bool(np.allclose(a, b, atol=TOLERANCE * max(1.0, float(np.abs(b).max()))))


def check_skinning_matrix(equation, ref) -> Check:
    check = Check("skinning_matrix", "6 random joints")
    got = [_call(check, equation.skinning_matrix, w.copy(), b.copy()) for w, b in zip(ref["world"], ref["bind"],
                                                                                      strict=True)]
    if check.message:
        return check
    got = np.array(got)
    inverse = np.linalg.inv(ref["bind"])
    mistakes = {"the bind matrix is not inverted: use (T_j^Bind)^-1": ref["world"] @ ref["bind"],
                "the multiplication is in the wrong order: T_j^W · (T_j^Bind)^-1, world first":
                    inverse @ ref["world"],
                "the bind matrix is not inverted and the order is wrong": ref["bind"] @ ref["world"]}
    return _judge(check, got, ref["skinning_matrix"], mistakes)


def check_normal_matrix(equation, ref) -> Check:
    check = Check("normal_matrix", "6 joints with translation and scale 1.7")
    got = [_call(check, equation.normal_matrix, s.copy()) for s in ref["skins"]]
    if check.message:
        return check
    if any(np.shape(g) != (3, 3) for g in got):
        check.message = "translation applied to normals: return the 3x3 rotation only (no translation column)"
        return check
    got = np.array(got)
    a = ref["skins"][:, :3, :3]
    mistakes = {"scale left in normals: the 3x3 part as it is still scales them (divide the scale out)": a,
                "scale left in normals: the inverse-transpose still scales them (divide by det^(2/3))":
                    np.linalg.inv(a).swapaxes(1, 2) * np.linalg.det(a)[:, None, None],
                "scale left in normals: the inverse-transpose shrinks them (multiply the scale back)":
                    np.linalg.inv(a).swapaxes(1, 2)}
    return _judge(check, got, ref["normal_matrix"], mistakes)


def check_joint_term(equation, ref) -> Check:
    check = Check("joint_term", "6 joints, 40 weighted vertices")
    rows, skins = ref["rows"], ref["skins"]
    got = []
    for k in range(len(skins)):
        out = np.zeros((len(rows), 6), np.float32)
        result = _call(check, equation.joint_term, skins[k, :3].astype(np.float32).copy(),
                       ref["normal_matrix"][k].astype(np.float32).copy(), rows.copy(), out)
        if check.message:
            return check
        got.append(out if result is None else np.asarray(result))
    got = np.array(got)
    w = rows[:, 3:4].astype(np.float64)
    v, n = rows[:, :3] / w, rows[:, 4:7] / w
    m, t, nr = skins[:, :3, :3], skins[:, :3, 3], ref["normal_matrix"]
    expected = ref["joint_term"]

    def term(positions, normals):
        return np.concatenate([positions, normals], axis=-1)
    mv = np.einsum("kij,vj->kvi", m, v) + t[:, None]
    nn = np.einsum("kij,vj->kvi", nr, n)
    mistakes = {"weights ignored: each term is w_ji times the transformed vertex": term(mv, nn),
                "weights applied twice: the rows already hold w·v and w·n (and w for the translation)":
                    term(w * w * mv, w * w * nn),
                "the translation is not weighted: use the row's w (column 3) for the translation":
                    term(w * (mv - t[:, None]) + t[:, None], w * nn),
                "translation applied to normals: normals get the rotation only": term(w * mv, w * (nn + t[:, None])),
                "scale left in normals: use the normal rotation N, not the 3x3 of M":
                    term(w * mv, w * np.einsum("kij,vj->kvi", m, n))}
    return _judge(check, got, expected, mistakes)


def check_normalize_rows(equation, ref) -> Check:
    check = Check("normalize_rows", "40 normals, one of them zero")
    got = _call(check, equation.normalize_rows, ref["raw"].copy())
    if check.message:
        return check
    mistakes = {"normals not renormalised: divide each row by its length": ref["raw"]}
    return _judge(check, got, ref["normalize_rows"], mistakes)


def check_character(ref) -> list[Check]:
    """The sample character through the tree path (the student's functions for every joint)."""
    from engine.skinning.sample import load_sample
    checks = []
    character = load_sample()
    character.lab_functions, character.skinning_path, character.skinning_method = True, "tree", "linear"
    for clip, frame in ref["character_frames"]:
        check = Check("whole character", f"{character.clips[clip].name} frame {frame}")
        character.set_clip(int(clip))
        character.playback.seek_frame(int(frame))
        character.apply_pose()
        _call(check, character.draw)
        if not check.message:
            got = character.vertices[:, :6]
            if character.stats.get("not_implemented"):
                piece = re.search(r"\.py (\w+):", character.stats["not_implemented"])
                check.message = f"waits for {piece.group(1) if piece else 'the lab'}"
            elif not _close(got, ref[f"character_{clip}_{frame}"]):
                error = float(np.abs(got - ref[f"character_{clip}_{frame}"]).max())
                check.message = f"the skinned vertices are off by up to {error:.3g} cm"
            else:
                check.passed = True
        checks.append(check)
    return checks


def _judge(check: Check, got, expected, mistakes: dict[str, np.ndarray]) -> Check:
    if _close(got, expected):
        check.passed = True
        return check
    for message, wrong in mistakes.items():
        if _close(got, wrong):
            check.message = message
            return check
    error = float(np.abs(np.asarray(got, dtype=np.float64) - expected).max()) if np.shape(got) == np.shape(expected) \
        else float("nan")
    check.message = (f"wrong results (off by up to {error:.3g})" if error == error
                     else f"wrong shape: {np.shape(got)}, expected {np.shape(expected)}")
    return check


def run_checks(ref: dict[str, np.ndarray], equation=None) -> list[Check]:
    """Every check of the lab, on ``equation`` (default: this copy's ``engine.skinning.equation``)."""
    if equation is None:
        from engine.skinning import equation
    checks = [check_skinning_matrix(equation, ref), check_normal_matrix(equation, ref), check_joint_term(equation, ref),
              check_normalize_rows(equation, ref)]
    return checks + check_character(ref)


def signature_checks(root: Path, files: tuple[str, ...]) -> list[Check]:
    """The lab's submission rule: a name and a student number in a comment at the top of each file edited."""
    out = []
    for name in files:
        head = "\n".join((root / name).read_text().splitlines()[:15]) if (root / name).exists() else ""
        missing = [what for what, pattern in zip(("name", "student number"), SIGNATURE, strict=True)
                   if not pattern.search(head)]
        out.append(Check("submission", name, not missing,
                         "" if not missing else f"add a comment at the top with your {' and '.join(missing)}"))
    return out


def main(argv: list[str]) -> int:
    from engine.course.labs import SKINNING
    root = Path(next((a for a in argv if not a.startswith("--")), "."))
    reference = load_reference(root / "tests" / "lab_reference.npz")
    checks = run_checks(reference)
    submission = signature_checks(root, SKINNING.files)
    if "--json" in argv:
        print(json.dumps({"checks": [asdict(c) for c in checks], "submission": [asdict(c) for c in submission]}))
    else:
        for c in checks + submission:
            print(f"{'PASS' if c.passed else 'FAIL'}  {c.piece:<16} {c.case:<40} {c.message}")
    return 0 if all(c.passed for c in checks) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
