"""Even thinning: against a naive greedy pass, its guarantees, and invariance to a similarity."""

import numpy as np
from scipy.spatial.transform import Rotation

from scarp.geometry.thinning import even_thinning


def naive_thinning(points, radius):
    kept, owner = [], np.full(len(points), -1)
    for i, p in enumerate(points):
        if owner[i] >= 0:
            continue
        kept.append(i)
        for j, q in enumerate(points):
            if owner[j] < 0 and np.linalg.norm(p - q) <= radius:
                owner[j] = i
    return np.array(kept), owner


def test_matches_a_naive_greedy_pass(rng):
    points = rng.normal(size=(600, 3))
    kept, owner = even_thinning(points, 100)
    spacing = np.median(np.sort(np.linalg.norm(points[:, None] - points[None], axis=-1), axis=1)[:, 1])
    naive_kept, naive_owner = naive_thinning(points, spacing * np.sqrt(2 * 600 / 100))
    np.testing.assert_array_equal(kept, naive_kept)
    np.testing.assert_array_equal(owner, naive_owner)


def test_a_dense_grid_becomes_an_even_sparse_one(rng):
    # A 200x200 grid of a unit square, jittered: about the target count, no two kept points close.
    u, v = np.meshgrid(np.linspace(0, 1, 200), np.linspace(0, 1, 200))
    points = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], axis=1) + rng.normal(scale=1e-4, size=(u.size, 3))
    kept, owner = even_thinning(points, 1024)
    assert 400 < len(kept) < 1600
    gaps = np.sort(np.linalg.norm(points[kept][:, None] - points[kept][None], axis=-1), axis=1)[:, 1]
    assert gaps.min() > 0.5 * np.median(gaps)          # no clumps, as a random subsample would have
    assert (owner[kept] == kept).all()
    assert np.linalg.norm(points - points[owner], axis=1).max() <= 2.5 * np.median(gaps)


def test_a_cloud_no_larger_than_the_target_is_kept_whole(rng):
    points = rng.normal(size=(300, 3))
    kept, owner = even_thinning(points, 300)
    np.testing.assert_array_equal(kept, np.arange(300))
    np.testing.assert_array_equal(owner, np.arange(300))


def test_invariant_to_rotating_moving_and_scaling_the_cloud(rng):
    points = rng.normal(size=(3000, 3)) * [1.0, 0.5, 0.1]
    rotation = Rotation.random(random_state=7).as_matrix()
    kept, owner = even_thinning(points, 256)
    moved_kept, moved_owner = even_thinning(0.01 * points @ rotation.T + [5.0, -3.0, 100.0], 256)
    np.testing.assert_array_equal(kept, moved_kept)
    assert (owner == moved_owner).mean() > 0.999     # ties at the radius may fall either way in float64


def test_a_cloud_of_mostly_repeated_points_is_kept_whole(rng):
    # More than half the points have a twin at distance 0, so the median spacing is 0 and no radius
    # can be formed: nothing is thinned.
    points = np.repeat(rng.normal(size=(40, 3)), 2, axis=0)
    kept, owner = even_thinning(points, 10)
    assert np.array_equal(kept, np.arange(80)) and np.array_equal(owner, np.arange(80))
