"""Benchmark: load a generated OBJ of many triangles, beside trimesh when it is installed."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from engine.cli.timing import best_time
from engine.formats.obj import read_obj


def generate_obj(path: Path, triangles: int) -> None:
    """A grid with v, vt, vn and ``f v/vt/vn`` triangles, written with numpy."""
    side = int(np.ceil(np.sqrt(triangles / 2))) + 1
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    v = np.column_stack([i.ravel(), np.sin(i.ravel() * 0.1) * j.ravel() * 0.01, j.ravel()]).astype(float)
    vt = np.column_stack([i.ravel() / side, j.ravel() / side])
    a = (i[:-1, :-1] * side + j[:-1, :-1]).ravel()
    quads = np.stack([a, a + side, a + side + 1, a + 1], 1)
    tris = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])[:triangles] + 1
    corners = np.repeat(tris[:, :, None], 3, axis=2)
    corners[:, :, 2] = 1
    with open(path, "w") as f:
        f.write("# generated for the benchmark\n")
        f.write(("v %.4f %.4f %.4f\n" * len(v)) % tuple(v.ravel()))
        f.write(("vt %.5f %.5f\n" * len(vt)) % tuple(vt.ravel()))
        f.write("vn 0 1 0\n")
        f.write(("f %d/%d/%d %d/%d/%d %d/%d/%d\n" * len(tris)) % tuple(corners.ravel()))


def run_obj(triangles: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.obj"
        generate_obj(path, triangles)
        size_mb = path.stat().st_size / 1e6
        mesh = read_obj(path, load_materials=False)
        print(f"OBJ loading: {len(mesh.triangles):,} triangles, {mesh.vertex_count:,} v lines, {size_mb:.0f} MB "
              "(best of 3)")
        print(f"{'reader':<34} | {'seconds':>8} | {'Mtri/s':>7}")
        print("-" * 56)
        ours = best_time(lambda: read_obj(path, load_materials=False), 3, warmup=False)
        print(f"{'engine.formats.obj.read_obj':<34} | {ours:>8.3f} | {len(mesh.triangles) / ours / 1e6:>7.2f}")
        try:
            import trimesh
        except ImportError:
            print(f"{'trimesh.load':<34} | {'(trimesh is not installed)':>18}")
        else:
            theirs = best_time(lambda: trimesh.load(path, process=False, force="mesh"), 3, warmup=False)
            print(f"{'trimesh.load (process=False)':<34} | {theirs:>8.3f} | {len(mesh.triangles) / theirs / 1e6:>7.2f}")
        print()
