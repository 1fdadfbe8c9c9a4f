"""Crowds: instances of one SkinData posed and skinned as one batch give, bit for bit, what each gives
alone: on different clips, at different times, and fading from one clip to another."""

from __future__ import annotations

import numpy as np
import pytest

from engine.scene.component import Component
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


def step_side_by_side(alone: list, crowd: Crowd) -> None:
    """One 60 Hz frame of each character on its own and of the crowd's batch (every member in it)."""
    for character in alone:
        character.update(1 / 60)
        character.draw()
    crowd.update(1 / 60)
    crowd.draw()
    assert crowd.active.all()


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
        step_side_by_side(alone, crowd)
        for a, b in zip(alone, batched, strict=True):
            assert np.array_equal(a.pose.trs, b.pose.trs), (step, a.name)
            assert np.array_equal(a.pose.world, b.pose.world), (step, a.name)
            assert np.array_equal(a.pose.palette_rows, b.pose.palette_rows), (step, a.name)
            assert np.array_equal(a.vertices, b.vertices), (step, a.name)
    assert any(c.animator.fade is None for c in batched) and all(c.animator.state for c in batched)


def test_a_crowd_of_a_mesh_whose_runs_are_too_short_blends_per_vertex_as_each_does_alone():
    """Random weights (neighbours that share no joints): the crowd takes the per-vertex form, as one character's
    palette blend does, and gives each member bit for bit what it gives alone."""
    from engine.cli.bench import synthetic_character
    from engine.skinning.kernels import runs_pay
    data = synthetic_character(2000).data
    assert not runs_pay(data.blend_runs, data.vertex_count)
    alone = [instance(data, i) for i in range(5)]
    crowd = Crowd(data)
    batched = [crowd.add(instance(data, i)) for i in range(5)]
    for _ in range(3):
        step_side_by_side(alone, crowd)
        for a, b in zip(alone, batched, strict=True):
            assert np.array_equal(a.vertices, b.vertices), a.name
    assert np.abs(alone[1].vertices[:, :3] - data.bind_rows[:, :3]).max() > 1e-3  # (they moved)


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
@pytest.mark.parametrize("mapped", [True, False])
def test_an_instanced_gpu_frame_has_the_pixels_of_the_per_instance_draws(data, mapped):
    """The batch poses straight into the persistently mapped buffer the instanced draw reads (or, unmapped, one
    upload): the same pixels as each member drawn with its own palette, and still after the crowd grows."""
    from engine.rendering.context import headless_context
    window = headless_context()
    try:
        from engine.rendering.crowd_renderer import CrowdRenderer
        from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
        crowd = Crowd(data)
        crowd.extend([instance(data, i, "gpu") for i in range(5)])
        instanced = CrowdRenderer(crowd, crowd.members[0].bind_mesh.texture_path, mapped=mapped)
        assert instanced.storage.mapped == mapped
        crowd.extend([instance(data, i, "gpu") for i in range(5, 7)])  # grows into a new buffer
        members = crowd.members
        tints = [(1.0, 1.0, 1.0), (1.0, 0.6, 0.5), (0.5, 0.8, 1.0), (0.6, 1.0, 0.6), (1.0, 0.9, 0.4),
                 (0.8, 0.6, 1.0), (0.6, 1.0, 0.9)]
        instanced.set_tints(tints)
        vp, eye, frame = crowd_picture()
        single = GpuMeshRenderer(members[0], members[0].bind_mesh.texture_path)

        def one_by_one():
            for member, tint in zip(members, tints, strict=True):
                single.character, single.tint = member, tint
                single.draw(vp, eye)
        for step in range(3):
            crowd.update(1 / 30)
            crowd.draw()
            assert crowd.steady.all()  # nothing but a clip plays: no member is updated or drawn on its own
            together, apart = frame(lambda: instanced.draw(vp, eye)), frame(one_by_one)
            drawn = (np.abs(apart - [51, 64, 76]).sum(axis=2) > 30).mean()
            assert drawn > 0.05  # the crowd is in the picture
            assert np.array_equal(apart, together), (step, int((apart != together).any(axis=2).sum()))
        assert instanced.uploads == 3  # every palette in one upload (none when mapped) a frame, one draw call
        again = CrowdRenderer(crowd, members[0].bind_mesh.texture_path, mapped=mapped)  # a second view of it
        assert again.storage is instanced.storage
        again.set_tints(tints)
        crowd.update(1 / 30)
        crowd.draw()
        assert np.array_equal(frame(lambda: again.draw(vp, eye)), frame(lambda: instanced.draw(vp, eye)))
        assert np.array_equal(frame(one_by_one), frame(lambda: again.draw(vp, eye)))
        assert np.shares_memory(members[6].pose.palette_rows, crowd.palette)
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
    # the search itself, on frames of a known cost (a real frame's cost is the benchmark's, and a loaded machine's)
    monkeypatch.setattr(bench_crowd, "frame_ms", lambda data, n, path, frames: 4.0 * n)  # 4 fit (16 ms), 5 do not
    assert bench_crowd.crowd_max(None, "palette", 2, start=2, limit=40) == (4, 16.0)
    assert "palette: 4 characters, 16.0 ms" in capsys.readouterr().err  # each trial said as it ends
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


class Nudge(Component):
    """A controller: moves its character a little every update (a component: the member is no longer steady)."""

    def update(self, dt: float) -> None:
        self.owner.position = self.owner.position + [dt * 30.0, 0.0, 0.0]


def _events(data):
    """At a step, before the update and between the update and the draw: what is done to member i (alone and in the
    crowd alike). Each one takes the member out of the batch's steady rows, or changes a row the batch keeps."""
    turn = np.array([0.96592583, 0.0, 0.25881905, 0.0])
    clips = len(data.clips)
    return {
        (2, "before"): [(1, lambda c: setattr(c.animator.playback, "speed", 1.7)),  # a bound row's field
                        (2, lambda c: c.animator.playback.toggle())],  # paused
        (4, "before"): [(3, lambda c: c.animator.play(c.animator.names[(3 + 1) % clips], fade=0.1)),
                        (0, lambda c: setattr(c.animator.playback, "mode", "lab"))],
        (6, "between"): [(4, lambda c: setattr(c.joints[5], "rotation", turn)),  # a joint set by hand
                         (5, lambda c: setattr(c, "position", c.position + [0.0, 0.0, 7.0]))],  # moved after update
        (7, "before"): [(6, lambda c: setattr(c.animator, "enabled", False)),
                        (7, lambda c: c.add_component(Nudge())),
                        (8, lambda c: setattr(c.animator.playback, "loop", False)),
                        (2, lambda c: c.animator.playback.toggle())],  # playing again
        (9, "between"): [(9, lambda c: setattr(c, "skinning_path", "palette" if c.skinning_path == "gpu" else "gpu"))],
        (10, "before"): [(6, lambda c: setattr(c.animator, "enabled", True)),
                         (10, lambda c: c.animator.seek(frame=3)),
                         (1, lambda c: c.animator.trigger("upper", c.animator.names[1]))],
        (12, "before"): [(0, lambda c: setattr(c.animator.playback, "mode", "interpolated"))],
    }


@pytest.mark.parametrize("path", ["palette", "gpu"])
def test_steady_members_leave_the_batch_when_anything_changes_and_stay_what_they_are_alone(data, path):
    """Members that only play a clip are advanced as rows of arrays and not updated one by one; a paused or sped-up
    row, a new clip, lab mode, a joint set by hand, a move, a disabled Animator, a controller, another path, a seek
    and a layer each make the batch look again, and every frame is still, bit for bit, what each gives alone."""
    from engine.animation.animator import Animator
    alone = [instance(data, i, path) for i in range(11)]
    crowd = Crowd(data)
    batched = [crowd.add(instance(data, i, path)) for i in range(11)]
    for character in (alone[1], batched[1]):  # an idle layer: steady until it is triggered
        character.animator.add_layer("upper", "Spine1")
    events = _events(data)
    updates, real_update = [], Animator.update

    def counted(self, dt):
        updates.append(self.owner)
        real_update(self, dt)
    Animator.update = counted
    try:
        for step in range(24):
            if step == 14:  # the crowd grows into new arrays, its steady rows bound all along
                alone += [instance(data, i, path) for i in (11, 12)]
                batched += [instance(data, i, path) for i in (11, 12)]
                crowd.extend(batched[11:])
            for when in ("before", "between"):
                for i, change in events.get((step, when), []):
                    change(alone[i])
                    change(batched[i])
                if when == "before":
                    updates.clear()
                    for character in alone:
                        character.update(1 / 60)
                    crowd.update(1 / 60)
            for character in alone:
                character.draw()
            crowd.draw()
            one_by_one = {id(c) for c in updates} & {id(c) for c in batched}
            steady = [c for c, s in zip(batched, crowd.steady, strict=True) if s]
            assert not one_by_one & {id(c) for c in steady}, step  # a steady member is not updated on its own
            if step == 1:
                assert len(steady) == 11  # at first, all are steady (one has a layer, idle)
            for a, b in zip(alone, batched, strict=True):
                assert np.array_equal(a.pose.trs, b.pose.trs), (step, a.name)
                assert np.array_equal(a.pose.world, b.pose.world), (step, a.name)
                assert np.array_equal(a.pose.palette_rows, b.pose.palette_rows), (step, a.name)
                if a.skinning_path == "palette":
                    assert np.array_equal(a.vertices, b.vertices), (step, a.name)
                assert a.animator.time == b.animator.time and a.animator.playback.time == b.animator.playback.time
        left = {c.name for c, s in zip(batched, crowd.steady, strict=True) if not s}
        layered = {"npc1"} if batched[1].animator.layers[0].playing else set()
        assert left == {"npc7"} | layered, left  # a controller keeps it out; the rest came back once only a clip played
    finally:
        Animator.update = real_update


def test_a_playback_bound_to_a_batch_row_reads_and_writes_it_and_advances_as_alone():
    """:class:`PlaybackBatch.advance` is :meth:`Playback.advance` (interpolated) for every row, bit for bit:
    looping or not, paused, backwards, any speed; a bound playback's fields are its row's, and carry over when
    it is unbound."""
    from engine.animation.playback import Playback
    from engine.animation.playback_batch import PlaybackBatch
    rng = np.random.default_rng(7)
    n = 64
    alone = [Playback(int(rng.integers(2, 90)), float(rng.choice([24.0, 30.0, 29.97, 60.0])),
                      time=float(rng.uniform(0, 3)), speed=float(rng.uniform(-2.5, 2.5)), loop=bool(rng.random() < 0.7),
                      playing=bool(rng.random() < 0.9)) for _ in range(n)]
    batch = PlaybackBatch(n)
    rows = [Playback(p.num_frames, p.fps, p.time, p.speed, p.loop, p.playing) for p in alone]
    for k, p in enumerate(rows):
        p.bind(batch, k)
    assert rows[3].bound and batch.time[3] == alone[3].time
    every = np.ones(n, np.bool_)
    for step in range(200):
        dt = float(rng.choice([1 / 60, 1 / 30, 0.37, 1e-4]))
        for p in alone:
            p.advance(dt)
        batch.advance(dt, every)
        for a, b in zip(alone, rows, strict=True):
            assert a.time == b.time and a.frame_position == b.frame_position, step
    rows[5].speed, rows[5].loop = -1.25, False
    assert batch.speed[5] == -1.25 and not batch.loop[5]
    rows[5].unbind()
    batch.speed[5] = 9.0
    assert rows[5].speed == -1.25 and not rows[5].bound and rows[5].time == batch.time[5]


@pytest.mark.render
@pytest.mark.parametrize("path", ["palette", "gpu"])
def test_a_scene_view_draws_a_crowd_in_one_call_as_it_draws_each_member(data, path):
    """SceneView.add_crowd (one multi-draw or one instanced draw, the shadows under every member) gives the pixels of
    the same crowd added member by member, each with its own renderer."""
    from engine.rendering import OrbitCamera, box
    from engine.rendering.context import headless_context
    from engine.rendering.offscreen import Offscreen
    from engine.rendering.scene_view import SceneView
    window = headless_context()
    try:
        crowd = Crowd(data)
        crowd.extend([instance(data, i, path) for i in range(6)])
        camera = OrbitCamera(target=np.array([150.0, 80.0, -25.0]), yaw=20.0, pitch=25.0, distance=600.0)
        camera.aspect = 320 / 200
        views = [SceneView(camera, capacity=8), SceneView(camera, capacity=8)]
        views[0].add_crowd(crowd)
        for member in crowd.members:
            views[1].add_character(member)
        for view in views:
            view.set_ground(*box((0.0, -1.0, 0.0), (2000.0, 2.0, 2000.0)))
        target = Offscreen(320, 200)
        for _ in range(3):
            crowd.update(1 / 30)
            crowd.draw()  # (the per-member renderers hear of their members' vertices, or read their palettes)
            pictures = []
            for view in views:
                target.bind()
                view.render()
                pictures.append(target.read().astype(int))
            shirt = (pictures[0][..., 0] > pictures[0][..., 1] + 50) & (pictures[0][..., 0] > pictures[0][..., 2] + 50)
            assert shirt.sum() > 200  # the crowd is in the picture
            assert np.array_equal(*pictures), int((pictures[0] != pictures[1]).any(axis=2).sum())
    finally:
        window.close()


def test_a_member_taken_out_of_the_crowd_goes_on_alone_and_the_rest_stay_right(data):
    """Crowd.remove mid-run: the character keeps its pose and vertices in arrays of its own and is posed by its
    Animator from then on; the members whose rows moved keep playing, bit for bit as alone."""
    alone = [instance(data, i) for i in range(5)]
    crowd = Crowd(data)
    batched = [crowd.add(instance(data, i)) for i in range(5)]
    for step in range(20):
        if step == 6:
            left = batched[1]
            crowd.remove(left)
            assert left.parent is None and left.crowd is None and len(crowd.members) == 4
            assert not np.shares_memory(left.vertices, crowd.vertices) and not np.shares_memory(left.pose.trs, crowd.trs)
            assert not left.animator.playback.bound
        for character in alone:
            character.update(1 / 60)
            character.draw()
        crowd.update(1 / 60)
        crowd.draw()
        if step >= 6:
            left.update(1 / 60)
            left.draw()
        for a, b in zip(alone, batched, strict=True):
            assert np.array_equal(a.pose.palette_rows, b.pose.palette_rows), (step, a.name)
            assert np.array_equal(a.vertices, b.vertices), (step, a.name)
    assert crowd.steady.all()
