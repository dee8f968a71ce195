"""Every metric against a naive O(N·M) numpy reference, in float64."""

import itertools

import numpy as np
import pytest

from scarp.errors import ScarpError
from scarp.metrics import (
    chamfer_distance,
    density_aware_chamfer,
    earth_movers_distance,
    emd_lower_bound,
    fscore,
    hausdorff_distance,
    minimum_matching_distance,
    pair_metrics,
)

RTOL = 1e-6


def naive_distances(x, y):
    return np.sqrt(((x[:, None, :] - y[None, :, :]) ** 2).sum(-1))


def naive_nn(x, y):
    d = naive_distances(x, y)
    return d.min(1), d.argmin(1), d.min(0), d.argmin(0)


def naive_dcd(x, y, alpha, n_lambda):
    dxy, ixy, dyx, iyx = naive_nn(x, y)

    def term(dist, idx, n_query, n_target):
        total = 0.0
        for k in range(len(dist)):
            count = sum(1 for j in idx if j == idx[k])
            total += 1 - np.exp(-alpha * dist[k] ** 2) * (n_query / n_target) / count ** n_lambda
        return total / len(dist)

    return (term(dxy, ixy, len(x), len(y)) + term(dyx, iyx, len(y), len(x))) / 2


@pytest.fixture(params=[(64, 64), (50, 80), (97, 31)], ids=lambda p: f"{p[0]}x{p[1]}")
def clouds(request, rng):
    n, m = request.param
    return rng.normal(size=(n, 3)), rng.normal(size=(m, 3)) * 0.5 + 0.1


def test_chamfer_l2(clouds):
    x, y = clouds
    dxy, _, dyx, _ = naive_nn(x, y)
    np.testing.assert_allclose(chamfer_distance(x, y), (dxy ** 2).mean() + (dyx ** 2).mean(), rtol=RTOL)


def test_chamfer_l1(clouds):
    x, y = clouds
    dxy, _, dyx, _ = naive_nn(x, y)
    np.testing.assert_allclose(chamfer_distance(x, y, norm=1), (dxy.mean() + dyx.mean()) / 2, rtol=RTOL)


@pytest.mark.parametrize("norm", [1, 2])
def test_chamfer_one_sided(clouds, norm):
    x, y = clouds
    dxy, _, _, _ = naive_nn(x, y)
    np.testing.assert_allclose(chamfer_distance(x, y, norm=norm, one_sided=True), (dxy ** norm).mean(), rtol=RTOL)


@pytest.mark.parametrize("alpha,n_lambda", [(1000, 1), (10, 0.5), (1, 2)])
def test_dcd(clouds, alpha, n_lambda):
    x, y = clouds
    x, y = x * 0.05, y * 0.05  # a scale where exp(-alpha d²) is far from 0 and 1
    np.testing.assert_allclose(density_aware_chamfer(x, y, alpha=alpha, n_lambda=n_lambda),
                               naive_dcd(x, y, alpha, n_lambda), rtol=RTOL)


def test_dcd_identical_clouds_is_zero(rng):
    x = rng.normal(size=(40, 3))
    assert density_aware_chamfer(x, x.copy()) == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("threshold", [0.05, 0.3, 1.0])
def test_fscore(clouds, threshold):
    x, y = clouds
    dxy, _, dyx, _ = naive_nn(x, y)
    p, r = (dxy < threshold).mean(), (dyx < threshold).mean()
    expected = 0.0 if p + r == 0 else 2 * p * r / (p + r)
    np.testing.assert_allclose(fscore(x, y, threshold=threshold), expected, rtol=RTOL)


def test_fscore_rejects_nonpositive_threshold(clouds):
    with pytest.raises(ScarpError, match="positive"):
        fscore(*clouds, threshold=0)


def test_hausdorff(clouds):
    x, y = clouds
    d = naive_distances(x, y)
    np.testing.assert_allclose(hausdorff_distance(x, y), max(d.min(1).max(), d.min(0).max()), rtol=RTOL)
    np.testing.assert_allclose(hausdorff_distance(x, y, one_sided=True), d.min(1).max(), rtol=RTOL)


def test_emd_matches_brute_force_over_all_bijections(rng):
    x, y = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    d = naive_distances(x, y)
    best = min(d[np.arange(7), list(p)].mean() for p in itertools.permutations(range(7)))
    result = earth_movers_distance(x, y)
    assert result.exact
    np.testing.assert_allclose(result.value, best, rtol=RTOL)
    assert sorted(result.assignment) == list(range(7))


def test_emd_of_a_permutation_is_zero(rng):
    x = rng.normal(size=(300, 3))
    assert earth_movers_distance(x, x[rng.permutation(300)]).value == pytest.approx(0, abs=1e-12)


def test_emd_unequal_sizes_is_an_error(rng):
    with pytest.raises(ScarpError, match="equal size"):
        earth_movers_distance(rng.normal(size=(10, 3)), rng.normal(size=(11, 3)))


@pytest.mark.parametrize("leaf", [8, 64])
def test_approximate_emd_brackets_the_exact_value(rng, leaf):
    x, y = rng.normal(size=(500, 3)), rng.normal(size=(500, 3)) + 0.2
    exact = earth_movers_distance(x, y).value
    approx = earth_movers_distance(x, y, approximate=True, leaf_size=leaf)
    assert not approx.exact
    assert approx.lower <= exact + 1e-12 <= approx.upper + 2e-12
    assert approx.value == approx.upper
    d = naive_distances(x, y)
    np.testing.assert_allclose(approx.value, d[np.arange(500), approx.assignment].mean(), rtol=RTOL)
    assert sorted(approx.assignment) == list(range(500))


def test_emd_lower_bound_holds(rng):
    for shift in (0.0, 0.5, 3.0):
        x, y = rng.normal(size=(200, 3)), rng.normal(size=(200, 3)) + shift
        assert emd_lower_bound(x, y) <= earth_movers_distance(x, y).value + 1e-12


def test_mmd(rng):
    generated = [rng.normal(size=(30, 3)) for _ in range(4)]
    reference = [rng.normal(size=(30, 3)) + 0.3 for _ in range(3)]

    def cd(a, b):
        dab, _, dba, _ = naive_nn(a, b)
        return (dab ** 2).mean() + (dba ** 2).mean()

    expected = np.mean([min(cd(g, r) for g in generated) for r in reference])
    np.testing.assert_allclose(minimum_matching_distance(generated, reference), expected, rtol=RTOL)
    emd = np.mean([min(earth_movers_distance(g, r).value for g in generated) for r in reference])
    np.testing.assert_allclose(minimum_matching_distance(generated, reference, metric="emd"), emd, rtol=RTOL)


def test_mmd_of_a_set_with_itself_is_zero(rng):
    shapes = [rng.normal(size=(20, 3)) for _ in range(3)]
    assert minimum_matching_distance(shapes, shapes) == pytest.approx(0, abs=1e-12)


def test_pair_metrics_agrees_with_the_single_functions(clouds):
    x, y = clouds
    row = pair_metrics(x, y)
    assert row["cd_l2"] == pytest.approx(chamfer_distance(x, y), rel=RTOL)
    assert row["cd_l1"] == pytest.approx(chamfer_distance(x, y, norm=1), rel=RTOL)
    assert row["dcd"] == pytest.approx(density_aware_chamfer(x, y), rel=RTOL)
    assert row["fscore"] == pytest.approx(fscore(x, y), rel=RTOL)
    assert row["hausdorff"] == pytest.approx(hausdorff_distance(x, y), rel=RTOL)
    if len(x) == len(y):
        assert row["emd"] == pytest.approx(earth_movers_distance(x, y).value, rel=RTOL)
    else:
        assert row["emd"] is None


def test_large_cloud_query_order_does_not_change_results(rng):
    # Queries run in KD-tree order; results must come back in input order.
    x, y = rng.normal(size=(5000, 3)), rng.normal(size=(300, 3))
    from scarp.metrics.neighbours import Neighbours

    nb = Neighbours.between(x, y)
    d = naive_distances(x, y)
    np.testing.assert_allclose(nb.xy, d.min(1), rtol=RTOL)
    np.testing.assert_array_equal(nb.xy_index, d.argmin(1))
    np.testing.assert_array_equal(nb.yx_index, d.argmin(0))


@pytest.mark.parametrize("workers", [1, 2, -1])
@pytest.mark.parametrize("sizes", [(400, 57), (57, 400)])
def test_neighbours_on_one_thread_and_many_match_the_naive_reference(rng, workers, sizes):
    from scarp.metrics.neighbours import Neighbours

    x, y = rng.normal(size=(sizes[0], 3)), rng.normal(size=(sizes[1], 3)) * 0.7 + 0.2
    nb = Neighbours.between(x, y, workers=workers)
    dxy, ixy, dyx, iyx = naive_nn(x, y)
    np.testing.assert_allclose(nb.xy, dxy, rtol=RTOL)
    np.testing.assert_allclose(nb.yx, dyx, rtol=RTOL)
    np.testing.assert_array_equal(nb.xy_index, ixy)
    np.testing.assert_array_equal(nb.yx_index, iyx)


def test_emd_lower_bound_is_a_real_bound_not_zero(rng):
    # Shifted clouds: every point moves at least about the shift less the clouds' spread, so a bound
    # of 0 (or any bound far below the exact value) would be wrong in kind.
    x = rng.normal(size=(200, 3)) * 0.05
    y = x[rng.permutation(200)] + np.array([1.0, 0.0, 0.0])
    exact = earth_movers_distance(x, y).value
    lower = emd_lower_bound(x, y)
    assert lower <= exact + 1e-12
    assert lower > 0.8 * exact


def test_fscore_counts_exactly_tau_as_a_miss_in_each_direction():
    # One pair 0.5 apart (exact in binary) and one pair that coincides: P = R = 1/2 at tau = 0.5;
    # counting the pair at tau as a hit in either direction alone would give 2/3.
    x = np.array([[0.0, 0, 0], [5.0, 0, 0]])
    y = np.array([[0.5, 0, 0], [5.0, 0, 0]])
    assert fscore(x, y, threshold=0.5) == 0.5
    assert fscore(x[:1], y, threshold=0.5) == 0.0


def test_the_defaults_of_the_metrics_from_neighbours(rng):
    from scarp.metrics.chamfer import dcd_from, fscore_from, hausdorff_from
    from scarp.metrics.neighbours import Neighbours

    # Distances spread over 0–0.1, so that a tau of 0.01 splits them; y reaches further than x.
    x = 0.02 * rng.normal(size=(60, 3))
    y = np.vstack([0.02 * rng.normal(size=(40, 3)), [[0.3, 0, 0]]])
    nb = Neighbours.between(x, y)
    assert fscore_from(nb) == fscore_from(nb, threshold=0.01) != fscore_from(nb, threshold=1.01)
    assert fscore(x, y) == fscore_from(nb, threshold=0.01)
    assert hausdorff_from(nb) == hausdorff_from(nb, one_sided=False) > hausdorff_from(nb, one_sided=True)
    assert hausdorff_distance(x, y) == hausdorff_from(nb, one_sided=False)
    assert dcd_from(nb) == dcd_from(nb, alpha=1000.0, n_lambda=1.0) != dcd_from(nb, n_lambda=2.0)
