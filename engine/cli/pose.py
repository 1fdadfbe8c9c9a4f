"""``python -m engine pose``: the skinned mesh at one frame, written as an OBJ with the input's topology.

The character is the lab's three files (``--obj --weights --htr``) or, straight from the file with every
joint's scale kept, an FBX (``--fbx``) or glTF (``--gltf``) with one of its clips (``--anim``).
"""

from __future__ import annotations

import re
from pathlib import Path

from engine.cli.arguments import frame_rate
from engine.errors import EngineError
from engine.formats.obj import write_obj
from engine.skinning import SkinnedGameObject
from engine.skinning.vertex_match import BIND_MODES


def add_bind_options(p) -> None:
    """``--bind`` and ``--bind-pose``, as ``pose``, ``validate`` and the viewer take them."""
    p.add_argument("--bind", choices=BIND_MODES, default="auto",
                   help="how the weights meet the OBJ's v lines: by index (the lab's rule), by position against the "
                        "weights' <points>, or auto (index or position as fits, and unweighted vertices on a weighted "
                        "one's point take its weights: a duplicated shell, split seams)")
    p.add_argument("--bind-pose", type=Path, metavar="FILE",
                   help="the bind skeleton from another file of the same rig (HTR, FBX or glTF), for an HTR whose base "
                        "pose is no bind pose (e.g. all base translations 0)")


def bind_pose_of(args):
    """The ``--bind-pose`` file's skeleton (an HTR path is read by the loader itself), or None."""
    if args.bind_pose is None:
        return None
    if args.bind_pose.suffix.lower() in (".htr",):
        return args.bind_pose
    from engine.convert.rig_files import load_bind_skeleton
    return load_bind_skeleton(args.bind_pose)


def add_parser(sub) -> None:
    p = sub.add_parser("pose", help="write the skinned mesh at a frame or time as an OBJ")
    p.add_argument("--obj", type=Path, help="the bind-pose mesh (OBJ)")
    p.add_argument("--weights", type=Path, help="the skin weights (Maya deformerWeights XML)")
    p.add_argument("--htr", type=Path, help="the clip to pose (HTR; its base pose is the bind pose)")
    p.add_argument("--fbx", type=Path, help="pose straight from an FBX (exact: every joint's scale and inheritance)")
    p.add_argument("--gltf", type=Path, help="pose straight from a glTF/GLB")
    p.add_argument("--anim", help="with --fbx/--gltf: the animation stack or clip (default: the first)")
    p.add_argument("--fps", type=frame_rate, default=30.0, help="with --fbx/--gltf: the sampling rate of --frame")
    when = p.add_mutually_exclusive_group(required=True)
    when.add_argument("--frame", type=int, help="frame index, 0 for the first frame in the file")
    when.add_argument("--time", type=float, help="seconds from the first frame (interpolated)")
    p.add_argument("--out", type=Path, required=True, help="the posed mesh to write (OBJ)")
    p.add_argument("--method", choices=["linear", "dq", "blend"],
                   help="skinning method (default: the weights file's: blend if it has blendWeights, else linear)")
    add_bind_options(p)
    p.set_defaults(run=run)


def load(args) -> tuple[SkinnedGameObject, str]:
    """The character the arguments name, and the file its clip comes from."""
    direct = [f for f in (args.fbx, args.gltf) if f is not None]
    lab = [args.obj, args.weights, args.htr]
    if direct:
        if len(direct) > 1 or any(x is not None for x in lab):
            raise EngineError("pose takes the lab's three files (--obj --weights --htr), or one --fbx or --gltf file")
        if args.fbx is not None:
            from engine.convert.fbx import load_fbx_character
            character = load_fbx_character(args.fbx, args.fps)
        else:
            from engine.convert.gltf import load_gltf_character
            character = load_gltf_character(args.gltf, args.fps)
        if args.anim is not None:
            names = [c.name for c in character.clips]  # the converters' clip names: non-word runs become "_"
            wanted = [i for i, n in enumerate(names) if n in (args.anim, re.sub(r"\W+", "_", args.anim).strip("_"))]
            if not wanted:
                raise EngineError(f"{direct[0]}: no animation {args.anim!r}; it has {', '.join(names)}")
            character.animator.set_clip(wanted[0])
        return character, str(direct[0])
    if args.anim is not None:
        raise EngineError("--anim names a clip of --fbx or --gltf")
    if any(x is None for x in lab):
        raise EngineError("pose needs --obj, --weights and --htr together (or --fbx / --gltf)")
    return SkinnedGameObject.load(args.obj, args.weights, args.htr, bind=args.bind,
                                  bind_pose=bind_pose_of(args)), str(args.htr)


def run(args) -> int:
    character, source = load(args)
    if args.method is not None:
        character.skinning_method = args.method
    clip = character.animator.current
    # one rule for both: the time must lie within the clip's frames (no wrapping past the end)
    if args.frame is not None and not 0 <= args.frame < clip.num_frames:
        raise EngineError(f"{source}: --frame {args.frame} is outside the clip's frames 0..{clip.num_frames - 1}")
    last = (clip.num_frames - 1) / clip.fps
    if args.time is not None and not 0 <= args.time <= last:
        raise EngineError(f"{source}: --time {args.time} is outside the clip's frames, 0..{last:.4g} s")
    mesh = character.pose_mesh(frame=args.frame, seconds=args.time)
    when = f"frame {args.frame}" if args.frame is not None else f"time {args.time} s"
    name = f"{Path(source).name} ({clip.name})" if args.obj is None else f"{args.obj.name} skinned by {args.htr.name}"
    write_obj(mesh, args.out, header=f"{name} at {when}")
    print(f"wrote {args.out} ({mesh.vertex_count} vertices, {len(mesh.triangles)} triangles, {when})")
    return 0
