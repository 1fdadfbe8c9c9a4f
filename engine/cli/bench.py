"""``python -m engine bench``: skinning time per frame, naive loop vs per-joint numpy vs palette."""

from __future__ import annotations

import time

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.cli.timing import best_time
from engine.formats.obj import OBJMesh
from engine.formats.weights import JointWeights, SkinWeights
from engine.maths import compose, euler_to_quat
from engine.skinning import SkinnedGameObject
from engine.skinning.equation import naive_skin, skinning_matrices

JOINTS = 41
INFLUENCES = 4


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmark skinning, OBJ loading and headless rendering (prints tables)")
    p.add_argument("--sizes", type=int, nargs="+", default=[2500, 5000, 100_000])
    p.add_argument("--repeat", type=int, default=20, help="frames timed per path (the naive loop runs once)")
    p.add_argument("--only", choices=["skinning", "obj", "render"], action="append",
                   help="run only these tables (default: all)")
    p.add_argument("--obj-triangles", type=int, default=500_000, help="size of the generated OBJ to load")
    p.set_defaults(run=run)


def synthetic_character(vertices: int, seed: int = 0) -> SkinnedGameObject:
    """A grid mesh of ``vertices`` points, 41 joints, 4 influences per vertex, a 2-frame random clip."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(vertices)))
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="ij"), -1).reshape(-1, 2)[:vertices]
    positions = np.column_stack([grid[:, 0], grid[:, 1], rng.normal(0, 0.5, vertices)]).astype(float)
    a = np.arange(vertices - side - 1)
    a = a[(a % side) != side - 1]
    tris = np.concatenate([np.stack([a, a + 1, a + side], 1), np.stack([a + 1, a + side + 1, a + side], 1)])
    normals = np.tile([0.0, 0.0, 1.0], (vertices, 1))
    corners = np.stack([np.arange(vertices), -np.ones(vertices, int), np.arange(vertices)], 1)
    mesh = OBJMesh(positions, np.zeros((0, 2)), normals, corners, tris)
    names = [f"joint{j}" for j in range(JOINTS)]
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, JOINTS)])
    bind_local = compose(rng.normal(0, 5, (JOINTS, 3)), euler_to_quat(rng.uniform(-30, 30, (JOINTS, 3))), 1.0)
    skeleton = Skeleton(names, parents, bind_local)
    influence = np.argsort(rng.random((vertices, JOINTS)), axis=1)[:, :INFLUENCES]
    w = rng.random((vertices, INFLUENCES)) + 0.1
    w /= w.sum(1, keepdims=True)
    joints = []
    for j in range(JOINTS):
        v, k = np.nonzero(influence == j)
        joints.append(JointWeights(names[j], v, w[v, k]))
    weights = SkinWeights(joints, points=positions)
    t = np.repeat(bind_local[None, :, :3, 3], 2, 0)
    q = euler_to_quat(rng.uniform(-40, 40, (2, JOINTS, 3)))
    clip = AnimationClip("bench", 30.0, t, q, np.ones((2, JOINTS)), names)
    return SkinnedGameObject.from_data(mesh, weights, skeleton, [clip], "bench")


def measure(vertices: int, repeat: int) -> dict[str, float]:
    character = synthetic_character(vertices)
    character.pose_mesh(seconds=0.5 / 30)
    skin = skinning_matrices(character.joint_world_matrices(), character.skeleton.inverse_bind)
    joint_index, weights = character.binding.per_vertex()
    positions = character.bind_mesh.positions
    start = time.perf_counter()
    naive_skin(skin, positions, character.bind_normals, joint_index, weights)
    naive = time.perf_counter() - start

    def tree():
        character.skinning_path = "tree"
        character.draw()

    def palette():
        character.skinning_path = "palette"
        character.draw()

    def palette_positions():
        character.palette.skin_positions(skin)

    return {"naive": naive, "tree": best_time(tree, repeat), "palette": best_time(palette, repeat),
            "palette_positions": best_time(palette_positions, repeat)}


def run(args) -> int:
    tables = args.only or ["skinning", "obj", "render"]
    if "skinning" in tables:
        run_skinning(args)
    if "obj" in tables:
        from engine.cli.bench_obj import run_obj
        run_obj(args.obj_triangles)
    if "render" in tables:
        from engine.cli.bench_render import run_render
        run_render(args.repeat)
    return 0


def run_skinning(args) -> None:
    print("skinning per frame, best of", args.repeat, "frames; 41 joints, 4 influences per vertex")
    print("(a) the lab's loop in plain Python, positions and normals; (b) draw() walking the tree, per-joint")
    print("numpy; (c) draw() with the palette path; (b) and (c) also rebuild the GPU arrays;")
    print("(c') the palette blend of positions alone.\n")
    header = f"{'vertices':>9} | {'path':<28} | {'ms/frame':>10} | {'Minfl/s':>9} | {'vs (a)':>8}"
    print(header)
    print("-" * len(header))
    for v in args.sizes:
        r = measure(v, args.repeat)
        influences = v * INFLUENCES
        for key, label in (("naive", "(a) naive loop"), ("tree", "(b) per-joint tree (draw)"),
                           ("palette", "(c) palette (draw)"), ("palette_positions", "(c') palette, positions")):
            ms = r[key] * 1000
            print(f"{v:>9,} | {label:<28} | {ms:>10.3f} | {influences / r[key] / 1e6:>9.1f} | "
                  f"{r['naive'] / r[key]:>7.0f}x")
    print()
