"""A word on what a command is doing, before a part that may take seconds: no silent wait.

On a terminal (or wherever ``SKINNING_COMPILE_NOTICE=1`` asks, as for the compile notice), :func:`say` writes one line
to standard error; a pipe read by a program keeps its output as it was.
"""

from __future__ import annotations

import os
import sys


def wanted(stream=None) -> bool:
    """Whether notices go to ``stream`` (standard error): a terminal, or ``SKINNING_COMPILE_NOTICE=1``."""
    out = stream or sys.stderr
    return os.environ.get("SKINNING_COMPILE_NOTICE") == "1" or getattr(out, "isatty", lambda: False)()


def say(text: str) -> None:
    """One line on standard error, where notices are wanted."""
    if wanted():
        print(text, file=sys.stderr, flush=True)
