"""Sane magnitudes at the reader boundary: values past these are broken files, refused with a clear error.

Coordinates beyond ``MAX_COORDINATE`` overflow once squared or carried through a pose; indices beyond
``MAX_INDEX`` would make arrays larger than any mesh; more than ``MAX_FRAMES`` sampled frames is a
duration or frame rate that is wrong, not a long clip.
"""

MAX_COORDINATE = 1e9
MAX_INDEX = 2**31 - 1
MAX_FRAMES = 100_000
MIN_SCALE = 1e-6      # a joint scaled below this (or to 0) cannot be inverted or posed
MIN_FPS, MAX_FPS = 1e-3, 1000.0  # frame rates a clip may be sampled or stored at (the HTR reader's own range)
