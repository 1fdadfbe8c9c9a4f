"""The loop a small program needs: a window (or, headless, an offscreen target), fixed updates, one draw a frame.

For the examples and your own scripts (import it before anything of ``engine.rendering``: with ``--headless`` on
the command line it switches pyglet to its headless mode, which must come before any GL loads):
:func:`app_arguments` gives ``--headless --frames N --screenshot PNG
--size WxH``; :func:`run` calls ``update(dt)`` at 60 Hz and ``render()`` once a frame, in a pyglet window with
W A S D held into an :class:`~engine.gameplay.input.InputState` (if given), or offscreen for ``--frames`` frames.
"""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image

from engine.cli.arguments import image_path, positive_int, size
from engine.formats.files import atomic_write_bytes

STEP = 1 / 60
"""Seconds of one update: the loop runs at a fixed 60 Hz."""

if "--headless" in sys.argv:  # pyglet must know before any GL module loads: import this module first
    import pyglet
    pyglet.options["headless"] = True


def app_arguments(description: str) -> argparse.ArgumentParser:
    """A parser with the options every example takes (add your own to it)."""
    from engine.cli.report import OneLineParser
    p = OneLineParser(description=description)
    p.add_argument("--headless", action="store_true", help="render offscreen (EGL), no window")
    p.add_argument("--frames", type=positive_int, default=120, help="headless: frames to run (1/60 s each)")
    p.add_argument("--screenshot", type=image_path(".png"), help="headless: save the last frame as PNG")
    p.add_argument("--size", type=size, default=(800, 600), help="WIDTHxHEIGHT")
    return p


def gl_context(args):
    """The GL context to create renderers in: a hidden one when headless (call before making any renderer)."""
    import pyglet
    if args.headless:
        from engine.rendering.context import headless_context
        return headless_context()
    config = pyglet.gl.Config(major_version=3, minor_version=3, depth_size=24, double_buffer=True)
    return pyglet.window.Window(*args.size, caption="skinning engine", config=config)


def run(window, args, update: Callable[[float], None], render: Callable[[], None], state=None) -> np.ndarray | None:
    """Run the program: headless, ``args.frames`` updates then the last frame saved as ``args.screenshot`` (and
    returned, (H,W,3)); in a window, until it is closed."""
    if args.headless:
        from engine.rendering.offscreen import Offscreen
        target = Offscreen(*args.size)
        for _ in range(args.frames - 1):
            update(STEP)
        target.bind()
        render()
        image = target.read()
        if args.screenshot is not None:
            out = io.BytesIO()
            Image.fromarray(image).save(out, format="PNG")
            atomic_write_bytes(Path(args.screenshot), out.getvalue())
            print(f"wrote {args.screenshot} ({args.size[0]}x{args.size[1]}, {args.frames} frames)")
        window.close()
        return image
    import pyglet
    from pyglet.window import key
    keys = key.KeyStateHandler()
    window.push_handlers(keys)
    names = {"forward": key.W, "back": key.S, "left": key.A, "right": key.D, "run": key.LSHIFT}

    def tick(dt: float) -> None:
        if state is not None:
            state.held = {action for action, k in names.items() if keys[k]}
        update(dt)

    window.on_draw = lambda: (window.clear(), render())
    pyglet.clock.schedule_interval(tick, STEP)
    pyglet.app.run()
    return None
