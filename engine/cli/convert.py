"""``python -m engine convert``: a glTF/GLB character into the lab's OBJ + weights XML + HTR files."""

from __future__ import annotations

from pathlib import Path

from engine.cli.arguments import frame_rate
from engine.convert.rig_files import is_fbx


def add_parser(sub) -> None:
    p = sub.add_parser("convert", help="convert a rigged glTF/GLB or FBX into OBJ + weights XML + HTR clips")
    p.add_argument("model", type=Path, help="a rigged glTF/GLB or FBX file")
    p.add_argument("--out", type=Path, required=True, help="the folder to write the lab's files into")
    p.add_argument("--clip", nargs="+", action="extend", help="only these clips (default: all)")
    p.add_argument("--fps", type=frame_rate, default=30.0, help="sampling rate of the clips (at most 1000)")
    p.add_argument("--strip-namespace", action="store_true", help="FBX: mixamorig:Hips becomes Hips")
    p.set_defaults(run=run)


def run(args) -> int:
    from engine.progress import say
    say(f"reading {args.model} ({'FBX: ufbx, in a child process' if is_fbx(args.model) else 'glTF'})")
    if is_fbx(args.model):
        from engine.convert.fbx import convert_fbx_file
        written = convert_fbx_file(args.model, args.out, clips=args.clip, fps=args.fps,
                                   strip_namespace=args.strip_namespace)
    else:
        from engine.convert.gltf import convert_file
        written = convert_file(args.model, args.out, clips=args.clip, fps=args.fps)
    for path in written:
        print(f"wrote {path}")
    return 0
