"""One error path for the command lines: every failure is one line on stderr and an exit code.

Bad input (the project's :class:`~engine.errors.EngineError`), a file the system refuses (``OSError``)
and running out of memory exit 1; anything else is a bug of ours: one "internal error" line, exit 2, and
the traceback only with ``--debug``. Argument errors are the user's too: one line, exit 1, not the usage block.
"""

from __future__ import annotations

import argparse
import signal
import sys
import traceback
from collections.abc import Callable

from engine.errors import EngineError


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line naming the option and pointing at ``--help``."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(1, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def one_line(exc: BaseException) -> str:
    if isinstance(exc, MemoryError):
        return "out of memory: the input asks for more than this machine has"
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return " ".join(str(exc).split()) or type(exc).__name__


def run_reporting(run: Callable[[], int | None], debug: bool = False) -> int:
    """Run ``run`` and turn whatever it raises into one line on stderr and an exit code."""
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit (a full quota) is then an error on write, not a killed process
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    try:
        return int(run() or 0)
    except NotImplementedError as exc:  # a handout's stub: the student's part to write, said in one line
        print(f"error: not implemented yet: {exc}", file=sys.stderr)
        return 1
    except (EngineError, OSError, MemoryError) as exc:
        if debug:
            traceback.print_exc()
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # noqa: BLE001 - the one place that catches everything
        if debug:
            traceback.print_exc()
        print(f"internal error: {type(exc).__name__}: {one_line(exc)}; please report it "
              "(run again with --debug for the traceback)", file=sys.stderr)
        return 2
