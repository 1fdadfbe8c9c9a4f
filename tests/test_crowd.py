"""Crowds (issue #27): instances of one SkinData posed and skinned as one batch give, bit for bit, what each gives
alone: on different clips, at different times, and fading from one clip to another."""

from __future__ import annotations

import numpy as np
import pytest

from engine.skinning import SkinnedGameObject
from engine.skinning.crowd import Crowd
from engine.skinning.sample import load_sample


@pytest.fixture(scope="module")
def data():
    return load_sample().data


def instance(data, i: int, path: str = "palette") -> SkinnedGameObject:
    character = SkinnedGameObject.instance(data, f"npc{i}")
    character.skinning_path = path
    character.animator.set_clip(i % len(data.clips))
    character.animator.seek(seconds=(0.37 * i) % character.animator.current.duration)
    character.position = np.array([60.0 * i, 0.0, -25.0 * (i % 3)])
    return character


@pytest.mark.parametrize("path", ["palette", "gpu"])
def test_a_batch_gives_bit_for_bit_what_each_instance_gives_alone(data, path):
    alone = [instance(data, i, path) for i in range(11)]
    crowd = Crowd(data)
    batched = [crowd.add(instance(data, i, path)) for i in range(11)]
    for step in range(45):
        if step == 8:  # some start fading into another clip, at their own times
            for group in (alone, batched):
                for i, character in enumerate(group):
                    if i % 3 == 0:
                        character.animator.set_clip((i + 2) % len(data.clips), fade=0.3)
        if step == 20:
            for group in (alone, batched):
                group[4].position = group[4].position + [5.0, 0.0, 1.0]  # one moves: its root matrix changes
        for character in alone:
            character.update(1 / 60)
            character.draw()
        crowd.update(1 / 60)
        crowd.draw()
        assert crowd.active.all()
        for a, b in zip(alone, batched, strict=True):
            assert np.array_equal(a.pose.trs, b.pose.trs), (step, a.name)
            assert np.array_equal(a.pose.world, b.pose.world), (step, a.name)
            assert np.array_equal(a.pose.palette_rows, b.pose.palette_rows), (step, a.name)
            assert np.array_equal(a.vertices, b.vertices), (step, a.name)
    assert any(c.animator.fade is None for c in batched) and all(c.animator.state for c in batched)


def test_a_member_the_batch_cannot_pose_is_posed_on_its_own_and_still_right(data):
    alone, crowd = instance(data, 3), Crowd(data)
    member = crowd.add(instance(data, 3))
    for character in (alone, member):  # an upper-body layer playing: not the batch's job
        character.animator.add_layer("upper", "Spine1")
        character.animator.trigger("upper", character.animator.names[1])
    for _ in range(10):
        alone.update(1 / 60)
        alone.draw()
        crowd.update(1 / 60)
        crowd.draw()
        assert not crowd.active[0]
        assert np.array_equal(alone.vertices, member.vertices)


def test_a_crowd_takes_instances_of_its_own_data_only(data):
    other = load_sample().data
    with pytest.raises(ValueError, match="a crowd shares one SkinData"):
        Crowd(data).add(SkinnedGameObject.instance(other, "stranger"))


def test_the_members_stay_the_labs_characters_under_the_crowd(data):
    crowd = Crowd(data)
    member = crowd.add(instance(data, 1))
    assert member.parent is crowd and member.find("Hips/Spine") is not None
    crowd.update(1 / 60)
    crowd.draw()
    np.testing.assert_allclose(member.find("Hips").world_matrix, member.pose.world[0])


def crowd_picture():
    """A camera on the test crowd, and a function drawing into a 400x240 picture: ``(view_projection, eye, frame)``."""
    from pyglet import gl

    from engine.rendering.camera import OrbitCamera
    from engine.rendering.offscreen import Offscreen
    camera = OrbitCamera(target=np.array([180.0, 90.0, -25.0]), yaw=10.0, pitch=15.0, distance=650.0)
    camera.aspect = 400 / 240
    target = Offscreen(400, 240)

    def frame(draw) -> np.ndarray:
        target.bind()
        gl.glClearColor(0.2, 0.25, 0.3, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        draw()
        return target.read().astype(int)
    return camera.view_projection(), camera.eye, frame


@pytest.mark.render
def test_an_instanced_gpu_frame_has_the_pixels_of_the_per_instance_draws(data):
    from engine.rendering.context import headless_context
    window = headless_context()
    try:
        from engine.rendering.crowd_renderer import CrowdRenderer
        from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
        crowd = Crowd(data)
        members = [crowd.add(instance(data, i, "gpu")) for i in range(7)]
        for _ in range(5):
            crowd.update(1 / 60)
            crowd.draw()
        tints = [(1.0, 1.0, 1.0), (1.0, 0.6, 0.5), (0.5, 0.8, 1.0), (0.6, 1.0, 0.6), (1.0, 0.9, 0.4),
                 (0.8, 0.6, 1.0), (0.6, 1.0, 0.9)]
        vp, eye, frame = crowd_picture()
        single = GpuMeshRenderer(members[0], members[0].bind_mesh.texture_path)

        def one_by_one():
            for member, tint in zip(members, tints, strict=True):
                single.character, single.tint = member, tint
                single.draw(vp, eye)
        instanced = CrowdRenderer(crowd, members[0].bind_mesh.texture_path)
        instanced.set_tints(tints)
        apart, together = frame(one_by_one), frame(lambda: instanced.draw(vp, eye))
        drawn = (np.abs(apart - [51, 64, 76]).sum(axis=2) > 30).mean()
        assert drawn > 0.05  # the crowd is in the picture
        assert np.array_equal(apart, together), int((apart != together).any(axis=2).sum())
        assert instanced.uploads == 1  # every palette in one upload, every member in one draw call
    finally:
        window.close()


@pytest.mark.render
@pytest.mark.parametrize("mapped", [True, False])
def test_a_palette_crowd_skinned_into_one_mapped_buffer_draws_the_pixels_of_each_members_own(data, mapped):
    """The batch skins straight into a persistently mapped GL buffer (or, unmapped, one upload), drawn with one
    multi-draw: the same pixels as every member's own buffer and draw, and still after the crowd grows."""
    from engine.rendering.context import headless_context
    from engine.rendering.crowd_mesh_renderer import CrowdMeshRenderer
    from engine.rendering.mesh_renderer import MeshRenderer
    window = headless_context()
    try:
        crowd = Crowd(data)
        crowd.extend([instance(data, i) for i in range(5)])
        together = CrowdMeshRenderer(crowd, crowd.members[0].bind_mesh.texture_path, mapped=mapped)
        assert together.storage.mapped == mapped
        crowd.extend([instance(data, i) for i in range(5, 7)])  # grows into a new buffer
        vp, eye, frame = crowd_picture()
        for step in range(3):
            crowd.update(1 / 30)
            crowd.draw()
            own = [MeshRenderer(m.vertices.copy(), data.indices, m.bind_mesh.texture_path, materials=m.bind_mesh)
                   for m in crowd.members]
            apart = frame(lambda: [r.draw(vp, eye) for r in own])  # noqa: B023
            batched = frame(lambda: together.draw(vp, eye))
            assert (np.abs(apart - [51, 64, 76]).sum(axis=2) > 30).mean() > 0.05  # the crowd is in the picture
            assert np.array_equal(apart, batched), (step, int((apart != batched).any(axis=2).sum()))
        assert np.shares_memory(crowd.members[6].vertices, crowd.vertices)
    finally:
        window.close()


@pytest.mark.render
def test_the_crowd_bench_prints_the_largest_crowds_the_peers_and_the_bounds(monkeypatch, capsys):
    """The JSON's shape, with the searches cut short (the figures themselves are the benchmark's, not a test's)."""
    import json
    import types

    from engine.cli import bench_crowd
    from engine.rendering.context import headless_context
    window = headless_context()
    try:
        assert bench_crowd.frame_ms(load_sample().data, 3, "gpu", 2) > 0  # each path's frame runs
        assert bench_crowd.frame_ms(load_sample().data, 3, "palette", 2) > 0
    finally:
        window.close()
    monkeypatch.setattr(bench_crowd, "crowd_max", lambda data, path, frames: ({"tree": 2, "palette": 5}.get(path, 9), 1.0))
    monkeypatch.setattr(bench_crowd, "palette_scaling", lambda data, count, frames: {"1": 2.0, "2": 1.2})
    monkeypatch.setattr(bench_crowd, "fma_bound", lambda: 1e9)
    monkeypatch.setattr(bench_crowd, "copy_bound", lambda: 1e10)
    import engine.cli.bench_peers as peers
    monkeypatch.setattr(peers.importlib.util, "find_spec", lambda name: None)  # no peer installed: said so
    bench_crowd.run_crowd_max(types.SimpleNamespace(frames=5, json=True, peer=["raylib", "panda3d"]))
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["crowd_max"] == {"tree": 2, "palette": 5, "gpu": 9}
    assert result["peers"] == {"raylib": None, "panda3d": None} and "not installed" in result["peer_notes"]["raylib"]
    assert set(result) >= {"palette_scaling_ms", "influences_per_second_per_thread", "bound_fma_per_second_per_thread",
                           "bound_copy_bytes_per_second"}
