"""A playable scene's frame in milliseconds, by system: what ``python -m game --profile`` prints and what
``engine bench --scene-max`` adds up.

A frame is one fixed step of the scene (the root's input, then each system, then the other components), then the
skinning and its upload: on the palette path each character's vertices blended and handed to its vertex buffer; on
the gpu path each character's pose and palette, and the palette's upload (the vertex shader skins; that and the GL
draw are not the CPU's frame and are timed apart, where at all).
"""

from __future__ import annotations

import time

import numpy as np

SYSTEMS = ("movement", "animation", "foot IK", "look at")
PARTS = (*SYSTEMS, "other components", "skinning and upload")
OPTIONAL = ("physics",)  # systems a scene may not have: a row of their own only where one has them


def step_frame(game, renderers: list | None = None) -> dict[str, float]:
    """One 60 Hz step of ``game`` and its skinning (and, given the gpu path's ``renderers``, their palette uploads);
    the milliseconds of each of :data:`PARTS`, and ``frame`` (their sum)."""
    scene = game.scene
    scene.profile = {}
    start = time.perf_counter()
    scene.update(scene.step)
    scene.time += scene.step
    scene.steps += 1
    middle = time.perf_counter()
    scene.draw()
    for renderer in renderers or ():
        renderer.upload_palette()
    end = time.perf_counter()
    parts = frame_parts(scene.profile, (middle - start) * 1000, (end - middle) * 1000)
    scene.profile = None
    return parts


def frame_parts(profile: dict[str, float], update_ms: float, skinning_ms: float) -> dict[str, float]:
    """A frame's :data:`PARTS` and ``frame`` from a scene's profile of its update (by system), the update's own
    milliseconds (the rest of it is the other components) and the skinning's."""
    parts = {name: profile.get(name, 0.0) for name in SYSTEMS}
    parts.update({name: profile[name] for name in OPTIONAL if name in profile})
    parts["other components"] = max(update_ms - sum(parts.values()), 0.0)
    parts["skinning and upload"] = skinning_ms
    parts["frame"] = update_ms + skinning_ms
    return parts


def medians(frames: list[dict[str, float]]) -> dict[str, float]:
    """Each part's median over ``frames`` (the frame's own median, not the sum of the parts' medians)."""
    return {name: float(np.median([f[name] for f in frames])) for name in frames[0]}


def budget_table(columns: dict[str, dict[str, float]], peers: dict[str, str] | None = None) -> str:
    """The parts as rows, one column per scene measured (e.g. "8 NPCs"), milliseconds; the peers' lines below."""
    names = list(columns)
    width = max(10, *(len(n) for n in names))
    lines = [f"{'ms per frame':<22}" + "".join(f" | {n:>{width}}" for n in names)]
    lines.append("-" * len(lines[0]))
    extra = [name for name in OPTIONAL if any(name in column for column in columns.values())]
    for part in (*PARTS[:1], *extra, *PARTS[1:], "frame"):
        label = "frame (the sum)" if part == "frame" else part
        lines.append(f"{label:<22}" + "".join(f" | {columns[n].get(part, 0.0):>{width}.2f}" for n in names))
    for name, text in (peers or {}).items():
        lines.append(f"{name}: {text}")
    return "\n".join(lines)
