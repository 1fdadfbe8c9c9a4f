"""Motion Analysis HTR (skeleton, bind pose, animation), read and written as FORMATS.md describes.

The reader keeps the file's own numbers (file units, degrees or radians); ``engine.animation``
turns them into transforms. Arrays: ``base`` (N,7) ``Tx Ty Tz Rx Ry Rz BoneLength`` and
``frames`` (N,F,7) ``Tx Ty Tz Rx Ry Rz BoneScaleFactor``, segments in hierarchy order.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np

from engine.errors import FormatError
from engine.formats.files import atomic_write_text, read_bytes, without_bom
from engine.formats.limits import MAX_COORDINATE, MIN_FPS, MIN_SCALE
from engine.maths.rotation import ROTATION_ORDERS

UNIT_TO_CM = {"mm": 0.1, "cm": 1.0, "m": 100.0}
_HEADER_KEYS = ["FileType", "DataType", "FileVersion", "NumSegments", "NumFrames", "DataFrameRate",
                "EulerRotationOrder", "CalibrationUnits", "RotationUnits", "GlobalAxisofGravity",
                "BoneLengthAxis", "ScaleFactor"]
_CANONICAL = {k.lower(): k for k in _HEADER_KEYS}


@dataclass
class HTRFile:
    """The contents of an HTR file."""

    segments: list[str]
    parents: list[str | None]
    base: np.ndarray
    frames: np.ndarray
    frame_numbers: np.ndarray
    header: dict[str, str] = field(default_factory=dict)
    path: Path | None = None

    # -- header, typed ---------------------------------------------------------------------------
    @property
    def rotation_order(self) -> str:
        return self.header.get("EulerRotationOrder", "ZYX").upper()

    @property
    def fps(self) -> float:
        return float(self.header.get("DataFrameRate", 30))

    @property
    def units(self) -> str:
        return self.header.get("CalibrationUnits", "mm").lower()

    @property
    def degrees(self) -> bool:
        return self.header.get("RotationUnits", "Degrees").lower().startswith("deg")

    @property
    def scale_factor(self) -> float:
        return float(self.header.get("ScaleFactor", 1.0))

    @property
    def to_cm(self) -> float:
        """Factor that takes the file's translations to centimetres (the working unit)."""
        return UNIT_TO_CM[self.units] * self.scale_factor

    @property
    def num_frames(self) -> int:
        return self.frames.shape[1]

    @property
    def root(self) -> str:
        return self.segments[self.parents.index(None)]

    def parent_indices(self) -> np.ndarray:
        """Index of each segment's parent, -1 for the root(s)."""
        index = {name: i for i, name in enumerate(self.segments)}
        return np.array([-1 if p is None else index[p] for p in self.parents], dtype=np.int64)


# Sane header values: a frame rate or scale outside these ranges is a broken file, and would overflow the pose.
HEADER_RANGES = {"DataFrameRate": (MIN_FPS, 1e5), "ScaleFactor": (1e-6, 1e6), "NumSegments": (1, 1e5),
                 "NumFrames": (1, 1e8)}


def _number(path, line_no: int, text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FormatError(path, f"line {line_no}", f"{what} must be a number, got {text!r}") from None
    if not abs(value) <= MAX_COORDINATE:
        raise FormatError(path, f"line {line_no}",
                          f"{what} must be a finite number of magnitude at most {MAX_COORDINATE:g}, got {text!r}")
    return value


def _row(path, line_no: int, parts: list[str], names: tuple[str, ...], context: str) -> list[float]:
    if len(parts) != len(names):
        raise FormatError(path, f"line {line_no}",
                          f"{context}: expected {len(names)} columns ({' '.join(names)}), got {len(parts)}")
    return [_number(path, line_no, p, n) for p, n in zip(parts, names, strict=True)]


_BASE_COLS = ("name", "Tx", "Ty", "Tz", "Rx", "Ry", "Rz", "BoneLength")
_FRAME_COLS = ("frame", "Tx", "Ty", "Tz", "Rx", "Ry", "Rz", "BoneScaleFactor")


def read_htr(path: str | PathLike) -> HTRFile:
    """Read an HTR file; bad input raises :class:`FormatError` naming the line."""
    path = Path(path)
    data = read_bytes(path)
    return parse_htr(without_bom(data).decode("utf-8", errors="replace"), path)


def parse_htr(text: str, path: str | PathLike | None = None) -> HTRFile:
    """Parse HTR text; ``path`` names the file in errors."""
    header: dict[str, str] = {}
    hierarchy: list[tuple[str, str, int]] = []
    base: dict[str, tuple[list[float], int]] = {}
    tracks: dict[str, list[tuple[int, list[float], int]]] = {}
    section: str | None = None
    section_line = 0
    seen_sections: set[str] = set()
    ended = False
    for line_no, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if ended:  # a student's exporter appended an OBJ, say: the HTR ends at its marker
            warnings.warn(f"{path}: text after [EndOfFile] (from line {line_no} on) is not HTR; ignored", stacklevel=3)
            break
        if line.startswith("["):
            if not line.endswith("]") or len(line) < 3:
                raise FormatError(path, f"line {line_no}", f"a section name in brackets, got {line!r}")
            section, section_line = line[1:-1].strip(), line_no
            key = section.lower()
            if key in seen_sections:
                raise FormatError(path, f"line {line_no}", f"section [{section}] appears twice")
            seen_sections.add(key)
            if key == "endoffile":
                ended = True
            elif key not in ("header", "segmentnames&hierarchy", "baseposition"):
                if "segmentnames&hierarchy" not in seen_sections:
                    raise FormatError(path, f"line {line_no}",
                                      f"[{section}] before [SegmentNames&Hierarchy]")
                if section not in {h[0] for h in hierarchy}:
                    raise FormatError(path, f"line {line_no}",
                                      f"[{section}] is not a segment named in [SegmentNames&Hierarchy]")
                tracks[section] = []
            continue
        parts = line.split()
        if section is None:
            raise FormatError(path, f"line {line_no}", "expected a section such as [Header] first")
        key = section.lower()
        if key == "header":
            if len(parts) < 2:
                raise FormatError(path, f"line {line_no}", f"a header line is 'Key Value', got {line!r}")
            name = _CANONICAL.get(parts[0].lower(), parts[0])
            header[name] = " ".join(parts[1:])
        elif key == "segmentnames&hierarchy":
            if len(parts) != 2:
                raise FormatError(path, f"line {line_no}",
                                  f"a hierarchy line is 'child parent', got {len(parts)} columns")
            hierarchy.append((parts[0], parts[1], line_no))
        elif key == "baseposition":
            if len(parts) != len(_BASE_COLS):
                raise FormatError(path, f"line {line_no}", f"[BasePosition]: expected 8 columns "
                                  f"({' '.join(_BASE_COLS)}), got {len(parts)}")
            values = [_number(path, line_no, p, n) for p, n in zip(parts[1:], _BASE_COLS[1:], strict=True)]
            if parts[0] in base:
                raise FormatError(path, f"line {line_no}", f"segment {parts[0]!r} has two base positions")
            base[parts[0]] = (values, line_no)
        elif key != "endoffile":
            values = _row(path, line_no, parts, _FRAME_COLS, f"[{section}]")
            if values[0] != int(values[0]):
                raise FormatError(path, f"line {line_no}", f"frame number must be an integer, got {parts[0]!r}")
            if not abs(values[7]) >= MIN_SCALE:
                raise FormatError(path, f"line {line_no}", f"BoneScaleFactor must be at least {MIN_SCALE:g} in "
                                  f"magnitude (a joint scaled to nothing cannot be posed), got {parts[7]!r}")
            tracks[section].append((int(values[0]), values[1:], line_no))
    return _assemble(path, header, hierarchy, base, tracks, seen_sections, ended, section_line)


def _assemble(path, header, hierarchy, base, tracks, seen_sections, ended, last_line) -> HTRFile:
    for needed, title in (("header", "[Header]"), ("segmentnames&hierarchy", "[SegmentNames&Hierarchy]"),
                          ("baseposition", "[BasePosition]")):
        if needed not in seen_sections:
            raise FormatError(path, None, f"missing section {title}")
    order = header.get("EulerRotationOrder", "ZYX").upper()
    if order not in ROTATION_ORDERS:
        raise FormatError(path, "[Header] EulerRotationOrder",
                          f"unknown rotation order {order!r}; expected one of {', '.join(ROTATION_ORDERS)}")
    units = header.get("CalibrationUnits", "mm").lower()
    if units not in UNIT_TO_CM:
        raise FormatError(path, "[Header] CalibrationUnits", f"expected mm, cm or m, got {units!r}")
    rot_units = header.get("RotationUnits", "Degrees").lower()
    if not (rot_units.startswith("deg") or rot_units.startswith("rad")):
        raise FormatError(path, "[Header] RotationUnits", f"expected Degrees or Radians, got {rot_units!r}")
    for key, (low, high) in HEADER_RANGES.items():
        if key in header:
            try:
                value = float(header[key])
            except ValueError:
                value = float("nan")
            if not low <= value <= high:
                raise FormatError(path, f"[Header] {key}", f"expected a number from {low:g} to {high:g}, "
                                  f"got {header[key]!r}")
    for key in ("NumSegments", "NumFrames"):
        if key in header and not header[key].isdigit():
            raise FormatError(path, f"[Header] {key}", f"expected a whole number, got {header[key]!r}")
    segments: list[str] = []
    parents: list[str | None] = []
    for child, parent, line_no in hierarchy:
        if child in segments:
            raise FormatError(path, f"line {line_no}", f"segment {child!r} is named twice in the hierarchy")
        if child.upper() == "GLOBAL":
            raise FormatError(path, f"line {line_no}", "GLOBAL is the root's parent, not a segment")
        segments.append(child)
        parents.append(None if parent.upper() == "GLOBAL" else parent)
    if not segments:
        raise FormatError(path, "[SegmentNames&Hierarchy]", "expected at least one segment")
    names = set(segments)
    for (child, parent, line_no), p in zip(hierarchy, parents, strict=True):
        if p is not None and p not in names:
            raise FormatError(path, f"line {line_no}", f"parent {parent!r} of {child!r} is not a segment")
    parent_of = dict(zip(segments, parents, strict=True))
    for (child, _, line_no) in hierarchy:
        seen, node = {child}, parent_of[child]
        while node is not None:
            if node in seen:
                raise FormatError(path, f"line {line_no}", f"the hierarchy has a cycle through {child!r}")
            seen.add(node)
            node = parent_of[node]
    if "NumSegments" in header and int(float(header["NumSegments"])) != len(segments):
        raise FormatError(path, "[Header] NumSegments",
                          f"header says {header['NumSegments']} segments, the hierarchy names {len(segments)}")
    for name, (_, line_no) in base.items():
        if name not in names:
            raise FormatError(path, f"line {line_no}", f"[BasePosition] names {name!r}, which is not a segment")
    missing = [s for s in segments if s not in base]
    if missing:
        raise FormatError(path, "[BasePosition]", f"no base position for segment {missing[0]!r}")
    order_idx = _hierarchy_order(segments, parents)
    segments = [segments[i] for i in order_idx]
    parents = [parents[i] for i in order_idx]
    num_frames = int(float(header["NumFrames"])) if "NumFrames" in header else None
    missing = [s for s in segments if s not in tracks]
    if missing and (num_frames or 0) > 0:
        raise FormatError(path, None, f"missing the frame section [{missing[0]}]")
    counts = {s: len(tracks.get(s, [])) for s in segments}
    held = set(counts.values())
    if num_frames is not None and len(held) == 1 and num_frames not in held and min(held) > 0:
        warnings.warn(f"{path}: [Header] NumFrames says {num_frames}, but every segment holds {min(held)} frames: "
                      f"reading {min(held)}", stacklevel=3)
        num_frames = min(held)
    if num_frames is None:
        num_frames = max(counts.values())
    if num_frames == 0:
        raise FormatError(path, "[Header] NumFrames", "the file has no frames; an HTR clip needs at least one")
    for s in segments:
        if counts[s] != num_frames:
            raise FormatError(path, f"[{s}]", f"segment {s!r} has {counts[s]} frames, expected {num_frames}"
                              + ("" if ended else " (is the file truncated?)"))
    frame_numbers = np.array([f for f, _, _ in tracks[segments[0]]], dtype=np.int64) if num_frames else \
        np.zeros(0, np.int64)
    for s in segments:
        numbers = [f for f, _, _ in tracks[s]]
        if numbers != frame_numbers.tolist():
            bad = next(i for i, (a, b) in enumerate(zip(numbers, frame_numbers, strict=True)) if a != b)
            raise FormatError(path, f"line {tracks[s][bad][2]}",
                              f"frame {numbers[bad]} of [{s}] where frame {frame_numbers[bad]} was expected "
                              f"(frames of every segment must match [{segments[0]}])")
    if num_frames and (np.diff(frame_numbers) != 1).any():
        bad = int(np.argmax(np.diff(frame_numbers) != 1)) + 1
        raise FormatError(path, f"line {tracks[segments[0]][bad][2]}",
                          f"frames must be numbered consecutively, got {frame_numbers[bad]} after "
                          f"{frame_numbers[bad - 1]}")
    if not ended:
        warnings.warn(f"{path}: no [EndOfFile] after line {last_line}; reading what is there", stacklevel=3)
    base_arr = np.array([base[s][0] for s in segments], dtype=np.float64).reshape(len(segments), 7)
    frames = np.array([[v for _, v, _ in tracks[s]] for s in segments], dtype=np.float64)
    frames = frames.reshape(len(segments), num_frames, 7)
    return HTRFile(segments, parents, base_arr, frames, frame_numbers, header,
                   Path(path) if path is not None else None)


def _hierarchy_order(segments: list[str], parents: list[str | None]) -> list[int]:
    """Indices of the segments with every parent before its children, keeping file order otherwise."""
    index = {name: i for i, name in enumerate(segments)}
    placed: list[int] = []
    done: set[int] = set()

    def place(i: int) -> None:
        if i in done:
            return
        if parents[i] is not None:
            place(index[parents[i]])
        done.add(i)
        placed.append(i)

    for i in range(len(segments)):
        place(i)
    return placed


def write_htr(htr: HTRFile, path: str | PathLike) -> None:
    """Write an :class:`HTRFile` in the layout of the course's exporter."""
    header = dict(htr.header)
    header.setdefault("FileType", "htr")
    header.setdefault("DataType", "HTRS")
    header.setdefault("FileVersion", "1")
    header["NumSegments"] = str(len(htr.segments))
    header["NumFrames"] = str(htr.num_frames)
    header.setdefault("DataFrameRate", "30")
    header.setdefault("EulerRotationOrder", "ZYX")
    header.setdefault("CalibrationUnits", "mm")
    header.setdefault("RotationUnits", "Degrees")
    header.setdefault("GlobalAxisofGravity", "Y")
    header.setdefault("BoneLengthAxis", "Y")
    header.setdefault("ScaleFactor", "1.00")
    out = ["# Motion Analysis HTR (written by skinning-engine)", "[Header]", "# KeyWord<space>Value<CR>"]
    keys = [k for k in _HEADER_KEYS if k in header] + [k for k in header if k not in _HEADER_KEYS]
    out += [f"{k} {header[k]}" for k in keys]
    out += ["[SegmentNames&Hierarchy]", "# ObjectName<tab>ParentObjectName<CR>"]
    out += [f"{s}\t{p or 'GLOBAL'}" for s, p in zip(htr.segments, htr.parents, strict=True)]
    out += ["[BasePosition]", "# ObjectName<tab>Tx<tab>Ty<tab>Tz<tab>Rx<tab>Ry<tab>Rz<tab>BoneLength<CR>"]
    out += [s + "".join(f"\t{v:.6f}" for v in row) for s, row in zip(htr.segments, htr.base, strict=True)]
    for s, track in zip(htr.segments, htr.frames, strict=True):
        out += [f"[{s}]", "# Tx<tab>Ty<tab>Tz<tab>Rx<tab>Ry<tab>Rz<tab>BoneScaleFactor<CR>"]
        out += [f"{n}" + "".join(f"\t{v:.6f}" for v in row) for n, row in zip(htr.frame_numbers, track, strict=True)]
    out.append("[EndOfFile]")
    atomic_write_text(path, "\n".join(out) + "\n")
