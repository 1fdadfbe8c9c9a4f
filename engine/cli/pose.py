"""``python -m engine pose``: the skinned mesh at one frame, written as an OBJ with the input's topology."""

from __future__ import annotations

from pathlib import Path

from engine.errors import EngineError
from engine.formats.obj import write_obj
from engine.skinning import SkinnedGameObject


def add_parser(sub) -> None:
    p = sub.add_parser("pose", help="write the skinned mesh at a frame or time as an OBJ")
    p.add_argument("--obj", type=Path, required=True)
    p.add_argument("--weights", type=Path, required=True)
    p.add_argument("--htr", type=Path, required=True)
    when = p.add_mutually_exclusive_group(required=True)
    when.add_argument("--frame", type=int, help="frame index, 0 for the first frame in the file")
    when.add_argument("--time", type=float, help="seconds from the first frame (interpolated)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--method", choices=["linear", "dq", "blend"],
                   help="skinning method (default: the weights file's: blend if it has blendWeights, else linear)")
    p.set_defaults(run=run)


def run(args) -> int:
    character = SkinnedGameObject.load(args.obj, args.weights, args.htr)
    if args.method is not None:
        character.skinning_method = args.method
    clip = character.clip
    # one rule for both: the time must lie within the clip's frames (no wrapping past the end)
    if args.frame is not None and not 0 <= args.frame < clip.num_frames:
        raise EngineError(f"{args.htr}: --frame {args.frame} is outside the clip's frames 0..{clip.num_frames - 1}")
    last = (clip.num_frames - 1) / clip.fps
    if args.time is not None and not 0 <= args.time <= last:
        raise EngineError(f"{args.htr}: --time {args.time} is outside the clip's frames, 0..{last:.4g} s")
    mesh = character.pose_mesh(frame=args.frame, seconds=args.time)
    when = f"frame {args.frame}" if args.frame is not None else f"time {args.time} s"
    write_obj(mesh, args.out, header=f"{args.obj.name} skinned by {args.htr.name} at {when}")
    print(f"wrote {args.out} ({mesh.vertex_count} vertices, {len(mesh.triangles)} triangles, {when})")
    return 0
