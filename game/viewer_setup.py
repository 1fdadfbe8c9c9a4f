"""The viewer's character and how it is shown: loaded from the command line's files, texture, options."""

from __future__ import annotations

import warnings
from pathlib import Path

from engine.errors import EngineError
from engine.skinning.sample import SAMPLE


def load_character(args):
    from engine.skinning import SkinnedGameObject

    if args.gltf is not None:
        if any(x is not None for x in (args.obj, args.weights, args.htr)):
            raise EngineError("--gltf is a whole character: give it alone, without --obj, --weights or --htr")
        from engine.convert.gltf import load_gltf_character
        return load_gltf_character(args.gltf)
    if args.obj is not None and args.weights is None and args.htr is None:
        from engine.formats import read_obj
        return SkinnedGameObject.from_static_mesh(read_obj(args.obj), args.obj.stem)  # e.g. a posed OBJ
    if args.htr is not None and args.obj is None and args.weights is None:  # a clip before any skin
        from engine.animation.clip import AnimationClip
        skeleton, first = AnimationClip.load(args.htr[0])
        clips = [first] + [AnimationClip.load(p)[1] for p in args.htr[1:]]
        return SkinnedGameObject.from_skeleton(skeleton, clips, Path(args.htr[0]).stem)
    given = [args.obj, args.weights, args.htr]
    if any(x is not None for x in given) and not all(x is not None for x in given):
        raise EngineError("--obj, --weights and --htr go together (--obj alone shows a static mesh, --htr alone "
                          "the skeleton; none at all plays the sample character)")
    obj, weights, htr = (args.obj, args.weights, args.htr) if args.obj else (SAMPLE["obj"], SAMPLE["weights"],
                                                                            SAMPLE["htr"])
    return SkinnedGameObject.load(obj, weights, htr)


def texture_for(character, args) -> Path | None:
    if args.no_texture and args.texture is None:
        return None
    path = args.texture or character.bind_mesh.texture_path
    if path is None:
        return None
    if not Path(path).exists():
        warnings.warn(f"texture {path} not found; drawing untextured", stacklevel=2)
        return None
    return Path(path)


def configure(view, character, args) -> None:
    o = view.options
    o.texture = o.texture and not args.no_texture
    o.bones, o.xray, o.mesh = args.bones, args.xray, not args.no_mesh
    if args.htr is not None and args.obj is None:  # a skeleton alone: its joints are what there is to see
        o.bones, o.texture = True, False
    view.camera.yaw = 25.0 if args.camera_yaw is None else args.camera_yaw
    view.camera.pitch = 10.0 if args.camera_pitch is None else args.camera_pitch
    view.camera.aspect = args.size[0] / args.size[1]
    character.skinning_path = "gpu" if args.gpu else ("palette" if args.palette else "tree")
    if args.lab_playback:
        character.playback.mode = "lab"
    if args.clip is not None:
        names = [c.name for c in character.clips]
        match = [i for i, n in enumerate(names) if n == args.clip or n.endswith("_" + args.clip)]
        if args.clip.isdigit():
            match = [int(args.clip)] if int(args.clip) < len(names) else []
        if not match:
            raise EngineError(f"no clip {args.clip!r}; the clips are {', '.join(names)}")
        character.set_clip(match[0])
    view.frame_clip()  # the whole clip in view
    if args.distance:
        view.camera.distance = args.distance
