"""Argument value types shared by the command lines: each refuses a bad value in one line."""

from __future__ import annotations

import argparse
from pathlib import Path

from engine.formats.limits import MAX_FPS, MIN_FPS


def size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 640x480, got {text!r}") from None
    if not (0 < w <= MAX_SIZE and 0 < h <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"width and height must be 1 to {MAX_SIZE}, got {text!r}")
    return w, h


MAX_SIZE = 8192  # the largest offscreen image llvmpipe and common GPUs render


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def positive_float(text: str, high: float = float("inf")) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (0 < value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number above 0, got {text!r}")
    if value > high:
        raise argparse.ArgumentTypeError(f"must be at most {high:g}, got {text!r}")
    return value


def frame_rate(text: str) -> float:
    """A sampling rate in frames per second, from 0.001 to 1000 (what an HTR file may hold)."""
    value = positive_float(text, MAX_FPS)
    if value < MIN_FPS:
        raise argparse.ArgumentTypeError(f"must be at least {MIN_FPS:g} frames per second, got {text!r}")
    return value


def image_path(suffix: str):
    """An output image path: the right extension, in a folder that exists, not a folder itself."""
    def check(text: str) -> Path:
        path = Path(text)
        if path.suffix.lower() != suffix:
            raise argparse.ArgumentTypeError(f"expected a {suffix} file name, got {text!r}")
        if path.is_dir() or not path.parent.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder or is in a folder that does not exist")
        return path
    return check


def bounded_float(low: float, high: float):
    """A finite number from ``low`` to ``high`` (NaN and infinities refused)."""
    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not low <= value <= high:  # also False for NaN
            raise argparse.ArgumentTypeError(f"must be a finite number from {low:g} to {high:g}, got {text!r}")
        return value
    return check
