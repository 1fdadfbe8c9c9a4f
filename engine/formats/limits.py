"""Sane magnitudes at the reader boundary: values past these are broken files, refused with a clear error.

Coordinates beyond ``MAX_COORDINATE`` overflow once squared or carried through a pose; indices beyond
``MAX_INDEX`` would make arrays larger than any mesh; more than ``MAX_FRAMES`` sampled frames is a
duration or frame rate that is wrong, not a long clip.
"""

MAX_COORDINATE = 1e9
MAX_INDEX = 2**31 - 1
MAX_FRAMES = 100_000
