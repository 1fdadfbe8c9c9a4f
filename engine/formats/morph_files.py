"""Morph targets beside the lab's files: one OBJ per shape, as Maya's blend shape targets are whole meshes, and a JSON.

The lab's OBJ, weights XML and HTR cannot hold morph targets. ``convert`` writes them beside:

- ``<name>_morph_<target>.obj`` (an in-between: ``<name>_morph_<target>_at_<weight>.obj``): the bind mesh with the
  shape whole, the same ``v`` lines and faces (its delta is the difference of the ``v`` lines);
- ``<name>_morphs.json``: each target's name, rest weight and shapes (file, full weight), and per HTR file (by its
  name without ``.htr``) the weight of each target it animates at every one of its frames (``null``: left alone).

:func:`read_morph_files` reads them back for :meth:`SkinnedGameObject.load
<engine.skinning.skinned_game_object.SkinnedGameObject.load>` (normals are made again from the positions: the OBJ
targets' normals are not read).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from engine.errors import FormatError
from engine.formats.files import atomic_write_bytes, read_bytes
from engine.formats.morph_targets import MorphShape, MorphTargets
from engine.formats.obj import OBJMesh, read_obj, write_obj

SUFFIX = "_morphs.json"


def morph_json_for(obj: str | Path) -> Path:
    """Where an OBJ's morph targets are, if it has any: ``<stem>_morphs.json`` beside it."""
    obj = Path(obj)
    return obj.with_name(obj.stem + SUFFIX)


def _file_label(name: str) -> str:
    return re.sub(r"\W+", "_", name).strip("_") or "target"


def write_morph_files(targets: MorphTargets, mesh: OBJMesh, tracks: dict[str, np.ndarray], folder: Path,
                      name: str) -> list[str]:
    """Write every shape as an OBJ and the JSON into ``folder``; ``tracks``: HTR file stem → (F,C) weights (NaN where
    a clip leaves a target alone). Returns the file names written."""
    written, entries, used = [], [], set()
    for c, channel in enumerate(targets.names):
        shapes = []
        for s, shape in enumerate(targets.shapes):
            if shape.channel != c:
                continue
            label = _file_label(channel) + ("" if shape.full_weight == 1.0 else f"_at_{shape.full_weight:g}")
            file_name = f"{name}_morph_{label}.obj"
            while file_name in used:
                file_name = file_name[:-4] + "_.obj"
            used.add(file_name)
            whole = mesh.copy()
            whole.positions = mesh.positions + targets.dense(s, mesh.vertex_count)
            whole.materials, whole.mtllib = {}, []
            write_obj(whole, folder / file_name, header=f"{name}: morph target {channel!r} whole (full weight "
                      f"{shape.full_weight:g}); its delta is the difference from {name}.obj", write_mtl=False)
            shapes.append({"file": file_name, "full_weight": float(shape.full_weight)})
            written.append(file_name)
        entries.append({"name": channel, "default": float(targets.defaults[c]), "shapes": shapes})
    clips = {stem: {"weights": {channel: [None if np.isnan(w) else round(float(w), 9) for w in weights[:, c]]
                                for c, channel in enumerate(targets.names) if not np.isnan(weights[:, c]).all()}}
             for stem, weights in tracks.items()}
    document = {"mesh": f"{name}.obj", "targets": entries, "clips": clips}
    atomic_write_bytes(folder / f"{name}{SUFFIX}", json.dumps(document, indent=1).encode())
    return [*written, f"{name}{SUFFIX}"]


def read_morph_files(path: str | Path, mesh: OBJMesh) -> tuple[MorphTargets, dict[str, tuple[list[str], np.ndarray]]]:
    """The targets of ``<name>_morphs.json`` on ``mesh`` (the OBJ beside it), and per HTR stem its weight tracks
    (target names, (F,M) weights with NaN where left alone). A FormatError names the file and the key that is wrong."""
    path = Path(path)
    try:
        document = json.loads(read_bytes(path))
    except (ValueError, UnicodeDecodeError) as exc:
        raise FormatError(path, None, f"not a readable JSON file ({exc})") from None
    if not isinstance(document, dict) or not isinstance(document.get("targets"), list):
        raise FormatError(path, "targets", "expected an object with a list of targets")
    names, defaults, shapes = [], [], []
    for k, entry in enumerate(document["targets"]):
        where = f"targets[{k}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str) or not isinstance(
                entry.get("shapes"), list) or not entry["shapes"]:
            raise FormatError(path, where, "expected {name, default, shapes: [{file, full_weight}, ...]}")
        names.append(entry["name"])
        defaults.append(_number(path, f"{where}.default", entry.get("default", 0.0)))
        for s, shape in enumerate(entry["shapes"]):
            there = f"{where}.shapes[{s}]"
            if not isinstance(shape, dict) or not isinstance(shape.get("file"), str):
                raise FormatError(path, there, "expected {file, full_weight}")
            whole = read_obj(path.parent / Path(shape["file"]).name, load_materials=False)
            if whole.vertex_count != mesh.vertex_count:
                raise FormatError(path.parent / shape["file"], None, f"morph target {entry['name']!r} has "
                                  f"{whole.vertex_count} vertices, its mesh {mesh.vertex_count}: a target needs the "
                                  "vertex count of its mesh")
            delta = whole.positions - mesh.positions
            moved = np.flatnonzero((np.abs(delta) > 0).any(axis=1))
            shapes.append(MorphShape(k, _number(path, f"{there}.full_weight", shape.get("full_weight", 1.0)), moved,
                                     delta[moved]))
    targets = MorphTargets(names, shapes, np.array(defaults))
    targets.check(mesh.vertex_count, path, Path(document.get("mesh") or path.stem).stem)
    tracks = {}
    clips = document.get("clips") or {}
    if not isinstance(clips, dict):
        raise FormatError(path, "clips", "expected an object: HTR file name → {weights: {target: [per frame]}}")
    for stem, clip in clips.items():
        weights = clip.get("weights") if isinstance(clip, dict) else None
        if not isinstance(weights, dict):
            raise FormatError(path, f"clips.{stem}", "expected {weights: {target: [one weight per frame]}}")
        columns, lengths = [], set()
        for target, values in weights.items():
            if target not in names or not isinstance(values, list):
                raise FormatError(path, f"clips.{stem}.weights.{target}", f"expected a list of weights of one of "
                                  f"the targets ({', '.join(names)})")
            columns.append((target, np.array([np.nan if v is None else _number(path, f"clips.{stem}.weights.{target}",
                                                                              v) for v in values])))
            lengths.add(len(values))
        if len(lengths) > 1:
            raise FormatError(path, f"clips.{stem}.weights", f"the tracks have different lengths ({sorted(lengths)}): "
                              "one weight per frame of the clip each")
        if columns:
            tracks[stem] = ([t for t, _ in columns], np.column_stack([v for _, v in columns]))
    return targets, tracks


def _number(path: Path, where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise FormatError(path, where, f"expected a finite number, got {value!r}")
    return float(value)
