"""A child process for the fuzz tests: reads one ``KIND PATH`` per stdin line, answers one JSON line each.

KIND is obj, htr, weights, convert (a glTF into a fresh folder) or convert_fbx (an FBX likewise). The answer says
whether the input was read,
refused with the project's error (which must leave no output behind), or broke with another exception.
The parent runs this under an address-space limit: a crash or runaway allocation ends the process, which
the parent sees as a missing answer.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

from engine.errors import EngineError


def run(kind: str, path: str) -> dict:
    from engine.convert.gltf import convert_file
    from engine.formats import read_htr, read_obj, read_weights
    readers = {"obj": read_obj, "htr": read_htr, "weights": read_weights}
    out = Path(tempfile.mkdtemp()) / "out"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if kind == "convert":
                convert_file(path, out)
            elif kind == "convert_fbx":
                from engine.convert.fbx import convert_fbx_file
                convert_fbx_file(path, out)
            else:
                readers[kind](path)
        return {"result": "read"}
    except EngineError as exc:
        left = out.exists() or any(out.parent.iterdir())
        return {"result": "refused", "message": str(exc), "left_output": left}
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which fails the test
        return {"result": "broke", "message": f"{type(exc).__name__}: {exc}"}
    finally:
        shutil.rmtree(out.parent, ignore_errors=True)


def main() -> None:
    import contextlib
    import io
    for line in sys.stdin:
        kind, path = line.rstrip("\n").split(" ", 1)
        with contextlib.redirect_stdout(io.StringIO()):  # convert prints its notes
            answer = run(kind, path)
        print(json.dumps(answer), flush=True)


if __name__ == "__main__":
    main()
