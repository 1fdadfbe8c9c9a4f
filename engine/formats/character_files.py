"""The lab's files of one character named by its OBJ: ``<stem>_weights.xml`` and ``<stem>_*.htr`` beside it (the
names the converters write)."""

from __future__ import annotations

from pathlib import Path

from engine.errors import EngineError


def character_files(obj: Path, weights: Path | None, htr: list[Path] | None) -> tuple[Path, Path, list[Path]]:
    """The OBJ, weights and HTR files of a character named by its OBJ (sibling files by the converter's names)."""
    weights = weights or obj.with_name(f"{obj.stem}_weights.xml")
    clips = htr or sorted(p for p in obj.parent.glob(f"{obj.stem}_*") if p.suffix.lower() == ".htr")
    if not obj.is_file():
        raise EngineError(f"{obj}: no such OBJ file")
    if not weights.is_file():
        raise EngineError(f"{weights}: no weights file for {obj.name} (give --weights)")
    if not clips:
        raise EngineError(f"{obj.parent}: no {obj.stem}_*.htr clips beside {obj.name} (give --htr)")
    return obj, weights, clips
