"""Headless rendering: offscreen through EGL, to a PNG screenshot or an animated GIF."""

from __future__ import annotations

import io
import sys

import numpy as np
from PIL import Image

from engine.course.settings import HANDOUT
from engine.formats.files import atomic_write_bytes


def save_image(path, image: Image.Image, **options) -> None:
    """Encode in memory, then write the file whole (never a truncated image)."""
    out = io.BytesIO()
    image.save(out, **options)
    atomic_write_bytes(path, out.getvalue())


def save_gif(path, images: list[np.ndarray], fps: float) -> None:
    """An animated GIF of (H,W,3) frames, looping, written whole."""
    frames = [Image.fromarray(im).convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for im in images]
    save_image(path, frames[0], format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / fps),
               loop=0)


def write_outputs(args, character, last: np.ndarray, images: list[np.ndarray], described: str) -> None:
    """What the options ask for after a headless run: the screenshot, the GIF, and a handout's missing code."""
    if character.stats.get("not_implemented"):
        print(f"warning: skinning not implemented yet, drawn in the bind pose: {character.stats['not_implemented']}",
              file=sys.stderr)
    if args.screenshot is not None:
        save_image(args.screenshot, Image.fromarray(last), format="PNG")
        print(f"wrote {args.screenshot} ({args.size[0]}x{args.size[1]}, {described})")
    if args.record is not None:
        save_gif(args.record, images, args.fps)
        print(f"wrote {args.record} ({len(images)} frames)")


def make_view(character, args):
    from engine.rendering import gl_utils
    from engine.rendering.context import headless_context

    window = headless_context()
    from engine.rendering.character_view import CharacterView
    from game.viewer_setup import configure, texture_for

    gl_utils.DEBUG = args.debug_gl
    view = CharacterView(character, texture_for(character, args), gpu=args.gpu and not HANDOUT)
    configure(view, character, args)
    return window, view


def run_headless(character, args) -> int:
    from engine.rendering.frames import render_frames

    window, view = make_view(character, args)
    images, timings, last = [], [], None
    for image, timing in render_frames(character, view, args.size, args.frames, args.fps):
        timings.append(timing)
        last = image
        if args.record is not None:
            images.append(image)
    animator = character.animator
    write_outputs(args, character, last, images, f"frame {animator.playback.frame} of {animator.current.name}")
    t = np.array([[x["skin_ms"], x["upload_ms"], x["draw_ms"], x["total_ms"]] for x in timings[1:] or timings])
    print("ms per frame  skin {:.2f}  upload {:.2f}  draw {:.2f}  total {:.2f}  ({:.0f} fps)".format(
        *t.mean(0), 1000 / t[:, 3].mean()))
    window.close()
    return 0
