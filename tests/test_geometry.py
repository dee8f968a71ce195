"""Pose helpers against their defining formulas, and ICP against a naive reference, in float64."""

import numpy as np

from scarp.geometry import apply_pose, invert_pose, pose_matrix, random_rotation


def test_random_rotation_is_proper(rng):
    for _ in range(20):
        r = random_rotation(rng)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) > 0


def test_random_rotation_is_uniform(rng):
    # Under the Haar measure each column is uniform on the sphere, so its z has mean 0 and variance 1/3.
    z = np.array([random_rotation(rng)[2, 0] for _ in range(4000)])
    assert abs(z.mean()) < 0.05 and abs(z.var() - 1 / 3) < 0.03


def test_apply_and_invert_pose(rng):
    q = rng.normal(size=(40, 3))
    r, t, s = random_rotation(rng), rng.normal(size=3), 2.5
    x = apply_pose(q, r, t, s)
    np.testing.assert_allclose(x, np.array([s * r @ p + t for p in q]), atol=1e-12)
    np.testing.assert_allclose(invert_pose(x, r, t, s), q, atol=1e-12)
    homogeneous = np.c_[q, np.ones(len(q))] @ pose_matrix(r, t, s).T
    np.testing.assert_allclose(homogeneous[:, :3], x, atol=1e-12)


def _naive_icp(source, target, max_distance, iterations):
    """Reference ICP: brute-force nearest neighbours and an SVD Kabsch step, no early stop."""
    rotation, translation = np.eye(3), np.zeros(3)
    for _ in range(iterations):
        moved = source @ rotation.T + translation
        distance = np.linalg.norm(moved[:, None] - target[None], axis=-1)
        nearest = distance.argmin(axis=1)
        keep = distance[np.arange(len(source)), nearest] <= max_distance
        a, b = source[keep], target[nearest[keep]]
        a0, b0 = a - a.mean(axis=0), b - b.mean(axis=0)
        u, _, vt = np.linalg.svd(b0.T @ a0)
        d = np.sign(np.linalg.det(u @ vt))
        rotation = u @ np.diag([1.0, 1.0, d]) @ vt
        translation = b.mean(axis=0) - a.mean(axis=0) @ rotation.T
    return rotation, translation


def test_icp_matches_a_naive_reference_and_recovers_a_known_motion():
    from scipy.spatial.transform import Rotation

    from scarp.geometry import icp

    rng = np.random.default_rng(3)
    target = rng.normal(size=(400, 3)) * [1.0, 0.7, 0.4]
    truth = Rotation.from_rotvec([0.08, -0.05, 0.1]).as_matrix()
    offset = np.array([0.05, -0.02, 0.03])
    # The source is part of the target, moved away by the inverse of (truth, offset).
    source = (target[:250] - offset) @ truth
    rotation, translation = icp(source, target, max_distance=0.5, iterations=60, tolerance=0.0)
    reference = _naive_icp(source, target, 0.5, 60)
    np.testing.assert_allclose(rotation, reference[0], atol=1e-9)
    np.testing.assert_allclose(translation, reference[1], atol=1e-9)
    np.testing.assert_allclose(rotation, truth, atol=1e-9)
    np.testing.assert_allclose(translation, offset, atol=1e-9)


def test_align_to_observed_moves_the_completion_onto_the_observation():
    from scipy.spatial.transform import Rotation

    from scarp.geometry import align_to_observed

    rng = np.random.default_rng(4)
    surface = rng.normal(size=(500, 3)) * [1.0, 0.6, 0.3]
    observed = surface[:200]
    error = Rotation.from_rotvec([0.0, 0.1, -0.06]).as_matrix()
    completion = surface @ error.T + [0.04, 0.0, -0.03]
    fix, shift = align_to_observed(completion, observed, reach=0.5, iterations=60)
    np.testing.assert_allclose(completion @ fix.T + shift, surface, atol=1e-8)
    assert np.allclose(fix @ fix.T, np.eye(3)) and np.linalg.det(fix) > 0


def test_icp_without_pairs_in_reach_is_the_identity():
    from scarp.geometry import icp

    rotation, translation = icp(np.zeros((5, 3)), np.full((5, 3), 10.0), max_distance=1.0)
    assert np.array_equal(rotation, np.eye(3)) and np.array_equal(translation, np.zeros(3))


def test_the_flipped_start_recovers_the_other_front():
    from conftest import REPO
    from scarp.geometry import align_to_observed
    from scarp.geometry.registration import half_turn
    from scarp.io import read_points

    full = read_points(REPO / "examples" / "mug_full.ply").points.astype(np.float64)
    observed = read_points(REPO / "examples" / "mug_partial.ply").points.astype(np.float64)
    centre = full.mean(axis=0)
    up = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])
    rotation, shift = half_turn(up, centre)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rotation @ up, up, atol=1e-12)
    np.testing.assert_allclose(centre @ rotation.T + shift, centre, atol=1e-12)
    # A completion with the wrong front: the flipped start undoes the half turn, a plain ICP cannot.
    wrong = full @ rotation.T + shift
    fix, move = align_to_observed(wrong, observed, flip=(up, centre))
    plain = align_to_observed(wrong, observed)
    error = np.abs(wrong @ fix.T + move - full).max()
    assert error < 0.05 * np.abs(full - centre).max()
    assert np.abs(wrong @ plain[0].T + plain[1] - full).max() > 10 * error


def test_the_default_scale_is_one(rng):
    points, rotation, translation = rng.normal(size=(5, 3)), random_rotation(rng), rng.normal(size=3)
    assert np.allclose(invert_pose(points, rotation, translation), (points - translation) @ rotation)
    assert np.allclose(apply_pose(points, rotation, translation), points @ rotation.T + translation)
    matrix = pose_matrix(rotation, translation)
    assert np.allclose(matrix[:3, :3], rotation) and np.allclose(matrix[:3, 3], translation)
    assert np.array_equal(matrix[3], [0, 0, 0, 1])
