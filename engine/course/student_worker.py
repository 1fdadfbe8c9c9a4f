"""The child process that runs a student's functions for the grader, one call at a time.

Run by path (``python .../student_worker.py RESULT_FD``) with the student's copy first on ``PYTHONPATH``: it
imports only the standard library and numpy itself, and the student's ``engine`` for the calls. Requests come
on stdin, answers go out on ``RESULT_FD``, a pipe the grader opened (the student's prints on stdout and stderr
are not read). Each message is a JSON header and an ``.npz`` of arrays, each with its length in front.

An answer carries arrays only, never a verdict: the grader (:mod:`engine.course.sandbox`) compares them with
results it computed itself, so a student's code that writes to the pipe can at most hand in other arrays.
"""

from __future__ import annotations

import io
import json
import os
import struct
import sys
import traceback

import numpy as np


def read_message(stream) -> tuple[dict, dict[str, np.ndarray]] | None:
    head = stream.read(4)
    if len(head) < 4:
        return None
    header = json.loads(stream.read(struct.unpack("<I", head)[0]))
    size = struct.unpack("<Q", stream.read(8))[0]
    payload = stream.read(size)
    with np.load(io.BytesIO(payload), allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return header, arrays


def message_bytes(header: dict, arrays: dict[str, np.ndarray]) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    text = json.dumps(header).encode()
    return struct.pack("<I", len(text)) + text + struct.pack("<Q", buffer.tell()) + buffer.getvalue()


def described(value) -> tuple[str, np.ndarray | list | None]:
    """What a student's function returned: ("array", the float64 array), ("tuple", its float64 arrays), or a word
    for what it is instead."""
    if isinstance(value, tuple) and value:
        parts = [described(v) for v in value]
        if all(kind == "array" for kind, _ in parts):
            return "tuple", [array for _, array in parts]
        return f"a tuple holding {next(kind for kind, _ in parts if kind != 'array')}", None
    if value is None:
        return "None", None
    if isinstance(value, (str, bytes)):
        return f"a {type(value).__name__}", None
    try:
        array = np.asarray(value, dtype=np.float64)
    except (ValueError, TypeError):
        return ("a ragged list" if isinstance(value, (list, tuple)) else f"a {type(value).__name__}"), None
    return "array", array


def results_of(kind: str, result) -> dict[str, np.ndarray]:
    """The answer's arrays: ``result``, or ``result_0``, ``result_1``… for a tuple."""
    if result is None:
        return {}
    return {f"result_{k}": a for k, a in enumerate(result)} if kind == "tuple" else {"result": result}


class Character:
    """The sample character through the tree path, with the student's functions for every joint."""

    def __init__(self):
        from engine.skinning.sample import load_sample
        self.character = load_sample()
        self.character.lab_functions, self.character.skinning_path = True, "tree"
        self.character.skinning_method = "linear"

    def frame(self, clip: int, frame: int) -> np.ndarray:
        c = self.character
        c.animator.set_clip(clip)
        c.animator.seek(frame)
        c.draw()
        missing = c.stats.get("not_implemented")
        if missing:
            raise NotImplementedError(missing)
        return c.vertices[:, :6].astype(np.float64)


def skeleton_frame(clip: int, frame: int) -> np.ndarray:
    """(J,3) world joint positions of the sample's ``clip``-th HTR at ``frame``, through the student's loader and
    forward kinematics (the HTR lab)."""
    from engine.animation import fk
    from engine.animation.clip import AnimationClip
    from engine.skinning.sample import SAMPLE
    skeleton, loaded = AnimationClip.load(SAMPLE["htr"][clip])
    local = fk.local_matrices(loaded.translations[frame], loaded.rotations[frame], loaded.scales[frame])
    return np.asarray(fk.world_matrices(local, skeleton.parents), dtype=np.float64)[:, :3, 3]


def answer(request: dict, arrays: dict[str, np.ndarray], state: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """Run one request: a lab function on the arrays given, one frame of the whole character, or of the skeleton."""
    import importlib
    try:
        if request["call"] == "character":
            if "character" not in state:
                state["character"] = Character()
            return {"status": "ok", "result": "array"}, {"result": state["character"].frame(*request["frame"])}
        if request["call"] == "skeleton":
            return {"status": "ok", "result": "array"}, {"result": skeleton_frame(*request["frame"])}
        module = importlib.import_module(request.get("module", "engine.skinning.equation"))
        args = [arrays[f"arg{k}"] for k in range(len(arrays))]
        extra = {k: v for k, v in request.get("keywords", {}).items()}
        kind, result = described(getattr(module, request["call"])(*args, **extra))
        out = {f"arg{k}": np.asarray(a) for k, a in enumerate(args)}  # joint_term writes into its out argument
        return {"status": "ok", "result": kind}, {**out, **results_of(kind, result)}
    except NotImplementedError as exc:
        return {"status": "not implemented", "message": str(exc)}, {}
    except MemoryError:
        return {"status": "out of memory", "message": "ran out of memory"}, {}
    except Exception as exc:  # noqa: BLE001 - the student's code may raise anything: report it
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return {"status": "raised", "message": f"{type(exc).__name__}: {exc} ({os.path.basename(where.filename)} line "
                                                f"{where.lineno})"}, {}


def main() -> None:
    results = os.fdopen(int(sys.argv[1]), "wb", buffering=0)
    requests = sys.stdin.buffer
    state: dict = {}
    while (message := read_message(requests)) is not None:
        header, arrays = answer(*message, state)
        results.write(message_bytes(header, arrays))


if __name__ == "__main__":
    sys.path = [p for p in sys.path if os.path.abspath(p) != os.path.dirname(os.path.abspath(__file__))]
    main()
