"""The skinning lab's grader: the student's five functions against reference results, mistakes named.

Each check runs one of ``engine.skinning.equation``'s lab functions on fixed inputs and compares with the
project's own results. A wrong answer is compared with the usual mistakes, computed here from the same
inputs, so the message says what went wrong. The whole character is checked too: the sample's vertices
through the tree path at several frames of its clips, positions and normals judged apart.

Where the student's code runs is the ``student`` a check is given: :class:`engine.course.sandbox.Sandbox`
for ``python -m engine grade`` (a child process, each call under a time and memory limit, arrays back, every
verdict computed here from results this process made itself), or :class:`InProcess` for the handout's own
tests. ``python -m engine.course.skinning_grader [--json] [DIR]`` runs the checks in DIR's own process (what
the handout's ``pytest`` does), against ``tests/lab_reference.npz``.
"""

from __future__ import annotations

import importlib
import json
import re
import sys
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

TOLERANCE = 1e-4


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
    np.savez_compressed(out, **reference_data())


def reference_data() -> dict[str, np.ndarray]:
    """Inputs and the project's own results for every check (made here, by this engine: what ``grade`` trusts)."""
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
    term_vertex = np.concatenate([np.arange(12), rng.integers(0, 12, 28)])  # 12 of 15 vertices, most several times
    rng.shuffle(term_vertex)
    loose_terms = rng.normal(0, 5, (40, 6)).astype(np.float32)
    raw = rng.normal(0, 3, (40, 3)).astype(np.float32)
    raw[3] = 0.0
    data = {"world": world, "bind": bind, "skinning_matrix": np.array([equation.skinning_matrix(w, b)
                                                                         for w, b in zip(world, bind, strict=True)]),
            "skins": skins, "normal_matrix": equation.normal_matrix(skins), "rows": rows, "joint_term": terms,
            "raw": raw, "normalize_rows": equation.normalize_rows(raw.copy()), "terms": loose_terms,
            "term_vertex": term_vertex, "sum_terms": equation.sum_terms(loose_terms, term_vertex, 15)}
    frames = []
    character = load_sample()
    character.lab_functions, character.skinning_path, character.skinning_method = True, "tree", "linear"
    for clip in range(len(character.clips)):
        character.animator.set_clip(clip)
        for frame in (0, character.animator.current.num_frames // 3):
            frames.append((clip, frame))
            character.animator.seek(frame)
            character.draw()
            data[f"character_{clip}_{frame}"] = character.vertices[:, :6].copy()
    data["character_frames"] = np.array(frames)
    data["clip_names"] = np.array([c.name for c in character.clips])
    return data


REFERENCE_KEYS = ("world", "bind", "skinning_matrix", "skins", "normal_matrix", "rows", "joint_term", "terms",
                  "term_vertex", "sum_terms", "raw", "normalize_rows", "character_frames")


def load_reference(path: Path, keys: tuple[str, ...] = REFERENCE_KEYS, lab: str = "skinning") -> dict[str, np.ndarray]:
    """The handout's stored reference results; a broken file is said to be the handout's, not the student's."""
    from engine.errors import EngineError
    advice = f"it is the handout's file, not your code: get a fresh copy (python -m engine handout {lab} --out DIR)"
    try:
        with np.load(path, allow_pickle=False) as data:
            reference = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise EngineError(f"{path}: the lab's reference results cannot be read ({type(exc).__name__}: {exc}); "
                          f"{advice}") from None
    missing = [k for k in keys if k not in reference]
    missing += [f"character_{c}_{f}" for c, f in reference.get("character_frames", np.zeros((0, 2), int))
                if f"character_{c}_{f}" not in reference]
    if missing:
        raise EngineError(f"{path}: the lab's reference results lack {', '.join(missing[:4])}; {advice}")
    return reference


class InProcess:
    """The student's functions called in this very process (the handout's own tests; no limits)."""

    def __init__(self, equation):
        self.equation = equation
        self._character = None

    def call(self, name: str, *args, frame=None, module=None, keywords=None) -> tuple[str, dict]:
        from engine.course.sandbox import StudentFailure
        from engine.course.student_worker import Character, described, results_of, skeleton_frame
        try:
            if name == "character":
                self._character = self._character or Character()
                return "array", {"result": self._character.frame(*frame)}
            if name == "skeleton":
                return "array", {"result": skeleton_frame(*frame)}
            given = self.equation is not None and hasattr(self.equation, name)  # the functions handed in, else the module's
            target = self.equation if given or module is None else importlib.import_module(module)
            value = getattr(target, name)(*args, **(keywords or {}))
        except NotImplementedError as exc:
            raise StudentFailure(f"not implemented yet: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - the student's code may raise anything: report it
            raise StudentFailure(f"raised {type(exc).__name__}: {exc}") from None
        kind, result = described(value)
        out = {f"arg{k}": np.asarray(a) for k, a in enumerate(args)}
        return kind, {**out, **results_of(kind, result)}


def _student(student):
    """A caller of the student's functions: a :class:`Sandbox`, an :class:`InProcess`, or a module (or namespace) of
    the lab's functions, called here."""
    return student if hasattr(student, "call") else InProcess(student)


def _answer(check: Check, student, name: str, *args, expect: str, out_arg: int | None = None, frame=None, module=None,
            keywords=None):
    """The student's ``name(*args)`` as a float64 array, or None with the check failed and the message that says
    why: it raised, did not return, returned the wrong kind of thing, or NaN. ``out_arg``: a function that may
    write its answer into that argument and return None."""
    from engine.course.sandbox import StudentFailure
    try:
        options = {"frame": frame} if frame else {}
        options.update({"module": module} if module else {})
        options.update({"keywords": keywords} if keywords else {})
        kind, arrays = student.call(name, *[np.array(a) for a in args], **options)
    except StudentFailure as exc:
        check.message = str(exc)
        return None
    value = arrays.get("result")
    if value is None and kind == "None" and out_arg is not None:
        value = arrays.get(f"arg{out_arg}")
    if value is None:
        check.message = f"{name} returned {kind}, expected {expect}"
        return None
    value = np.asarray(value, dtype=np.float64)
    bad = ~np.isfinite(value)
    if bad.any():
        what = "NaN" if np.isnan(value).any() else "infinity"
        check.message = f"{name} returned {what} ({int(bad.sum())} of {value.size} values)"
        return None
    return value


def _close(a, b) -> bool:
    a = np.asarray(a, dtype=np.float64)
    return a.shape == np.shape(b) and bool(np.allclose(a, b, atol=TOLERANCE * max(1.0, float(np.abs(b).max()))))


def check_skinning_matrix(student, ref) -> Check:
    check = Check("skinning_matrix", "6 random joints")
    student, got = _student(student), []
    for w, b in zip(ref["world"], ref["bind"], strict=True):
        got.append(_answer(check, student, "skinning_matrix", w, b, expect="a 4x4 array"))
        if check.message:
            return check
    if any(g.shape != (4, 4) for g in got):
        check.message = f"skinning_matrix returned shape {next(g.shape for g in got if g.shape != (4, 4))}, expected 4x4"
        return check
    got = np.array(got)
    inverse = np.linalg.inv(ref["bind"])
    mistakes = {"the matrix is transposed (row-vector convention): the engine uses column vectors, M · v":
                    np.swapaxes(ref["skinning_matrix"], 1, 2),
                "the bind matrix is not inverted: use (T_j^Bind)^-1": ref["world"] @ ref["bind"],
                "the multiplication is in the wrong order: T_j^W · (T_j^Bind)^-1, world first":
                    inverse @ ref["world"],
                "the bind matrix is not inverted and the order is wrong": ref["bind"] @ ref["world"]}
    return _judge(check, got, ref["skinning_matrix"], mistakes)


def check_normal_matrix(student, ref) -> Check:
    check = Check("normal_matrix", "6 joints with translation and scale 1.7")
    student, got = _student(student), []
    for skin in ref["skins"]:
        got.append(_answer(check, student, "normal_matrix", skin, expect="a 3x3 array"))
        if check.message:
            return check
    if any(np.shape(g) != (3, 3) for g in got):
        check.message = "translation applied to normals: return the 3x3 rotation only (no translation column)"
        return check
    got = np.array(got)
    a = ref["skins"][:, :3, :3]
    mistakes = {"the normal rotation is transposed (row-vector convention): the engine uses column vectors, N · n":
                    np.swapaxes(ref["normal_matrix"], 1, 2),
                "scale left in normals: the 3x3 part as it is still scales them (divide the scale out)": a,
                "scale left in normals: the inverse-transpose still scales them (divide by det^(2/3))":
                    np.linalg.inv(a).swapaxes(1, 2) * np.linalg.det(a)[:, None, None],
                "scale left in normals: the inverse-transpose shrinks them (multiply the scale back)":
                    np.linalg.inv(a).swapaxes(1, 2)}
    return _judge(check, got, ref["normal_matrix"], mistakes)


def check_joint_term(student, ref) -> Check:
    check = Check("joint_term", "6 joints, 40 weighted vertices")
    rows, skins = ref["rows"], ref["skins"]
    student, got = _student(student), []
    for k in range(len(skins)):
        out = np.zeros((len(rows), 6), np.float32)
        got.append(_answer(check, student, "joint_term", skins[k, :3].astype(np.float32),
                           ref["normal_matrix"][k].astype(np.float32), rows, out, expect="a 40x6 array in out",
                           out_arg=3))
        if check.message:
            return check
    if any(g.shape != (len(rows), 6) for g in got):
        check.message = f"joint_term gave shape {next(g.shape for g in got if g.shape != (len(rows), 6))}, expected " \
                        f"({len(rows)}, 6)"
        return check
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
                "translation applied to normals: the 3x4 skinning matrix on (w n, w) adds w t; normals get N only":
                    term(w * mv, w * (np.einsum("kij,vj->kvi", m, n) + t[:, None])),
                "translation applied to normals (unweighted): normals get the rotation only, and no + t":
                    term(w * mv, w * nn + t[:, None]),
                "the matrices are transposed (row-vector convention): with column vectors it is M · v and N · n":
                    term(w * (np.einsum("kji,vj->kvi", m, v) + t[:, None]), w * np.einsum("kji,vj->kvi", nr, n)),
                "scale left in normals: use the normal rotation N, not the 3x3 of M":
                    term(w * mv, w * np.einsum("kij,vj->kvi", m, n))}
    return _judge(check, got, expected, mistakes)


def check_sum_terms(student, ref) -> Check:
    check = Check("sum_terms", "40 terms on 15 vertices, 3 of them unmoved")
    terms, index = ref["terms"], ref["term_vertex"]
    got = _answer(check, _student(student), "sum_terms", terms, index, len(ref["sum_terms"]), expect="a 15x6 array")
    if check.message:
        return check
    count = np.bincount(index, minlength=len(ref["sum_terms"]))[:, None]
    last, first = np.zeros_like(ref["sum_terms"]), np.zeros_like(ref["sum_terms"])
    last[index] = terms  # numpy keeps the last of repeated indices
    first[index[::-1]] = terms[::-1]
    mistakes = {"weights not summed: out[vertex_of_term] = terms keeps one joint's term per vertex (the last); add "
                "them all, e.g. np.add.at(out, vertex_of_term, terms)": last,
                "weights not summed: each vertex kept its first joint's term only; add every joint's term": first,
                "the terms are averaged, not summed: the weights are already in them (they sum to 1 per vertex)":
                    ref["sum_terms"] / np.maximum(count, 1)}
    return _judge(check, got, ref["sum_terms"], mistakes)


def check_normalize_rows(student, ref) -> Check:
    check = Check("normalize_rows", "40 normals, one of them zero")
    got = _answer(check, _student(student), "normalize_rows", ref["raw"], expect="a 40x3 array")
    if check.message:
        return check
    mistakes = {"normals not renormalised: divide each row by its length": ref["raw"]}
    return _judge(check, got, ref["normalize_rows"], mistakes)


def check_character(ref, student=None) -> list[Check]:
    """The sample character through the tree path (the student's functions for every joint), positions and normals
    judged apart. After a frame that does not return or ends the process, the rest are not run."""
    student = _student(student) if student is not None else InProcess(None)
    names = [str(n) for n in ref.get("clip_names", [])]
    checks, stopped = [], ""
    for clip, frame in ref["character_frames"]:
        label = names[int(clip)] if int(clip) < len(names) else f"clip {int(clip)}"
        check = Check("whole character", f"{label} frame {frame}")
        checks.append(check)
        if stopped:
            check.message = f"not run: {stopped}"
            continue
        got = _answer(check, student, "character", expect="the skinned vertices", frame=(int(clip), int(frame)))
        if got is None:
            piece = re.search(r"\.py (\w+):", check.message)
            if check.message.startswith("not implemented yet") and piece:
                check.message = f"waits for {piece.group(1)}"
            elif any(w in check.message for w in ("did not return", "ended the grader", "took more than",
                                                  "waited without computing")):
                stopped = check.message
            continue
        expected = ref[f"character_{clip}_{frame}"]
        if got.shape != expected.shape:
            check.message = f"the skinned vertex array has shape {got.shape}, expected {expected.shape}"
            continue
        position_error = float(np.abs(got[:, :3] - expected[:, :3]).max())
        normal_error = float(np.abs(got[:, 3:] - expected[:, 3:]).max())
        scale = max(1.0, float(np.abs(expected[:, :3]).max()))
        if position_error > TOLERANCE * scale:
            check.message = f"the skinned positions are off by up to {position_error:.3g} cm" + (
                f" (and the normals by up to {normal_error:.3g})" if normal_error > TOLERANCE else "")
        elif normal_error > TOLERANCE:
            check.message = f"the positions are right; the skinned normals are off by up to {normal_error:.3g}"
        else:
            check.passed = True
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


def run_checks(ref: dict[str, np.ndarray], student=None) -> list[Check]:
    """Every check of the lab, on ``student`` (a :class:`~engine.course.sandbox.Sandbox`, or by default this copy's
    own ``engine.skinning.equation``, called here)."""
    if student is None:
        from engine.skinning import equation
        student = InProcess(equation)
    student = _student(student)
    checks = [check_skinning_matrix(student, ref), check_normal_matrix(student, ref), check_joint_term(student, ref),
              check_sum_terms(student, ref), check_normalize_rows(student, ref)]
    return checks + check_character(ref, student)


def signature_checks(root: Path, files: tuple[str, ...]) -> list[Check]:
    """The lab's submission rule: a name and a student number in a comment at the top of each file edited."""
    from engine.course.signature import name_and_number
    out = []
    for name in files:
        said = name_and_number((root / name).read_text() if (root / name).exists() else "")
        missing = [what for what, value in zip(("name", "student number"), said, strict=True) if not value]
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
