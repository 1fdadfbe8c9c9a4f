"""Headless rendering: offscreen through EGL, to a PNG screenshot or an animated GIF."""

from __future__ import annotations

import time

import numpy as np
from PIL import Image

from engine.errors import EngineError


def make_view(character, args):
    import pyglet

    from engine.rendering import gl_utils
    from engine.rendering.character_view import CharacterView
    from game.app import configure, texture_for

    gl_utils.DEBUG = args.debug_gl
    try:
        window = pyglet.window.Window(width=16, height=16, visible=False)
    except Exception as exc:  # pyglet raises several kinds when no EGL device exists
        raise EngineError(f"cannot create a headless OpenGL context ({exc}); is Mesa's EGL installed?") from None
    view = CharacterView(character, texture_for(character, args), gpu=args.gpu)
    configure(view, character, args)
    return window, view


def render_frames(character, args, view):
    """Yield (H,W,3) images of ``args.frames`` frames at ``args.fps``, with per-frame timings."""
    from engine.rendering.offscreen import Offscreen

    target = Offscreen(*args.size)
    view.camera.aspect = args.size[0] / args.size[1]
    for i in range(args.frames):
        if i:
            character.update(1.0 / args.fps)
        target.bind()
        start = time.perf_counter()
        character.draw()
        total = (time.perf_counter() - start) * 1000
        yield target.read(), {"total_ms": total, "skin_ms": character.stats["skin_ms"], **view.timing}


def run_headless(character, args) -> int:
    window, view = make_view(character, args)
    images, timings, last = [], [], None
    for image, timing in render_frames(character, args, view):
        timings.append(timing)
        last = image
        if args.record is not None:
            images.append(image)
    if args.screenshot is not None:
        Image.fromarray(last).save(args.screenshot)
        print(f"wrote {args.screenshot} ({args.size[0]}x{args.size[1]}, frame {character.playback.frame} "
              f"of {character.clip.name})")
    if args.record is not None:
        frames = [Image.fromarray(im).convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for im in images]
        frames[0].save(args.record, save_all=True, append_images=frames[1:], duration=int(1000 / args.fps), loop=0)
        print(f"wrote {args.record} ({len(frames)} frames)")
    t = np.array([[x["skin_ms"], x["upload_ms"], x["draw_ms"], x["total_ms"]] for x in timings[1:] or timings])
    print("ms per frame  skin {:.2f}  upload {:.2f}  draw {:.2f}  total {:.2f}  ({:.0f} fps)".format(
        *t.mean(0), 1000 / t[:, 3].mean()))
    window.close()
    return 0
