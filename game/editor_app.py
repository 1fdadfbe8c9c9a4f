"""``python -m game edit``: the animation editor, headless (``--edit SCRIPT``) or in a window (Dear ImGui panels,
ImGuizmo's rotation gizmo, a timeline; ``game/editor_window.py``)."""

from __future__ import annotations

import json
import sys

from engine.errors import EngineError
from engine.formats.files import atomic_write_text


def editor_for(character, args):
    """The editor over ``--clip`` (the character's clip), or over a new clip of ``--length`` frames from the bind
    pose."""
    from engine.editing import Editor
    clip = character.animator.current if args.clip is not None else None
    return Editor(character, clip, frames=args.length, fps=args.fps if args.clip is None else 30.0)


PANEL_WIDTH, JOINT_PANEL_WIDTH, TIMELINE_HEIGHT = 190, 230, 92


def view_area(width: int, height: int) -> tuple[int, int, int, int]:
    """The 3D view's viewport in a window of ``width`` x ``height``: between the panels, above the timeline
    (x, y from the bottom left, width, height; GL's and pyglet's mouse convention)."""
    return (PANEL_WIDTH, TIMELINE_HEIGHT, max(width - PANEL_WIDTH - JOINT_PANEL_WIDTH, 16),
            max(height - TIMELINE_HEIGHT, 16))


def editor_camera(character, args, editor=None, size: tuple[int, int] | None = None):
    """The 3D view's camera as the window and the tests frame it (the whole clip in view, from the front-left);
    framing samples the clip, so the editor's pose is put back after."""
    from engine.rendering.camera import OrbitCamera
    from engine.rendering.framing import clip_bounds
    camera = OrbitCamera(yaw=25.0 if args.camera_yaw is None else args.camera_yaw,
                         pitch=10.0 if args.camera_pitch is None else args.camera_pitch)
    width, height = size or args.size
    camera.aspect = width / height
    camera.frame(*clip_bounds(character))
    if editor is not None:
        editor.pose()
    return camera


def state_record(editor, actions: list[str]) -> dict:
    """What the window did, for ``--log``: the selection, its local rotations, the keys, the frame, the actions."""
    names = editor.skeleton.names
    pose = editor.character.pose
    return {"selected": [names[j] for j in editor.selected],
            "rotations": {names[j]: [round(float(v), 9) for v in pose.rotations[j]] for j in editor.selected},
            "keys": {names[j]: sorted(frames) for j, frames in editor.keyed.keys.items()},
            "frame": editor.frame, "can_undo": editor.can_undo, "actions": list(actions)}


def write_state(path, editor, actions: list[str]) -> None:
    if path is not None:
        atomic_write_text(path, json.dumps(state_record(editor, actions)) + "\n")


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
    print(f"{len(editor.keyed.keys)} joints keyed, at frames {editor.keyed.key_frames()}", file=sys.stderr)
    return 0
