"""Scenes as data: a TOML file (read with ``tomllib``) listing characters with their roles, props, the ground, the
camera and the light, as Godot's ``.tscn`` or a Unity scene. :func:`read_scene` checks it (one line naming the
file, the key and its line for anything unknown, mistyped, missing or contradictory); :func:`build_scene` makes
the playable scene of it, without GL.

    [[character]]
    role = "player"                  # player | npc | idle | clip
    model = "sample"                 # "sample", a .glb/.gltf/.fbx path, or obj/weights/htr keys
    position = [0, 0, 0]             # cm, Y up
    [[prop]]
    center = [300, 40, -200]
    size = [80, 80, 80]

Every key is in :data:`KEYS`; paths are relative to the scene file. Walk and run speeds are measured from the
clips' strides, as for the sample.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from engine.errors import EngineError, FormatError

ROLES = ("player", "npc", "idle", "clip")
NUMBER, TEXT, FLAG = (int, float), (str,), (bool,)
CHARACTER = {"role": TEXT, "model": TEXT, "obj": TEXT, "weights": TEXT, "htr": (str, list), "position": "vec3",
             "heading": NUMBER, "scale": NUMBER, "tint": "vec3", "clips": dict, "actions": dict, "upper": TEXT,
             "clip": TEXT, "radius": NUMBER, "feet": list, "speeds": dict}
KEYS = {
    "scene": {"seed": (int,), "name": TEXT},
    "camera": {"distance": NUMBER, "pitch": NUMBER, "yaw": NUMBER, "height": NUMBER, "smoothing": NUMBER},
    "ground": {"size": "vec2", "colour": "vec3", "grid": FLAG, "grid_step": NUMBER, "grid_colour": "vec3"},
    "light": {"direction": "vec3", "sky": "vec3"},
    "character": CHARACTER,
    "crowd": {**CHARACTER, "count": (int,), "ring": "vec2", "start": NUMBER},
    "prop": {"center": "vec3", "size": "vec3", "kind": TEXT, "colour": "vec3", "mass": NUMBER, "friction": NUMBER},
    "physics": {"gravity": "vec3", "step": NUMBER},
}
ARRAYS = ("character", "crowd", "prop")
PROP_KINDS = ("box", "step", "ramp", "dynamic")  # dynamic: a box that falls and is pushed (it has a mass, kg)


@dataclass
class SceneSpec:
    """A checked scene file: its tables as dicts (arrays of tables as lists), and where it is."""

    path: Path
    text: str
    tables: dict[str, object] = field(default_factory=dict)

    def get(self, table: str, key: str, default=None):
        return self.tables.get(table, {}).get(key, default)

    def relative(self, value: str) -> Path:
        path = Path(value)
        return path if path.is_absolute() else self.path.parent / path


def locate(text: str, table: str, index: int | None, key: str | None) -> int | None:
    """The line (1-based) of ``key`` in the ``index``-th ``[[table]]`` (or in ``[table]``), or of the header."""
    header = re.compile(rf"^\s*\[\[\s*{re.escape(table)}\s*\]\]" if index is not None else rf"^\s*\[\s*{re.escape(table)}\s*\]")
    lines = text.splitlines()
    seen, start = -1, None
    for k, line in enumerate(lines):
        if header.match(line):
            seen += 1
            if index is None or seen == index:
                start = k
                break
    if start is None:
        return None
    if key is None:
        return start + 1
    for k in range(start + 1, len(lines)):
        if re.match(r"^\s*\[", lines[k]):
            break
        if re.match(rf"^\s*\"?{re.escape(key)}\"?\s*=", lines[k]):
            return k + 1
    return start + 1


def _fail(spec_path: Path, text: str, table: str, index: int | None, key: str | None, expected: str) -> FormatError:
    line = locate(text, table, index, key)
    where = f"[[{table}]] #{index + 1}" if index is not None else f"[{table}]"
    place = f"line {line} {where}" if line else where
    return FormatError(spec_path, f"{place}{' ' + key if key else ''}", expected)


def _check_value(value, kind) -> str | None:
    """What is wrong with ``value`` for ``kind``, or None."""
    if kind in ("vec2", "vec3"):
        n = int(kind[-1])
        ok = isinstance(value, list) and len(value) == n and all(isinstance(v, NUMBER) and not isinstance(v, bool)
                                                                  and np.isfinite(v) for v in value)
        return None if ok else f"expected {n} finite numbers, e.g. [{', '.join(['0'] * n)}], got {value!r}"
    if isinstance(value, bool) and kind is not FLAG:
        return f"expected {' or '.join(t.__name__ for t in kind)}, got {value!r}"
    if not isinstance(value, kind if isinstance(kind, tuple) else (kind,)):
        names = " or ".join(t.__name__ for t in (kind if isinstance(kind, tuple) else (kind,)))
        return f"expected {names.replace('str', 'a string').replace('dict', 'a table').replace('list', 'a list')}, " \
               f"got {value!r}"
    if isinstance(value, float) and not np.isfinite(value):
        return f"expected a finite number, got {value!r}"
    return None


def read_scene(path: str | Path) -> SceneSpec:
    """The scene file, checked: known tables and keys, value types, roles, files that exist, one player."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the scene file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise FormatError(path, None, "a scene file is UTF-8 TOML text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FormatError(path, None, f"not valid TOML ({exc})") from None
    spec = SceneSpec(path, text, data)
    for table, value in data.items():
        if table not in KEYS:
            raise _fail(path, text, table, None, None, f"unknown table [{table}]; a scene has {', '.join(KEYS)}")
        entries = value if table in ARRAYS else [value]
        if table in ARRAYS and not isinstance(value, list):
            raise _fail(path, text, table, None, None, f"{table} is an array of tables: write [[{table}]]")
        for k, entry in enumerate(entries):
            index = k if table in ARRAYS else None
            for key, item in entry.items():
                if key not in KEYS[table]:
                    raise _fail(path, text, table, index, key, f"unknown key {key!r}; [{table}] takes "
                                f"{', '.join(KEYS[table])}")
                problem = _check_value(item, KEYS[table][key])
                if problem:
                    raise _fail(path, text, table, index, key, problem)
            _check_entry(spec, table, index, entry)
    players = [k for k, c in enumerate(data.get("character", [])) if c.get("role", "npc") == "player"]
    players += [k for k, c in enumerate(data.get("crowd", [])) if c.get("role", "npc") == "player"]
    if len(players) > 1:
        raise _fail(path, text, "character", players[1], "role", "a scene has one player; this is the second")
    if not data.get("character") and not data.get("crowd"):
        raise FormatError(path, None, "a scene needs at least one [[character]]")
    return spec


def _check_entry(spec: SceneSpec, table: str, index: int | None, entry: dict) -> None:
    path, text = spec.path, spec.text
    if table in ("character", "crowd"):
        role = entry.get("role", "npc")
        if role not in ROLES:
            raise _fail(path, text, table, index, "role", f"expected one of {', '.join(ROLES)}, got {role!r}")
        if role == "clip" and "clip" not in entry:
            raise _fail(path, text, table, index, "role", "role = \"clip\" needs clip = \"NAME\" (the clip it loops)")
        lab = [k for k in ("obj", "weights", "htr") if k in entry]
        if lab and "model" in entry:
            raise _fail(path, text, table, index, lab[0], "give model or obj/weights/htr, not both")
        if lab and len(lab) < 3:
            missing = next(k for k in ("obj", "weights", "htr") if k not in entry)
            raise _fail(path, text, table, index, lab[0], f"obj, weights and htr go together ({missing} is missing)")
        model = str(entry.get("model", "sample"))
        if model != "sample" and not model.lower().endswith((".glb", ".gltf", ".fbx")):
            stem = Path(model).stem
            lab_keys = (f'obj = "{model}", weights = "{stem}_weights.xml", htr = ["{stem}_walk.htr", ...]'
                        if model.lower().endswith(".obj") else "obj = ..., weights = ..., htr = [...]")
            raise _fail(path, text, table, index, "model", f"expected \"sample\" or a .glb, .gltf or .fbx file, got "
                        f"{model!r}; a character of the lab's three files takes {lab_keys}")
        files = [model] if model != "sample" else []
        files += [entry[k] for k in ("obj", "weights") if k in entry]
        htr = entry.get("htr", [])
        files += [htr] if isinstance(htr, str) else list(htr)
        for name in files:
            if not spec.relative(name).is_file():
                key = next(k for k in ("model", "obj", "weights", "htr") if k in entry and
                           (entry[k] == name or (isinstance(entry[k], list) and name in entry[k])))
                raise _fail(path, text, table, index, key, f"no such file {name!r} (paths are relative to the scene file)")
        if entry.get("scale", 1) <= 0:
            raise _fail(path, text, table, index, "scale", f"expected a number above 0, got {entry['scale']!r}")
    if table == "prop":
        for key in ("center", "size"):
            if key not in entry:
                raise _fail(path, text, table, index, None, f"a prop needs {key} = [x, y, z]")
        if entry.get("kind", "box") not in PROP_KINDS:
            raise _fail(path, text, table, index, "kind", f"expected one of {', '.join(PROP_KINDS)}, got "
                        f"{entry['kind']!r}")
        if min(entry["size"]) <= 0:
            raise _fail(path, text, table, index, "size", f"every size must be above 0, got {entry['size']!r}")
        dynamic = entry.get("kind", "box") == "dynamic"
        if "mass" in entry and not dynamic:
            raise _fail(path, text, table, index, "mass", "only a kind = \"dynamic\" prop has a mass (the others "
                        "never move)")
        if dynamic and entry.get("mass", 1.0) <= 0:
            raise _fail(path, text, table, index, "mass", f"expected a mass above 0 (kg), got {entry['mass']!r}")
        if entry.get("friction", 0.8) < 0:
            raise _fail(path, text, table, index, "friction", f"expected 0 or more, got {entry['friction']!r}")
    if table == "physics" and not 0 < entry.get("step", 1 / 240) <= 0.1:
        raise _fail(path, text, table, index, "step", f"expected a physics step above 0 and at most 0.1 s, got "
                    f"{entry['step']!r}")


def scene_error(spec: SceneSpec, table: str, index: int | None, key: str | None, expected: str) -> EngineError:
    """An error found while building (a clip name the model does not have, say), placed like the checks'."""
    return _fail(spec.path, spec.text, table, index, key, expected)
