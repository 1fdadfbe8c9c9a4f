"""The examples: each runs headless for 30 frames, and its screenshot shows a character, not the
background alone."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from tests.conftest import ROOT

EXAMPLES = sorted(p.name for p in (ROOT / "examples").glob("*.py"))


def test_there_are_the_four_examples_and_each_is_short():
    assert {"walk_your_character.py", "crowd.py", "custom_component.py", "lab_character.py"} <= set(EXAMPLES)
    for name in EXAMPLES:
        assert len((ROOT / "examples" / name).read_text().splitlines()) <= 60, name


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in ("crowd.py", "morph_targets.py") else n
                                  for n in EXAMPLES])
def test_an_example_runs_headless_and_shows_its_character(tmp_path, name):
    shot = tmp_path / "shot.png"
    run = subprocess.run([sys.executable, str(ROOT / "examples" / name), "--headless", "--frames", "30", "--screenshot",
                          str(shot), "--size", "200x150"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    # the character's shirt: the sample's red-orange stripes, which neither the sky, the ground nor the grid has
    shirt = (image[..., 0] > image[..., 1] + 50) & (image[..., 0] > image[..., 2] + 50)
    assert shirt.sum() > 20, f"{name}: no character in the picture"
