"""A character-skinning engine: the skinning lab's OBJ + HTR + weights pipeline, in Python."""

from engine.errors import EngineError, FormatError

__all__ = ["EngineError", "FormatError"]
