"""The demo: the playable scene (no model files), the viewer (``view``, or model files) or the animation editor
(``edit``); windowed or headless."""

from __future__ import annotations

from engine.cli import prepare_run
from engine.cli.report import run_reporting
from engine.errors import EngineError
from game.options import SCENE_ONLY, VIEWER_ONLY, parser


def wants_viewer(args, argv: list[str]) -> bool:
    """``view`` first, or any model file: the viewer; otherwise the playable scene. Options of the other mode
    are refused in one line rather than ignored."""
    viewer = bool(argv[:1] == ["view"]) or any(x is not None for x in (args.obj, args.weights, args.htr, args.gltf,
                                                                       args.fbx, args.anim))
    mode, other = ("viewer", SCENE_ONLY) if viewer else ("playable scene", VIEWER_ONLY)
    given = [name for name in other if getattr(args, name) not in (None, False)]
    if given:
        flag = "--" + given[0].replace("_", "-")
        hint = "python -m game (no model files)" if viewer else "python -m game view"
        raise EngineError(f"{flag} is not an option of the {mode}; it belongs to {hint}")
    return viewer


def main(argv: list[str] | None = None) -> int:
    import sys
    argv = list(sys.argv[1:] if argv is None else argv)
    view, edit = argv[:1] == ["view"], argv[:1] == ["edit"]
    args = parser(viewer=view, editor=edit).parse_args(argv[1:] if view or edit else argv)
    prepare_run()

    def run() -> int:
        import pyglet

        from engine.formats.files import check_writable
        for output in (args.screenshot, args.record, args.log):  # all of them before any is written
            if output is not None:
                check_writable(output)
        if args.headless:
            pyglet.options["headless"] = True
        if edit:
            from game.editor_app import run_editor
            from game.viewer_setup import load_character
            return run_editor(load_character(args), args)
        if not wants_viewer(args, argv):
            from game.scene_runner import run_scene
            return run_scene(args)
        from game.viewer_setup import load_character
        character = load_character(args)
        if args.headless:
            from game.headless import run_headless
            return run_headless(character, args)
        from game.window import run_window
        return run_window(character, args)

    return run_reporting(run, args.debug)
