"""The editor's setup, shared by its headless run and its window: the editor over the chosen clip, the 3D view's
area and camera, and the state ``--log`` writes."""

from __future__ import annotations

import json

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
