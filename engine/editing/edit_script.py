"""Scripted editing: every action of the editor's window as a line of text, for tests and headless use.

    select LeftForeArm; rotate x 30; key; frame 20; rotate x -30; key; save out.htr

Commands, separated by ``;`` or new lines (``#`` starts a comment):

- ``select JOINT [JOINT ...]`` (or ``all``, ``none``); ``frame K`` (0-based, as ``pose --frame``);
- ``rotate AXIS DEGREES [local|world]``: the selected joints about their own axis (default) or the world's;
- ``move X Y Z``: the root joint by world cm;
- ``ik JOINT to X Y Z [chain N]``: the N joints above JOINT (2: two-bone IK; more: CCD) put it at the point;
- ``pin JOINT`` / ``unpin JOINT``: an effector that later edits keep where it is;
- ``key [all] [linear|catmull-rom]``, ``delete-key [all]``, ``retime FROM TO``;
- ``morph TARGET WEIGHT``: a morph target's weight at this frame (``key`` keys it);
- ``undo``, ``redo``; ``save PATH`` (.htr, .glb or .gltf); ``apply`` (the clip replaces the character's own).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.errors import EngineError
from engine.formats.commands import command_lines

USAGE = ("select JOINT.. | frame K | rotate AXIS DEG [local|world] | move X Y Z | ik JOINT to X Y Z [chain N] | "
         "pin JOINT | unpin JOINT | morph TARGET WEIGHT | key [all] [linear|catmull-rom] | delete-key [all] | "
         "retime FROM TO | undo | redo | save PATH | apply")


@dataclass
class Edit:
    """One command of a script: its verb, its words, and where it is (for the error line)."""

    verb: str
    words: list[str]
    where: str


def parse_edits(text: str, source: str = "--edit") -> list[Edit]:
    """The commands of a script, each checked for its shape (its joints are checked when it runs)."""
    out = []
    for words, where in command_lines(text, source):
        verb, rest = words[0].lower(), words[1:]
        shapes = {"select": (1, 99), "frame": (1, 1), "rotate": (2, 3), "move": (3, 3), "ik": (5, 7),
                  "pin": (1, 1), "unpin": (1, 1), "key": (0, 2), "delete-key": (0, 1), "retime": (2, 2),
                  "morph": (2, 2), "undo": (0, 0), "redo": (0, 0), "save": (1, 1), "apply": (0, 0)}
        if verb not in shapes or not shapes[verb][0] <= len(rest) <= shapes[verb][1]:
            raise EngineError(f"{where}: expected {USAGE}")
        if verb == "ik" and (rest[1].lower() != "to" or (len(rest) > 5 and (len(rest) != 7 or rest[5] != "chain"))):
            raise EngineError(f"{where}: expected 'ik JOINT to X Y Z [chain N]'")
        numbers = {"frame": rest[:1], "rotate": rest[1:2], "move": rest, "ik": rest[2:5] + rest[6:7],
                   "retime": rest, "morph": rest[1:]}.get(verb, [])
        for word in numbers:
            try:
                value = float(word)
            except ValueError:
                value = float("nan")
            if not np.isfinite(value):
                raise EngineError(f"{where}: expected a number, got {word!r}")
        out.append(Edit(verb, rest, where))
    return out


def run_edit(editor, edit: Edit) -> str:
    """Carry out one command; what it did, in a few words."""
    verb, w = edit.verb, edit.words
    try:
        if verb == "select":
            editor.select(w)
            return f"selected {', '.join(editor.skeleton.names[j] for j in editor.selected) or 'nothing'}"
        if verb == "frame":
            editor.set_frame(int(float(w[0])))
            return f"frame {editor.frame}"
        if verb == "rotate":
            space = w[2].lower() if len(w) > 2 else "local"
            if space not in ("local", "world"):
                raise EngineError(f"expected local or world, got {w[2]!r}")
            editor.rotate(w[0].lower(), float(w[1]), space)
            return f"rotated {w[0]} {float(w[1]):g}°"
        if verb == "move":
            editor.move(np.array([float(x) for x in w]))
            return "moved the root"
        if verb == "ik":
            chain = int(float(w[6])) if len(w) == 7 else 2
            if chain < 2:
                raise EngineError("chain is at least 2 (two-bone IK)")
            left = editor.ik(w[0], np.array([float(x) for x in w[2:5]]), chain)
            return f"ik {w[0]}: {left:.3f} cm from the target"
        if verb == "morph":
            editor.morph(w[0], float(w[1]))
            return f"morph {w[0]} {float(w[1]):g}"
        if verb in ("pin", "unpin"):
            editor.pin(w[0], verb == "pin")
            return f"{verb}ned {w[0]}"
        if verb == "key":
            every = "all" in [x.lower() for x in w]
            modes = [x.lower() for x in w if x.lower() != "all"]
            joints = editor.key(every, modes[0] if modes else None)
            morphs = len([t for t, frames in editor.keyed.morph_keys.items() if editor.frame in frames])
            return f"keyed {len(joints)} joint{'s' * (len(joints) != 1)}" + \
                (f" and {morphs} morph target{'s' * (morphs != 1)}" if morphs else "") + f" at frame {editor.frame}"
        if verb == "delete-key":
            return f"deleted {editor.delete_key(bool(w) and w[0].lower() == 'all')} keys at frame {editor.frame}"
        if verb == "retime":
            return f"moved {editor.retime(int(float(w[0])), int(float(w[1])))} keys"
        if verb == "apply":
            return f"the character's clip {editor.apply()!r} is now the edited one"
        if verb in ("undo", "redo"):
            done = editor.undo() if verb == "undo" else editor.redo()
            return verb if done else f"nothing to {verb}"
        path = editor.save(w[0])
        return f"wrote {path}"
    except EngineError as exc:
        raise EngineError(f"{edit.where}: {exc}") from None


def run_edits(editor, edits: list[Edit]) -> list[str]:
    """Carry out the commands in order (the first that fails stops the run: one line naming it)."""
    return [run_edit(editor, edit) for edit in edits]
