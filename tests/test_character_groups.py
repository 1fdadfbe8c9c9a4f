"""A scene's characters of one data on the gpu path are drawn as one instanced group: the pixels of each drawn with
its own renderer, every palette sent in one upload a frame, whether their poses are one batch's rows or not."""

from __future__ import annotations

import numpy as np
import pytest

from engine.cli.bench_scene import default_scene
from engine.gameplay.frame_budget import step_frame
from engine.gameplay.input import parse_script
from engine.gameplay.playable import attach_view, build_scene


def pictures(reverse: bool, frames: int = 4):
    """The sample scene with 7 NPCs on the gpu path, grouped (in the scene's order, or the other way round) and one
    by one, after each of ``frames`` steps."""
    from engine.rendering.offscreen import Offscreen
    from engine.rendering.scene_view import SceneView
    game = build_scene(default_scene(), npcs=7, script=parse_script("hold W 1; hold D 0.5"), path="gpu")
    view = attach_view(game)
    characters = game.characters[::-1] if reverse else game.characters
    tints = [game.tints.get(id(c), (1.0, 1.0, 1.0)) for c in characters]
    for group in view.groups:
        group.release()
    view.groups = []
    view.add_characters(characters, tints=tints)
    one_by_one = SceneView(game.camera, sky=view.sky, light=view.light)  # (each character its own renderer)
    one_by_one.add_characters(characters, tints=tints, group_from=10_000)
    one_by_one.marked, one_by_one.ground, one_by_one.props = view.marked, view.ground, view.props
    one_by_one.grid = view.grid
    target = Offscreen(320, 200)
    out = []
    for _ in range(frames):
        step_frame(game, view.palette_uploaders())
        shots = []
        for v in (view, one_by_one):
            target.bind()
            v.render()
            shots.append(target.read().astype(int))
        out.append(shots)
    return game, view, one_by_one, out


@pytest.mark.render
@pytest.mark.parametrize("reverse", [False, True], ids=["the animation's rows", "the other way round"])
def test_a_group_draws_the_pixels_of_each_character_drawn_alone(reverse):
    from engine.rendering.context import headless_context
    window = headless_context()
    try:
        game, view, alone, shots = pictures(reverse)
        assert len(view.groups) == 1 and len(view.groups[0].characters) == len(game.characters) == 8
        assert not view.characters and len(alone.characters) == 8
        group = view.groups[0]
        batch, rows = group._batch_rows()
        assert batch is not None and ((rows is None) != reverse)  # (in order: the batch's array as it stands)
        for together, apart in shots:
            drawn = (np.abs(apart - apart[0, 0]).sum(axis=2) > 30).mean()
            assert drawn > 0.02  # characters are in the picture
            assert np.array_equal(together, apart), int((together != apart).any(axis=2).sum())
        assert group.uploads >= len(shots)  # one upload a frame for all eight (and one per render)
        alone.release()
        view.release()
    finally:
        window.close()


@pytest.mark.render
def test_characters_whose_poses_are_their_own_are_gathered_into_the_group():
    """Instances in no batch (each pose in arrays of its own), posed at other frames and places: the group's one
    upload gathers their palettes, and draws what each one's own renderer draws."""
    from engine.rendering import OrbitCamera
    from engine.rendering.context import headless_context
    from engine.rendering.offscreen import Offscreen
    from engine.rendering.scene_view import SceneView
    from engine.skinning import SkinnedGameObject
    from engine.skinning.sample import load_sample
    window = headless_context()
    try:
        data = load_sample().data
        characters = []
        for k in range(5):
            c = SkinnedGameObject.instance(data, f"guy{k}")
            c.skinning_path = "gpu"
            c.position = (120.0 * k - 240.0, 0.0, 30.0 * k)
            c.animator.set_clip(k % len(c.clips))
            c.update(0.2 + 0.1 * k)
            characters.append(c)
        camera = OrbitCamera(target=np.array([0.0, 90.0, 0.0]), yaw=10.0, pitch=15.0, distance=800.0)
        camera.aspect = 320 / 200
        grouped, alone = SceneView(camera), SceneView(camera)
        tints = [(1.0, 0.7, 0.6), (0.6, 0.8, 1.0), (1.0, 1.0, 1.0), (0.7, 1.0, 0.7), (1.0, 0.9, 0.5)]
        grouped.add_characters(characters, tints=tints)
        alone.add_characters(characters, tints=tints, group_from=10_000)
        assert len(grouped.groups) == 1 and grouped.groups[0]._batch_rows() == (None, None)
        target = Offscreen(320, 200)
        shots = []
        for view in (grouped, alone):
            for c in characters:
                c.draw()
            target.bind()
            view.render()
            shots.append(target.read().astype(int))
        assert (np.abs(shots[1] - shots[1][0, 0]).sum(axis=2) > 30).mean() > 0.02
        assert np.array_equal(*shots), int((shots[0] != shots[1]).any(axis=2).sum())
        grouped.release()
        alone.release()
    finally:
        window.close()
