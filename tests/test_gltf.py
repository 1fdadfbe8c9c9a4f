"""The glTF converter: its HTR + weights + OBJ reproduce the glTF's own skinning (independent reference)."""

import json
import warnings

import numpy as np
import pytest

from engine.cli import main
from engine.convert.gltf import convert, convert_file
from engine.errors import FormatError
from engine.formats import read_htr, read_obj, read_weights
from engine.skinning import SkinnedGameObject
from tests.conftest import SHARED
from tests.gltf_builder import bar_rig
from tests.gltf_reference import clip_start, skinned_positions

GREENMAN = SHARED / "gltf" / "greenman.glb"


def check_against_reference(model, out, every=1):
    """pose --frame k equals the glTF's skinning at clip start + k / fps within 1e-4 of the model height: the files
    written, and the largest distance over every frame checked as a share of the height."""
    written = convert_file(model, out)
    obj = next(p for p in written if p.suffix == ".obj")
    weights = next(p for p in written if p.name.endswith("_weights.xml"))
    clips = [p for p in written if p.suffix == ".htr"]
    assert clips
    worst = 0.0
    for clip_index, htr in enumerate(clips):
        assert main(["validate", "--obj", str(obj), "--weights", str(weights), "--htr", str(htr)]) == 0
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            character = SkinnedGameObject.load(obj, weights, htr)
        start = clip_start(model, clip_index)
        for k in range(0, character.animator.current.num_frames, every):
            posed = out / "posed.obj"
            assert main(["pose", "--obj", str(obj), "--weights", str(weights), "--htr", str(htr), "--frame", str(k),
                         "--out", str(posed)]) == 0
            ours = read_obj(posed).positions
            reference = skinned_positions(model, clip_index, start + k / 30.0) * 100.0  # metres -> cm
            height = np.ptp(reference[:, 1])
            np.testing.assert_allclose(ours, reference, atol=1e-4 * height, rtol=0,
                                       err_msg=f"{htr.name} frame {k}")
            worst = max(worst, float(np.abs(ours - reference).max() / height))
    return written, worst


def test_built_rig_nested_joints_non_joint_parent_scale_step_cubic_two_primitives(tmp_path):
    model = bar_rig(tmp_path / "bar.glb")
    written, _ = check_against_reference(model, tmp_path / "out")
    htrs = {p.stem: read_htr(p) for p in written if p.suffix == ".htr"}
    assert set(htrs) == {"bar_steps", "bar_cubic"}
    steps = htrs["bar_steps"]
    assert steps.segments == ["Root", "Mid", "Tip", "SideA", "SideB"] and steps.parents[1] == "Root"
    assert (steps.rotation_order, steps.units, steps.degrees, steps.fps) == ("ZYX", "mm", True, 30.0)
    assert steps.num_frames == 23  # 0 .. 0.75 s at 30 fps
    assert htrs["bar_cubic"].num_frames == 31  # 0.2 .. 1.2 s
    cubic = htrs["bar_cubic"]
    mid = cubic.segments.index("Mid")
    assert cubic.frames[mid, :, 6].max() > 1.4  # the non-unit scale is carried
    w = read_weights(tmp_path / "out" / "bar_weights.xml")
    assert w.influence_counts().max() == 5  # JOINTS_1 kept: more than 4 influences
    mesh = read_obj(tmp_path / "out" / "bar.obj")
    assert mesh.vertex_count == 24 + 24  # both primitives merged (each has its own copy of the middle ring)


def test_mesh_without_normals_gets_computed_ones(tmp_path):
    model = bar_rig(tmp_path / "bare.glb", with_normals=False)
    c = convert(model)
    assert np.allclose(np.linalg.norm(c.mesh.normals, axis=1), 1.0)
    check_against_reference(model, tmp_path / "out", every=5)


def test_only_the_clips_asked_for(tmp_path):
    model = bar_rig(tmp_path / "bar.glb")
    written = convert_file(model, tmp_path / "out", clips=["cubic"])
    assert [p.name for p in written if p.suffix == ".htr"] == ["bar_cubic.htr"]
    with pytest.raises(FormatError, match="no clip named 'nope'"):
        convert(model, clips=["nope"])


def test_no_skin_is_converted_as_a_static_mesh_and_said_so(tmp_path, capsys):
    model = bar_rig(tmp_path / "static.glb", skinned=False)
    assert main(["convert", str(model), "--out", str(tmp_path / "out")]) == 0
    assert "no skin: converted as a static mesh" in capsys.readouterr().out
    mesh = read_obj(tmp_path / "out" / "static.obj")
    assert mesh.vertex_count > 40
    assert main(["validate", "--obj", str(tmp_path / "out" / "static.obj"), "--weights",
                 str(tmp_path / "out" / "static_weights.xml"), "--htr", str(tmp_path / "out" / "static_rest.htr")]) == 0


def test_unsupported_inputs_get_clear_messages(tmp_path, capsys):
    not_gltf = tmp_path / "x.glb"
    not_gltf.write_bytes(b"PK\x03\x04 this is a zip")
    assert main(["convert", str(not_gltf), "--out", str(tmp_path)]) == 1
    assert "not a glTF file" in capsys.readouterr().err
    model = bar_rig(tmp_path / "draco.glb")
    import pygltflib
    g = pygltflib.GLTF2().load(str(model))
    g.extensionsUsed = g.extensionsRequired = ["KHR_draco_mesh_compression"]
    g.save_binary(str(tmp_path / "draco.glb"))
    with pytest.raises(FormatError, match="Draco mesh compression is not supported"):
        convert(tmp_path / "draco.glb")
    g.extensionsUsed = g.extensionsRequired = ["EXT_meshopt_compression"]
    g.save_binary(str(tmp_path / "meshopt.glb"))
    with pytest.raises(FormatError, match="meshopt compression is not supported"):
        convert(tmp_path / "meshopt.glb")
    morph = bar_rig(tmp_path / "morph.glb", skinned=False)
    g = pygltflib.GLTF2().load(str(morph))
    times = len(g.accessors)  # the first two floats of the positions' view, read as increasing key times
    g.accessors.append(pygltflib.Accessor(bufferView=g.accessors[0].bufferView, componentType=5126, count=1,
                                          type="SCALAR"))
    g.animations = [pygltflib.Animation(name="m", samplers=[pygltflib.AnimationSampler(input=times, output=0)],
                                        channels=[pygltflib.AnimationChannel(
                                            sampler=0, target=pygltflib.AnimationChannelTarget(node=0, path="weights"))])]
    g.save_binary(str(morph))
    with pytest.raises(FormatError, match="weights channel of node .*animates morph target weights, but the node has no mesh"):
        convert(morph)
    json_gltf = tmp_path / "broken.gltf"
    json_gltf.write_text(json.dumps({"asset": {"version": "2.0"}}))
    with pytest.raises(FormatError, match="no mesh"):
        convert(json_gltf)


@pytest.fixture
def greenman():
    if not GREENMAN.exists():
        pytest.skip("../shared/gltf/greenman.glb is not here")
    return GREENMAN


@pytest.mark.slow
def test_greenman_all_clips_match_the_gltf_skinning(greenman, tmp_path):
    written, worst = check_against_reference(greenman, tmp_path / "out", every=3)
    assert worst <= 2e-6, worst  # the figure the docs quote (python -m tests.test_gltf prints it)
    assert len([p for p in written if p.suffix == ".htr"]) == 4
    pngs = sorted((tmp_path / "out").glob("*.png"))
    assert len(pngs) == 1 and f"map_Kd {pngs[0].name}" in (tmp_path / "out" / "greenman.mtl").read_text()


def test_greenman_round_trip_renders(greenman, tmp_path):
    import subprocess
    import sys

    from PIL import Image

    from tests.conftest import ROOT
    convert_file(greenman, tmp_path)
    shot = tmp_path / "shot.png"
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--obj", str(tmp_path / "greenman.obj"),
                          "--weights", str(tmp_path / "greenman_weights.xml"), "--htr",
                          str(tmp_path / "greenman_1_idle.htr"), "--size", "160x120", "--screenshot", str(shot)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    green = (image[..., 1] > image[..., 0] + 30) & (image[..., 1] > image[..., 2] + 30)
    assert green.mean() > 0.05  # the green character is there
    direct = tmp_path / "direct.png"
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--gltf", str(greenman), "--size", "160x120",
                          "--screenshot", str(direct)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    straight = np.asarray(Image.open(direct).convert("RGB")).astype(int)  # the file itself, not its lab files
    green = (straight[..., 1] > straight[..., 0] + 30) & (straight[..., 1] > straight[..., 2] + 30)
    assert green.mean() > 0.05


if __name__ == "__main__":  # the agreement figure the docs quote for the shared glTF: python -m tests.test_gltf
    import contextlib
    import io
    import sys
    import tempfile
    from pathlib import Path
    if not GREENMAN.exists():
        sys.exit(f"{GREENMAN} is not here (set SKINNING_SHARED)")
    with tempfile.TemporaryDirectory() as scratch, contextlib.redirect_stdout(io.StringIO()):  # (pose's own lines)
        written, worst = check_against_reference(GREENMAN, Path(scratch) / "out")
    clips = sum(p.suffix == ".htr" for p in written)
    print(f"{GREENMAN.name}: every frame of its {clips} clips posed from the converted files, against an independent "
          f"evaluation of the file's skinning: largest distance {worst:.1e} of its height")
