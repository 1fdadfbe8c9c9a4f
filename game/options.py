"""Command-line options of the demo."""

from __future__ import annotations

import argparse
from pathlib import Path

from engine.cli.arguments import bounded_float, image_path, positive_float, positive_int, size
from engine.cli.pose import add_bind_options
from engine.cli.report import OneLineParser

MOST_NPCS = 100_000  # beyond the memory check's own refusal, a typing slip


def morph_weight(text: str) -> tuple[str, float]:
    """``TARGET=WEIGHT`` for --morph."""
    name, _, number = text.rpartition("=")
    try:
        weight = float(number)
    except ValueError:
        weight = float("nan")
    if not name or not -10.0 <= weight <= 10.0:
        raise argparse.ArgumentTypeError(f"expected TARGET=WEIGHT with a weight from -10 to 10, got {text!r}")
    return name, weight


def count(text: str) -> int:
    """A whole number from 0 to ``MOST_NPCS`` (a scene that would not fit in memory is refused when it is built)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= value <= MOST_NPCS:
        raise argparse.ArgumentTypeError(f"must be 0 to {MOST_NPCS:,}, got {value}")
    return value


def log_path(text: str) -> Path:
    path = Path(text)
    if path.suffix.lower() != ".jsonl" or path.is_dir() or not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"expected a .jsonl file in a folder that exists, got {text!r}")
    return path


def state_path(text: str) -> Path:
    path = Path(text)
    if path.suffix.lower() != ".json" or path.is_dir() or not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"expected a .json file in a folder that exists, got {text!r}")
    return path


VIEWER_ONLY = ("clip", "bones", "xray", "no_mesh", "lab_playback", "distance", "bind_pose", "heat")
SCENE_ONLY = ("scene", "npcs", "script", "input", "log", "profile")


def parser(viewer: bool = False, editor: bool = False) -> argparse.ArgumentParser:
    """The demo's options; ``viewer``: those of ``python -m game view`` alone (no scene options); ``editor``: the
    viewer's and the editor's own (``python -m game edit``)."""
    viewer = viewer or editor
    if editor:
        p = OneLineParser(prog="python -m game edit", description="The animation editor: pose the joints by hand "
                          "and by IK, key them over a clip (--clip) or a new one from the bind pose, undo, save as "
                          "HTR or glTF; the character's files as for python -m game view.")
    elif viewer:
        p = OneLineParser(prog="python -m game view", description="The viewer: the sample character's clips, or your "
                          "own files (--obj --weights --htr, --gltf, --fbx), one clip at a time.")
    else:
        p = OneLineParser(prog="python -m game", description="The playable scene (no model files), or the viewer: "
                          "python -m game view [--obj ... --weights ... --htr ... | --gltf ...].")
    p.add_argument("--debug", action="store_true", help="print the traceback of an internal error")
    p.add_argument("--obj", type=Path, help="bind-pose mesh (default: the sample character); alone: a static mesh")
    p.add_argument("--weights", type=Path, help="Maya deformerWeights XML")
    p.add_argument("--htr", type=Path, action="append", help="an HTR clip; repeat for several clips")
    p.add_argument("--texture", type=Path, help="texture image (default: the MTL's map_Kd)")
    add_bind_options(p)
    p.add_argument("--gltf", type=Path, help="load a rigged glTF/GLB directly")
    p.add_argument("--fbx", type=Path, help="load a rigged FBX directly (Mixamo, Maya, Blender, 3ds Max)")
    p.add_argument("--anim", type=Path, action="append", help="more clips from an animation-only FBX (or a glTF); "
                   "repeat for several; joints are matched by name, namespaces stripped")
    p.add_argument("--clip", help="start with this clip (name or index)")
    p.add_argument("--headless", action="store_true", help="render offscreen (EGL), no window")
    p.add_argument("--frames", type=positive_int, default=1, help="headless: frames to render")
    p.add_argument("--fps", type=positive_float, default=30.0, help="headless: simulated frames per second")
    p.add_argument("--screenshot", type=image_path(".png"), help="headless: save the last frame as PNG")
    p.add_argument("--record", type=image_path(".gif"), help="headless: save all frames as an animated GIF")
    p.add_argument("--size", type=size, default=(800, 600), help="WIDTHxHEIGHT")
    p.add_argument("--no-texture", action="store_true", help="draw the materials in their colours only (T toggles)")
    p.add_argument("--bones", action="store_true", help="draw the joints as lines")
    p.add_argument("--xray", action="store_true", help="draw the joints over the mesh")
    p.add_argument("--no-mesh", action="store_true", help="hide the mesh (M toggles): the joints alone")
    p.add_argument("--heat", metavar="JOINT",
                   help="show JOINT's skin weights as a heat map on the mesh, blue 0 to red 1 (G toggles it for the "
                        "joint Tab selects)")
    p.add_argument("--camera-yaw", type=bounded_float(-360.0, 360.0),
                   help="degrees (viewer default 25, scene: behind the player)")
    p.add_argument("--camera-pitch", type=bounded_float(-89.0, 89.0), help="degrees above the horizon (viewer default 10)")
    p.add_argument("--distance", type=positive_float, help="camera distance (default: frame the character)")
    p.add_argument("--morph", type=morph_weight, action="append", metavar="TARGET=WEIGHT",
                   help="a morph target's weight (repeat for several; a clip's weight tracks still play theirs); "
                        "in the window [ ] pick a target and , . change its weight")
    p.add_argument("--palette", action="store_true", help="skin with the palette path instead of the tree walk")
    p.add_argument("--gpu", action="store_true", help="skin in the vertex shader (GPU) instead of on the CPU")
    p.add_argument("--skinning", choices=["linear", "dq", "blend"],
                   help="skinning method: the lab's linear blend, dual quaternion, or blended per vertex "
                        "(default: the weights file's, linear unless it has blendWeights)")
    p.add_argument("--lab-playback", action="store_true", help="one HTR frame per update, as the lab did")
    p.add_argument("--debug-gl", action="store_true", help="check for GL errors after every call group")
    if editor:
        group = p.add_argument_group("the editor")
        group.add_argument("--edit", help="headless: an edit script, e.g. \"select LeftForeArm; rotate x 30; key; "
                           "frame 20; rotate x -30; key; save out.htr\"")
        group.add_argument("--length", type=positive_int, default=60, help="frames of a new clip (without --clip)")
        group.add_argument("--log", type=state_path, help="write the editor's state (selection, keys, actions) "
                           "as JSON after every action")
        p.set_defaults(size=(1024, 640))  # room for the panels beside the 3D view
        return p
    # the scene's own options: in the viewer's parser too, unlisted, so that giving one there is answered in one line
    # naming where it belongs (python -m game), not as an unknown word
    hidden = argparse.SUPPRESS if viewer else None
    scene = p.add_argument_group(None if viewer else "the playable scene")
    scene.add_argument("--scene", type=Path, help=hidden or "play this scene file (TOML; default "
                       "game/scenes/sample.toml)")
    scene.add_argument("--npcs", type=count, help=hidden or "NPC characters around the player (default: the scene's)")
    scripted = scene.add_mutually_exclusive_group()
    scripted.add_argument("--script", type=Path,
                          help=hidden or "input script file, a command a line: hold KEYS SECONDS / tap KEYS / wait SECONDS / "
                               "walk-to X Z [SECONDS] / run-to X Z [SECONDS]")
    scripted.add_argument("--input", help=hidden or 'input script inline, the --script commands separated by ";", e.g. '
                          '"hold W 2.0; tap J; hold W+Shift 1.5; walk-to 300 -200"')
    scene.add_argument("--log", type=log_path, help=hidden or "write one JSON object per frame (player position, "
                       "speed, blend weights, feet); in a window, each line as its frame happens")
    scene.add_argument("--profile", action="store_true", help=hidden or "headless: print the frame's milliseconds "
                       "by system (movement, animation, foot IK, look at, the other components, skinning and "
                       "upload, GL draw)")
    return p
