"""``python -m engine``: info, pose, validate, bench, convert, export, retarget, weights, handout, grade, docs."""

from __future__ import annotations

import warnings

from engine.cli.report import OneLineParser, run_reporting


def build_parser() -> OneLineParser:
    from engine.cli import bench, convert, docs, export, handout, info, pose, retarget, validate, weights

    parser = OneLineParser(prog="python -m engine", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="print the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in (info, pose, validate, bench, convert, export, retarget, weights, handout, docs):
        module.add_parser(sub)
    return parser


def use_course_settings() -> None:
    """A handout's copy draws through the student's functions: the course setting, handed to the core from here."""
    from engine.course.settings import HANDOUT
    from engine.skinning.skinned_game_object import SkinnedGameObject
    SkinnedGameObject.lab_functions_default = HANDOUT


def prepare_run() -> None:
    """What a command's or the game's run sets up first: the course setting, a word while numba compiles, a compile
    cache that cannot be written as a warning, and warnings as one ``warning:`` line each (the user's, not a
    library's)."""
    use_course_settings()
    from engine.compile_progress import announce_compiles
    announce_compiles()  # on a terminal: a word while a kernel compiles, the first run after an install
    from engine.compile_cache import tolerate_cache_write_failures
    tolerate_cache_write_failures()  # (a full disk slows the next start; it does not fail this run)
    warnings.simplefilter("default")
    for kind in (DeprecationWarning, PendingDeprecationWarning, SyntaxWarning):  # a library's, not the user's to see
        warnings.filterwarnings("ignore", category=kind)
    warnings.formatwarning = lambda message, category, *rest: f"warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    prepare_run()
    return run_reporting(lambda: args.run(args), args.debug)
