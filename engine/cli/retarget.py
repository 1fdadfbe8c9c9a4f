"""``python -m engine retarget CLIP --to TARGET --out NEW.htr``: a clip made for another rig, for this one."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

from engine.cli.arguments import frame_rate
from engine.errors import EngineError, FormatError


def add_parser(sub) -> None:
    p = sub.add_parser("retarget", help="carry a clip (HTR, FBX or glTF) over to another rig, written as HTR")
    p.add_argument("clip", type=Path, help="the clip: an HTR, or an FBX/glTF (its first animation unless --clip)")
    p.add_argument("--to", type=Path, required=True, metavar="TARGET",
                   help="the target rig: an HTR (its base pose), the lab's OBJ (its HTR beside it), an FBX or a glTF")
    p.add_argument("--out", type=Path, required=True, help="the .htr to write")
    p.add_argument("--clip", dest="name", help="which animation of an FBX/glTF clip file (default: the first)")
    p.add_argument("--map", type=Path, metavar="FILE.toml", help="joint names the names alone do not match: "
                   "target = \"source\" lines")
    p.add_argument("--keep-feet", action=argparse.BooleanOptionalAction, default=True,
                   help="where the source's feet touch its ground the target's touch its own: the hips moved up or "
                        "down, the contact feet placed by two-bone IK (the default; --no-keep-feet: the joints' turns "
                        "alone)")
    p.add_argument("--fps", type=frame_rate, default=30.0, help="sampling rate of an FBX/glTF clip")
    p.add_argument("--verbose", action="store_true", help="list every joint and where its motion comes from")
    p.set_defaults(run=run)


def read_map(path: Path) -> dict[str, str]:
    """A joint map file: TOML of ``target = "source"`` (quote names with ``:`` or spaces), or a [joints] table."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the map ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise FormatError(path, None, f"not a TOML joint map ({exc})") from None
    table = data.get("joints", data)
    bad = next((k for k, v in table.items() if not isinstance(v, str)), None)
    if bad is not None:
        raise FormatError(path, f"key {bad!r}", f"a joint map line is target = \"source joint\", got {table[bad]!r}")
    return dict(table)


def pick(clips: list, name: str | None, path: Path):
    if name is None:
        return clips[0]
    from engine.animation.clip_roles import named
    match = named([c.name for c in clips], name)
    if not match:
        raise EngineError(f"{path}: no clip {name!r}; it has {', '.join(c.name for c in clips)}")
    return clips[match[0]]


def run(args) -> int:
    from engine.animation.htr_export import clip_to_htr
    from engine.animation.retarget import retarget
    from engine.convert.rig_files import load_rig
    from engine.formats.htr import write_htr
    if args.out.suffix.lower() != ".htr":
        raise EngineError(f"{args.out}: --out is an .htr file")
    from engine.progress import say
    say(f"reading {args.clip} and {args.to}")
    source, clips = load_rig(args.clip, args.fps)
    target, _ = load_rig(args.to, args.fps)
    mapping = read_map(args.map) if args.map is not None else None
    clip = pick(clips, args.name, args.clip)
    say(f"retargeting {clip.num_frames} frames of {clip.name!r} onto {len(target)} joints")
    out, joints = retarget(clip, source, target, mapping, keep_feet=args.keep_feet, name=args.out.stem)
    print(joints.line())
    if args.verbose:
        print("\n".join(joints.lines()))
    write_htr(clip_to_htr(target, out), args.out)
    print(f"wrote {args.out} ({out.num_frames} frames of {clip.name!r} for {args.to.name}'s {len(target)} joints)")
    return 0
