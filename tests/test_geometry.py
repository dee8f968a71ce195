"""Pose helpers against their defining formulas, in float64."""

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
