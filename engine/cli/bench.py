"""``python -m engine bench``: per-frame skinning cost, tables as printed.

Default: the skinning paths on synthetic meshes, OBJ loading and headless rendering. ``--peer raylib
MODEL.glb`` compares each path with raylib on the same file, ``--crowd N`` runs N sample characters,
``--crowd-max [--json] [--peer raylib --peer panda3d]`` finds the largest crowd each path fits in a frame
(:mod:`engine.cli.bench_crowd`), ``--scene-max`` the largest playable scene (:mod:`engine.cli.bench_scene`),
``--scaling`` tabulates the cost against vertices and joints.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.cli.timing import best_time
from engine.formats.obj import OBJMesh
from engine.formats.weights import JointWeights, SkinWeights
from engine.maths import compose, euler_to_quat
from engine.skinning import SkinnedGameObject
from engine.skinning.kernels import _linear_blend

JOINTS = 41
INFLUENCES = 4


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmark skinning, OBJ loading and headless rendering (prints tables)")
    p.add_argument("--sizes", type=int, nargs="+", default=[2500, 5000, 100_000],
                   help="with --only skinning: the synthetic meshes' vertex counts")
    p.add_argument("--repeat", type=int, default=20, help="frames timed per path (the naive loop runs once)")
    p.add_argument("--only", choices=["skinning", "obj", "render", "weights", "morphs", "physics", "first-run"],
                   action="append",
                   help="run only these tables (default: skinning, obj and render; weights: automatic weights' time; "
                        "morphs: what 50 active morph targets cost a frame; physics: MuJoCo beside Bullet, and a "
                        "scene's physics; first-run: each one-off command's first run after an install)")
    p.add_argument("--morph-counts", type=int, nargs="+", default=[10, 50],
                   help="with --only morphs: the numbers of active morph targets")
    p.add_argument("--obj-triangles", type=int, default=500_000, help="size of the generated OBJ to load")
    p.add_argument("--peer", choices=["raylib", "panda3d", "blender"], action="append",
                   help="compare with raylib's UpdateModelAnimation on MODEL; with --crowd-max, run each peer's own "
                        "crowd (raylib, panda3d; repeat for both); with --only weights, Blender's automatic weights "
                        "on the sample and the shared characters")
    p.add_argument("model", nargs="?", help="with --peer: a rigged glTF/GLB file")
    p.add_argument("--clip", type=int, default=0, help="with --peer: the animation index")
    p.add_argument("--json", action="store_true", help="with --peer: print one JSON object instead of the table")
    p.add_argument("--crowd", type=int, metavar="N", help="N instances of the sample character")
    p.add_argument("--crowd-max", action="store_true", help="the largest crowd each path fits in 16.7 ms, the "
                   "palette crowd's scaling from 1 thread to all, and this machine's FMA and memory-copy bounds")
    p.add_argument("--scene-max", action="store_true", help="the largest number of NPCs the playable scene holds "
                   "within 16.7 ms a frame (update, skinning and upload), on the palette path and the gpu path's CPU "
                   "side, and the frame's parts by system at --scene-counts NPCs; --peer raylib: its crowd beside it")
    p.add_argument("--scene", type=Path, help="with --scene-max: this scene file instead of the sample scene")
    p.add_argument("--scene-counts", type=int, nargs="+", default=[8, 100, 1000],
                   help="with --scene-max: the NPC counts whose frame is shown by system")
    p.add_argument("--scaling", action="store_true", help="ms per frame against vertices and joints")
    p.add_argument("--scaling-vertices", type=int, nargs="+", default=[1_000, 5_000, 20_000, 50_000, 100_000, 200_000],
                   help="with --scaling: the vertex counts measured")
    p.add_argument("--scaling-joints", type=int, nargs="+", default=[20, 50, 100, 200],
                   help="with --scaling: the joint counts measured (at 10,000 vertices)")
    p.add_argument("--frames", type=int, default=300, help="frames timed for --peer, --crowd and --scaling")
    p.set_defaults(run=run)


def synthetic_character(vertices: int, seed: int = 0, joints: int = JOINTS) -> SkinnedGameObject:
    """A grid mesh of ``vertices`` points, ``joints`` joints, 4 influences per vertex, a 2-frame random clip."""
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
    names = [f"joint{j}" for j in range(joints)]
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, joints)])
    bind_local = compose(rng.normal(0, 5, (joints, 3)), euler_to_quat(rng.uniform(-30, 30, (joints, 3))), 1.0)
    skeleton = Skeleton(names, parents, bind_local)
    influence = np.argsort(rng.random((vertices, joints)), axis=1)[:, :INFLUENCES]
    w = rng.random((vertices, INFLUENCES)) + 0.1
    w /= w.sum(1, keepdims=True)
    per_joint = []
    for j in range(joints):
        v, k = np.nonzero(influence == j)
        per_joint.append(JointWeights(names[j], v, w[v, k]))
    weights = SkinWeights(per_joint, points=positions)
    t = np.repeat(bind_local[None, :, :3, 3], 2, 0)
    q = euler_to_quat(rng.uniform(-40, 40, (2, joints, 3)))
    clip = AnimationClip("bench", 30.0, t, q, np.ones((2, joints)), names)
    return SkinnedGameObject.from_data(mesh, weights, skeleton, [clip], "bench")


def measure(vertices: int, repeat: int) -> dict[str, float]:
    """Seconds per frame (``update`` + ``draw``, no GL) of each path, and of the uncompiled blend loop."""
    character = synthetic_character(vertices)
    character.pose_mesh(seconds=0.5 / 30)
    pose, data = character.pose, character.data
    out = character.vertices.copy()
    start = time.perf_counter()
    _linear_blend(pose.skin, pose.normal, data.joints, data.weights, data.bind_rows, out)
    naive = time.perf_counter() - start

    def frame(path):
        def run_frame():
            character.skinning_path = path
            character.update(1 / 60)
            character.draw()
        return run_frame

    return {"naive": naive, **{path: best_time(frame(path), repeat) for path in ("tree", "palette", "gpu")}}


def run(args) -> int:
    if args.only == ["weights"] and args.peer == ["blender"]:
        from engine.cli.bench_weights import run_weights_vs_blender
        run_weights_vs_blender()
        return 0
    if args.peer and "blender" in args.peer:
        from engine.errors import EngineError
        raise EngineError("--peer blender compares automatic weights: give it with --only weights alone")
    if args.scene_max:
        from engine.cli.bench_scene import run_scene_max
        run_scene_max(args)
        return 0
    if args.crowd_max:
        from engine.cli.bench_crowd import run_crowd_max
        run_crowd_max(args)
        return 0
    if args.peer or args.crowd or args.scaling:
        from engine.cli import bench_frames
        if args.peer:
            bench_frames.run_peer(args)
        if args.crowd:
            bench_frames.run_crowd(args.crowd, args.frames)
        if args.scaling:
            bench_frames.run_scaling(args.scaling_vertices, args.scaling_joints, args.frames)
        return 0
    tables = args.only or ["skinning", "obj", "render"]
    if "skinning" in tables:
        run_skinning(args)
    if "weights" in tables:
        from engine.cli.bench_weights import run_weights
        run_weights()
    if "first-run" in tables:
        from engine.cli.bench_first_run import run_first_runs
        run_first_runs()
    if "physics" in tables:
        from engine.cli.bench_physics import run_physics
        run_physics()
    if "morphs" in tables:
        from engine.cli.bench_morphs import run_morphs
        run_morphs(args.morph_counts, max(args.repeat, 50))
    if "obj" in tables:
        from engine.cli.bench_obj import run_obj
        run_obj(args.obj_triangles)
    if "render" in tables:
        from engine.cli.bench_render import run_render
        run_render(args.repeat)
    return 0


def run_skinning(args) -> None:
    print("skinning per frame (update + draw, no GL), best of", args.repeat, "frames; 41 joints, 4 influences")
    print("(a) the palette blend's loop run as plain Python (the compiled kernel's source, uncompiled);")
    print("(b) the lab's tree walk, per-joint numpy; (c) the compiled palette blend; (d) the GPU path's CPU side,")
    print("the pose alone (its skinning is the vertex shader's, not timed here). (b) and (c) write the interleaved")
    print("float32 vertex array that is uploaded.\n")
    header = f"{'vertices':>9} | {'path':<28} | {'ms/frame':>10} | {'Minfl/s':>9} | {'vs (a)':>8}"
    print(header)
    print("-" * len(header))
    for v in args.sizes:
        r = measure(v, args.repeat)
        influences = v * INFLUENCES
        for key, label in (("naive", "(a) naive loop"), ("tree", "(b) per-joint tree"),
                           ("palette", "(c) palette"), ("gpu", "(d) gpu: CPU side (pose)")):
            ms = r[key] * 1000
            if key == "gpu":  # it blends no influence (the shader does): no rate, no ratio to set beside the others
                print(f"{v:>9,} | {label:<28} | {ms:>10.3f} | {'—':>9} | {'—':>8}")
                continue
            print(f"{v:>9,} | {label:<28} | {ms:>10.3f} | {influences / r[key] / 1e6:>9.1f} | "
                  f"{r['naive'] / r[key]:>7.0f}x")
    print()
