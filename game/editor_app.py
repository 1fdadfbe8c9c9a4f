"""``python -m game edit``: the animation editor, headless (``--edit SCRIPT``) or in a window (Dear ImGui panels,
ImGuizmo's rotation gizmo, a timeline; ``game/editor_window.py``)."""

from __future__ import annotations

import sys

from engine.errors import EngineError
from game.editor_setup import editor_camera, editor_for, write_state


def run_editor(character, args) -> int:
    from engine.editing import parse_edits
    edits = parse_edits(args.edit) if args.edit is not None else []
    if args.headless:
        return run_editor_headless(character, args, edits)
    if edits:
        raise EngineError("--edit runs headless: add --headless (the window is for editing by hand)")
    from game.editor_window import run_editor_window
    return run_editor_window(character, args)


def run_editor_headless(character, args, edits) -> int:
    from engine.editing import run_edits
    from game.headless import make_view, write_outputs
    window, view = make_view(character, args)
    editor = editor_for(character, args)
    for line in run_edits(editor, edits):
        print(line)
    write_state(args.log, editor, [e.verb for e in edits])
    if args.screenshot is not None or args.record is not None:
        from engine.rendering.offscreen import Offscreen
        view.camera = editor_camera(character, args, editor)
        view.options.bones = True
        view.options.selected = editor.selected[0] if editor.selected else None
        target = Offscreen(*args.size)
        images = []
        frames = range(editor.keyed.num_frames) if args.record is not None else [editor.frame]
        if args.record is not None:
            editor.play()
        for _ in frames:
            target.bind()
            if args.record is not None:
                character.update(1.0 / editor.keyed.fps)
            character.draw()
            images.append(target.read())
        write_outputs(args, character, images[-1], images, f"frame {editor.frame} of {editor.keyed.base.name}")
    window.close()
    keyed = len(editor.keyed.keys)
    morphs = len(editor.keyed.morph_keys)
    also = f" and {morphs} morph target{'s' if morphs != 1 else ''}" if morphs else ""
    print(f"{keyed} joint{'s' if keyed != 1 else ''}{also} keyed, at frames {editor.keyed.key_frames()}", file=sys.stderr)
    return 0
