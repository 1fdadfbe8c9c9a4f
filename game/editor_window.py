"""The editor's window: the character in 3D with its joints, Dear ImGui panels (the hierarchy, the selected joint,
the timeline) and ImGuizmo's gizmo on the selected joint, through ``imgui-bundle``'s pyglet backend.

Mouse: click a joint or a bone to select it (or click it in the hierarchy); drag the gizmo's rings to turn it
(local or world axes; the root also moves), or in IK mode drag its arrows or its centre to move the joint, and
the two above it follow (two-bone IK); right drag orbits, middle drag pans, the wheel zooms. Keys: K keys the
selection (Shift+K every joint), I switches the gizmo to IK and back, Delete removes its key, Ctrl+Z and
Ctrl+Shift+Z undo and redo, Space plays the clip, Left / Right step a frame, Esc quits.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from engine.errors import EngineError
from game.editor_setup import (
    JOINT_PANEL_WIDTH,
    PANEL_WIDTH,
    TIMELINE_HEIGHT,
    editor_camera,
    editor_for,
    view_area,
    write_state,
)


def gizmo_matrices(camera) -> tuple[list[float], list[float]]:
    """The camera's view and projection as ImGuizmo reads them (OpenGL's column-major 16 floats)."""
    import pyrr
    view = pyrr.matrix44.create_look_at(camera.eye, camera.target, [0.0, 1.0, 0.0])
    projection = pyrr.matrix44.create_perspective_projection(camera.fov, camera.aspect, camera.near, camera.far)
    return [float(v) for v in np.asarray(view).ravel()], [float(v) for v in np.asarray(projection).ravel()]


def run_editor_window(character, args) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and sys.platform.startswith("linux"):
        raise EngineError("no display to open a window on; edit headless with --headless --edit SCRIPT")
    import pyglet
    from pyglet.window import key, mouse

    try:
        config = pyglet.gl.Config(major_version=3, minor_version=3, depth_size=24, double_buffer=True)
        window = pyglet.window.Window(*args.size, caption="skinning engine: editor", resizable=True, config=config)
    except Exception as exc:  # pyglet raises several kinds when no display or GL context exists
        raise EngineError(f"cannot open a window ({exc})") from None
    from imgui_bundle import imgui, imguizmo
    from imgui_bundle.python_backends.pyglet_backend import create_renderer

    from engine.editing.picking import pick_joint
    from engine.rendering.character_view import CharacterView
    from game.viewer_setup import configure, texture_for

    view = CharacterView(character, texture_for(character, args))
    configure(view, character, args)
    editor = editor_for(character, args)
    view.camera = editor_camera(character, args, editor, view_area(*args.size)[2:])
    view.options.bones = True
    imgui.create_context()
    imgui.get_io().set_ini_filename(None)  # no imgui.ini left behind
    renderer = create_renderer(window)
    gizmo = imguizmo.im_guizmo
    ui = {"mode": 0, "dragging": False, "playing": False, "save": "edited.htr", "message": "", "actions": []}

    def act(what: str) -> None:
        ui["actions"].append(what)
        write_state(args.log, editor, ui["actions"])

    def select(joint: int | None, how: str) -> None:
        editor.select([] if joint is None else [editor.skeleton.names[joint]])
        view.options.selected = joint
        ui["scroll_to"] = joint if how == "click" else None  # the hierarchy shows the joint picked in 3D
        act(f"select {editor.skeleton.names[joint] if joint is not None else 'none'} ({how})")

    def hierarchy() -> None:
        imgui.set_next_window_pos((0, 0))
        imgui.set_next_window_size((PANEL_WIDTH, window.height - TIMELINE_HEIGHT))
        imgui.begin("Skeleton", flags=imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize)
        names, parents = editor.skeleton.names, editor.skeleton.parents
        depth = np.zeros(len(names), int)
        for j, p in enumerate(parents):
            depth[j] = depth[p] + 1 if p >= 0 else 0
        for j, name in enumerate(names):
            imgui.set_cursor_pos_x(8 + 10 * depth[j])
            if imgui.selectable(f"{name}##{j}", j in editor.selected)[0]:
                select(j, "hierarchy")
            if ui.get("scroll_to") == j:
                imgui.set_scroll_here_y()
                ui["scroll_to"] = None
        imgui.end()

    def joint_panel() -> None:
        imgui.set_next_window_pos((window.width - JOINT_PANEL_WIDTH, 0))
        imgui.set_next_window_size((JOINT_PANEL_WIDTH, window.height - TIMELINE_HEIGHT))
        imgui.begin("Joint", flags=imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize)
        if editor.selected:
            joint = editor.selected[0]
            imgui.text(f"selected: {editor.skeleton.names[joint]}")
            from engine.maths import euler_to_quat, matrix_to_euler, quat_to_matrix
            euler = [float(v) for v in matrix_to_euler(quat_to_matrix(character.pose.rotations[joint]), "XYZ")]
            changed, values = imgui.drag_float3("local XYZ", euler, 0.5)
            if imgui.is_item_activated():
                editor.begin_drag()
            if changed:
                editor.set_local_rotation(joint, euler_to_quat(np.array(values), "XYZ"), record=False)
            if imgui.is_item_deactivated_after_edit():
                act("rotate (fields)")
            pinned = joint in editor.pins
            if imgui.checkbox("pinned (kept where it is)", pinned)[0]:
                editor.pin(editor.skeleton.names[joint], not pinned)
                act(("unpin " if pinned else "pin ") + editor.skeleton.names[joint])
        else:
            imgui.text("selected: none")
        imgui.text("gizmo")
        if imgui.radio_button("local", ui["mode"] == 0):
            ui["mode"] = 0
        imgui.same_line()
        if imgui.radio_button("world", ui["mode"] == 1):
            ui["mode"] = 1
        imgui.same_line()
        if imgui.radio_button("IK", ui["mode"] == 2):
            ui["mode"] = 2
        smooth = editor.interpolation == "catmull-rom"
        if imgui.checkbox("smooth keys (Catmull-Rom)", smooth)[0]:
            editor.interpolation = "linear" if smooth else "catmull-rom"
        if imgui.checkbox("its weights as a heat map", view.options.heat)[0]:  # the lab's w_ji, on the mesh
            view.options.heat = not view.options.heat
            act("heat on" if view.options.heat else "heat off")
        if imgui.button("Key (K)"):
            key_selection(False)
        imgui.same_line()
        if imgui.button("Delete key"):
            delete_key()
        if imgui.button("Undo"):
            undo()
        imgui.same_line()
        if imgui.button("Redo"):
            redo()
        imgui.set_next_item_width(90)
        _, ui["retime"] = imgui.input_int("##to", ui.get("retime", editor.frame))
        imgui.same_line()
        if imgui.button("move keys here to"):
            try:
                moved = editor.retime(editor.frame, int(ui["retime"]))
                act(f"retime {editor.frame} {ui['retime']}")
                ui["message"] = f"moved {moved} keys"
            except EngineError as exc:
                ui["message"] = str(exc)
        _, ui["save"] = imgui.input_text("file", ui["save"])
        if imgui.button("Save (.htr/.glb)"):
            try:
                ui["message"] = f"wrote {editor.save(ui['save'])}"
                act(f"save {ui['save']}")
            except EngineError as exc:
                ui["message"] = str(exc)
        if imgui.button("Apply to the character"):
            ui["message"] = f"the character's clip {editor.apply()!r} is now the edited one"
            act("apply")
        morph_sliders()
        imgui.text_wrapped(ui["message"])
        imgui.end()

    def morph_sliders() -> None:
        """A slider per morph target: its weight at this frame (K keys it)."""
        if not character.morphs.names:
            return
        imgui.separator()
        imgui.text("morph targets (K keys them)")
        for name in character.morphs.names:
            changed, value = imgui.slider_float(name, character.morphs[name], -1.0, 1.0)
            if imgui.is_item_activated():
                editor.begin_drag()
            if changed:
                editor.morph(name, value, record=False)
            if imgui.is_item_deactivated_after_edit():
                act(f"morph {name} {character.morphs[name]:.4g}")

    def timeline() -> None:
        imgui.set_next_window_pos((0, window.height - TIMELINE_HEIGHT))
        imgui.set_next_window_size((window.width, TIMELINE_HEIGHT))
        imgui.begin("Timeline", flags=imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize)
        if imgui.button("Pause" if ui["playing"] else "Play"):
            toggle_play()
        imgui.same_line()
        changed_loop, ui["loop"] = imgui.checkbox("loop", ui.get("loop", True))
        if changed_loop and ui["playing"]:
            character.animator.playback.loop = ui["loop"]
        imgui.same_line()
        last = editor.keyed.num_frames - 1
        imgui.set_next_item_width(window.width - 160)
        shown = editor.playing_frame() if ui["playing"] else editor.frame  # the slider follows playback
        changed, frame = imgui.slider_int("##frame", shown, 0, last)
        low, high = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        if changed and not ui["playing"]:
            editor.set_frame(frame)
            act(f"frame {frame}")
        bar = imgui.get_cursor_screen_pos()  # a row of its own under the slider: the keys
        draw = imgui.get_window_draw_list()
        draw.add_rect_filled((low.x, bar.y), (high.x, bar.y + 12), imgui.get_color_u32((0.18, 0.18, 0.2, 1.0)))
        chosen = set(editor.keyed.key_frames(editor.selected)) if editor.selected else set()
        for f in editor.keyed.key_frames():
            x = low.x + 6 + (high.x - low.x - 12) * f / max(last, 1)
            colour = imgui.get_color_u32((1.0, 0.8, 0.1, 1.0) if f in chosen else (0.7, 0.7, 0.7, 1.0))
            draw.add_rect_filled((x - 3, bar.y + 1), (x + 3, bar.y + 11), colour)
        imgui.dummy((high.x - low.x, 12))
        imgui.text(f"frame {shown}/{last}   keys at {editor.keyed.key_frames()[:12]}")
        imgui.end()

    def manipulate() -> None:
        if not editor.selected or ui["playing"]:
            return
        joint = editor.selected[0]
        gizmo.set_orthographic(False)
        gizmo.set_drawlist(imgui.get_background_draw_list())
        x, y, width, height = view_area(window.width, window.height)
        gizmo.set_rect(x, window.height - y - height, width, height)
        view_m, projection = gizmo_matrices(view.camera)
        world = character.computed_pose().world[joint]
        matrix = imguizmo.im_guizmo.Matrix16([float(v) for v in world.T.ravel()])
        root = editor.skeleton.parents[joint] < 0
        ik = ui["mode"] == 2 and not root
        if ik and int(editor.skeleton.parents[int(editor.skeleton.parents[joint])]) < 0:
            ik = False  # two joints above it are needed
        operation = gizmo.OPERATION.translate if ik else \
            gizmo.OPERATION.rotate | (gizmo.OPERATION.translate if root else 0)
        mode = gizmo.MODE.local if ui["mode"] == 0 else gizmo.MODE.world
        changed = gizmo.manipulate(imguizmo.im_guizmo.Matrix16(view_m), imguizmo.im_guizmo.Matrix16(projection),
                                   operation, mode, matrix)
        using = gizmo.is_using()
        if using and not ui["dragging"]:
            editor.begin_drag()
            ui["turned"] = False
        if changed:
            ui["turned"] = True
            new = np.asarray(matrix.values, float).reshape(4, 4).T
            if ik:
                editor.ik(editor.skeleton.names[joint], new[:3, 3], record=False)
            else:
                editor.set_world_rotation(joint, new[:3, :3], record=False)
                if root:
                    editor.move(new[:3, 3] - world[:3, 3], record=False)
        if ui["dragging"] and not using:
            if ui.get("turned"):
                act("ik (gizmo)" if ik else "rotate (gizmo)")
            else:
                editor.cancel_drag()  # a press on the gizmo that turned nothing: no undo step
        ui["dragging"] = using

    def key_selection(every: bool) -> None:
        try:
            editor.key(every)
            act("key all" if every else "key")
        except EngineError as exc:
            ui["message"] = str(exc)

    def delete_key() -> None:
        try:
            editor.delete_key()
            act("delete-key")
        except EngineError as exc:
            ui["message"] = str(exc)

    def undo() -> None:
        if editor.undo():
            view.options.selected = editor.selected[0] if editor.selected else None
            act("undo")

    def redo() -> None:
        if editor.redo():
            view.options.selected = editor.selected[0] if editor.selected else None
            act("redo")

    def toggle_play() -> None:
        ui["playing"] = not ui["playing"]
        if ui["playing"]:
            editor.play(ui.get("loop", True))
        else:
            editor.stop()
        act("play" if ui["playing"] else "stop")

    def on_draw():
        window.clear()
        x, y, width, height = view_area(window.width, window.height)
        view.camera.aspect = width / height
        pyglet.gl.glViewport(x, y, width, height)
        character.draw()  # the view renders the mesh and the joints
        pyglet.gl.glViewport(0, 0, *window.get_framebuffer_size())
        renderer.process_inputs()
        imgui.new_frame()
        gizmo.begin_frame()
        hierarchy()
        joint_panel()
        timeline()
        manipulate()
        imgui.render()
        renderer.render(imgui.get_draw_data())

    def over_ui() -> bool:
        return imgui.get_io().want_capture_mouse or gizmo.is_over() or gizmo.is_using()

    def on_mouse_press(x, y, button, modifiers):
        ax, ay, width, height = view_area(window.width, window.height)
        if button == mouse.LEFT and not over_ui() and ax <= x < ax + width and ay <= y < ay + height:
            world = character.computed_pose().world
            joint = pick_joint(view.camera.view_projection(), world, editor.skeleton.parents, (width, height),
                               x - ax, y - ay)
            select(joint, "click")

    def on_mouse_drag(x, y, dx, dy, buttons, modifiers):
        if imgui.get_io().want_capture_mouse or gizmo.is_using():
            return
        if buttons & mouse.RIGHT:
            view.camera.orbit(-dx * 0.4, -dy * 0.4)
        elif buttons & mouse.MIDDLE:
            view.camera.pan(-dx, -dy, window.height)

    def on_mouse_scroll(x, y, scroll_x, scroll_y):
        if not imgui.get_io().want_capture_mouse:
            view.camera.zoom(scroll_y)

    def on_key_press(symbol, modifiers):
        if imgui.get_io().want_capture_keyboard:
            return
        if symbol == key.K:
            key_selection(bool(modifiers & key.MOD_SHIFT))
        elif symbol == key.DELETE:
            delete_key()
        elif symbol == key.Z and modifiers & key.MOD_CTRL:
            redo() if modifiers & key.MOD_SHIFT else undo()
        elif symbol == key.SPACE:
            toggle_play()
        elif symbol == key.I:  # the gizmo between turning the joint and moving it by IK
            ui["mode"] = 0 if ui["mode"] == 2 else 2
            act("gizmo ik" if ui["mode"] == 2 else "gizmo rotate")
        elif symbol in (key.LEFT, key.RIGHT) and not ui["playing"]:
            frame = int(np.clip(editor.frame + (1 if symbol == key.RIGHT else -1), 0, editor.keyed.num_frames - 1))
            editor.set_frame(frame)
            act(f"frame {frame}")

    def tick(dt):
        if ui["playing"]:
            character.update(dt)

    # a frame of their own, above the imgui backend's (which would otherwise lose its handlers to these)
    window.push_handlers(on_draw=on_draw, on_mouse_press=on_mouse_press, on_mouse_drag=on_mouse_drag,
                         on_mouse_scroll=on_mouse_scroll, on_key_press=on_key_press)
    write_state(args.log, editor, ui["actions"])
    pyglet.clock.schedule_interval(tick, 1 / 60)
    pyglet.app.run()
    write_state(args.log, editor, ui["actions"])
    return 0
