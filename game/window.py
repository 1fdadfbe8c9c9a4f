"""The interactive window: camera, keys, HUD and the hierarchy panel."""

from __future__ import annotations

import os
import sys
import time

from engine.course.settings import HANDOUT
from engine.errors import EngineError

SPEEDS = (0.05, 0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 8.0)


def next_speed(speed: float, direction: int) -> float:
    """The next playback speed up (+1) or down (-1) the steps, which pass through exactly 1.00."""
    if direction > 0:
        return next((s for s in SPEEDS if s > speed + 1e-9), SPEEDS[-1])
    return next((s for s in reversed(SPEEDS) if s < speed - 1e-9), SPEEDS[0])


def run_window(character, args) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and sys.platform.startswith("linux"):
        print("error: no display to open a window on; use --headless --screenshot out.png (or run under Xvfb)",
              file=sys.stderr)
        return 1
    import pyglet
    from pyglet.window import key, mouse

    from engine.rendering import gl_utils
    from engine.rendering.camera import ground_axes
    from engine.rendering.character_view import CharacterView
    from game.viewer_overlay import ViewerOverlay
    from game.viewer_setup import (
        change_clip,
        configure,
        morph_line,
        nudge_morph,
        texture_for,
        toggle_dual_quaternions,
        toggle_heat,
        toggle_joints,
        toggle_texture,
    )

    gl_utils.DEBUG = args.debug_gl
    try:
        config = pyglet.gl.Config(major_version=3, minor_version=3, depth_size=24, double_buffer=True)
        window = pyglet.window.Window(*args.size, caption="skinning engine", resizable=True, config=config)
    except Exception as exc:  # pyglet raises several kinds when no display or GL context exists
        raise EngineError(f"cannot open a window ({exc})") from None
    view = CharacterView(character, texture_for(character, args), gpu=args.gpu and not HANDOUT)
    configure(view, character, args)
    keys = key.KeyStateHandler()  # pushed after the window's own handlers below, on a frame of its own
    overlay = ViewerOverlay(character, view.options)
    state = {"fps": 0.0, "notice": "", "notice_until": 0.0, "morph": 0}

    from engine.skinning.warm_up import KernelWarmUp, PendingSwitch
    switch = PendingSwitch(KernelWarmUp().start())  # K's kernels compile while the window runs

    def notify(text: str | None) -> None:
        if text:
            state["notice"], state["notice_until"] = text, time.perf_counter() + 3.0

    def hud_text() -> str:
        pb, clip = character.animator.playback, character.animator.current
        missing = character.stats.get("not_implemented")
        banner = f"skinning not implemented yet: {missing.split(':')[0]}\n" if missing else ""
        if time.perf_counter() < state["notice_until"]:
            banner += state["notice"] + "\n"
        return (f"{banner}{clip.name}  frame {pb.frame + 1}/{clip.num_frames}  t {pb.time:.2f}s  speed {pb.speed:.2f}"
                f"{'' if pb.playing else '  (paused)'}\nfps {state['fps']:.0f}  skinning "
                f"{character.stats['skin_ms']:.2f} ms ({character.skinning_path}, {character.skinning_method})  vertices "
                f"{character.bind_mesh.vertex_count}  joints {len(character.joints)}   H: help"
                f"{morph_line(character, state['morph'])}")

    @window.event
    def on_draw():
        window.clear()
        notify(switch.poll())
        view.camera.aspect = window.width / max(window.height, 1)
        character.draw()
        overlay.layout(window.width, window.height, hud_text())
        overlay.draw()

    @window.event
    def on_key_press(symbol, modifiers):
        o, pb = view.options, character.animator.playback
        actions = {key.SPACE: pb.toggle, key.T: lambda: notify(toggle_texture(view)),
                   key.B: lambda: toggle_joints(view), key.X: lambda: setattr(o, "xray", not o.xray),
                   key.M: lambda: setattr(o, "mesh", not o.mesh),
                   key.H: lambda: setattr(overlay, "show_help", not overlay.show_help),
                   key.N: lambda: change_clip(view, character, 1),
                   key.P: lambda: change_clip(view, character, -1),
                   key.F: view.frame_clip,
                   key.K: lambda: notify(switch.ask(lambda: toggle_dual_quaternions([character]))),
                   key.G: lambda: toggle_heat(view, character, notify)}
        if symbol in actions:
            actions[symbol]()
        elif symbol in (key.PLUS, key.EQUAL, key.NUM_ADD, key.MINUS, key.NUM_SUBTRACT):
            pb.speed = next_speed(pb.speed, 1 if symbol in (key.PLUS, key.EQUAL, key.NUM_ADD) else -1)
        elif symbol == key.TAB:
            o.selected = 0 if o.selected is None else (o.selected + 1) % len(character.joints)
            if not o.joints_shown:
                o.bones = True
        elif symbol in (key.LEFT, key.RIGHT, key.UP, key.DOWN) and modifiers & key.MOD_SHIFT:
            forward, right = ground_axes(view.camera.yaw)  # as seen from the camera
            step = {key.LEFT: -right, key.RIGHT: right, key.UP: forward, key.DOWN: -forward}[symbol] * 5.0
            character.position = character.position + step
        elif symbol in (key.LEFT, key.RIGHT) and not pb.playing:
            pb.step(1 if symbol == key.RIGHT else -1)
            character.animator.apply_pose()
        elif symbol in (key.BRACKETLEFT, key.BRACKETRIGHT):
            state["morph"] += 1 if symbol == key.BRACKETRIGHT else -1
        elif symbol in (key.COMMA, key.PERIOD):
            notify(nudge_morph(character, state["morph"], 0.1 if symbol == key.PERIOD else -0.1))

    @window.event
    def on_mouse_drag(x, y, dx, dy, buttons, modifiers):
        if buttons & mouse.LEFT:
            view.camera.orbit(-dx * 0.4, -dy * 0.4)
        elif buttons & (mouse.RIGHT | mouse.MIDDLE):
            view.camera.pan(-dx, -dy, window.height)  # the point under the cursor follows it

    @window.event
    def on_mouse_scroll(x, y, scroll_x, scroll_y):
        view.camera.zoom(scroll_y)

    def tick(dt):
        state["fps"] = 0.9 * state["fps"] + 0.1 / max(dt, 1e-6)
        speed = 100.0 * dt
        view.camera.move((keys[key.W] - keys[key.S]) * speed, (keys[key.D] - keys[key.A]) * speed,
                         (keys[key.E] - keys[key.Q]) * speed)
        character.update(dt)

    # on its own handler frame, so that on_key_press above does not replace the tracker's (W A S D Q E)
    window.push_handlers(keys)
    pyglet.clock.schedule_interval(tick, 1 / 60)
    pyglet.app.run()
    return 0
