"""``bench --crowd-max``: the largest crowd of sample characters each path fits in one 60 Hz frame, and the bounds.

Per frame, for N instances of the sample character on one ``SkinData``, each at its own clip and time:

- ``tree``: each character on its own, the lab's recursion, its vertex buffer uploaded;
- ``palette``: one :class:`~engine.skinning.crowd.Crowd` (sampling, pose and palette in one call, the blend of all
  instances in another, straight into the persistently mapped vertex buffer that
  :class:`~engine.rendering.crowd_mesh_renderer.CrowdMeshRenderer` draws: no upload copies it);
- ``gpu``: the crowd's pose call, straight into the persistently mapped buffer the instanced draw reads its palettes
  from (:class:`~engine.rendering.crowd_renderer.CrowdRenderer`; CPU side).

The largest N within 16.7 ms is found by doubling, then halving the gap. Beside it: the palette crowd at 1 and 2
threads (its scaling), the vertex-influences it blends per second per thread, and two bounds measured here: a
fused multiply-add loop (float32, 8 lanes, 16 independent chains per thread) and a memory copy.
"""

from __future__ import annotations

import json
import time

import numpy as np

from engine.skinning import SkinnedGameObject

DT = 1.0 / 60.0


def sample_instances(data, count: int, path: str) -> list[SkinnedGameObject]:
    out = []
    for i in range(count):
        character = SkinnedGameObject.instance(data, f"npc{i}")
        character.skinning_path = path
        character.animator.set_clip(i % len(data.clips))
        character.animator.seek(seconds=(0.37 * i) % character.animator.current.duration)
        character.position = np.array([(i % 50) * 80.0, 0.0, (i // 50) * 80.0])
        out.append(character)
    return out


class CrowdFrame:
    """One path's frame for N instances: update, skinning and the upload, as the docstring above says."""

    def __init__(self, data, count: int, path: str):
        from pyglet import gl

        from engine.rendering.gl_utils import BufferUpload, buffer
        self.path = path
        members = sample_instances(data, count, path)
        if path == "tree":
            self.members = members
            self.uploads = [BufferUpload(gl.GL_ARRAY_BUFFER, buffer(gl.GL_ARRAY_BUFFER, m.vertices)) for m in members]
            return
        from engine.skinning.crowd import Crowd
        self.crowd = Crowd(data)
        self.crowd.extend(members)
        if path == "palette":
            from engine.rendering.crowd_mesh_renderer import CrowdMeshRenderer
            self.renderer = CrowdMeshRenderer(self.crowd)
        else:
            from engine.rendering.crowd_renderer import CrowdRenderer
            self.renderer = CrowdRenderer(self.crowd)

    def __call__(self) -> None:
        if self.path == "tree":
            for member, upload in zip(self.members, self.uploads, strict=True):
                member.update(DT)
                member.draw()
                upload(member.vertices)
            return
        self.crowd.update(DT)
        self.crowd.draw()
        if self.path == "palette":
            self.renderer.upload()  # nothing, where the buffer is mapped
        else:
            self.renderer.upload_palettes()

    def close(self) -> None:
        """Free the GL buffers: the members' own on the tree path, the crowd's mapped one else (a search makes many)."""
        if self.path != "tree":
            self.renderer.storage.release()
            return
        from pyglet import gl
        names = (gl.GLuint * len(self.uploads))(*[upload.name for upload in self.uploads])
        gl.glDeleteBuffers(len(self.uploads), names)


def frame_ms(data, count: int, path: str, frames: int) -> float:
    """Median ms of ``frames`` frames of ``count`` instances on ``path`` (after three untimed ones)."""
    frame = CrowdFrame(data, count, path)
    for _ in range(3):
        frame()
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        frame()
        times.append(time.perf_counter() - start)
    frame.close()
    return float(np.median(times) * 1000)


def crowd_max(data, path: str, frames: int, start: int = 16, limit: int = 40_000) -> tuple[int, float]:
    """The largest N whose frame fits in 16.7 ms, and its ms."""
    import sys

    from engine.cli.crowd_search import largest_within

    def measured(n: int) -> float:  # each trial said as it ends: a search of many crowds is no silent wait
        ms = frame_ms(data, n, path, frames)
        print(f"  {path}: {n:,} characters, {ms:.1f} ms a frame", file=sys.stderr, flush=True)
        return ms
    return largest_within(measured, start, limit)


def fma_bound(seconds: float = 0.3) -> float:
    """Fused multiply-adds per second per thread: 16 independent 8-lane float32 chains, compiled."""
    from numba import njit

    @njit(fastmath=True, cache=False)
    def chains(n, out):  # pragma: no cover - compiled
        acc = np.ones((16, 8), np.float32)
        m, c = np.float32(0.9999999), np.float32(1e-7)
        for _ in range(n):
            for a in range(16):
                for b in range(8):
                    acc[a, b] = acc[a, b] * m + c
        out[0] = acc.sum()
    out = np.zeros(1, np.float32)
    chains(10, out)
    n = 1_000_000
    start = time.perf_counter()
    chains(n, out)
    elapsed = time.perf_counter() - start
    return n * 128 / elapsed


def copy_bound() -> float:
    """Bytes per second a 200 MB copy moves (read and written)."""
    a = np.ones(25_000_000, np.float64)
    b = np.empty_like(a)
    np.copyto(b, a)
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - start)
    return 2 * a.nbytes / best


def palette_scaling(data, count: int, frames: int) -> dict[str, float]:
    """The palette crowd's ms at 1 thread and at every thread numba has."""
    import numba
    threads = numba.config.NUMBA_NUM_THREADS
    out = {}
    for t in sorted({1, threads}):
        numba.set_num_threads(t)
        out[str(t)] = frame_ms(data, count, "palette", frames)
    numba.set_num_threads(threads)
    return out


def run_crowd_max(args) -> None:
    import numba

    from engine.cli.bench_peers import peer_crowds
    from engine.rendering.context import headless_context
    from engine.skinning.sample import load_sample

    window = headless_context()
    data = load_sample().data
    frames = max(5, min(args.frames, 30))
    paths = {}
    for path in ("tree", "palette", "gpu"):
        paths[path] = crowd_max(data, path, frames)
    n_palette = paths["palette"][0]
    scaling = palette_scaling(data, max(n_palette, 16), frames)
    threads = numba.config.NUMBA_NUM_THREADS
    influences = int(np.count_nonzero(data.weights))
    rate = n_palette * influences / (paths["palette"][1] / 1000) / threads if n_palette else 0.0
    fma, copy = fma_bound(), copy_bound()
    # what a frame of the blend needs at the bound: 21 multiply-adds per influence, 32 bytes per vertex written
    window.close()
    peers = peer_crowds(args.peer or [], data, frames)
    result = {"crowd_max": {p: n for p, (n, _) in paths.items()},
              "ms_at_max": {p: round(ms, 3) for p, (_, ms) in paths.items()},
              "peers": {name: value["crowd_max"] for name, value in peers.items()},
              "peer_notes": {name: value.get("note", "") for name, value in peers.items()},
              "palette_scaling_ms": {k: round(v, 3) for k, v in scaling.items()},
              "threads": threads, "vertices": int(data.drawn), "joints": len(data.skeleton),
              "influences_per_character": influences,
              "influences_per_second_per_thread": round(rate),
              "bound_fma_per_second_per_thread": round(fma), "bound_copy_bytes_per_second": round(copy),
              "palette_share_of_fma_bound": round(rate * 21 / fma, 3) if fma else None}
    if args.json:
        print(json.dumps(result))
        return
    print(f"crowds of the sample character ({data.drawn:,} vertices, {len(data.skeleton)} joints, {influences:,} "
          f"influences each): the largest N within 16.7 ms per frame (update + skinning + upload; gpu: CPU side)")
    print(f"{'path':<8} | {'N':>7} | {'ms at N':>8}")
    print("-" * 30)
    for path, (n, ms) in paths.items():
        print(f"{path:<8} | {n:>7,} | {ms:>8.2f}")
    for name, value in peers.items():
        print(f"{name:<8} | {value['crowd_max'] if value['crowd_max'] is not None else '-':>7} | "
              f"{value.get('ms', float('nan')):>8.2f}  {value.get('note', '')}")
    print(f"palette crowd of {max(n_palette, 16)}: " + ", ".join(f"{v:.2f} ms at {k} thread(s)" for k, v in scaling.items()))
    print(f"palette blend: {rate / 1e6:.0f} M vertex-influences/s per thread; bounds here: {fma / 1e9:.1f} G "
          f"multiply-adds/s per thread (21 per influence: {fma / 21 / 1e6:.0f} M influences/s), memory copy "
          f"{copy / 1e9:.1f} GB/s")
