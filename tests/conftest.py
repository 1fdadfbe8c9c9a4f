"""Shared fixtures: the third-party lab files (skipped when ../shared is absent) and small consistent rigs."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pyglet
import pytest
from hypothesis import settings

from engine.formats.htr import HTRFile
from engine.formats.obj import OBJMesh
from engine.formats.weights import JointWeights, SkinWeights

pyglet.options["headless"] = True  # in-process renders use EGL; windowed runs are child processes
settings.register_profile("project", database=None)  # hypothesis keeps no example database in the repository
settings.load_profile("project")

ROOT = Path(__file__).resolve().parents[1]
# the third-party files (lab/, gltf/, fbx/): ../shared beside the project, or wherever SKINNING_SHARED says
SHARED = Path(os.environ.get("SKINNING_SHARED", ROOT.parent / "shared")).expanduser()
LAB = SHARED / "lab"
ASSETS = ROOT / "assets"


def pytest_report_header(config) -> str:
    """One line at the start of the run: where the lab files were found, or that the tests needing them skip."""
    if (LAB / "jab.HTR").exists():
        return f"lab files: {LAB} (set SKINNING_SHARED to use another folder)"
    return (f"lab files: not found at {LAB}; the tests that need them skip (set SKINNING_SHARED to the folder "
            "holding lab/, gltf/ and fbx/)")


SHARED_FIXTURES = {"lab", "fbx_dir", "greenman"}
SHARED_NAMES = ("SHARED", "LAB", "FBX", "GREENMAN", "DQ_FILE")


def _needs_shared(item) -> bool:
    """Whether a test reads the third-party files: it takes their fixture, names them, or skips without them."""
    import inspect
    if SHARED_FIXTURES & set(getattr(item, "fixturenames", ())):
        return True
    if any("shared" in str(m.kwargs.get("reason", "")).lower() for m in item.iter_markers("skipif")):
        return True
    try:
        source = inspect.getsource(item.function)
    except (AttributeError, OSError, TypeError):
        return False
    return any(re.search(rf"\b{name}\b", source) for name in SHARED_NAMES)


def pytest_collection_finish(session) -> None:
    """The run's first line when the third-party files are missing: how many tests skip, and how to give them."""
    if (LAB / "jab.HTR").exists():
        return
    count = sum(_needs_shared(item) for item in session.items)
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None and count:
        reporter.write_line(f"third-party files: not found at {SHARED}; up to {count} of the {len(session.items)} "
                            "tests read them and will skip (set SKINNING_SHARED to the folder holding lab/, gltf/ "
                            "and fbx/)")


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    """The same line at the end, where ``-q`` (which hides the header) still shows it: it explains the skips."""
    terminalreporter.write_line(pytest_report_header(config))


@pytest.fixture(scope="session")
def clean_handout(tmp_path_factory) -> Path:
    """The skinning lab's handout, made once for the run (tests copy it before they change it)."""
    from engine.cli import main
    out = tmp_path_factory.mktemp("hostile") / "lab"
    assert main(["handout", "skinning", "--out", str(out)]) == 0
    return out


@pytest.fixture
def lab() -> Path:
    if not (LAB / "jab.HTR").exists():
        pytest.skip(f"no lab files at {LAB} (third-party files; set SKINNING_SHARED)")
    return LAB


def bar_mesh(segments: int = 8, height: float = 20.0) -> OBJMesh:
    """A square tube along +y, ``segments`` rings of 4 vertices, with normals pointing outwards."""
    ring = np.array([[1, 0, 1], [1, 0, -1], [-1, 0, -1], [-1, 0, 1]], dtype=float)
    ys = np.linspace(0, height, segments + 1)
    positions = np.concatenate([ring + [0, y, 0] for y in ys])
    normals = ring / np.linalg.norm(ring, axis=1, keepdims=True)
    n_v = len(positions)
    tris = []
    for r in range(segments):
        for k in range(4):
            a, b = r * 4 + k, r * 4 + (k + 1) % 4
            c, d = a + 4, b + 4
            tris += [[a, b, d], [a, d, c]]
    tris = np.array(tris)
    corners = np.stack([np.arange(n_v), -np.ones(n_v, int), np.arange(n_v) % 4], axis=1)
    return OBJMesh(positions, np.zeros((0, 2)), normals, corners, tris)


def two_joint_rig(frames: np.ndarray | None = None, height: float = 20.0):
    """A bar mesh bound to joints ``Lower`` (origin) and ``Upper`` (half height): weights by height.

    Returns (mesh, weights, htr). Vertices below 40% go to Lower, above 60% to Upper, between blended
    half and half. ``frames`` (2,F,7) are the HTR frame rows (zero = bind pose).
    """
    mesh = bar_mesh(height=height)
    y = mesh.positions[:, 1] / height
    upper = np.where(y < 0.4, 0.0, np.where(y > 0.6, 1.0, 0.5))
    idx = np.arange(len(y))
    weights = SkinWeights([JointWeights("Lower", idx[upper < 1], 1 - upper[upper < 1]),
                           JointWeights("Upper", idx[upper > 0], upper[upper > 0])], points=mesh.positions.copy())
    if frames is None:
        frames = np.zeros((2, 2, 7))
        frames[..., 6] = 1
    base = np.array([[0, 0, 0, 0, 0, 0, 1], [0, height / 2 * 10, 0, 0, 0, 0, 1]], dtype=float)  # mm
    htr = HTRFile(["Lower", "Upper"], [None, "Lower"], base, frames, np.arange(frames.shape[1]),
                  {"EulerRotationOrder": "ZYX", "CalibrationUnits": "mm", "RotationUnits": "Degrees",
                   "DataFrameRate": "30"})
    return mesh, weights, htr


@pytest.fixture(autouse=True)
def _warnings_are_visible():
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        yield


def picture_from_above(game, pitch: float, length: float, steps: int, size: tuple[int, int], step: float = 1 / 60):
    """A playable scene run ``steps`` steps with its view attached and its spring arm set (no smoothing), then drawn
    offscreen: ``(view, image)``, the image as ints (H,W,3). A GL context must be current."""
    from engine.gameplay.playable import attach_view
    from engine.rendering.offscreen import Offscreen
    view = attach_view(game, game.player.bind_mesh.texture_path)
    game.follow.set_arm(pitch=pitch, length=length)
    game.follow.smoothing = 0.0
    for _ in range(steps):
        game.scene.advance(step)
    target = Offscreen(*size)
    game.camera.aspect = size[0] / size[1]
    target.bind()
    game.scene.draw()
    view.render()
    return view, target.read().astype(int)


def busy_loops(count: int) -> list[subprocess.Popen]:
    """``count`` processes that spin a core each (until killed): a loaded machine."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]
