"""``python -m engine info FILE [--json]``: what an OBJ, HTR or weights file holds."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from engine.errors import FormatError
from engine.formats import read_htr, read_obj, read_weights


def add_parser(sub) -> None:
    p = sub.add_parser("info", help="summarise an OBJ, HTR or weights XML file")
    p.add_argument("file", type=Path)
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(run=run)


def kind_of(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in (".obj", ".htr", ".xml"):
        return suffix[1:]
    try:
        head = path.read_bytes()[:512].lstrip()
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the file ({exc.strerror})") from None
    if head.startswith(b"<"):
        return "xml"
    if b"[Header]" in head:
        return "htr"
    return "obj"


def summarise(path: Path) -> dict:
    kind = kind_of(path)
    if kind == "obj":
        m = read_obj(path)
        lo, hi = m.bounding_box()
        return {"kind": "OBJ", "vertices": m.vertex_count, "normals": len(m.normals), "uvs": len(m.uvs),
                "faces": len(m.triangles), "gpu_vertices": len(m.corners),
                "pieces": [name for name, _ in m.pieces], "materials": [n for n, _ in m.material_ranges],
                "bbox_min": lo.round(4).tolist(), "bbox_max": hi.round(4).tolist()}
    if kind == "htr":
        h = read_htr(path)
        return {"kind": "HTR", "segments": len(h.segments), "root": h.root, "frames": h.num_frames,
                "first_frame": int(h.frame_numbers[0]) if h.num_frames else None, "fps": h.fps,
                "rotation_order": h.rotation_order, "units": h.units,
                "rotation_units": "degrees" if h.degrees else "radians", "scale_factor": h.scale_factor}
    w = read_weights(path)
    _, counts, sums = w.referenced()
    weighted = sums[sums > 0]
    return {"kind": "weights", "shape": w.shape_name, "shape_points": len(w.points), "joints": len(w.joints),
            "largest_index": w.max_index, "max_influences": int(counts.max()) if len(counts) else 0,
            "sum_min": float(np.round(weighted.min(), 6)) if len(weighted) else None,
            "sum_max": float(np.round(weighted.max(), 6)) if len(weighted) else None,
            "unweighted_vertices": w.vertex_count() - len(weighted)}


def run(args) -> int:
    summary = summarise(args.file)
    if args.json:
        print(json.dumps(_finite(summary), indent=2, allow_nan=False))
    else:
        print(f"{args.file}")
        for key, value in summary.items():
            print(f"  {key:>20}: {value}")
    return 0


def _finite(value):
    """``value`` with every NaN or infinity replaced by None: JSON has no such numbers."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
