"""The viewer's character and how it is shown: loaded from the command line's files, texture, options."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from engine.course.settings import HANDOUT
from engine.errors import EngineError, listed
from engine.skinning.sample import SAMPLE


def load_character(args):
    from engine.skinning import SkinnedGameObject

    if args.gltf is not None or args.fbx is not None:
        if args.gltf is not None and args.fbx is not None:
            raise EngineError("--gltf and --fbx are each a whole character: give one of them")
        flag = "--gltf" if args.gltf is not None else "--fbx"
        if args.obj is not None or args.weights is not None:
            raise EngineError(f"{flag} is a whole character: give it without --obj or --weights (--htr and --anim "
                              "add clips to it)")
        if args.gltf is not None:
            from engine.convert.gltf import load_gltf_character
            character = load_gltf_character(args.gltf)
        else:
            from engine.convert.fbx import load_fbx_character
            character = load_fbx_character(args.fbx)
        add_clips(character, extra_clips(args, character.skeleton.names))
        return character
    if args.anim:
        raise EngineError("--anim adds clips to a character given with --gltf or --fbx")
    if args.obj is not None and args.weights is None and args.htr is None:
        from engine.formats import read_obj
        return SkinnedGameObject.from_static_mesh(read_obj(args.obj), args.obj.stem)  # e.g. a posed OBJ
    if args.htr is not None and args.obj is None and args.weights is None and not args.anim:  # a clip before any skin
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
    from engine.cli.pose import bind_pose_of
    return SkinnedGameObject.load(obj, weights, htr, bind=args.bind, bind_pose=bind_pose_of(args))


def extra_clips(args, joint_names: list[str]) -> list[tuple[str, object, object]]:
    """(source, AnimationClip, its rig's Skeleton or None) for every --htr and --anim given beside a whole character:
    an animation-only FBX whose joints are the character's is taken for those joints (by name, namespaces
    stripped); any other file comes with its own rig, for retargeting."""
    from engine.animation.clip import AnimationClip
    from engine.convert.rig_files import load_rig
    from engine.errors import MismatchError
    out = [(str(p), *reversed(AnimationClip.load(p))) for p in args.htr or []]
    for path in args.anim or []:
        stem = Path(path).stem  # the exact clips: every joint's scale as the file has it
        if Path(path).suffix.lower() not in (".glb", ".gltf"):
            from engine.convert.fbx import convert_fbx
            try:
                converted = convert_fbx(path, strip_namespace=True, joint_names=joint_names)
                out += [(f"{path} ({name})", replace(clip, name=f"{stem}_{name}"), None)
                        for name, clip in converted.exact.items()]
                continue
            except MismatchError:  # another rig's joints: its own skeleton, and retargeting
                pass
        rig, clips = load_rig(path)
        out += [(f"{path} ({clip.name})", replace(clip, name=f"{stem}_{clip.name}"), rig) for clip in clips]
    return out


def add_clips(character, clips: list[tuple[str, object, object]]) -> None:
    """Append clips to the character: one whose joints are the character's (by name, namespaces stripped) as it is,
    one for another rig retargeted onto it (saying so), one with neither a match nor a rig refused."""
    from engine.animation.retarget import retarget
    from engine.convert.fbx import strip
    from engine.errors import MismatchError, listed
    names = character.skeleton.names
    for source, clip, rig in clips:
        stripped = [strip(n) for n in clip.joint_names]
        missing = [n for n in names if n not in stripped]
        if not missing:
            clip.joint_names = stripped
            character.add_clip(clip)
            continue
        if rig is None:
            raise MismatchError(f"{source}: the clip has no track for {len(missing)} of the character's joints "
                                f"({listed(missing)})")
        try:
            moved, joints = retarget(clip, rig, character.skeleton, name=clip.name)
        except EngineError as exc:
            raise MismatchError(f"{source}: {exc}") from None
        warnings.warn(f"{source}: a clip for another rig ({len(rig)} joints): {joints.line()}", stacklevel=2)
        character.add_clip(moved)


def texture_for(character, args) -> Path | None:
    """The image given with --texture (laid over every material), or None: each material draws its own."""
    if args.texture is None:
        return None
    if not Path(args.texture).exists():
        warnings.warn(f"texture {args.texture} not found; drawing untextured", stacklevel=2)
        return None
    return Path(args.texture)


def texture_missing(args) -> bool:
    """A --texture that is not there: the character is drawn untextured (after a warning)."""
    return args.texture is not None and not Path(args.texture).exists()


def configure(view, character, args) -> None:
    o = view.options
    o.texture = o.texture and not args.no_texture and not texture_missing(args)
    o.bones, o.xray, o.mesh = args.bones, args.xray, not args.no_mesh
    view.skeleton_only = args.htr is not None and args.obj is None and args.gltf is None and args.fbx is None
    if view.skeleton_only:  # a skeleton alone: its markers stand for the mesh
        o.bones, o.texture = True, False
    view.camera.yaw = 25.0 if args.camera_yaw is None else args.camera_yaw
    view.camera.pitch = 10.0 if args.camera_pitch is None else args.camera_pitch
    view.camera.aspect = args.size[0] / args.size[1]
    character.skinning_path = "gpu" if args.gpu else ("palette" if args.palette else "tree")
    if getattr(args, "heat", None):
        if args.heat not in character.skeleton:
            raise EngineError(f"--heat {args.heat}: no such joint; the character's joints are "
                              f"{listed(character.skeleton.names)}")
        if args.gpu:
            raise EngineError("--heat draws the weights on the CPU paths; leave out --gpu")
        o.selected, o.heat = character.skeleton.index(args.heat), True
    if HANDOUT:  # a student's copy draws with the student's code: the tree path, one call per joint
        if args.gpu or args.palette:
            warnings.warn("this handout draws with your code only: the tree path (--palette and --gpu are off)",
                          stacklevel=2)
        character.skinning_path = "tree"
    if args.skinning is not None:
        character.skinning_method = args.skinning
    for name, weight in getattr(args, "morph", None) or []:
        try:
            character.morphs[name] = weight
        except KeyError as exc:
            raise EngineError(f"--morph {name}={weight:g}: {exc.args[0]}") from None
    if args.lab_playback:
        character.animator.playback.mode = "lab"
    if args.clip is not None:
        names = [c.name for c in character.clips]
        from engine.animation.clip_roles import named
        match = named(names, args.clip)  # (a clip called so, before guy_jab)
        if args.clip.isdigit():
            match = [int(args.clip)] if int(args.clip) < len(names) else []
        if not match:
            raise EngineError(f"no clip {args.clip!r}; the clips are {', '.join(names)}")
        character.animator.set_clip(match[0])
    view.frame_clip()  # the whole clip in view
    if args.distance:
        view.camera.distance = args.distance


def toggle_dual_quaternions(characters: list) -> str:
    """The K key: every character between the lab's linear blend and dual quaternions (a weight-blended skin goes to
    linear first); returns the method now shown."""
    method = "linear" if characters[0].skinning_method != "linear" else "dq"
    for character in characters:
        character.skinning_method = method
    return method


def toggle_texture(view) -> str | None:
    """The T key: the texture on or off; a line for the HUD when there is none to show."""
    if not view.mesh_has_texture:
        view.options.texture = False
        return "no texture (use --texture FILE)"
    view.options.texture = not view.options.texture
    return None


def toggle_joints(view) -> None:
    """The B key: the joints as lines on or off. With a skeleton alone, its markers stay: the view is never empty."""
    o = view.options
    o.bones = not o.bones
    if getattr(view, "skeleton_only", False):
        o.mesh = True


def toggle_heat(view, character, notify) -> None:
    """The G key: the selected joint's skin weights as a heat map on the mesh (the first joint if none is), or off."""
    o = view.options
    if character.skinning_path == "gpu":
        notify("the weights heat map is drawn on the CPU paths (the demo without --gpu)")
        return
    o.heat = not o.heat
    if o.heat and o.selected is None:
        o.selected = 0
    if o.heat:
        notify(f"weights of {character.skeleton.names[o.selected]} (Tab: the next joint)")


def change_clip(view, character, step: int) -> None:
    """N / P: the next or previous clip, crossfading; a skeleton alone is framed again (a clip may walk away)."""
    character.animator.set_clip(character.animator.clip_index + step, fade=0.3)
    if getattr(view, "skeleton_only", False):
        view.frame_clip()


def morph_line(character, selected: int) -> str:
    """The HUD's line of morph targets and their weights, the one ``[ ]`` picked marked (empty without targets)."""
    names = character.morphs.names
    if not names:
        return ""
    shown = []
    for k, name in enumerate(names[:8]):
        weight = character.morphs[name]
        bar = "#" * int(round(np.clip(weight, 0, 1) * 5))
        shown.append(f"{'>' if k == selected % len(names) else ''}{name} {weight:.2f} [{bar:<5}]")
    more = f"  (+{len(names) - 8} more)" if len(names) > 8 else ""
    return "\nmorphs: " + "  ".join(shown) + more


def nudge_morph(character, selected: int, step: float) -> str | None:
    """, and . : the picked morph target's weight down or up by ``step``."""
    names = character.morphs.names
    if not names:
        return "this mesh has no morph targets"
    name = names[selected % len(names)]
    character.morphs[name] = round(character.morphs[name] + step, 6)
    return None
