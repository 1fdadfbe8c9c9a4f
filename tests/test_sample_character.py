"""The project's own sample character: deterministic, valid, no tearing, a looping walk."""

import warnings

import numpy as np
import pytest

from engine.animation.clip import AnimationClip, Skeleton
from engine.authoring.sample_character import CLIPS, NAME, write_character
from engine.cli import main
from engine.formats import read_htr, read_obj, read_weights
from engine.maths import quat_multiply
from engine.skinning import SkinnedGameObject
from tests.conftest import ASSETS

CLIP_FILES = [ASSETS / f"{NAME}_{clip}.htr" for clip in CLIPS]


def test_generator_is_deterministic_and_matches_the_committed_assets(tmp_path):
    written = write_character(tmp_path)
    for path in written:
        committed = ASSETS / path.name
        assert committed.exists(), f"{committed} is not committed"
        assert path.read_bytes() == committed.read_bytes(), f"{path.name} differs from assets/"


def test_the_mesh_is_a_real_sized_humanoid():
    mesh = read_obj(ASSETS / f"{NAME}.obj")
    assert mesh.vertex_count >= 3000 and len(mesh.uvs) and len(mesh.normals)
    lo, hi = mesh.bounding_box()
    assert 170 <= hi[1] - lo[1] <= 182 and abs(lo[1]) < 1.0  # about 175 cm, standing on y = 0
    assert mesh.texture_path is not None and mesh.texture_path.exists()
    # closed: every edge of every piece is shared by exactly two triangles
    tri_v = mesh.corner_v[mesh.triangles]
    edges = np.sort(np.concatenate([tri_v[:, [0, 1]], tri_v[:, [1, 2]], tri_v[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()


def test_weights_fit_the_lab_conventions():
    w = read_weights(ASSETS / f"{NAME}_weights.xml")
    assert w.influence_counts().max() <= 4
    sums = w.sums()
    assert np.abs(sums - 1).max() <= 1e-9 + 5e-4
    htr = read_htr(CLIP_FILES[0])
    assert len(htr.segments) >= 20 and set(w.joint_names) <= set(htr.segments)
    for name in ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm",
                 "LeftHand", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightArm", "RightFoot"):
        assert name in htr.segments


@pytest.mark.parametrize("clip", CLIP_FILES, ids=lambda p: p.stem)
def test_validate_passes_clean_for_every_clip(clip, capsys):
    code = main(["validate", "--obj", str(ASSETS / f"{NAME}.obj"), "--weights", str(ASSETS / f"{NAME}_weights.xml"),
                 "--htr", str(clip)])
    out = capsys.readouterr().out
    assert code == 0 and "WARNING" not in out, out
    h = read_htr(clip)
    assert (h.rotation_order, h.units, h.degrees, h.fps) == ("ZYX", "mm", True, 30.0)
    assert h.num_frames / h.fps >= 0.6  # the run's cycle is the shortest: two strides in 2/3 s


@pytest.fixture(scope="module")
def guy():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the sample must load without a single warning
        return SkinnedGameObject.load(ASSETS / f"{NAME}.obj", ASSETS / f"{NAME}_weights.xml", CLIP_FILES)


def test_no_tearing_in_any_frame_of_any_clip(guy):
    bind = guy.bind_mesh.positions
    tri_v = guy.bind_mesh.corner_v[guy.bind_mesh.triangles]
    edges = np.unique(np.sort(np.concatenate([tri_v[:, [0, 1]], tri_v[:, [1, 2]], tri_v[:, [2, 0]]]), axis=1), axis=0)
    bind_len = np.linalg.norm(bind[edges[:, 0]] - bind[edges[:, 1]], axis=1)
    joints, weights = guy.binding.per_vertex()
    heaviest = joints[:, 0]
    bind_dist = np.linalg.norm(bind - guy.skeleton.bind_world[heaviest, :3, 3], axis=1)
    for c in range(len(guy.clips)):
        guy.animator.set_clip(c)
        for frame in range(guy.animator.current.num_frames):
            p = guy.pose_mesh(frame=frame).positions
            length = np.linalg.norm(p[edges[:, 0]] - p[edges[:, 1]], axis=1)
            assert (length <= 3 * bind_len + 1e-9).all(), (guy.animator.current.name, frame, (length / bind_len).max())
            joint_pos = guy.joint_world_matrices()[heaviest, :3, 3]
            dist = np.linalg.norm(p - joint_pos, axis=1)
            # 10% further at most; 6 mm of slack for the few vertices that sit within a centimetre of their joint
            # (the crotch, on the Hips joint, follows a thigh swung 60 degrees by a quarter)
            assert (dist <= 1.1 * bind_dist + 0.6).all(), (guy.animator.current.name, frame)
    guy.animator.set_clip(0)


def test_walk_loops(guy):
    clip = next(c for c in guy.clips if c.name.endswith("walk"))
    last, first = clip.rotations[-1], clip.rotations[0]
    conj = first * np.array([-1, -1, -1, 1])
    delta = quat_multiply(conj, last)
    angle = np.degrees(2 * np.arccos(np.clip(np.abs(delta[:, 3]), 0, 1)))
    steps = [quat_multiply(clip.rotations[f] * np.array([-1, -1, -1, 1]), clip.rotations[f + 1])
             for f in range(clip.num_frames - 1)]
    largest_step = max(np.degrees(2 * np.arccos(np.clip(np.abs(s[:, 3]), 0, 1))).max() for s in steps)
    assert angle.max() <= largest_step + 1e-9  # last to first frame: no bigger than any other step of the cycle
    assert largest_step < 25.0  # (a swinging shin turns fastest: about 20 degrees a frame)
    skeleton, again = AnimationClip.load(ASSETS / f"{NAME}_walk.htr")
    assert isinstance(skeleton, Skeleton) and again.num_frames == clip.num_frames
