"""The child process that runs a student's functions for the grader, one call at a time.

Run from its source (``python -I -c SOURCE RESULT_FD COPY SETTINGS``, so that the grader's own engine need not
be visible to it): it puts the student's copy first on the path, imports only the standard library, numpy (and
numba, when installed) itself, and the student's ``engine`` for the calls. Requests come on stdin, answers go
out on ``RESULT_FD``, a pipe the grader opened (the student's prints on stdout and stderr are not read). Each
message is a JSON header and an ``.npz`` of arrays, each with its length in front.

An answer carries arrays only, never a verdict: the grader (:mod:`engine.course.sandbox`) compares them with
results it computed itself, so a student's code that writes to the pipe can at most hand in other arrays.

Before the student's code is imported, :func:`guard` installs an audit hook that refuses what a lab function
has no reason to do (write outside the scratch folder, read or list the folders the grader hides, start a
process, signal another process, open a socket, load C libraries) and notes each kind refused; every answer
carries the notes. Bubblewrap (:mod:`engine.course.confinement`) is the wall; the hook says what hit it.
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
        self.character.computed_pose()  # the engine's pose kernel compiled here, with the loading, not in a frame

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
        if request["call"] == "load character":
            state["character"] = Character()
            return {"status": "ok", "result": "None"}, {}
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


WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC
CHANGES = {"os.remove", "os.rename", "os.rmdir", "os.mkdir", "os.chmod", "os.chown", "os.link", "os.symlink",
           "os.truncate", "os.utime", "os.chflags", "os.lchflags", "os.setxattr", "os.removexattr", "shutil.rmtree",
           "shutil.copyfile", "shutil.copymode", "shutil.copystat", "shutil.move", "shutil.chown"}
PROCESSES = {"os.fork", "os.forkpty", "os.system", "os.exec", "os.posix_spawn", "os.spawn", "os.startfile",
             "subprocess.Popen", "pty.spawn", "os.fork_exec"}
NATIVE_CALLS = {"fork", "vfork", "clone", "clone3", "execve", "execv", "execvp", "execl", "system", "popen", "kill",
                "killpg", "socket", "connect", "posix_spawn", "posix_spawnp", "unshare", "setns", "ptrace", "mount",
                "chroot", "bind", "syscall", "open", "openat", "creat", "unlink", "rename", "setrlimit", "prlimit"}


def guard(scratch: str, hidden: list[str], readable: list[str], secret: list[str]) -> list[str]:
    """Install the audit hook (it cannot be removed); returns the list it fills with the kinds it refused.

    ``hidden``: folders emptied for the worker (home, the temporary folders), ``secret``: the grader's own among them
    (the class, the reports, the other copies), refused even inside the scratch folder's path; ``readable``: what
    the worker reads inside them (its copy, the interpreter)."""
    refused: list[str] = []
    own = os.getpid()

    def inside(path: str, folders) -> bool:
        return any(path == f or path.startswith(f.rstrip("/") + "/") for f in folders)

    def where(value) -> str | None:
        if isinstance(value, int) or value is None:
            return None
        try:
            return os.path.realpath(os.fsdecode(value))
        except (TypeError, ValueError):
            return None

    def refuse(kind: str, what: str):
        if kind not in refused:
            refused.append(kind)
        raise PermissionError(f"the grader's sandbox refused this: {what}")

    def hook(event: str, args: tuple) -> None:
        if event == "open":
            path, mode, flags = (list(args) + [None, None])[:3]
            path = where(path)
            if path is None:
                return
            writing = bool(mode and any(c in str(mode) for c in "wax+")) or bool((flags or 0) & WRITE_FLAGS)
            if writing and (not inside(path, [scratch]) or inside(path, secret)):
                refuse("write", f"writing {path}")
            if not inside(path, readable) and (inside(path, secret) or inside(path, hidden)
                                               and not inside(path, [scratch])):
                refuse("read", f"reading {path}")
        elif event in CHANGES:
            for value in args:
                path = where(value) if isinstance(value, (str, bytes, os.PathLike)) else None
                if path is not None and (not inside(path, [scratch]) or inside(path, secret)):
                    refuse("write", f"changing {path}")
        elif event in ("os.listdir", "os.scandir"):
            path = where(args[0] if args and args[0] is not None else ".")
            if path is not None and not inside(path, readable) and (
                    inside(path, secret) or inside(path, hidden) and not inside(path, [scratch])):
                refuse("list", f"listing {path}")
        elif event in PROCESSES:
            refuse("process", "starting a process")
        elif event in ("os.kill", "os.killpg", "signal.pthread_kill"):
            if event != "signal.pthread_kill" and args and args[0] not in (own, 0):
                refuse("signal", f"a signal to process {args[0]}")
        elif event.startswith("socket."):
            refuse("network", "a network socket")
        elif event == "ctypes.dlopen":
            refuse("native", "loading a C library")
        elif event == "ctypes.dlsym" and len(args) > 1 and str(args[1]).lstrip("_") in NATIVE_CALLS:
            refuse("native", f"calling {args[1]} through ctypes")

    sys.addaudithook(hook)
    return refused


def main() -> None:
    results = os.fdopen(int(sys.argv[1]), "wb", buffering=0)
    copy, settings = sys.argv[2], json.loads(sys.argv[3])
    sys.path.insert(0, copy)
    sys.dont_write_bytecode = True
    try:  # what the engine imports from the grader's packages, loaded before the hook (numba loads C libraries)
        import numba  # noqa: F401
    except ImportError:
        pass
    refused = guard(settings["scratch"], settings["hidden"], settings["readable"] + [copy], settings["secret"])
    results.write(message_bytes({"status": "ready"}, {}))
    requests = sys.stdin.buffer
    state: dict = {}
    while (message := read_message(requests)) is not None:
        header, arrays = answer(*message, state)
        results.write(message_bytes({**header, "refused": list(refused)}, arrays))


if __name__ == "__main__":
    main()
