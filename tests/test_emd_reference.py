"""The approximate EMD and its lower bound against naive re-implementations of what the docstrings
say, and the exact solver's limits."""

import itertools

import numpy as np
import pytest

import scarp.metrics.emd as emd
from scarp.errors import ScarpError


def _naive_assignment(x, y):
    """Exact matching by trying every bijection (tiny clouds only)."""
    cost = np.linalg.norm(x[:, None] - y[None], axis=-1)
    best = min(itertools.permutations(range(len(x))), key=lambda p: cost[np.arange(len(x)), list(p)].sum())
    return np.array(best)


def _naive_bisection(x, y, leaf):
    """Split both clouds at once into equal-count halves along their joint widest axis (stable sorts),
    until a part has at most ``leaf`` points; match each part exactly."""
    out = np.empty(len(x), dtype=int)

    def split(ix, iy):
        if len(ix) <= leaf:
            out[ix] = iy[_naive_assignment(x[ix], y[iy])]
            return
        both = np.vstack([x[ix], y[iy]])
        axis = int(np.argmax(np.ptp(both, axis=0)))
        ox = ix[np.argsort(x[ix, axis], kind="stable")]
        oy = iy[np.argsort(y[iy, axis], kind="stable")]
        half = len(ix) // 2
        split(ox[:half], oy[:half])
        split(ox[half:], oy[half:])

    split(np.arange(len(x)), np.arange(len(y)))
    return out


@pytest.mark.parametrize("n, leaf", [(13, 2), (24, 3), (24, 6), (7, 7)])
def test_the_approximate_bijection_is_the_naive_bisections(rng, n, leaf):
    # Anisotropic clouds, so that the widest axis changes from split to split.
    x = rng.normal(size=(n, 3)) * [3.0, 1.0, 0.3]
    y = rng.normal(size=(n, 3)) * [0.5, 2.0, 1.0] + 0.2
    result = emd.earth_movers_distance(x, y, approximate=True, leaf_size=leaf)
    expected = _naive_bisection(x, y, max(2, leaf))
    assert np.array_equal(result.assignment, expected)
    assert result.value == pytest.approx(np.linalg.norm(x - y[expected], axis=1).mean(), rel=1e-12)
    assert result.upper == result.value and not result.exact


def test_a_leaf_of_one_is_taken_as_two(rng):
    x, y = rng.normal(size=(9, 3)), rng.normal(size=(9, 3))
    one = emd.earth_movers_distance(x, y, approximate=True, leaf_size=1)
    assert np.array_equal(one.assignment, _naive_bisection(x, y, 2))


def test_the_default_leaf_is_1024(rng):
    # 1,024 points are solved whole, exactly; 1,025 are split once, which costs a little.
    x, y = rng.normal(size=(1025, 3)), rng.normal(size=(1025, 3))
    whole = emd.earth_movers_distance(x[:1024], y[:1024], approximate=True)
    assert whole.value == pytest.approx(emd.earth_movers_distance(x[:1024], y[:1024]).value, rel=1e-12)
    split = emd.earth_movers_distance(x, y, approximate=True)
    assert split.value > emd.earth_movers_distance(x, y).value * (1 + 1e-6)


def _naive_lower_bound(x, y, directions, seed):
    rng = np.random.default_rng(seed)
    units = rng.normal(size=(directions, 3))
    units = np.vstack([np.eye(3), units / np.linalg.norm(units, axis=1, keepdims=True)])
    sliced = max(np.abs(np.sort(x @ u) - np.sort(y @ u)).mean() for u in units)
    cost = np.linalg.norm(x[:, None] - y[None], axis=-1)
    return max(cost.min(axis=1).mean(), cost.min(axis=0).mean(), sliced,
               np.linalg.norm(x.mean(axis=0) - y.mean(axis=0)))


@pytest.mark.parametrize("spread, shift", [(1.0, 0.0), (3.0, 0.0), (1.0, 2.0), (0.2, 0.0)])
def test_lower_bound_against_naive(rng, spread, shift):
    x = rng.normal(size=(60, 3))
    y = rng.normal(size=(60, 3)) * spread + shift
    for seed in (0, 5):
        assert emd.emd_lower_bound(x, y, seed=seed) == pytest.approx(_naive_lower_bound(x, y, 64, seed), rel=1e-12)
    assert emd.emd_lower_bound(x, y, directions=3, seed=2) == pytest.approx(_naive_lower_bound(x, y, 3, 2), rel=1e-12)


def test_the_sliced_term_and_its_seed_reach_the_result(rng):
    # Both on one diagonal line, with the same centroid but different densities along it: the
    # nearest-neighbour and centroid terms are near 0, and the sliced term is largest along a drawn
    # direction close to the line, so it depends on the seed.
    line = np.ones(3) / np.sqrt(3)
    x = rng.uniform(0, 1, size=(300, 1)) * line
    y = (1 - np.cos(np.pi * rng.uniform(0, 1, size=(300, 1)))) / 2 * line
    bounds = {seed: emd.emd_lower_bound(x, y, seed=seed) for seed in (0, 1)}
    assert bounds[0] != bounds[1]
    assert emd.emd_lower_bound(x, y) == bounds[0]
    approx = emd.earth_movers_distance(x, y, approximate=True, leaf_size=8, seed=1)
    assert approx.lower == pytest.approx(min(approx.value, bounds[1]), rel=1e-12)
    assert emd.earth_movers_distance(x, y, approximate=True, leaf_size=8).lower == \
        pytest.approx(min(approx.value, bounds[0]), rel=1e-12)


def test_float32_clouds_are_measured_in_float64(rng):
    x, y = rng.normal(size=(40, 3)).astype(np.float32), rng.normal(size=(40, 3)).astype(np.float32)
    for approximate in (False, True):
        low = emd.earth_movers_distance(x, y, approximate=approximate, leaf_size=8)
        high = emd.earth_movers_distance(x.astype(np.float64), y.astype(np.float64), approximate=approximate,
                                         leaf_size=8)
        assert low.value == high.value and low.lower == high.lower


def test_exact_emd_above_the_limit_says_what_it_would_need(monkeypatch, rng):
    x = np.zeros((emd.EXACT_LIMIT + 1, 3))
    with pytest.raises(ScarpError, match=r"^exact EMD for 16385 points needs 2\.0 GiB; use the approximate "
                                         r"mode \(--approx\) above 16384 points$"):
        emd.earth_movers_distance(x, x)
    monkeypatch.setattr(emd, "EXACT_LIMIT", 5)
    small = rng.normal(size=(5, 3))
    assert emd.earth_movers_distance(small, small[::-1]).exact  # at the limit: still exact
    with pytest.raises(ScarpError, match=r"^exact EMD for 6 points needs 0\.0 GiB"):
        emd.earth_movers_distance(rng.normal(size=(6, 3)), rng.normal(size=(6, 3)))
    with pytest.raises(ScarpError, match=r"^exact EMD needs clouds of equal size, got 5 and 6 points; "
                                         r"resample one of them \(e\.g\. --sample N for meshes\)$"):
        emd.earth_movers_distance(small, rng.normal(size=(6, 3)))


def test_ties_are_split_in_their_order(rng):
    # Coordinates on a small grid tie often: the halves are those of a stable sort. Leaf matchings
    # of tied costs may differ, so the values are compared, not the bijections.
    for seed in range(4):
        grid = np.random.default_rng(seed)
        x = grid.integers(0, 3, (40, 3)).astype(float) * [3.0, 1.0, 0.3]
        y = grid.integers(0, 3, (40, 3)).astype(float)
        value = emd.earth_movers_distance(x, y, approximate=True, leaf_size=3).value
        expected = _naive_bisection(x, y, 3)
        assert value == pytest.approx(np.linalg.norm(x - y[expected], axis=1).mean(), rel=1e-12)


def test_the_lower_bound_draws_64_directions_by_default(rng):
    # The diagonal clouds of the test above, where the sliced term decides, and a seed (found by
    # search) whose 65th direction would raise the bound.
    line = np.ones(3) / np.sqrt(3)
    x = rng.uniform(0, 1, size=(300, 1)) * line
    y = (1 - np.cos(np.pi * rng.uniform(0, 1, size=(300, 1)))) / 2 * line
    assert _naive_lower_bound(x, y, 64, 3) != _naive_lower_bound(x, y, 65, 3)
    assert emd.emd_lower_bound(x, y, seed=3) == pytest.approx(_naive_lower_bound(x, y, 64, 3), rel=1e-12)
