"""One error path: one line and exit 1 for bad input, "internal error" and exit 2 for bugs, no partial output."""

from __future__ import annotations

import subprocess
import sys

import pytest

from engine.cli import main
from engine.cli.report import run_reporting
from tests.conftest import ROOT, two_joint_rig


def one_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if not line.startswith("warning:")]
    assert len(lines) == 1, text
    return lines[0]


def test_bad_input_memory_and_os_errors_are_one_line_exit_1(capsys):
    from engine.errors import FormatError
    for exc in (FormatError("f.obj", "line 3", "expected x"), MemoryError(), FileNotFoundError(2, "No such file", "a.htr")):
        def boom(exc=exc):
            raise exc
        assert run_reporting(boom) == 1
        assert one_line(capsys.readouterr().err).startswith("error: ")


def test_an_unexpected_exception_is_an_internal_error_exit_2_with_the_traceback_only_under_debug(capsys):
    def bug():
        raise ZeroDivisionError("division by zero")
    assert run_reporting(bug) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith("internal error: ZeroDivisionError") and "please report" in line
    assert run_reporting(bug, debug=True) == 2
    assert "Traceback" in capsys.readouterr().err


def test_argument_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["pose", "--obj", "x.obj"])
    assert exit_info.value.code == 1  # a user's mistake: 2 is kept for internal errors
    assert "see python -m engine pose --help" in one_line(capsys.readouterr().err)


@pytest.mark.parametrize("args, expected", [
    (["--frames", "0"], "--frames: must be at least 1"),
    (["--frames", "-1"], "--frames: must be at least 1"),
    (["--fps", "0"], "--fps: must be a finite number above 0"),
    (["--fps", "inf"], "--fps: must be a finite number above 0"),
    (["--size", "100000x100000"], "--size: width and height must be 1 to 8192"),
    (["--screenshot", "shot.txt"], "--screenshot: expected a .png file name"),
    (["--screenshot", "no/such/folder/shot.png"], "is in a folder that does not exist"),
    (["--screenshot", "."], "--screenshot: expected a .png file name"),
    (["--distance", "-50"], "--distance: must be a finite number above 0"),
    (["--size", "0x0"], "--size: width and height must be 1 to 8192"),
    (["--camera-pitch", "nan"], "--camera-pitch: must be a finite number from -89 to 89"),
    (["--camera-pitch", "95"], "--camera-pitch: must be a finite number from -89 to 89"),
    (["--camera-yaw", "inf"], "--camera-yaw: must be a finite number from -360 to 360"),
])
def test_the_game_refuses_bad_argument_values_in_one_line(args, expected):
    run = subprocess.run([sys.executable, "-m", "game", "--headless", *args], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert run.returncode == 1
    assert expected in one_line(run.stderr)


@pytest.mark.parametrize("args, expected", [
    (["view", "--clip", "99"], "no clip '99'"),
    (["--gltf", "x.glb", "--obj", "y.obj"], "--gltf is a whole character"),
    (["--clip", "walk"], "--clip is not an option of the playable scene; it belongs to python -m game view"),
    (["view", "--npcs", "3"], "--npcs is not an option of the viewer"),
    (["--input", "hold W two"], "command 1 'hold W two': expected a number of seconds"),
    (["--input", "hold Z 1"], "unknown key 'Z'"),
])
def test_the_game_refuses_contradictions_in_one_line(args, expected):
    run = subprocess.run([sys.executable, "-m", "game", *args, "--headless"], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert run.returncode == 1
    assert expected in one_line(run.stderr)


def lab_files(tmp_path):
    from engine.formats import write_htr, write_obj, write_weights
    mesh, weights, htr = two_joint_rig()
    write_obj(mesh, tmp_path / "bar.obj")
    write_weights(weights, tmp_path / "bar_weights.xml")
    write_htr(htr, tmp_path / "bar.htr")
    return ["--obj", str(tmp_path / "bar.obj"), "--weights", str(tmp_path / "bar_weights.xml"),
            "--htr", str(tmp_path / "bar.htr")]


def test_pose_holds_frames_and_times_to_the_same_rule(tmp_path, capsys):
    files = lab_files(tmp_path)  # 2 frames at 30 fps: frames 0..1, times 0..1/30 s
    out = tmp_path / "p.obj"
    assert main(["pose", *files, "--time", "0.02", "--out", str(out)]) == 0
    for when in (["--time", "99"], ["--time", "-0.1"], ["--frame", "2"]):
        out.unlink(missing_ok=True)
        assert main(["pose", *files, *when, "--out", str(out)]) == 1
        assert "outside the clip's frames" in one_line(capsys.readouterr().err)
        assert not out.exists()


def test_writers_leave_no_partial_file_behind(tmp_path):
    from engine.errors import FormatError
    from engine.formats import write_obj
    from engine.formats.obj import Material
    mesh, _, _ = two_joint_rig()
    with pytest.raises(FormatError, match="does not exist"):
        write_obj(mesh, tmp_path / "missing" / "m.obj")
    (tmp_path / "folder.obj").mkdir()
    with pytest.raises(FormatError, match="it is a folder"):
        write_obj(mesh, tmp_path / "folder.obj")
    mesh.materials = {"m": Material("m", (0.5, 0.5, 0.5))}
    mesh.material_ranges = [("m", 0)]
    write_obj(mesh, tmp_path / "ok.obj")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.obj", "ok.mtl", "ok.obj"]  # no temporary names left


def test_a_one_number_kd_is_a_grey_and_writes_back(tmp_path):
    from engine.formats.obj import read_mtl, write_mtl_file
    (tmp_path / "a.mtl").write_text("newmtl grey\nKd 0.5\n")
    materials = read_mtl(tmp_path / "a.mtl")
    assert materials["grey"].diffuse == (0.5, 0.5, 0.5)
    write_mtl_file(materials, tmp_path / "b.mtl")
    assert read_mtl(tmp_path / "b.mtl")["grey"].diffuse == (0.5, 0.5, 0.5)
    (tmp_path / "c.mtl").write_text("newmtl bad\nKd 0.5 0.2\n")
    from engine.errors import FormatError
    with pytest.raises(FormatError, match="c.mtl:line 2: Kd takes three finite numbers"):
        read_mtl(tmp_path / "c.mtl")


def test_a_failing_convert_leaves_the_output_folder_as_it_was(tmp_path, monkeypatch):
    from engine.convert import converted, gltf
    from tests.gltf_builder import bar_rig
    model = bar_rig(tmp_path / "bar.glb")
    out = tmp_path / "out"

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(converted, "write_weights", disk_full)
    with pytest.raises(OSError):
        gltf.convert_file(model, out)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bar.glb"]  # no staging folder left either
    monkeypatch.undo()
    written = gltf.convert_file(model, out)
    assert {p.parent for p in written} == {out} and (out / "bar_weights.xml").exists()


def test_a_byte_order_mark_hides_no_line(tmp_path):
    from engine.formats import read_htr, read_obj, write_htr
    (tmp_path / "bom.obj").write_bytes(b"\xef\xbb\xbfv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert read_obj(tmp_path / "bom.obj").vertex_count == 3
    _, _, htr = two_joint_rig()
    write_htr(htr, tmp_path / "plain.htr")
    (tmp_path / "bom.htr").write_bytes(b"\xef\xbb\xbf" + (tmp_path / "plain.htr").read_bytes())
    assert read_htr(tmp_path / "bom.htr").segments == ["Lower", "Upper"]


def test_info_json_is_strict_json_and_huge_coordinates_are_refused(tmp_path, capsys):
    import json

    from engine.cli.info import _finite
    assert json.loads(json.dumps(_finite({"a": [float("inf"), 1.0], "b": float("nan")}), allow_nan=False)) == \
        {"a": [None, 1.0], "b": None}
    (tmp_path / "far.obj").write_text("v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n")
    assert main(["info", "--json", str(tmp_path / "far.obj")]) == 1
    assert "far.obj:line 2: 'v' values must be finite numbers of magnitude at most 1e+09" in capsys.readouterr().err
