"""Morph targets: the mesh plus weighted deltas before the skin, on every path, from every reader."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from engine.formats.morph_targets import MorphShape, MorphTargets
from engine.skinning import SkinnedGameObject
from engine.skinning.sample import load_sample
from engine.skinning.skin_data import SkinData


def sample_morphs(character, count: int = 2, seed: int = 0) -> MorphTargets:
    """``count`` local shapes on the sample's mesh: each moves the v lines near one point by a smooth bump."""
    rng = np.random.default_rng(seed)
    positions = character.bind_mesh.positions
    shapes = []
    for k in range(count):
        centre = positions[rng.integers(len(positions))]
        near = np.flatnonzero(np.linalg.norm(positions - centre, axis=1) < 15.0)
        bump = np.exp(-np.linalg.norm(positions[near] - centre, axis=1) ** 2 / 50.0)[:, None]
        shapes.append(MorphShape(k, 1.0, near, bump * rng.normal(0, 3.0, 3)))
    return MorphTargets([f"shape{k}" for k in range(count)], shapes)


def morphed_character(count: int = 2, tracks: bool = False, seed: int = 0) -> SkinnedGameObject:
    guy = load_sample()
    data = guy.data
    targets = sample_morphs(guy, count, seed)
    clips = list(data.clips)
    if tracks:  # the walk animates shape0's weight from 0 to 1 and back
        walk = next(c for c in clips if c.name == "guy_walk")
        f = walk.num_frames
        weights = np.column_stack([0.5 - 0.5 * np.cos(np.linspace(0, 2 * np.pi, f))])
        clips = [replace(c, morph_names=["shape0"], morph_weights=weights) if c is walk else c for c in clips]
    data = SkinData.build(data.mesh, _weights(guy), data.skeleton, clips, morphs=targets)
    return SkinnedGameObject.instance(data, "morphed")


def _weights(guy):
    from engine.formats.weights import read_weights
    from engine.skinning.sample import SAMPLE
    return read_weights(SAMPLE["weights"])


def numpy_skin(character) -> np.ndarray:
    """The equation with the inner sum, by hand: morph the v lines, then ``sum_j w_ji M_j`` (float64)."""
    data = character.data
    morphed = data.morphs.targets.morphed_positions(data.mesh.positions, character.pose.morph_weights)
    palette = character.computed_pose().palette().astype(np.float64)  # (J+1,4,4), the root's last
    matrix = data.binding.matrix.tocsr()
    out = np.zeros((data.mesh.vertex_count, 3))
    homogeneous = np.column_stack([morphed, np.ones(len(morphed))])
    for j in range(matrix.shape[1]):
        column = matrix[:, j].toarray().ravel()
        moved = np.flatnonzero(column)
        out[moved] += column[moved, None] * (homogeneous[moved] @ palette[j].T)[:, :3]
    unweighted = np.asarray(matrix.sum(axis=1)).ravel() <= 0
    out[unweighted] = (homogeneous[unweighted] @ palette[-1].T)[:, :3]
    return out


@pytest.mark.parametrize("path", ["tree", "palette"])
def test_every_cpu_path_skins_the_morphed_mesh_as_the_equation_says(path):
    character = morphed_character()
    character.animator.set_clip("guy_walk")
    character.animator.seek(frame=7)
    character.morphs["shape0"] = 0.8
    character.morphs["shape1"] = -0.4
    character.skinning_path = path
    skinned = character.pose_mesh().positions
    expected = numpy_skin(character)
    height = np.ptp(character.bind_mesh.positions[:, 1])
    assert np.abs(skinned - expected).max() < 1e-4 * height
    character.morphs["shape0"] = character.morphs["shape1"] = 0.0
    unmorphed = character.pose_mesh().positions
    assert np.abs(expected - unmorphed).max() > 0.5  # (the shapes do move it)
    assert np.abs(unmorphed - numpy_skin(character)).max() < 1e-4 * height


def test_zero_weights_skin_exactly_the_bind_mesh_and_the_paths_agree_with_dual_quaternions():
    character = morphed_character()
    character.animator.set_clip("guy_walk")
    plain = SkinnedGameObject.instance(character.data)
    plain.animator.set_clip("guy_walk")
    for c in (character, plain):
        c.animator.seek(frame=4)
    assert not character.morphing
    assert np.array_equal(character.pose_mesh().positions, plain.pose_mesh().positions)
    character.morphs["shape1"] = 1.0
    results = {}
    for path in ("tree", "palette"):
        character.skinning_path, character.skinning_method = path, "dq"
        results[path] = character.pose_mesh().positions
    assert np.abs(results["tree"] - results["palette"]).max() < 1e-4
    character.skinning_method = "linear"
    assert np.abs(results["tree"] - character.pose_mesh().positions).max() > 1e-3  # (dq is not linear on a bend)


def test_an_animated_weight_track_plays_crossfades_and_a_layer_sets_a_face():
    character = morphed_character(tracks=True)
    animator = character.animator
    animator.set_clip("guy_walk")
    walk = animator.clip("guy_walk")
    half = walk.num_frames // 2
    animator.seek(frame=half)
    assert character.morphs["shape0"] == pytest.approx(walk.morph_weights[half, 0])
    assert character.morphs["shape0"] > 0.9
    character.morphs["shape1"] = 0.3  # a target the clip does not animate keeps what a script set
    animator.update(1 / 30)
    assert character.morphs["shape1"] == 0.3
    animator.play("guy_idle", fade=0.5)  # the idle has no track: shape0 fades from the walk's to what the idle leaves
    before = character.morphs["shape0"]
    animator.update(0.25)
    assert 0.0 < character.morphs["shape0"] <= before + 1e-9
    with pytest.raises(KeyError, match="no morph target named 'Smile'"):
        character.morphs["Smile"] = 1.0


def test_in_between_shapes_pass_from_one_to_the_next():
    shapes = [MorphShape(0, 0.5, np.array([0]), np.array([[1.0, 0, 0]])),
              MorphShape(0, 1.0, np.array([0]), np.array([[0, 2.0, 0]])),
              MorphShape(1, 1.0, np.array([1]), np.array([[0, 0, 1.0]]))]
    targets = MorphTargets(["bend", "other"], shapes)
    assert targets.shape_weights(np.array([0.25, 0.5])) == pytest.approx([0.5, 0.0, 0.5])
    assert targets.shape_weights(np.array([0.75, 0.0])) == pytest.approx([0.5, 0.5, 0.0])
    assert targets.shape_weights(np.array([1.5, 0.0])) == pytest.approx([-1.0, 2.0, 0.0])  # on along the last two
    assert targets.shape_weights(np.array([-0.5, 0.0])) == pytest.approx([-1.0, 0.0, 0.0])  # back along the first


def test_bad_targets_are_refused_naming_the_mesh_and_the_target():
    guy = load_sample()
    v = guy.bind_mesh.vertex_count
    for shape, expected in ((MorphShape(0, 1.0, np.array([v]), np.zeros((1, 3))), "the mesh has"),
                            (MorphShape(0, 1.0, np.array([0]), np.array([[np.nan, 0, 0]])), "finite"),
                            (MorphShape(0, 1.0, np.array([0, 1]), np.zeros((1, 3))), "1 position deltas for 2")):
        with pytest.raises(Exception, match=expected) as caught:
            SkinData.build(guy.data.mesh, _weights(guy), guy.skeleton, [], morphs=MorphTargets(["Smile"], [shape]))
        assert "morph target 'Smile'" in str(caught.value)


def test_the_gpu_path_skins_the_morphed_mesh_as_the_cpu_paths_do():
    from engine.rendering.context import headless_context
    window = headless_context()
    try:
        from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
        from engine.rendering.gpu_readback import read_back
        character = morphed_character()
        character.animator.set_clip("guy_walk")
        character.animator.seek(frame=7)
        renderer = GpuMeshRenderer(character)
        character.skinning_path = "gpu"
        for weights in ((0.0, 0.0), (0.8, -0.4), (1.0, 1.0)):
            character.morphs["shape0"], character.morphs["shape1"] = weights
            character.draw()
            gpu = read_back(renderer)
            character.skinning_path = "palette"
            character.draw()
            cpu = character.vertices[:, :6].copy()
            character.skinning_path = "gpu"
            assert np.abs(gpu[:, :3] - cpu[:, :3]).max() < 1e-4 * np.ptp(cpu[:, 1]), weights
            drawn = character.data.drawn
            assert np.abs(gpu[:drawn, 3:] - cpu[:drawn, 3:]).max() < 1e-3, weights
        renderer.release()
    finally:
        window.close()


def test_the_gpu_path_sends_the_weights_in_the_palettes_upload_and_apart_where_the_pose_is_held_elsewhere():
    """The pose keeps its morph weights right after its palette, so one upload sends both (no weights call a frame);
    a pose moved into other arrays (a crowd's row) sends them in the shader's own arrays. Both skin as the CPU does."""
    from pyglet import gl

    from engine.rendering.context import headless_context
    window = headless_context()
    weight_calls, send = [], gl.glUniform1fv
    try:
        from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
        from engine.rendering.gpu_readback import read_back
        character = morphed_character()
        character.animator.set_clip("guy_walk")
        character.animator.seek(frame=7)
        character.morphs["shape0"], character.morphs["shape1"] = 0.8, -0.4
        renderer = GpuMeshRenderer(character)
        gl.glUniform1fv = lambda *args: (weight_calls.append(args[0]), send(*args))[1]  # (pyglet's module proxy)

        def gpu_against_palette() -> float:
            character.skinning_path = "gpu"
            character.draw()
            gpu = read_back(renderer)
            character.skinning_path = "palette"
            character.draw()
            return float(np.abs(gpu[:, :3] - character.vertices[:, :3]).max() / np.ptp(gpu[:, 1]))

        for _ in range(3):
            character.animator.update(1 / 60)
            assert gpu_against_palette() < 1e-4
        character.pose.morph_weights = np.array([0.2, 0.9])  # (new weights set whole: they still follow the palette)
        assert gpu_against_palette() < 1e-4
        assert weight_calls == []
        pose = character.pose
        pose.use_arrays(pose.trs.copy(), pose.local.copy(), pose.world.copy(), pose.palette_rows.copy())
        pose.morph_weights = pose.morph_weights.copy()
        character.morphs["shape1"] = 0.6
        assert gpu_against_palette() < 1e-4
        assert weight_calls  # (the shader's arrays)
        renderer.release()
    finally:
        gl.glUniform1fv = send
        window.close()


def test_two_morphed_characters_drawn_in_turn_each_read_their_own_deltas_in_every_context():
    """The deltas' texture is bound on its unit only when another character's is there: two characters with other
    shapes, drawn in turn, then again in a new GL context (whose texture names start again), each skin as the CPU
    does."""
    from engine.rendering.context import headless_context
    for _ in range(2):
        window = headless_context()
        try:
            from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
            from engine.rendering.gpu_readback import read_back
            characters = []
            for seed in (0, 1):
                character = morphed_character(seed=seed)
                character.animator.set_clip("guy_walk")
                character.morphs["shape0"], character.morphs["shape1"] = 1.0, 0.7
                characters.append((character, GpuMeshRenderer(character)))
            for _round in range(2):
                for character, renderer in characters:
                    character.skinning_path = "gpu"
                    character.draw()
                    gpu = read_back(renderer)
                    character.skinning_path = "palette"
                    character.draw()
                    assert np.abs(gpu[:, :3] - character.vertices[:, :3]).max() < 1e-4 * np.ptp(gpu[:, 1])
            for _, renderer in characters:
                renderer.release()
        finally:
            window.close()


def test_a_skinned_gltf_with_morph_targets_and_animated_weights_plays_exactly_on_every_path(tmp_path):
    from engine.convert.gltf import load_gltf_character
    from engine.convert.gltf_writer import export_glb
    from engine.rendering.context import headless_context
    from tests.gltf_reference import skinned_positions
    source = morphed_character(tracks=True)
    glb = export_glb(source.data, tmp_path / "talking.glb", "talking")
    character = load_gltf_character(glb)
    assert character.morphs.names == ["shape0", "shape1"]
    walk = character.animator.names.index("guy_walk")
    character.animator.set_clip("guy_walk")
    window = headless_context()
    try:
        from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
        from engine.rendering.gpu_readback import read_back
        renderer = GpuMeshRenderer(character)
        drawn = character.data.drawn
        for frame in (3, 16):
            character.animator.seek(frame=frame)
            assert character.morphs["shape0"] > 0.05
            expected = skinned_positions(glb, walk, frame / character.animator.current.fps) * 100.0  # m → cm
            height = np.ptp(expected[:, 1])
            for path in ("tree", "palette", "gpu"):
                character.skinning_path = path
                character.draw()
                got = read_back(renderer)[:drawn, :3] if path == "gpu" else character.vertices[:drawn, :3]
                assert np.abs(got - expected).max() < 1e-4 * height, (frame, path)
        renderer.release()
    finally:
        window.close()


def morph_only_glb(path, interpolation: str = "LINEAR"):
    """A 20 cm cube (no skin) whose one morph target, ``Squash``, its animation flattens and lets go over 1 s (keys
    at 0, 0.5 and 1 s; CUBICSPLINE with flat tangents)."""
    import pygltflib as g

    from engine.convert.gltf_builder import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, UINT, Builder
    corners = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (0.0, 0.2) for z in (-0.1, 0.1)])
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    tris = np.array([[f[0], f[1], f[2]] for f in faces] + [[f[0], f[2], f[3]] for f in faces])
    squash = np.where(corners[:, 1:2] > 0, [[0.05, -0.15, 0.05]], 0.0) * np.sign(corners) * [1, 1, 1]
    squash[:, 1] = np.where(corners[:, 1] > 0, -0.15, 0.0)
    b = Builder()
    target = g.Attributes(POSITION=b.accessor(squash, target=ARRAY_BUFFER))
    primitive = g.Primitive(attributes=g.Attributes(POSITION=b.accessor(corners, target=ARRAY_BUFFER)),
                            indices=b.accessor(tris.ravel(), UINT, target=ELEMENT_ARRAY_BUFFER), targets=[target])
    b.gltf.meshes.append(g.Mesh(name="cube", primitives=[primitive], weights=[0.0], extras={"targetNames": ["Squash"]}))
    node = b.node("cube", mesh=0)
    b.gltf.scenes[0].nodes = [node]
    keys = np.array([0.0, 1.0, 0.0])
    if interpolation == "CUBICSPLINE":  # (in-tangent, value, out-tangent) per key
        keys = np.column_stack([np.zeros(3), keys, np.zeros(3)]).ravel()
    times, weights = b.accessor(np.array([0.0, 0.5, 1.0])), b.accessor(keys)
    b.gltf.animations.append(g.Animation(name="squash", samplers=[g.AnimationSampler(
        input=times, output=weights, interpolation=interpolation)],
                                         channels=[g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(
                                             node=node, path="weights"))]))
    return b.save(path)


def test_a_morph_only_gltf_is_a_morph_animated_mesh(tmp_path):
    from engine.convert.gltf import load_gltf_character
    with pytest.warns(UserWarning, match="no skin"):
        cube = load_gltf_character(morph_only_glb(tmp_path / "cube.glb"))
    assert cube.animator.names == ["squash"]
    heights = []
    for frame in (0, 15, 30):
        heights.append(np.ptp(cube.pose_mesh(frame=frame).positions[:, 1]))
    assert heights == pytest.approx([20.0, 5.0, 20.0], abs=1e-4)



@pytest.mark.parametrize("interpolation, quarter", [("STEP", 0.0), ("CUBICSPLINE", 0.5), ("LINEAR", 0.5)])
def test_gltf_weight_channels_interpolate_as_the_file_says(tmp_path, interpolation, quarter):
    from engine.convert.gltf import load_gltf_character
    with pytest.warns(UserWarning, match="no skin"):
        cube = load_gltf_character(morph_only_glb(tmp_path / "cube.glb", interpolation), fps=60.0)
    cube.animator.seek(frame=15)  # 0.25 s: half way from the first key to the second
    assert cube.morphs["Squash"] == pytest.approx(quarter, abs=1e-9)
    cube.animator.seek(frame=30)
    assert cube.morphs["Squash"] == pytest.approx(1.0)


@pytest.mark.render
@pytest.mark.slow
def test_a_morph_only_gltf_plays_in_the_viewer(tmp_path):
    import subprocess
    import sys

    from PIL import Image
    glb = morph_only_glb(tmp_path / "cube.glb")
    shots = {}
    for frames in (1, 16):
        png = tmp_path / f"cube_{frames}.png"
        run = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--gltf", str(glb), "--frames",
                              str(frames), "--size", "200x200", "--distance", "120", "--screenshot", str(png)],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        shots[frames] = np.asarray(Image.open(png).convert("RGB")).astype(int)
    def top(image):  # the topmost row of the cube's lit faces (the floor and its grid are greys below 150)
        return np.flatnonzero((image.min(axis=2) > 150).any(axis=1)).min()
    assert top(shots[16]) > top(shots[1]) + 15  # its top comes down: squashed to a quarter of its height at 0.5 s


# file, reference OBJs (time k / fps), fps, the stack's start
BLEND_SHAPE_FILES = [
    ("blender440_shape_weight_anim_7400_binary", [5, 15, 25], 24, 0.0),
    ("maya_blend_inbetween_7500_binary", [1, 30, 60, 65, 71, 80, 89, 120], 24, 1 / 24),
    ("max7_blend_cube_5000_binary", [8, 24], 30, 0.0),
]


@pytest.mark.parametrize("stem, frames, fps, start", BLEND_SHAPE_FILES, ids=[f[0].split("_")[0] for f in BLEND_SHAPE_FILES])
def test_fbx_blend_shapes_pose_as_the_authoring_tool_did(stem, frames, fps, start):
    from engine.convert.fbx import load_fbx_character
    from engine.convert.fbx_scene import load_fbx
    from tests.test_fbx import FBX, reference_in_engine_space
    if not (FBX / f"{stem}.fbx").exists():
        pytest.skip(f"no FBX test files at {FBX} (third-party files; set SKINNING_SHARED)")
    with pytest.warns(UserWarning):
        character = load_fbx_character(FBX / f"{stem}.fbx", fps=fps)
    assert character.morphs.names and character.animator.current.morph_weights is not None
    conversion = load_fbx(FBX / f"{stem}.fbx", fps).conversion
    for k in frames:
        expected, ordered, _ = reference_in_engine_space(FBX / f"{stem.rsplit('_', 2)[0]}_{k}.obj", conversion)
        frame = int(round((k / fps - start) * fps))
        for path in ("tree", "palette"):
            character.skinning_path = path
            mine = character.pose_mesh(frame=frame).positions
            height = float(np.ptp(expected, axis=0).max())
            if ordered and mine.shape == expected.shape:
                error = float(np.abs(mine - expected).max())
            else:  # (3ds Max's control points are split per face; its OBJ welds them): by position, both ways
                from scipy.spatial import cKDTree
                error = max(float(cKDTree(expected).query(mine)[0].max()), float(cKDTree(mine).query(expected)[0].max()))
            assert error <= 1e-4 * height, (k, path, error, height)


def test_convert_writes_the_targets_beside_the_lab_files_and_load_plays_them_back(tmp_path, capsys):
    from engine.cli import main
    from engine.convert.gltf import load_gltf_character
    from engine.convert.gltf_writer import export_glb
    glb = export_glb(morphed_character(tracks=True).data, tmp_path / "talking.glb", "talking")
    assert main(["convert", str(glb), "--out", str(tmp_path / "out")]) == 0
    said = capsys.readouterr().out
    assert "2 morph targets (shape0, shape1), which the lab's OBJ, weights and HTR cannot hold" in said
    out = tmp_path / "out"
    assert (out / "talking_morph_shape0.obj").exists() and (out / "talking_morphs.json").exists()
    loaded = SkinnedGameObject.load(out / "talking.obj", out / "talking_weights.xml", sorted(out.glob("*.htr")))
    direct = load_gltf_character(glb)
    assert loaded.morphs.names == ["shape0", "shape1"]
    for character in (loaded, direct):
        character.animator.set_clip("talking_guy_walk" if character is loaded else "guy_walk")
        character.animator.seek(frame=12)
    assert loaded.morphs["shape0"] == pytest.approx(direct.morphs["shape0"], abs=1e-6) and direct.morphs["shape0"] > 0.1
    error = np.abs(loaded.pose_mesh().positions - direct.pose_mesh().positions).max()
    assert error < 0.05  # (the HTR's text and the OBJ's six decimals)
    document = (out / "talking_morphs.json").read_text().replace('"full_weight": 1.0', '"full_weight": "one"', 1)
    (out / "talking_morphs.json").write_text(document)
    with pytest.raises(Exception, match=r"talking_morphs.json:targets\[0\].shapes\[0\].full_weight: expected a finite"):
        SkinnedGameObject.load(out / "talking.obj", out / "talking_weights.xml", sorted(out.glob("*.htr")))


def test_the_editor_keys_morph_weights_on_the_timeline_and_undoes_them(tmp_path):
    from engine.editing.edit_script import parse_edits, run_edits
    from engine.editing.editor import Editor
    character = morphed_character()
    editor = Editor(character, character.animator.clip("guy_walk"))
    said = run_edits(editor, parse_edits("morph shape0 1; key; frame 20; morph shape1 0.5; morph shape0 0; key; "
                                         "frame 10"))
    assert said[1] == "keyed 0 joints and 1 morph target at frame 0"
    assert character.morphs["shape0"] == pytest.approx(0.5) and character.morphs["shape1"] == pytest.approx(0.5)
    clip = editor.baked()
    assert clip.morph_names == ["shape0", "shape1"]
    assert clip.morph_weights[[0, 10, 20, 30], 0] == pytest.approx([1.0, 0.5, 0.0, 0.0])
    run_edits(editor, parse_edits("undo; undo; undo"))  # the frame, the key at 20 and the two weights set there
    assert editor.keyed.morph_keys == {0: {0: 1.0}}
    played = editor.play()
    character.animator.seek(frame=5)
    assert character.animator.state == played and character.morphs["shape0"] == pytest.approx(1.0)
    with pytest.raises(Exception, match="command 1 'morph Smile 1': no morph target named 'Smile'"):
        run_edits(editor, parse_edits("morph Smile 1"))
    editor.save(tmp_path / "edited.glb")
    from engine.convert.gltf import load_gltf_character
    back = load_gltf_character(tmp_path / "edited.glb")
    back.animator.set_clip(clip.name)
    back.animator.seek(frame=12)
    assert back.morphs["shape0"] == pytest.approx(1.0, abs=1e-6)


def test_morph_in_the_input_script_sets_the_players_weight_and_a_wrong_name_is_one_line():
    from engine.errors import EngineError
    from engine.gameplay.input import InputState, ScriptedInput, parse_script
    from engine.gameplay.playable import PlayerActions
    character = morphed_character()
    state = InputState()
    script = ScriptedInput(state, parse_script("wait 0.1; morph shape1 0.75; morph Smile 1", "talk.txt"))
    actions = PlayerActions(state, character.animator)
    for _ in range(6):
        script.update(1 / 30)
        if len(state.morphs) == 2:
            break
        actions.update(1 / 30)
    with pytest.raises(EngineError, match=r"^talk.txt: command 3 'morph Smile 1': no morph target named 'Smile'"):
        actions.update(1 / 30)
    assert character.morphs["shape1"] == 0.75
    with pytest.raises(EngineError, match="expected 'morph NAME WEIGHT'"):
        parse_script("morph Smile")


def test_the_compiled_morph_pass_over_runs_adds_what_the_numpy_sum_adds():
    """Shapes of scattered rows, gaps of every width, an empty shape, shapes that overlap: the pass over runs (gaps
    filled with zero deltas) gives the plain numpy sum, for any active set and weights."""
    from engine.skinning.morphs import RUN_GAP, GpuMorphs, add_morphs, morphed_rows
    rng = np.random.default_rng(7)
    count = 400
    rows = [np.sort(rng.choice(count, size, replace=False)) for size in (0, 1, 3, 40, 200, 399)]
    rows.append(np.r_[np.arange(10, 20), np.arange(20 + RUN_GAP, 30 + RUN_GAP), [count - 1]])  # a gap at the limit
    offsets = np.cumsum([0] + [len(r) for r in rows])
    deltas = rng.normal(size=(offsets[-1], 6)).astype(np.float32)
    morphs = GpuMorphs(None, offsets, np.concatenate(rows).astype(np.int64), deltas, count)
    bind = rng.normal(size=(count, 6)).astype(np.float32)
    columns = np.ascontiguousarray(bind.T)
    for active in (np.arange(len(rows)), np.array([2, 4, 6]), np.array([], np.int64)):
        weights = np.zeros(len(rows))
        weights[active] = rng.uniform(-1.5, 1.5, len(active))
        out = np.empty_like(columns)
        add_morphs(columns, *morphs.kernel_layout, active, weights[active], out)
        np.testing.assert_allclose(out.T, morphed_rows(bind, morphs, weights), atol=2e-6)


def test_the_morphed_blend_run_by_run_is_the_blend_of_the_morphed_mesh():
    """The palette path's fused pass (each blend run's vertices morphed where the blend reads them) against the morph
    pass then the blend: shapes that cross runs, runs split at RUN_LENGTH, runs no shape moves, a shape at weight
    0, on one core and on all."""
    from engine.skinning.kernels import RUN_LENGTH, blend_runs, morphed_blend_parallel, morphed_blend_serial, run_blend_serial
    from engine.skinning.morphs import GpuMorphs, add_morphs, blend_pieces
    rng = np.random.default_rng(3)
    count, joint_count = 1200, 6
    block = np.repeat(np.arange(count // 100), 100) % joint_count  # (runs of 100, and one of 300: split at 256)
    block[500:800] = 5
    joints = np.stack([block, (block + 1) % joint_count], axis=1)
    weights = np.stack([np.full(count, 0.7), np.full(count, 0.3)], axis=1).astype(np.float32)
    layout = blend_runs(joints, weights)
    assert (layout.runs[:, 1] - layout.runs[:, 0]).max() == RUN_LENGTH
    rows = [np.arange(90, 130), np.sort(rng.choice(count, 300, replace=False)), np.arange(520, 790), np.arange(3),
            np.arange(1190, 1200)]
    offsets = np.cumsum([0] + [len(r) for r in rows])
    morphs = GpuMorphs(None, offsets, np.concatenate(rows).astype(np.int64),
                       rng.normal(size=(offsets[-1], 6)).astype(np.float32), count)
    bind = np.ascontiguousarray(rng.normal(size=(6, count)).astype(np.float32))
    skin, normal = (rng.normal(size=(joint_count + 1, 12)).astype(np.float32) for _ in range(2))
    shape_weights = np.array([0.8, -0.5, 1.3, 0.0, 0.4])
    active = np.flatnonzero(shape_weights)
    morphed = np.empty_like(bind)
    add_morphs(bind, *morphs.kernel_layout, active, shape_weights[active], morphed)
    expected = np.zeros((count, 8), np.float32)
    run_blend_serial(skin, normal, layout.runs, layout.joints, layout.weights, morphed, expected)
    pieces = blend_pieces(morphs.kernel_layout, layout.runs)
    for kernel in (morphed_blend_serial, morphed_blend_parallel):
        out = np.zeros((count, 8), np.float32)
        kernel(skin, normal, layout.runs, layout.joints, layout.weights, bind, *pieces, shape_weights, out)
        np.testing.assert_allclose(out, expected, atol=2e-5)
    assert np.abs(morphed - bind).max() > 0.5  # (the shapes do move it)


def test_weights_that_stand_still_skin_as_weights_that_change():
    """Changing weights take the fused morphed blend; weights that stand still the morphed bind mesh, made once,
    then the plain blend: frame after frame, both give the equation's mesh."""
    character = morphed_character()
    character.animator.set_clip("guy_walk")
    character.skinning_path = "palette"
    height = np.ptp(character.bind_mesh.positions[:, 1])
    for weights in ((0.8, -0.4), (0.8, -0.4), (0.8, -0.4), (0.3, 1.0), (0.3, 1.0)):
        character.morphs["shape0"], character.morphs["shape1"] = weights
        character.animator.seek(frame=3)
        skinned = character.pose_mesh().positions
        assert np.abs(skinned - numpy_skin(character)).max() < 1e-4 * height, weights
