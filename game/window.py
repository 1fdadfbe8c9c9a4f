"""The interactive window: camera, keys, HUD and the hierarchy panel."""

from __future__ import annotations

import os
import sys

from engine.errors import EngineError

HELP = """Space  play / pause
<- ->  step one frame (paused)
+ -  playback speed
N P  next / previous clip
T  texture    B  joints    X  x-ray    M  mesh
Tab  next joint    F  frame the character
mouse: left orbit, right/middle pan, wheel zoom
W A S D Q E  move the camera
Shift + arrows  move the character
H  hide this help"""


def run_window(character, args) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and sys.platform.startswith("linux"):
        print("error: no display to open a window on; use --headless --screenshot out.png (or run under Xvfb)",
              file=sys.stderr)
        return 1
    import pyglet
    from pyglet.window import key, mouse

    from engine.rendering import gl_utils
    from engine.rendering.character_view import CharacterView
    from game.viewer_setup import configure, texture_for

    gl_utils.DEBUG = args.debug_gl
    try:
        config = pyglet.gl.Config(major_version=3, minor_version=3, depth_size=24, double_buffer=True)
        window = pyglet.window.Window(*args.size, caption="skinning engine", resizable=True, config=config)
    except Exception as exc:  # pyglet raises several kinds when no display or GL context exists
        raise EngineError(f"cannot open a window ({exc})") from None
    view = CharacterView(character, texture_for(character, args), gpu=args.gpu)
    configure(view, character, args)
    keys = key.KeyStateHandler()  # pushed after the window's own handlers below, on a frame of its own
    hud = pyglet.text.Label("", x=8, y=8, multiline=True, width=600, font_size=10, anchor_y="bottom")
    panel = pyglet.text.Label("", x=8, y=args.size[1] - 8, multiline=True, width=360, font_size=9, anchor_y="top")
    help_label = pyglet.text.Label(HELP, multiline=True, width=330, font_size=10, anchor_x="right", anchor_y="top")
    state = {"help": False, "fps": 0.0}

    def hierarchy_text() -> str:
        sel = view.options.selected
        lines = []
        for j, name in enumerate(character.skeleton.names):
            depth, p = 0, character.skeleton.parents[j]
            while p >= 0:
                depth, p = depth + 1, character.skeleton.parents[p]
            lines.append(("> " if j == sel else "  ") + "  " * depth + name)
        if sel is not None:
            joint = character.joints[sel]
            lines.append(f"local {joint.position.round(1).tolist()}  world {joint.world_position.round(1).tolist()}")
        return "\n".join(lines)

    @window.event
    def on_draw():
        window.clear()
        view.camera.aspect = window.width / max(window.height, 1)
        character.draw()
        pb, clip = character.playback, character.clip
        hud.text = (f"{clip.name}  frame {pb.frame}/{clip.num_frames}  t {pb.time:.2f}s  speed {pb.speed:.2f}"
                    f"{'' if pb.playing else '  (paused)'}\nfps {state['fps']:.0f}  skinning "
                    f"{character.stats['skin_ms']:.2f} ms ({character.skinning_path})  vertices "
                    f"{character.bind_mesh.vertex_count}  joints {len(character.joints)}   H: help")
        hud.draw()
        if view.options.bones:
            panel.y = window.height - 8
            panel.text = hierarchy_text()
            panel.draw()
        if state["help"]:
            help_label.x, help_label.y = window.width - 8, window.height - 8
            help_label.draw()

    @window.event
    def on_key_press(symbol, modifiers):
        o, pb = view.options, character.playback
        actions = {key.SPACE: pb.toggle, key.T: lambda: setattr(o, "texture", not o.texture),
                   key.B: lambda: setattr(o, "bones", not o.bones), key.X: lambda: setattr(o, "xray", not o.xray),
                   key.M: lambda: setattr(o, "mesh", not o.mesh), key.H: lambda: state.update(help=not state["help"]),
                   key.N: lambda: character.set_clip(character.clip_index + 1, fade=0.3),
                   key.P: lambda: character.set_clip(character.clip_index - 1, fade=0.3),
                   key.F: lambda: view.camera.frame(*character.skinned_mesh.bounding_box())}
        if symbol in actions:
            actions[symbol]()
        elif symbol in (key.PLUS, key.EQUAL, key.NUM_ADD):
            pb.speed = min(pb.speed * 1.25, 8.0)
        elif symbol in (key.MINUS, key.NUM_SUBTRACT):
            pb.speed = max(pb.speed / 1.25, 0.05)
        elif symbol == key.TAB:
            o.bones = True
            o.selected = 0 if o.selected is None else (o.selected + 1) % len(character.joints)
        elif symbol in (key.LEFT, key.RIGHT, key.UP, key.DOWN) and modifiers & key.MOD_SHIFT:
            step = {key.LEFT: (-5, 0, 0), key.RIGHT: (5, 0, 0), key.UP: (0, 0, -5), key.DOWN: (0, 0, 5)}[symbol]
            character.position = character.position + step
        elif symbol in (key.LEFT, key.RIGHT) and not pb.playing:
            pb.step(1 if symbol == key.RIGHT else -1)
            character.apply_pose()

    @window.event
    def on_mouse_drag(x, y, dx, dy, buttons, modifiers):
        if buttons & mouse.LEFT:
            view.camera.orbit(-dx * 0.4, -dy * 0.4)
        elif buttons & (mouse.RIGHT | mouse.MIDDLE):
            view.camera.pan(-dx, -dy)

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
