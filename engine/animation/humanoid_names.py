"""One name for each humanoid joint, whatever convention a rig was named in: Mixamo's (and Maya HumanIK's),
Unreal's mannequin, 3ds Max's Biped, Blender's Rigify and Unity's, so that a clip of one rig plays on a rig of
another with no joint map (as Unity's Humanoid avatar maps bones by name).

The name is Mixamo's (``LeftUpLeg``, ``Spine1``, ``RightHandIndex2``): ``thigh_l`` (Unreal), ``Bip01 L Thigh``
(Biped), ``DEF-thigh.L`` (Rigify), ``UpperLeg.L`` and ``LeftUpperLeg`` (Unity) are all ``LeftUpLeg``; Unity's
``Chest`` and ``UpperChest`` are ``Spine1`` and ``Spine2``. Joints with no humanoid part (twist bones, IK targets,
end sites, a root) have none.
"""

from __future__ import annotations

import re

PARTS = {  # a sided part's words -> its Mixamo name
    "Shoulder": ("shoulder", "clavicle", "collar", "collarbone"),
    "Arm": ("arm", "upperarm", "uparm"),
    "ForeArm": ("forearm", "lowerarm", "elbow"),
    "Hand": ("hand", "wrist"),
    "UpLeg": ("upleg", "thigh", "upperleg"),
    "Leg": ("leg", "calf", "shin", "lowerleg", "knee"),
    "Foot": ("foot", "ankle"),
    "ToeBase": ("toebase", "toe", "toes", "toe0", "ball"),
}
SIDED = {word: part for part, words in PARTS.items() for word in words}
MIDDLE = {"hips": "Hips", "pelvis": "Hips", "neck": "Neck", "neck01": "Neck", "neck1": "Neck", "head": "Head",
          "chest": "Spine1", "upperchest": "Spine2"}  # (Unity's Chest and UpperChest are Mixamo's Spine1 and Spine2)
FINGER = re.compile(r"(?:hand)?(thumb|index|middle|ring|pinky)0?([1-4])")
SPINE = re.compile(r"spine(0?)([0-9]?)")
PREFIXES = re.compile(r"^(?:bip(?:ed)?\d*\s*|def[-_.]|character\d*_)", re.I)
OTHER_RIGIFY = re.compile(r"^(?:org|mch|ctrl|vis)[-_.]", re.I)  # Rigify's copies of its DEF bones


def humanoid_name(name: str) -> str | None:
    """The joint's Mixamo name, or None when it is no humanoid part (or its convention is not one of these)."""
    core = name.rsplit(":", 1)[-1].strip()
    if OTHER_RIGIFY.match(core):
        return None
    rigify = re.match(r"def[-_.]", core, re.I) is not None
    core = PREFIXES.sub("", core)
    tokens = [t for t in re.split(r"[\s_.\-]+", core) if t]
    side = ""
    if len(tokens) > 1 and tokens[0].lower() in ("l", "r"):
        side = tokens.pop(0).lower()
    elif len(tokens) > 1 and tokens[-1].lower() in ("l", "r"):
        side = tokens.pop().lower()
    word = "".join(tokens).lower()
    if not side:
        for letter, full in (("l", "left"), ("r", "right")):
            if word.startswith(full) or word.endswith(full):
                side = letter
                word = word[len(full):] if word.startswith(full) else word[: -len(full)]
                break
    if side:
        prefix = "Left" if side == "l" else "Right"
        if word in SIDED:
            return prefix + SIDED[word]
        finger = FINGER.fullmatch(word)
        return f"{prefix}Hand{finger[1].capitalize()}{finger[2]}" if finger else None
    if word in MIDDLE:
        return MIDDLE[word]
    spine = SPINE.fullmatch(word)
    if spine is None or rigify:  # (Rigify's spine chain starts at the hips: not Mixamo's)
        return None
    padded, number = spine[1] == "0", int(spine[2] or 0)
    if padded:  # Unreal's spine_01, spine_02, spine_03 are Mixamo's Spine, Spine1, Spine2
        return None if number == 0 else "Spine" if number == 1 else f"Spine{number - 1}"
    return "Spine" if number == 0 else f"Spine{number}"


def humanoid_index(names: list[str]) -> dict[str, int]:
    """Each humanoid name that exactly one of ``names`` has -> that joint's index (a name two joints share is
    left out: which one is meant cannot be told)."""
    found: dict[str, list[int]] = {}
    for k, name in enumerate(names):
        part = humanoid_name(name)
        if part is not None:
            found.setdefault(part, []).append(k)
    return {part: ks[0] for part, ks in found.items() if len(ks) == 1}
