"""Fast OBJ scanning with numpy: classify every line by its keyword and cut out the bodies of one kind.

The reader parses each kind of line in one go (``np.fromstring`` over the joined bodies) and only
falls back to a line-by-line scan to name the offending line when the fast path finds bad data.
"""

from __future__ import annotations

import warnings

import numpy as np

from engine.formats.limits import MAX_COORDINATE

SPACE, TAB, NEWLINE, RETURN = 32, 9, 10, 13


class LineIndex:
    """Start and end (the ``\\n``) of every line of an OBJ file, with the first bytes of each."""

    HEAD = 8

    def __init__(self, data: bytes):
        self.data = data if data.endswith(b"\n") else data + b"\n"
        self.array = np.frombuffer(self.data, np.uint8)
        self.ends = np.flatnonzero(self.array == NEWLINE)
        self.starts = np.concatenate([[0], self.ends[:-1] + 1]).astype(np.int64)
        padded = np.concatenate([self.array, np.zeros(self.HEAD, np.uint8)])
        self.heads = padded[self.starts[:, None] + np.arange(self.HEAD)]

    @property
    def indented(self) -> bool:
        """Whether any line starts with white space (the fast path then defers to the regex scan)."""
        return bool(np.isin(self.heads[:, 0], (SPACE, TAB)).any())

    def select(self, keyword: bytes) -> np.ndarray:
        """Indices of the lines whose first token is ``keyword``."""
        k = len(keyword)
        match = np.all(self.heads[:, :k] == np.frombuffer(keyword, np.uint8), axis=1)
        return np.flatnonzero(match & np.isin(self.heads[:, k], (SPACE, TAB)))

    def bare(self, keyword: bytes) -> np.ndarray:
        """Indices of the lines that hold ``keyword`` and nothing else."""
        k = len(keyword)
        match = np.all(self.heads[:, :k] == np.frombuffer(keyword, np.uint8), axis=1)
        return np.flatnonzero(match & np.isin(self.heads[:, k], (NEWLINE, RETURN)))

    def bodies(self, lines: np.ndarray, keyword: bytes) -> bytes:
        """The chosen ``keyword`` lines without the keyword, each ending with ``\\n``, joined.

        Exporters write each kind of line in long runs, so the runs are sliced whole and the keywords
        then removed at every line start.
        """
        breaks = np.flatnonzero(np.diff(lines) != 1) + 1
        firsts, lasts = lines[np.concatenate([[0], breaks])], lines[np.concatenate([breaks - 1, [len(lines) - 1]])]
        text = b"\n" + b"".join(self.data[a:b] for a, b in zip(self.starts[firsts].tolist(),
                                                                (self.ends[lasts] + 1).tolist(), strict=True))
        return text.replace(b"\n" + keyword + b" ", b"\n").replace(b"\n" + keyword + b"\t", b"\n")[1:]

    def text(self, line: int, skip: int) -> str:
        return self.data[self.starts[line] + skip:self.ends[line]].decode("utf-8", "replace").strip()


def cut(array: np.ndarray, begin: np.ndarray, end: np.ndarray) -> bytes:
    """The bytes ``array[begin[i]:end[i]]`` for every i, joined (ranges in increasing order, disjoint)."""
    marks = np.zeros(len(array) + 1, np.int8)
    np.add.at(marks, begin, 1)
    np.add.at(marks, end, -1)
    return array[np.cumsum(marks[:-1], dtype=np.int8).astype(bool)].tobytes()


def parse_numbers(body: bytes, dtype) -> np.ndarray | None:
    """Every number of ``body`` (white-space separated), or None if anything else is in it."""
    if b"#" in body:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return np.fromstring(body, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            return None


def normalise_spaces(body: bytes) -> bytes:
    """Single spaces between tokens, none at the ends of lines."""
    body = body.replace(b"\t", b" ").replace(b"\r", b" ")
    while b"  " in body:
        body = body.replace(b"  ", b" ")
    return body.replace(b" \n", b"\n").replace(b"\n ", b"\n").lstrip(b" ")


def tokens_per_line(body: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Token count of each line of a :func:`normalise_spaces` body, and the raw bytes."""
    raw = np.frombuffer(body, np.uint8)
    ends = np.flatnonzero(raw == NEWLINE)
    spaces = np.diff(np.searchsorted(np.flatnonzero(raw == SPACE), ends), prepend=0)
    return spaces + 1, raw


def floats(lines: LineIndex, keyword: bytes, width: int) -> np.ndarray | None:
    """(n, width) values of the ``keyword`` lines (extra columns dropped), or None if any is not a number."""
    chosen = lines.select(keyword)
    if not len(chosen):
        return np.zeros((0, width))
    body = lines.bodies(chosen, keyword)
    flat = parse_numbers(body, np.float64)
    if flat is None or not (np.abs(flat) <= MAX_COORDINATE).all():  # NaN fails too
        return None
    if len(flat) == width * len(chosen):
        return flat.reshape(-1, width)
    counts, _ = tokens_per_line(normalise_spaces(body))  # extra columns (w, vertex colours)
    if len(counts) != len(chosen) or counts.sum() != len(flat) or (counts < width).any():
        return None
    first = np.cumsum(counts) - counts
    return flat[first[:, None] + np.arange(width)]


def face_corners(lines: LineIndex) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Raw corner triples (v, vt, vn as written; 0 where absent), corners per face, byte start of each face.

    None when a face line is unusual (a comment, a corner form that changes within the line, too few
    corners, something not an integer): the careful scan then finds and names it.
    """
    chosen = lines.select(b"f")
    if not len(chosen):
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    body = normalise_spaces(lines.bodies(chosen, b"f")).replace(b"//", b"/0/")
    if b"#" in body:
        return None
    n_corners, raw = tokens_per_line(body)
    ends = np.flatnonzero(raw == NEWLINE)
    if len(ends) != len(chosen):
        return None
    slashes = np.diff(np.searchsorted(np.flatnonzero(raw == ord("/")), ends), prepend=0)
    form = slashes // n_corners
    if (n_corners < 3).any() or (slashes % n_corners).any() or form.max() > 2:
        return None
    corners = np.zeros((int(n_corners.sum()), 3), np.int64)
    first_corner = np.cumsum(n_corners) - n_corners
    line_starts = np.concatenate([[0], ends[:-1] + 1])
    for k in np.unique(form):
        group = np.flatnonzero(form == k)
        text = body if len(group) == len(form) else cut(raw, line_starts[group], ends[group] + 1)
        values = parse_numbers(text.replace(b"/", b" "), np.int64)
        count = int(n_corners[group].sum())
        if values is None or len(values) != count * (k + 1):
            return None
        rows = np.repeat(first_corner[group], n_corners[group]) + (
            np.arange(count) - np.repeat(np.cumsum(n_corners[group]) - n_corners[group], n_corners[group]))
        corners[rows, : k + 1] = values.reshape(count, k + 1)
    return corners, n_corners, lines.starts[chosen]
