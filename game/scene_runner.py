"""Running the playable scene: headless (scripted input, screenshots, GIF, log) or in a window (keyboard, mouse)."""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

from engine.course.settings import HANDOUT
from engine.errors import EngineError
from engine.formats.files import atomic_write_text
from engine.gameplay.input import KEY_ACTIONS, ClickOrDrag, parse_script, read_script
from engine.gameplay.playable import attach_view, build_scene, frame_record
from game.headless import write_outputs
from game.viewer_setup import texture_for, texture_missing, toggle_dual_quaternions

CONTROLS = """W A S D / arrows  move (relative to the camera)
Shift  run     J / left click  jab     E  wave
(J or E during the other: it plays next)
left or right drag  orbit     wheel  zoom
K  linear blend / dual quaternions
H  hide this help     Esc  quit"""


def script_of(args):
    if args.script is not None:
        return read_script(args.script)
    if args.input is not None:
        return parse_script(args.input)
    return None


def make_game(args):
    from game.scenes import SAMPLE_SCENE
    game = build_scene(args.scene or SAMPLE_SCENE, npcs=args.npcs, script=script_of(args),
                       path="tree" if HANDOUT else ("gpu" if args.gpu else "palette"))
    if game.player is None:
        raise EngineError(f"{args.scene}: the scene has no player (role = \"player\") to play")
    for note in game.notes:  # what the scene found for itself: which clip plays which role
        print(note, file=sys.stderr)
    if args.skinning is not None:
        for character in [game.player, *game.npcs]:
            character.skinning_method = args.skinning
    if args.camera_yaw is not None:
        game.camera.yaw = args.camera_yaw
    if args.camera_pitch is not None:
        game.follow.set_arm(pitch=args.camera_pitch)
    return game


def untextured(view, args) -> None:
    """--no-texture: every character in its materials' colours."""
    if args.no_texture or texture_missing(args):
        for renderer in view.renderers():
            renderer.use_texture = False


def run_scene(args) -> int:
    if args.profile and not args.headless:
        raise EngineError("--profile times a headless run: add --headless (a window's frames wait for the display)")
    if args.headless:
        return run_scene_headless(args)
    return run_scene_window(args)


def run_scene_headless(args) -> int:
    from engine.rendering.context import headless_context
    from engine.rendering.offscreen import Offscreen

    window = headless_context()
    game = make_game(args)
    view = attach_view(game, texture_for(game.player, args))
    untextured(view, args)
    target = Offscreen(*args.size)
    game.camera.aspect = args.size[0] / args.size[1]
    images, log, last, draw_ms, update_ms, profiled = [], [], None, [], [], []
    for i in range(args.frames):
        if i:
            start = time.perf_counter()
            game.scene.profile = {} if args.profile else None
            game.scene.advance(1.0 / args.fps)
            update_ms.append((time.perf_counter() - start) * 1000)
            if args.profile:
                profiled.append(profile_frame(game, view, target, update_ms[-1]))
                draw_ms.append(profiled[-1]["skinning and upload"] + profiled[-1]["GL draw"])
        log.append(frame_record(game, first=not log))
        if args.record is not None or i == args.frames - 1:
            start = time.perf_counter()
            target.bind()
            game.scene.draw()
            view.render()
            last = target.read()
            draw_ms.append((time.perf_counter() - start) * 1000)
            if args.record is not None:
                images.append(last)
    if args.log is not None:
        atomic_write_text(args.log, "".join(json.dumps(r) + "\n" for r in log))
        print(f"wrote {args.log} ({len(log)} frames)")
    write_outputs(args, game.player, last, images, f"t {game.scene.time:.2f} s, {len(game.characters)} characters")
    print(frame_costs(update_ms, draw_ms, len(game.characters)))
    if profiled:
        print(profile_table(profiled, len(game.npcs), args.fps))
    window.close()
    return 0


def profile_frame(game, view, target, update_ms: float) -> dict[str, float]:
    """--profile: this frame's update by system (its steps' sum), then its skinning and upload, then its GL draw."""
    from engine.gameplay.frame_budget import frame_parts
    start = time.perf_counter()
    target.bind()
    game.scene.draw()
    middle = time.perf_counter()
    view.render()
    target.read()
    end = time.perf_counter()
    parts = frame_parts(game.scene.profile or {}, update_ms, (middle - start) * 1000)
    parts["GL draw"] = (end - middle) * 1000
    game.scene.profile = None
    return parts


def profile_table(frames: list[dict[str, float]], npcs: int, fps: float) -> str:
    from engine.gameplay.frame_budget import budget_table, medians
    column = f"{npcs} NPCs"
    middle = medians(frames)
    gl = middle.pop("GL draw")
    return (f"median of {len(frames)} frames at {fps:g} fps (each frame's fixed 60 Hz steps):\n"
            + budget_table({column: middle})
            + f"\nGL draw (not in the frame; llvmpipe draws on the CPU here): {gl:.2f} ms")


def frame_costs(update_ms: list[float], draw_ms: list[float], characters: int) -> str:
    """What a headless run cost per frame: the simulation steps, and the drawn frames apart from the first (which
    compiles the shaders and uploads the textures), or that first one alone, said so."""
    update = f"{len(update_ms) + 1} frames, update {np.mean(update_ms):.2f} ms each" if update_ms else "1 frame"
    if len(draw_ms) > 1:
        drawn = f"{len(draw_ms)} drawn, {np.mean(draw_ms[1:]):.2f} ms each after the first ({draw_ms[0]:.1f} ms)"
    else:
        drawn = f"1 drawn, in {draw_ms[0]:.1f} ms (the first draw: shaders compiled, textures uploaded)"
    return f"{update}; {drawn}; {characters} characters skinned, uploaded and rendered per drawn frame"


def run_scene_window(args) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and sys.platform.startswith("linux"):
        raise EngineError("no display to open a window on; use --headless --screenshot out.png (or run under Xvfb)")
    import pyglet
    from pyglet.window import key, mouse

    try:
        config = pyglet.gl.Config(major_version=3, minor_version=3, depth_size=24, double_buffer=True)
        window = pyglet.window.Window(*args.size, caption="skinning engine: playable scene", resizable=True,
                                      config=config)
    except Exception as exc:  # pyglet raises several kinds when no display or GL context exists
        raise EngineError(f"cannot open a window ({exc})") from None
    game = make_game(args)
    view = attach_view(game, texture_for(game.player, args))
    untextured(view, args)
    keys = key.KeyStateHandler()
    names = {getattr(key, name): name for name in KEY_ACTIONS if name != "SHIFT"}
    names.update({key.LSHIFT: "SHIFT", key.RSHIFT: "SHIFT"})
    hud = pyglet.text.Label("", x=8, y=8, multiline=True, width=560, font_size=10, anchor_y="bottom")
    help_label = pyglet.text.Label(CONTROLS, multiline=True, width=420, font_size=10, anchor_y="top")
    state = {"help": True, "fps": 0.0, "notice": "", "notice_until": 0.0, "frames": 0, "last": None}
    from engine.skinning.warm_up import KernelWarmUp, PendingSwitch
    switch = PendingSwitch(KernelWarmUp().start())  # K's kernels compile while the game runs

    def say(text: str | None) -> None:
        if text:
            state["notice"], state["notice_until"] = text, time.perf_counter() + 3.0
    pointer = ClickOrDrag()
    stream = None if args.log is None else open(args.log, "w", encoding="utf-8")  # noqa: SIM115 - closed after run()

    def record(scene=None) -> None:  # every step, as headless; with --log each line written as it happens
        state["last"] = frame_record(game, first=scene is None)  # (the HUD reads it)
        state["frames"] += 1
        if stream is not None:
            stream.write(json.dumps(state["last"]) + "\n")
            stream.flush()
    record()
    game.scene.step_listeners.append(record)

    def poll_keys() -> None:
        if game.script is None:
            game.input.held = {KEY_ACTIONS[name] for symbol, name in names.items() if keys[symbol]}

    @window.event
    def on_draw():
        window.clear()
        game.camera.aspect = window.width / max(window.height, 1)
        game.scene.draw()
        view.render()
        record = state["last"]["player"]
        blend = "  ".join(f"{k} {v:.2f}" for k, v in record["blend"].items())
        hud.width = max(window.width - 16, 50)  # wraps instead of running off the right edge
        notice = state["notice"] + "\n" if time.perf_counter() < state["notice_until"] else ""
        hud.text = (f"{notice}speed {record['speed']:.0f} cm/s   {blend}   upper layer {record['layer']:.2f}\n"
                    f"fps {state['fps']:.0f}   characters {len(game.characters)}   skinning {game.player.skinning_path}, "
                    f"{game.player.skinning_method}   H: help")
        hud.draw()
        if state["help"] and window.width >= 440 and window.height >= 200:
            help_label.x, help_label.y = 8, window.height - 8
            help_label.draw()

    @window.event
    def on_key_press(symbol, modifiers):
        if symbol == key.H:
            state["help"] = not state["help"]
        elif symbol == key.J:
            game.input.press("jab")
        elif symbol == key.E:
            game.input.press("wave")
        elif symbol == key.K:
            say(switch.ask(lambda: toggle_dual_quaternions([game.player, *game.npcs])))

    @window.event
    def on_mouse_press(x, y, button, modifiers):
        if button == mouse.LEFT:
            pointer.press()

    @window.event
    def on_mouse_release(x, y, button, modifiers):
        if button == mouse.LEFT and pointer.release():
            game.input.press("jab")

    @window.event
    def on_mouse_drag(x, y, dx, dy, buttons, modifiers):
        if not buttons & mouse.LEFT or pointer.drag(dx, dy):  # a left press is a click until it moves
            game.follow.orbit(-dx * 0.3, -dy * 0.3)

    @window.event
    def on_mouse_scroll(x, y, scroll_x, scroll_y):
        game.follow.zoom(scroll_y)

    def tick(dt):
        state["fps"] = 0.9 * state["fps"] + 0.1 / max(dt, 1e-6)
        say(switch.poll())
        poll_keys()
        game.scene.advance(dt)

    window.push_handlers(keys)  # a frame of its own, after the window's handlers
    pyglet.clock.schedule_interval(tick, 1 / 60)
    try:
        pyglet.app.run()
    finally:
        if stream is not None:
            stream.close()
    if stream is not None:
        print(f"wrote {args.log} ({state['frames']} frames)")
    return 0
