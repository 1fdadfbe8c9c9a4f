"""Benchmark: headless frames per second of the sample character, split into skinning, upload and draw."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

SIZE = (640, 480)

SAMPLE_SCENE = Path(__file__).resolve().parents[2] / "game" / "scenes" / "sample.toml"  # the demo's scene (data)


def run_render(frames: int) -> None:
    from engine.rendering.context import headless_context

    window = headless_context()
    from engine.rendering.character_view import CharacterView
    from engine.rendering.frames import render_frames
    from engine.skinning.sample import load_sample

    for path in ("tree", "palette", "gpu"):
        character = load_sample()
        character.animator.set_clip(1)  # walk
        view = CharacterView(character, character.bind_mesh.texture_path, gpu=path == "gpu")
        character.skinning_path = path
        rows = np.array([[t["skin_ms"], t["upload_ms"], t["draw_ms"], t["total_ms"]]
                         for _, t in list(render_frames(character, view, SIZE, max(frames, 10), 30.0))[1:]])
        skin, upload, draw, total = rows.mean(axis=0)
        if path == "tree":
            print(f"headless rendering, sample character ({character.data.drawn:,} vertices, "
                  f"{len(character.joints)} joints), {SIZE[0]}x{SIZE[1]}, mean of {len(rows)} frames")
            print(f"{'skinning path':<14} | {'fps':>6} | {'skin ms':>8} | {'upload ms':>9} | {'draw ms':>8} | {'frame ms':>8}")
            print("-" * 68)
        print(f"{path:<14} | {1000 / total:>6.0f} | {skin:>8.2f} | {upload:>9.2f} | {draw:>8.2f} | {total:>8.2f}")
    for path in ("palette", "gpu"):
        scene_row(path, max(frames, 10))
    for path in ("palette", "gpu"):
        crowd_row(path, max(frames, 10))
    window.close()
    print("(frame = skinning + upload + draw + reading the pixels back; draw includes glFinish; on the gpu path")
    print(" 'skin' is the pose and palette alone and the skinning itself runs inside 'draw', on llvmpipe's CPU;")
    print(" scene = the game's playable scene: the player walking and 8 NPCs, animators, ground, props, shadows;")
    print(" crowd = 100 sample characters as one Crowd batch: palette, one mapped buffer, one multi-draw; gpu, one "
          "instanced draw)")


def scene_row(path: str, frames: int) -> None:
    """The playable scene (player + 8 NPCs) rendered headless: update, skinning and upload, render, read back."""
    from engine.gameplay.input import parse_script
    from engine.gameplay.playable import attach_view, build_scene
    from engine.rendering.offscreen import Offscreen

    game = build_scene(SAMPLE_SCENE, npcs=8, script=parse_script("hold W 1000"), path=path)
    view = attach_view(game, game.player.bind_mesh.texture_path)
    target = Offscreen(*SIZE)
    game.camera.aspect = SIZE[0] / SIZE[1]
    rows = []
    for i in range(frames + 1):
        start = time.perf_counter()
        game.scene.advance(1 / 30)
        target.bind()
        game.scene.draw()
        skinned = time.perf_counter()
        view.render()
        target.read()
        if i:  # the first frame compiles and uploads
            rows.append([(skinned - start) * 1000, view.timing["draw_ms"], (time.perf_counter() - start) * 1000])
    update_skin, draw, total = np.mean(rows, axis=0)
    print(f"{'scene ' + path:<14} | {1000 / total:>6.0f} | {update_skin:>8.2f} | {'(in skin)':>9} | {draw:>8.2f} | "
          f"{total:>8.2f}")


def crowd_row(path: str, frames: int, count: int = 100) -> None:
    """A crowd of ``count`` drawn: the batch's update, then on the palette path every member skinned into one mapped
    buffer and drawn with one multi-draw, on the gpu path every palette in one upload and every member in one
    instanced draw."""
    from pyglet import gl

    from engine.cli.bench_crowd import sample_instances
    from engine.rendering.camera import OrbitCamera
    from engine.rendering.crowd_mesh_renderer import CrowdMeshRenderer
    from engine.rendering.crowd_renderer import CrowdRenderer
    from engine.rendering.offscreen import Offscreen
    from engine.skinning.crowd import Crowd
    from engine.skinning.sample import load_sample
    data = load_sample().data
    crowd = Crowd(data)
    crowd.extend(sample_instances(data, count, path))
    texture = crowd.members[0].bind_mesh.texture_path
    renderers = [CrowdRenderer(crowd, texture) if path == "gpu" else CrowdMeshRenderer(crowd, texture)]
    camera = OrbitCamera(target=np.array([1960.0, 90.0, 40.0]), yaw=0.0, pitch=40.0, distance=2600.0)
    camera.aspect = SIZE[0] / SIZE[1]
    target, rows = Offscreen(*SIZE), []
    for i in range(frames + 1):
        start = time.perf_counter()
        crowd.update(1 / 30)
        target.bind()
        crowd.draw()
        skinned = time.perf_counter()
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        for renderer in renderers:
            renderer.draw(camera.view_projection(), camera.eye)
        gl.glFinish()
        drawn = time.perf_counter()
        target.read()
        if i:
            rows.append([(skinned - start) * 1000, (drawn - skinned) * 1000, (time.perf_counter() - start) * 1000])
    update_skin, draw, total = np.mean(rows, axis=0)
    print(f"{'crowd ' + path:<14} | {1000 / total:>6.0f} | {update_skin:>8.2f} | {'(in skin)':>9} | "
          f"{draw:>8.2f} | {total:>8.2f}")
