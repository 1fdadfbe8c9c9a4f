"""How long the project's own solution takes for each of a lab's calls, here and now: what the limits scale with.

The grader runs the project's solution through the same sandbox, on the same machine, in the same run as the
students' code, and keeps the CPU seconds each call took. A student's call may then take a multiple of that
(:class:`engine.course.sandbox.Limits`), so a slower machine or a busier one moves both together.
"""

from __future__ import annotations

from pathlib import Path

from engine.errors import EngineError

ROOT = Path(__file__).resolve().parents[2]  # the project, with its own solution in the lab's files


def reference_limits(grader, reference: dict, confine: bool, hidden: list[Path] | None = None):
    """:class:`~engine.course.sandbox.Limits` from timing the project's solution to ``grader``'s checks."""
    from engine.course.sandbox import Limits, Sandbox
    with Sandbox(ROOT, confine=confine, hidden=hidden, record=True) as solution:
        checks = grader.run_checks(reference, solution)
    failed = next((c for c in checks if not c.passed), None)
    if failed is not None:
        raise EngineError(f"the project's own solution fails its check here ({failed.piece}, {failed.case}: "
                          f"{failed.message}), so the grader cannot time it; is the installation complete?")
    return Limits(dict(solution.used))
