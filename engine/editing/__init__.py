"""The animation editor's model: keys over a clip (an offset layer), edits with undo, IK posing, scripted editing,
and saving as HTR and glTF. No GL here: ``python -m game edit`` is its window."""

from engine.editing.edit_script import parse_edits, run_edits
from engine.editing.editor import Editor
from engine.editing.keyed_clip import Key, KeyedClip, bind_clip

__all__ = ["Editor", "KeyedClip", "Key", "bind_clip", "parse_edits", "run_edits"]
