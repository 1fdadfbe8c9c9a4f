import warnings

import numpy as np
import pytest

from engine.animation import AnimationClip, Playback, Skeleton
from engine.maths import euler_to_quat, quat_to_matrix, slerp
from engine.skinning import SkinnedGameObject
from tests.conftest import two_joint_rig


def character(frames=None, **kw):
    mesh, weights, htr = two_joint_rig(frames, **kw)
    root = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr, "t")])
    return root, mesh


def bent(rz=90.0, rx=0.0):
    frames = np.zeros((2, 3, 7))
    frames[..., 6] = 1
    frames[1, 1, 5] = rz  # Upper turns about z at frame 1
    frames[1, 1, 3] = rx
    return frames


@pytest.mark.parametrize("path", ["tree", "palette"])
def test_bind_pose_reproduces_the_bind_mesh(path):
    root, mesh = character(bent())
    root.skinning_path = path
    skinned = root.pose_mesh(frame=0)
    np.testing.assert_allclose(skinned.positions, mesh.positions, atol=1e-5)
    np.testing.assert_allclose(skinned.normals, mesh.normals[mesh.corners[:, 2]], atol=1e-6)


@pytest.mark.parametrize("path", ["tree", "palette"])
def test_quarter_turn_moves_full_and_half_weighted_vertices(path):
    root, mesh = character(bent())
    root.skinning_path = path
    skinned = root.pose_mesh(frame=1)
    p = mesh.positions
    y = p[:, 1] / 20.0
    pivot = np.array([0.0, 10.0, 0.0])
    turned = (p - pivot) @ quat_to_matrix(euler_to_quat([0, 0, 90])).T + pivot
    full_upper, full_lower, half = y > 0.6, y < 0.4, (y >= 0.4) & (y <= 0.6)
    np.testing.assert_allclose(skinned.positions[full_upper], turned[full_upper], atol=1e-9)
    np.testing.assert_allclose(skinned.positions[full_lower], p[full_lower], atol=1e-9)
    np.testing.assert_allclose(skinned.positions[half], (turned[half] + p[half]) / 2, atol=1e-9)
    # normals: rotated, unit length, never translated
    corner_y = y[mesh.corner_v]
    n_bind = mesh.normals[mesh.corners[:, 2]]
    np.testing.assert_allclose(np.linalg.norm(skinned.normals, axis=1), 1.0, atol=1e-12)
    rot = quat_to_matrix(euler_to_quat([0, 0, 90]))
    np.testing.assert_allclose(skinned.normals[corner_y > 0.6], n_bind[corner_y > 0.6] @ rot.T, atol=1e-9)


def test_normals_ignore_joint_scale():
    frames = bent(rz=30)
    frames[1, 1, 6] = 2.5  # Upper scaled at frame 1
    root, mesh = character(frames)
    skinned = root.pose_mesh(frame=1)
    rot = quat_to_matrix(euler_to_quat([0, 0, 30]))
    upper = (mesh.positions[mesh.corner_v, 1] / 20.0) > 0.6
    np.testing.assert_allclose(skinned.normals[upper], mesh.normals[mesh.corners[upper, 2]] @ rot.T, atol=1e-9)


@pytest.mark.parametrize("path", ["tree", "palette"])
def test_moving_the_root_moves_every_vertex_rigidly(path):
    root, _ = character(bent())
    root.skinning_path = path
    before = root.pose_mesh(frame=1).positions.copy()
    d = np.array([3.0, -2.0, 7.5])
    root.position = d
    after = root.pose_mesh(frame=1).positions
    np.testing.assert_allclose(after - before, np.tile(d, (len(before), 1)), atol=1e-9)
    root.rotation = euler_to_quat([0, 90, 0])
    turned = root.pose_mesh(frame=1).positions
    np.testing.assert_allclose(turned - d, before @ quat_to_matrix(euler_to_quat([0, 90, 0])).T, atol=1e-9)


def test_tree_and_palette_paths_agree_on_a_mixed_pose():
    frames = bent(rz=50, rx=-35)
    frames[0, 2, 3:6] = [10, 20, 30]
    frames[0, 2, :3] = [5, 0, -5]
    root, _ = character(frames)
    tree = root.pose_mesh(seconds=0.04).positions.copy(), root.skinned_mesh.normals.copy()
    root.skinning_path = "palette"
    palette = root.pose_mesh(seconds=0.04).positions, root.skinned_mesh.normals
    # float32 in the per-frame path: agreement to float32 precision on a 20-unit bar
    np.testing.assert_allclose(palette[0], tree[0], atol=2e-6)
    np.testing.assert_allclose(palette[1], tree[1], atol=2e-6)


def test_interpolated_playback_halfway_is_the_slerp():
    root, _ = character(bent(rz=90, rx=40))
    root.pose_mesh(seconds=0.5 / 30)  # halfway between frame 0 and frame 1 at 30 fps
    upper = root.find("Upper")
    clip = root.animator.current
    expected = slerp(clip.rotations[0, 1], clip.rotations[1, 1], 0.5)
    np.testing.assert_allclose(quat_to_matrix(upper.rotation), quat_to_matrix(expected), atol=1e-12)


def test_draw_visits_each_joint_once_and_hands_the_mesh_over_once():
    root, _ = character(bent())
    handed = []
    root.mesh_listeners.append(lambda arrays: handed.append(arrays))
    calls = {"n": 0}
    for joint in root.joints:
        original = joint.add_skinning_terms

        def counted(original=original):
            calls["n"] += 1
            original()
        joint.add_skinning_terms = counted
    for frame in range(3):
        root.update(1 / 30)
        root.draw()
        assert calls["n"] == len(root.joints) * (frame + 1)
        assert len(handed) == frame + 1
        assert root.stats["joint_visits"] == len(root.joints)
    assert handed[0] is root.vertices  # the interleaved float32 array that is uploaded, handed over as it is
    assert handed[0].dtype == np.float32 and handed[0].shape == (len(root.bind_mesh.corners), 8)


def test_playback_is_frame_rate_independent_and_has_a_lab_mode():
    a, b = Playback(10, 30.0), Playback(10, 30.0)
    for _ in range(60):
        a.advance(1 / 120)
    for _ in range(15):
        b.advance(1 / 30)
    assert a.time == pytest.approx(b.time) and a.frame == b.frame == 5
    a.playing = False
    a.step(1)
    assert a.frame == 6
    a.step(-7)
    assert a.frame == 9  # wraps when looping
    a.speed = 2.0
    a.playing = True
    a.seek_frame(0)
    a.advance(1 / 30)
    assert a.frame == 2
    lab = Playback(10, 30.0, mode="lab")
    for dt in (0.5, 0.001, 1.0):  # one frame per update, whatever dt is
        lab.advance(dt)
    assert lab.frame == 3 and lab.frame_position == 3.0
    once = Playback(10, 30.0, loop=False)
    once.advance(5.0)
    assert once.frame == 9


def test_weights_policy_normalises_and_keeps_unweighted_vertices_in_place():
    mesh, weights, htr = two_joint_rig(bent())
    weights.joints[0].weights = weights.joints[0].weights * 0.5  # lower vertices sum to 0.5 now
    lost = weights.joints[0].indices[:4]
    keep = ~np.isin(weights.joints[0].indices, lost)
    weights.joints[0].indices, weights.joints[0].weights = weights.joints[0].indices[keep], weights.joints[0].weights[keep]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        root = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)])
    message = " ".join(str(w.message) for w in caught)
    assert "not summing to 1 (normalised)" in message and "4 vertices have no weight" in message
    root.position = (1.0, 0.0, 0.0)
    skinned = root.pose_mesh(frame=1)
    np.testing.assert_allclose(skinned.positions[lost], mesh.positions[lost] + [1, 0, 0])
    sums = np.asarray(root.binding.matrix.sum(axis=1)).ravel()
    assert np.allclose(sums[sums > 0], 1.0)


def test_lab_files_load_with_a_matching_skeleton(lab):
    # the lab ships no OBJ for guy_weights.xml: its own shape points serve as the bind mesh
    from engine.formats import read_htr, read_weights
    from engine.formats.obj import OBJMesh
    w = read_weights(lab / "guy_weights.xml")
    n = len(w.points)
    mesh = OBJMesh(w.points, np.zeros((0, 2)), np.zeros((0, 3)), np.stack([np.arange(n), -np.ones(n, int),
                   -np.ones(n, int)], 1), np.arange(n - n % 3).reshape(-1, 3))
    htr = read_htr(lab / "jab.HTR")
    root = SkinnedGameObject.from_data(mesh, w, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)])
    assert len(root.joints) == 41 and root.joints[0].name == "Hips"
    first = root.pose_mesh(frame=0).positions.copy()
    assert np.isfinite(first).all()
    assert not np.allclose(root.pose_mesh(frame=50).positions, first)


def test_gpu_influences_keep_the_four_heaviest_and_send_unweighted_vertices_to_the_root_slot():
    mesh, weights, htr = two_joint_rig(bent())
    lost = weights.joints[0].indices[:4]
    keep = ~np.isin(weights.joints[0].indices, lost)
    weights.joints[0].indices, weights.joints[0].weights = weights.joints[0].indices[keep], weights.joints[0].weights[keep]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        root = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)])
    joints, w = root.data.top_influences(4)
    assert joints.shape == w.shape == (len(mesh.corners), 4)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-6)
    rest = np.isin(mesh.corner_v, lost)
    assert (joints[rest, 0] == len(root.joints)).all() and (w[rest, 0] == 1).all()
    root.skinning_path = "gpu"
    root.pose_mesh(frame=1)
    palette = root.gpu_palette
    assert palette.shape == (3, 4, 4)
    np.testing.assert_allclose(palette[-1], root.world_matrix)
    np.testing.assert_allclose(palette[:2], root.joint_world_matrices() @ root.skeleton.inverse_bind)


def test_a_clip_from_another_skeleton_is_refused_with_a_clear_error():
    from engine.errors import MismatchError
    mesh, weights, htr = two_joint_rig(bent())
    other = AnimationClip.from_htr(htr, "other")
    other.joint_names = ["Lower", "Elbow"]
    with pytest.raises(MismatchError, match="clip 'other' has no track for joint 'Upper'"):
        SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr), other])


def test_switching_clips_crossfades_smoothly():
    mesh, weights, htr = two_joint_rig(bent(rz=0))  # every frame: Upper straight
    other = two_joint_rig(bent(rz=0))[2]
    other.frames[1, :, 5] = 80  # every frame: Upper turned 80 degrees
    first, second = AnimationClip.from_htr(htr, "still"), AnimationClip.from_htr(other, "bent")
    root = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [first, second])
    root.animator.set_clip(1, fade=0.5)
    upper = root.find("Upper")
    np.testing.assert_allclose(quat_to_matrix(upper.rotation), np.eye(3), atol=1e-12)  # starts at the old pose
    root.update(0.25)
    expected = slerp(first.rotations[0, 1], second.rotations[0, 1], 0.5)  # smoothstep(0.5) = 0.5
    np.testing.assert_allclose(quat_to_matrix(upper.rotation), quat_to_matrix(expected), atol=1e-12)
    root.update(0.25)
    np.testing.assert_allclose(quat_to_matrix(upper.rotation), quat_to_matrix(second.rotations[0, 1]), atol=1e-12)
    root.animator.set_clip(0)  # without a fade the switch is immediate
    np.testing.assert_allclose(quat_to_matrix(upper.rotation), np.eye(3), atol=1e-12)


@pytest.mark.parametrize("path", ["tree", "palette", "gpu"])
def test_objects_attached_to_the_character_are_drawn_on_every_path(path):
    from engine.scene import Component, GameObject

    class Count(Component):
        draws = 0

        def draw(self):
            self.draws += 1

    root, _ = character(bent())
    prop = root.add_child(GameObject("prop"))
    counter = prop.add_component(Count())
    root.skinning_path = path
    root.draw()
    assert counter.draws == 1
    assert root.stats["mesh_handoffs"] == (0 if path == "gpu" else 1)  # the shader path hands no mesh over


def test_the_labs_skinning_matrix_takes_the_bind_pose_to_the_world_pose():
    """``T_j^W · (T_j^Bind)^-1``: a point of the bind mesh, as the joint's bind frame holds it, goes to where the joint's
    world frame holds it; the bind pose itself gives the identity."""
    from engine.maths import compose
    from engine.skinning.equation import skinning_matrix
    rng = np.random.default_rng(11)
    for _ in range(5):
        world = compose(rng.normal(0, 20, 3), euler_to_quat(rng.uniform(-180, 180, 3), "ZYX"), 1.0)
        bind = compose(rng.normal(0, 20, 3), euler_to_quat(rng.uniform(-180, 180, 3), "ZYX"), 1.0)
        local = np.append(rng.normal(0, 5, 3), 1.0)  # a point in the joint's own frame
        np.testing.assert_allclose(skinning_matrix(world, bind) @ (bind @ local), world @ local, atol=1e-9)
        np.testing.assert_allclose(skinning_matrix(bind, bind), np.eye(4), atol=1e-9)
