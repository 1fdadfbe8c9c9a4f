"""An OpenGL 3.3 context without a visible window: pyglet's headless EGL mode (Mesa's llvmpipe here)."""

from __future__ import annotations

from engine.errors import EngineError


def headless_context():
    """A hidden 16x16 pyglet window whose context is current; close it when done."""
    import pyglet

    pyglet.options["headless"] = True
    try:
        return pyglet.window.Window(width=16, height=16, visible=False)
    except Exception as exc:  # pyglet raises several kinds when no EGL device exists
        raise EngineError(f"cannot create a headless OpenGL context ({exc}); is Mesa's EGL installed?") from None
