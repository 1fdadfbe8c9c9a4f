"""Command-line options of the demo."""

from __future__ import annotations

import argparse
from pathlib import Path

from engine.cli.arguments import image_path, positive_float, positive_int, size
from engine.cli.report import OneLineParser


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m game", description="The skinning lab's character, playing.")
    p.add_argument("--debug", action="store_true", help="print the traceback of an internal error")
    p.add_argument("--obj", type=Path, help="bind-pose mesh (default: the sample character); alone: a static mesh")
    p.add_argument("--weights", type=Path, help="Maya deformerWeights XML")
    p.add_argument("--htr", type=Path, action="append", help="an HTR clip; repeat for several clips")
    p.add_argument("--texture", type=Path, help="texture image (default: the MTL's map_Kd)")
    p.add_argument("--gltf", type=Path, help="load a rigged glTF/GLB directly")
    p.add_argument("--clip", help="start with this clip (name or index)")
    p.add_argument("--headless", action="store_true", help="render offscreen (EGL), no window")
    p.add_argument("--frames", type=positive_int, default=1, help="headless: frames to render")
    p.add_argument("--fps", type=positive_float, default=30.0, help="headless: simulated frames per second")
    p.add_argument("--screenshot", type=image_path(".png"), help="headless: save the last frame as PNG")
    p.add_argument("--record", type=image_path(".gif"), help="headless: save all frames as an animated GIF")
    p.add_argument("--size", type=size, default=(800, 600), help="WIDTHxHEIGHT")
    p.add_argument("--no-texture", action="store_true")
    p.add_argument("--bones", action="store_true", help="draw the joints as lines")
    p.add_argument("--xray", action="store_true", help="draw the joints over the mesh")
    p.add_argument("--no-mesh", action="store_true")
    p.add_argument("--camera-yaw", type=float, default=25.0)
    p.add_argument("--camera-pitch", type=float, default=10.0)
    p.add_argument("--distance", type=positive_float, help="camera distance (default: frame the character)")
    p.add_argument("--palette", action="store_true", help="skin with the palette path instead of the tree walk")
    p.add_argument("--gpu", action="store_true", help="skin in the vertex shader (GPU) instead of on the CPU")
    p.add_argument("--lab-playback", action="store_true", help="one HTR frame per update, as the lab did")
    p.add_argument("--debug-gl", action="store_true", help="check for GL errors after every call group")
    return p
