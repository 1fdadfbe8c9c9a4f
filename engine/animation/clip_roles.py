"""Which of a model's clips is its idle, walk, run, jab and wave, found by what clips are called in the wild.

Names are split into words (case, ``_ - . |`` and camelCase: ``Walk_A``, ``walk_cycle``, ``Armature|Running``,
``idleLoop``) and a role takes the clip with one of its words (``Walking`` is a walk, ``Run_Fast`` a run), the
fewest qualifiers (``Walk_Back``, ``Run_Left`` lose to ``Walk``, ``Run``) and the shortest name. A T-pose or a
clip of one frame is never idle. A model with one clip walks with it and holds its first frame as idle.
"""

from __future__ import annotations

import re
from dataclasses import replace

from engine.animation.clip import AnimationClip

ROLE_WORDS = {
    "idle": ("idle", "idling", "stand", "standing", "breathing", "breathe", "rest", "wait", "waiting"),
    "walk": ("walk", "walking", "walkcycle", "stroll", "move", "moving", "locomotion"),
    "run": ("run", "running", "runcycle", "jog", "jogging", "sprint", "sprinting"),
    "jab": ("jab", "punch", "punching", "attack", "hit", "strike", "slash"),
    "wave": ("wave", "waving", "greet", "greeting", "hello"),
}
QUALIFIERS = {"back", "backward", "backwards", "left", "right", "strafe", "carry", "crouch", "crouched", "injured",
              "start", "stop", "turn", "jump", "to", "from", "in", "out", "end", "begin", "aim", "gun", "sword"}
NOT_IDLE = {"tpose", "t", "pose", "apose", "bind", "bindpose", "reference"}


def words(name: str) -> list[str]:
    """A clip name's words, lower case: ``"Armature|WalkCycle_02"`` → ``["armature", "walk", "cycle", "02"]``."""
    parts = re.split(r"[^0-9A-Za-z]+", name)
    return [w.lower() for part in parts for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", part)]


def _moves(clip: AnimationClip) -> bool:
    return clip.num_frames > 1 and clip.duration > 0


def named(names: list[str], wanted: str) -> list[int]:
    """The clips called ``wanted``: exactly, else those whose name ends with ``_wanted`` (``guy_jab`` for ``jab``)."""
    return [k for k, n in enumerate(names) if n == wanted] or [k for k, n in enumerate(names) if n.endswith("_" + wanted)]


def find_roles(clips: list[AnimationClip], roles: tuple[str, ...] = tuple(ROLE_WORDS)) -> dict[str, AnimationClip]:
    """Each role in ``roles`` that a clip's name gives, to that clip; with one clip and no walk found, the clip is
    the walk and its first frame, held, the idle."""
    out: dict[str, AnimationClip] = {}
    for role in roles:
        best = None
        for index, clip in enumerate(clips):
            said = words(clip.name)
            joined = "".join(said)
            if not _moves(clip) or (role == "idle" and (NOT_IDLE & set(said) or joined in NOT_IDLE)):
                continue
            if not any(w in ROLE_WORDS[role] for w in said) and not any(joined.startswith(w) for w in ROLE_WORDS[role]):
                continue
            rank = (sum(w in QUALIFIERS for w in said), len(said), len(clip.name), index)
            if best is None or rank < best[0]:
                best = (rank, clip)
        if best is not None and all(best[1] is not c for c in out.values()):
            out[role] = best[1]
    moving = [c for c in clips if _moves(c)]
    if "walk" in roles and "walk" not in out and len(moving) == 1:
        out["walk"] = moving[0]
    if "idle" in roles and "idle" not in out and "walk" in out and len(moving) == 1:
        out["idle"] = held_first_frame(out["walk"])
    return out


def held_first_frame(clip: AnimationClip) -> AnimationClip:
    """A one-second clip that holds ``clip``'s first frame: the idle of a model whose one clip is its walk."""
    frames = max(2, int(round(clip.fps)))

    def held(track):
        return None if track is None else track[:1].repeat(frames, axis=0)
    return replace(clip, name=f"{clip.name} (first frame)", translations=held(clip.translations),
                   rotations=held(clip.rotations), scales=held(clip.scales), stretch=held(clip.stretch))
