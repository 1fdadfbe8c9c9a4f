import numpy as np
import pytest

from engine.errors import FormatError
from engine.formats.obj import parse_obj, read_obj, write_obj

CUBE_PIECES = b"""# Maya-like
mtllib cube.mtl
o first
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl skin
f 1/1/1 2/2/1 3/3/1 4/4/1
g second
v 0 0 1
v 1 0 1
vn 0 -1 0
f 1//2 2//2 -1//2 -2//2
s off
f 2/2 6/3 3/1
f 5 6 2
"""


def test_every_corner_form_polygons_and_pieces(tmp_path):
    (tmp_path / "cube.mtl").write_text("newmtl skin\nKd 0.5 0.25 1\nmap_Kd skin.png\n")
    path = tmp_path / "cube.obj"
    path.write_bytes(CUBE_PIECES)
    m = read_obj(path)
    assert m.vertex_count == 6 and len(m.uvs) == 4 and len(m.normals) == 2
    assert len(m.triangles) == 2 + 2 + 1 + 1  # two quads fanned into two triangles each
    assert m.pieces == [("first", 0), ("second", 2)]
    assert m.material_ranges == [("skin", 0)]
    assert m.materials["skin"].diffuse == (0.5, 0.25, 1.0)
    assert m.texture_path == tmp_path / "skin.png"
    tri_v = m.corner_v[m.triangles]
    np.testing.assert_array_equal(tri_v[0], [0, 1, 2])
    np.testing.assert_array_equal(tri_v[1], [0, 2, 3])
    np.testing.assert_array_equal(tri_v[2], [0, 1, 5])  # -1 is the 6th v line seen so far
    np.testing.assert_array_equal(tri_v[3], [0, 5, 4])
    # each GPU vertex remembers its v line; the v//vn corners have no uv
    c = m.corners[m.triangles[2]]
    np.testing.assert_array_equal(c[:, 1], [-1, -1, -1])
    np.testing.assert_array_equal(c[:, 2], [1, 1, 1])
    arrays = m.update()
    np.testing.assert_allclose(arrays["position"], m.positions[m.corner_v])
    assert arrays["indices"].dtype == np.uint32 and len(arrays["indices"]) == 18


def test_write_then_read_gives_the_same_mesh(tmp_path):
    (tmp_path / "cube.mtl").write_text("newmtl skin\nKd 0.5 0.25 1\nmap_Kd skin.png\n")
    (tmp_path / "cube.obj").write_bytes(CUBE_PIECES)
    m = read_obj(tmp_path / "cube.obj")
    write_obj(m, tmp_path / "out.obj")
    back = read_obj(tmp_path / "out.obj")
    np.testing.assert_allclose(back.positions, m.positions)
    np.testing.assert_allclose(back.uvs, m.uvs)
    np.testing.assert_allclose(back.normals, m.normals)
    np.testing.assert_array_equal(back.corners[back.triangles], m.corners[m.triangles])
    assert back.pieces == m.pieces and back.material_ranges == m.material_ranges
    assert back.materials["skin"].texture == tmp_path / "skin.png"


def test_missing_normals_are_computed():
    m = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    m.ensure_normals()
    np.testing.assert_allclose(m.normals, [[0, 0, 1]] * 3)
    assert (m.corners[:, 2] == m.corners[:, 0]).all()


@pytest.mark.parametrize("text, line, words", [
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "v index 4 out of range"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/2 2/1 3/1\n", 5, "vt index 2 out of range"),
    (b"v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n", 2, "must be numbers"),
    (b"v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", 2, "needs 3 numbers"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3 corners"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 a\n", 4, "face corners are integers"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", 4, "before the first v"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, "start at 1"),
])
def test_bad_obj_names_file_line_and_expectation(text, line, words):
    with pytest.raises(FormatError) as info:
        parse_obj(text, "bad.obj")
    assert str(info.value).startswith(f"bad.obj:line {line}:")
    assert words in str(info.value)


def test_truncated_obj_without_faces():
    with pytest.raises(FormatError, match="at least one face"):
        parse_obj(b"v 0 0 0\nv 1 0 0\n", "t.obj")


def test_missing_file_is_a_format_error(tmp_path):
    with pytest.raises(FormatError, match="cannot read"):
        read_obj(tmp_path / "nope.obj")


def test_fast_scan_and_careful_scan_agree():
    """An indented line sends the whole file through the line-by-line scan: both must read the same mesh."""
    fast = parse_obj(CUBE_PIECES, load_materials=False)
    careful = parse_obj(CUBE_PIECES.replace(b"\nv 0 0 1", b"\n  v 0 0 1"), load_materials=False)
    for name in ("positions", "uvs", "normals", "corners", "triangles"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(careful, name))
    assert fast.pieces == careful.pieces and fast.material_ranges == careful.material_ranges
    assert fast.mtllib == careful.mtllib == ["cube.mtl"]


def test_tabs_extra_spaces_crlf_and_extra_vertex_columns():
    text = b"v 0 0 0 1 0 0\r\nv\t1 0 0 1 0 0\r\nv 0  1 0 1 0 0\r\nf  1 2\t3 \r\n"
    m = parse_obj(text)
    np.testing.assert_allclose(m.positions, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(m.corner_v[m.triangles], [[0, 1, 2]])


def test_uvw_texture_coordinates_and_indented_files_read_alike():
    text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0 0\nvt 1 0 0\nvt 0 1 0.5\nf 1/1 2/2 3/3\n"
    fast = parse_obj(text)
    careful = parse_obj(text.replace(b"\nvt 0 0 0", b"\n vt 0 0 0"))
    np.testing.assert_allclose(fast.uvs, [[0, 0], [1, 0], [0, 1]])
    np.testing.assert_allclose(careful.uvs, fast.uvs)


def test_bad_values_are_named_on_both_scans():
    for text in (b"v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n", b"v 0 0 0\n v 1 0 inf\nv 0 1 0\nf 1 2 3\n"):
        with pytest.raises(FormatError, match=r"bad.obj:line 2: 'v' values must be finite"):
            parse_obj(text, "bad.obj")
