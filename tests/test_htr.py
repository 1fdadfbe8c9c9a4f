import numpy as np
import pytest

from engine.errors import FormatError
from engine.formats.htr import parse_htr, read_htr, write_htr

SMALL = """[Header]
filetype htr
NumSegments 2
NumFrames 2
DataFrameRate 24
EulerRotationOrder XYZ
CalibrationUnits m
RotationUnits Radians
ScaleFactor 2
[SegmentNames&Hierarchy]
Child Root
Root GLOBAL
[BasePosition]
Root 0 0 0 0 0 0 1
Child 0 1 0 0 0 0 1
[Root]
1 0 0 0 0 0 0 1
2 0 0 0 0 0 1.5 1
[Child]
1 0 0 0 0 0 0 1
2 0 0 0 0.5 0 0 2
[EndOfFile]
"""


def test_lab_jab(lab):
    h = read_htr(lab / "jab.HTR")
    assert (len(h.segments), h.num_frames, h.fps, h.rotation_order, h.root) == (41, 101, 30.0, "ZYX", "Hips")
    assert h.units == "mm" and h.degrees and h.to_cm == pytest.approx(0.1)
    assert h.frame_numbers[0] == 0
    assert h.frames.shape == (41, 101, 7) and h.base.shape == (41, 7)
    assert h.parents[h.segments.index("LeftForeArm")] == "LeftArm"


def test_lab_simple_rig_counts_frames_from_one(lab):
    h = read_htr(lab / "simple_rig.htr")
    assert (len(h.segments), h.num_frames, h.fps) == (6, 3, 60.0)
    assert h.frame_numbers.tolist() == [1, 2, 3]


@pytest.mark.parametrize("name", ["jab.HTR", "simple_rig.htr"])
def test_lab_files_round_trip(lab, tmp_path, name):
    h = read_htr(lab / name)
    write_htr(h, tmp_path / "out.htr")
    back = read_htr(tmp_path / "out.htr")
    assert back.segments == h.segments and back.parents == h.parents
    np.testing.assert_allclose(back.base, h.base, atol=5e-7)
    np.testing.assert_allclose(back.frames, h.frames, atol=5e-7)
    np.testing.assert_array_equal(back.frame_numbers, h.frame_numbers)
    assert (back.rotation_order, back.fps, back.units) == (h.rotation_order, h.fps, h.units)


def test_header_variants_and_hierarchy_order():
    h = parse_htr(SMALL)
    assert h.segments == ["Root", "Child"]  # parents placed before children
    assert h.rotation_order == "XYZ" and not h.degrees and h.units == "m"
    assert h.to_cm == pytest.approx(200.0)  # metres * ScaleFactor 2
    assert h.header["FileType"] == "htr"  # key case normalised
    np.testing.assert_allclose(h.frames[1, 1], [0, 0, 0, 0.5, 0, 0, 2])
    assert h.parent_indices().tolist() == [-1, 0]


def test_trailing_spaces_after_section_names_and_comments():
    text = SMALL.replace("[BasePosition]", "[BasePosition]   ").replace("[Root]\n", "[Root]\n# comment\n\n")
    assert parse_htr(text).segments == ["Root", "Child"]


def bad(replace_from, replace_to):
    return SMALL.replace(replace_from, replace_to)


@pytest.mark.parametrize("text, where, words", [
    (SMALL[: SMALL.index("[Child]\n") + 24], "[Child]", "has 1 frames, expected 2 (is the file truncated?)"),
    (SMALL[: SMALL.index("[Child]\n") + 20], "line 20", "expected 8 columns"),  # truncated mid-line
    (bad("[BasePosition]\nRoot 0 0 0 0 0 0 1\nChild 0 1 0 0 0 0 1\n", ""), None, "missing section [BasePosition]"),
    (bad("Child 0 1 0 0 0 0 1", "Child 0 1 0 0 0 1"), "line 15", "expected 8 columns"),
    (bad("2 0 0 0 0 0 1.5 1", "2 0 0 0 0 0 abc 1"), "line 18", "Rz must be a number"),
    (bad("EulerRotationOrder XYZ", "EulerRotationOrder XYW"), "[Header] EulerRotationOrder", "unknown rotation order"),
    (bad("Root GLOBAL", "Root GLOBAL\nChild Root"), "line 13", "named twice"),
    (bad("Child Root", "Child Nobody"), "line 11", "parent 'Nobody'"),
    (bad("Root GLOBAL", "Root Child"), "line 11", "cycle"),
    (bad("2 0 0 0 0.5 0 0 2\n", ""), "[Child]", "has 1 frames, expected 2"),
    (bad("2 0 0 0 0.5 0 0 2", "3 0 0 0 0.5 0 0 2"), "line 21", "frame 3 of [Child]"),
    (bad("CalibrationUnits m", "CalibrationUnits inch"), "[Header] CalibrationUnits", "mm, cm or m"),
    (bad("NumSegments 2", "NumSegments 3"), "[Header] NumSegments", "3 segments"),
    (bad("[Child]\n", "[Elbow]\n"), "line 19", "not a segment"),
    (bad("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1.5 1", "1 0 0 0 0 0 0 1\n2 0 0 0 0 0 nan 1"), "line 18", "finite"),
])
def test_bad_htr_names_place_and_expectation(text, where, words):
    with pytest.raises(FormatError) as info:
        parse_htr(text, "bad.htr")
    message = str(info.value)
    assert message.startswith("bad.htr:" + (where + ":" if where else " "))
    assert words in message
