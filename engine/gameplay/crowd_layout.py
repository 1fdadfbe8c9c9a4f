"""Where a scene's crowd stands at the start, and whether a crowd of that many fits in this machine's memory.

A crowd stands on its ring (``ring = [inner, outer]``, every other one on the outer radius). When more stand there
than the ring holds (one every ``SPACING`` cm on each radius), they stand spread evenly over the ground from the ring
out to 1 m from its edge, as a sunflower's seeds are.
"""

from __future__ import annotations

import os

import numpy as np

from engine.errors import EngineError

SPACING = 100.0  # cm between neighbours on one radius of a ring


def crowd_homes(count: int, inner: float, outer: float, start: float, half_size: float) -> np.ndarray:
    """(count, 3) the crowd's places on the floor."""
    if count <= 0:
        return np.zeros((0, 3))
    if count <= 2 * int(2 * np.pi * inner / SPACING):  # the ring holds them: every other one further out
        angle = 2 * np.pi * np.arange(count) / count + start
        radius = inner + (outer - inner) * (np.arange(count) % 2)
    else:  # a sunflower's seeds over the ground from the ring out: each as far from its neighbours as the others
        edge = max(half_size - 100.0, outer)
        k = np.arange(count)
        radius = np.sqrt(inner ** 2 + (edge ** 2 - inner ** 2) * (k + 0.5) / count)
        angle = start + k * np.pi * (3.0 - np.sqrt(5.0))
    return np.column_stack([np.cos(angle) * radius, np.zeros(count), np.sin(angle) * radius])


def bytes_per_character(vertices: int, joints: int) -> int:
    """What one more character of the scene holds: its skinned vertex array, the skinning system's row of it and
    its copy for the GPU (8 float32 each), its pose (local, world and skinning matrices, TRS) and Python's objects
    for it and every joint (sized from a scene of 1,000 sample NPCs: 559 kB each on the CPU, 167 kB on the GPU)."""
    vertex = vertices * 8 * 4 * 3
    pose = joints * (16 * 8 * 3 + 13 * 8 * 2 + 24 * 4)
    objects = joints * 3_000 + 120_000
    return vertex + pose + objects


def available_memory() -> int | None:
    """Bytes this machine can give a new program without swapping: Linux's ``MemAvailable`` (free memory and the
    caches it can drop), else the free pages; None where it cannot tell."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(where: str, count: int, vertices: int, joints: int, free: int | None = None) -> None:
    """Refuse, in one line, a crowd whose characters would not fit in the memory free."""
    free = available_memory() if free is None else free
    need = count * bytes_per_character(vertices, joints)
    if free is not None and need > 0.8 * free:
        each = bytes_per_character(vertices, joints)
        raise EngineError(f"{where}: {count:,} characters would take {need / 1e9:.1f} GB ({each / 1e3:.0f} kB each, "
                          f"{vertices:,} vertices and {joints} joints), more than this machine's {free / 1e9:.1f} GB "
                          "free; ask for fewer")
