import numpy as np
import pytest

from engine.errors import FormatError
from engine.formats.htr import read_htr
from engine.formats.weights import parse_weights, read_weights, write_weights

SMALL = b"""<?xml version="1.0"?>
<deformerWeight>
  <headerInfo fileName="x.xml" worldMatrix="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 "/>
  <shape name="s" group="1" stride="3" size="3" max="3">
    <point index="0" value=" 0 0 0"/>
    <point index="1" value=" 1 0 0"/>
    <point index="2" value=" 0 1 0"/>
  </shape>
  <weights deformer="skinCluster1" source="A" shape="s" layer="0" defaultValue="0.000" size="2" max="1">
    <point index="0" value="1.000"/>
    <point index="1" value="0.250"/>
  </weights>
  <weights deformer="skinCluster1" source="B" shape="s" layer="1" defaultValue="0.000" size="1" max="1">
    <point index="1" value="0.750"/>
  </weights>
  <weights deformer="skinCluster1" source="C" shape="s" layer="2" defaultValue="0.000" size="0" max="0"/>
</deformerWeight>
"""


def test_lab_guy_weights(lab):
    w = read_weights(lab / "guy_weights.xml")
    assert len(w.points) == 2374 and len(w.joints) == 41
    assert w.influence_counts().max() == 5
    sums = w.sums()
    assert 0.999 - 1e-9 <= sums.min() and sums.max() <= 1.001 + 1e-9
    assert set(w.joint_names) <= set(read_htr(lab / "jab.HTR").segments)


def test_lab_guy_weights_round_trip(lab, tmp_path):
    w = read_weights(lab / "guy_weights.xml")
    write_weights(w, tmp_path / "w.xml")
    back = read_weights(tmp_path / "w.xml")
    np.testing.assert_allclose(back.points, w.points, atol=5e-7)
    assert back.joint_names == w.joint_names
    for a, b in zip(w.joints, back.joints, strict=True):
        np.testing.assert_array_equal(a.indices, b.indices)
        np.testing.assert_allclose(a.weights, b.weights)


def test_per_joint_and_per_vertex_views():
    w = parse_weights(SMALL)
    assert w.joint_names == ["A", "B", "C"] and w.points.shape == (3, 3)
    np.testing.assert_array_equal(w.joints[0].indices, [0, 1])
    joints, weights = w.per_vertex()
    np.testing.assert_array_equal(joints, [[0, -1], [1, 0], [-1, -1]])  # heaviest first, padded
    np.testing.assert_allclose(weights, [[1, 0], [0.75, 0.25], [0, 0]])
    np.testing.assert_allclose(w.sums(), [1, 1, 0])


@pytest.mark.parametrize("old, new, words", [
    (b'<point index="1" value="0.750"/>', b'<point index="one" value="0.750"/>', "index must be a non-negative integer"),
    (b'<point index="1" value="0.750"/>', b'<point index="1.5" value="0.750"/>', "index must be a non-negative integer"),
    (b'<point index="1" value="0.750"/>', b'<point index="1" value="-0.750"/>', "must not be negative"),
    (b'<point index="1" value="0.750"/>', b'<point index="1" value="nan"/>', "finite"),
    (b'<point index="2" value=" 0 1 0"/>', b'<point index="2" value=" 0 1"/>', "3 numbers"),
])
def test_bad_weights_name_the_element(old, new, words):
    with pytest.raises(FormatError) as info:
        parse_weights(SMALL.replace(old, new), "w.xml")
    assert str(info.value).startswith("w.xml:line ") and "<point>" in str(info.value)
    assert words in str(info.value)


def test_truncated_and_wrong_xml():
    with pytest.raises(FormatError, match="not well-formed XML"):
        parse_weights(SMALL[:400], "w.xml")
    with pytest.raises(FormatError, match="<deformerWeight>"):
        parse_weights(b"<other/>", "w.xml")
    with pytest.raises(FormatError, match="missing attribute 'source'"):
        parse_weights(SMALL.replace(b'source="B" ', b""), "w.xml")
