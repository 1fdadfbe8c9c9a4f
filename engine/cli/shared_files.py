"""Where the third-party test files are (``../shared`` beside the project, or ``SKINNING_SHARED``): the benchmarks
that compare on them read them from there, never from the repository."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def shared_folder() -> Path:
    return Path(os.environ.get("SKINNING_SHARED", ROOT.parent / "shared"))
