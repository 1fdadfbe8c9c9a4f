"""Materials end to end: MTL groups kept on read and write, one material per source material in the converters,
each drawn in its own colour (one draw call per material, one upload per frame)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pygltflib as g
import pytest
from PIL import Image

from engine.formats.obj import Material, read_obj, write_obj
from tests.conftest import ROOT, two_joint_rig
from tests.gltf_builder import bar_rig

ORANGE, BLUE = (1.0, 0.45, 0.05), (0.1, 0.25, 1.0)


def test_usemtl_groups_kd_map_kd_and_d_survive_a_round_trip(tmp_path):
    mesh, _, _ = two_joint_rig()
    (tmp_path / "skin.png").write_bytes(b"")
    half = len(mesh.triangles) // 2
    mesh.materials = {"skin": Material("skin", (0.9, 0.6, 0.5), tmp_path / "skin.png"),
                      "glass": Material("glass", (0.2, 0.3, 0.9), opacity=0.4)}
    mesh.material_ranges = [("skin", 0), ("glass", half)]
    write_obj(mesh, tmp_path / "m.obj")
    again = read_obj(tmp_path / "m.obj")
    assert again.material_ranges == [("skin", 0), ("glass", half)]
    assert again.materials["skin"].diffuse == pytest.approx((0.9, 0.6, 0.5))
    assert again.materials["skin"].texture == tmp_path / "skin.png"
    assert again.materials["glass"].opacity == pytest.approx(0.4) and again.materials["skin"].opacity == 1.0


def coloured_bar(path):
    """The bar rig with its two primitives in two materials that have base-colour factors only."""
    bar_rig(path)
    gltf = g.GLTF2().load(str(path))
    gltf.materials = [g.Material(name="orange", pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[*ORANGE, 1])),
                      g.Material(name="blue", pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[*BLUE, 1]))]
    for k, prim in enumerate(gltf.meshes[0].primitives):
        prim.material = k
    gltf.save_binary(str(path))
    return path


def test_the_gltf_converter_writes_one_material_per_source_material(tmp_path):
    from engine.convert.gltf import convert
    character = convert(coloured_bar(tmp_path / "bar.glb"))
    mesh = character.mesh
    assert [n for n, _ in mesh.material_ranges] == ["bar_orange", "bar_blue"]
    assert mesh.materials["bar_orange"].diffuse == pytest.approx(ORANGE, abs=1e-6)
    assert mesh.materials["bar_blue"].diffuse == pytest.approx(BLUE, abs=1e-6)


def hue_share(image: np.ndarray, colour) -> float:
    """The share of pixels whose colour is ``colour`` lit by some amount (same proportions, any brightness)."""
    c = np.asarray(colour) / max(colour)
    lit = image / np.maximum(image.max(axis=2, keepdims=True), 1)
    return float((np.abs(lit - c).max(axis=2) < 0.12).mean())


@pytest.mark.render
def test_each_material_is_drawn_in_its_own_colour(tmp_path):
    shot = tmp_path / "bar.png"
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--gltf", str(coloured_bar(tmp_path / "bar.glb")),
                          "--size", "240x240", "--screenshot", str(shot)], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)
    if run.returncode != 0 and "cannot create a headless OpenGL context" in run.stderr:
        pytest.skip(run.stderr.strip())
    assert run.returncode == 0, run.stderr
    image = np.asarray(Image.open(shot).convert("RGB")).astype(float)
    assert hue_share(image, ORANGE) > 0.01 and hue_share(image, BLUE) > 0.01
