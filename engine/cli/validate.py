"""``python -m engine validate``: do the mesh, weights and skeleton fit together? Exit 1 when they cannot."""

from __future__ import annotations

from pathlib import Path

from engine.animation.clip import Skeleton
from engine.animation.rebind import rebind
from engine.cli.pose import add_bind_options, bind_pose_of
from engine.formats import read_htr, read_obj, read_weights
from engine.skinning.validation import validate


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="check that an OBJ, a weights XML and an HTR file fit together")
    mesh = p.add_mutually_exclusive_group(required=True)
    mesh.add_argument("--obj", type=Path, help="the bind-pose mesh (OBJ)")
    mesh.add_argument("--weights-points", action="store_true", help="use the weights file's own shape points")
    p.add_argument("--weights", type=Path, required=True, help="the skin weights (Maya deformerWeights XML)")
    p.add_argument("--htr", type=Path, required=True, action="append", help="one or more clips")
    add_bind_options(p)
    p.set_defaults(run=run)


def run(args) -> int:
    weights = read_weights(args.weights)
    if args.obj is not None:
        positions, name = read_obj(args.obj).positions, str(args.obj)
    else:
        positions, name = weights.points, f"{args.weights} <shape> points"
    bind_pose = bind_pose_of(args)
    if isinstance(bind_pose, Path):
        bind_pose = Skeleton.from_htr(read_htr(bind_pose))
    failed = False
    for htr_path in args.htr:
        skeleton = Skeleton.from_htr(read_htr(htr_path))
        if bind_pose is not None:
            skeleton = rebind(skeleton, bind_pose, str(args.bind_pose))
        report = validate(positions, weights, skeleton, name, args.bind)
        print(f"== {htr_path}" + (f" (bind pose from {args.bind_pose})" if bind_pose is not None else ""))
        print(report.text())
        failed |= not report.ok
    return 1 if failed else 0
