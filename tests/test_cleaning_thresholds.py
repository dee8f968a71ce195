"""The support-plane test and RANSAC on scenes built to sit exactly on each of their thresholds.

Each scene is a table (the plane's inliers) and an object standing on it, with one quantity at
its bound: the test must accept it there and reject it one step past. The counts are chosen so
that every share is exact in float64 (190 / 200 == 0.95, 0.02 * 500 == 10).
"""

import numpy as np
import pytest

from scarp.geometry.cleaning import _is_support, fit_plane, support_plane

DEFAULTS = dict(min_share=0.15, min_spread=1.2, one_side=0.95, min_beyond=0.3)
Z = np.array([0.0, 0.0, 1.0, 0.0])


def _basis(normal):
    """The in-plane axes that the sectors are counted from (documented in ``_is_support``'s code:
    u = n × x̂, or n × ŷ where n is nearly x̂)."""
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def _object(count=200, radius=0.1, below=0):
    """A column of ``count`` points over the unit disc of ``radius``, ``below`` of them under the plane
    (far under, so that the object's foot stays on the table)."""
    rng = np.random.default_rng(0)
    angle = rng.uniform(0, 2 * np.pi, count)
    height = np.linspace(0.05, 0.5, count)
    height[:below] = -0.3
    return np.c_[radius * np.cos(angle), radius * np.sin(angle), height]


def _table(per_sector, normal=(0.0, 0.0, 1.0), near=0):
    """Table points at the centres of the eight 45° sectors, ``per_sector[k]`` in sector k, 0.6–0.9
    from the object's axis, and ``near`` more inside the object's foot."""
    normal = np.asarray(normal, dtype=float)
    u, v = _basis(normal)
    rows = []
    for k, n in enumerate(per_sector):
        angle = -np.pi + (k + 0.5) * np.pi / 4
        reach = np.linspace(0.6, 0.9, n)[:, None]
        rows.append(reach * (np.cos(angle) * u + np.sin(angle) * v))
    rows.append(0.02 * np.linspace(-1, 1, near)[:, None] * u)
    return np.vstack(rows)


def _scene(per_sector, normal=(0.0, 0.0, 1.0), near=0, rest=None):
    """``points`` (N, 3), ``plane`` (4,) and ``inliers`` (N,) of a table under an object; the object
    is turned with the table so that it stands along ``normal``."""
    normal = np.asarray(normal, dtype=float)
    u, v = _basis(normal)
    rest = _object() if rest is None else rest
    lifted = rest[:, :1] * u + rest[:, 1:2] * v + rest[:, 2:] * normal
    table = _table(per_sector, normal, near)
    points = np.vstack([table, lifted])
    inliers = np.r_[np.ones(len(table), bool), np.zeros(len(lifted), bool)]
    return points, np.append(normal, 0.0), inliers


def _support(points, plane, inliers, **changes):
    return _is_support(points, plane, inliers, **{**DEFAULTS, **changes})


@pytest.mark.parametrize("normal", [(0, 0, 1.0), (1.0, 0, 0), (0, 1.0, 0), (0.6, 0.0, 0.8)])
def test_a_table_around_six_of_eight_sectors_is_a_support_and_five_is_not(normal):
    six = _scene([50, 50, 50, 0, 50, 50, 50, 0], normal)
    five = _scene([50, 50, 50, 0, 50, 50, 0, 0], normal)
    assert _support(*six)
    assert not _support(*five)


def test_a_sector_counts_from_two_per_cent_of_the_far_table_points():
    # 500 far points: a sixth sector of 10 (2 % exactly) counts, one of 9 does not.
    at = _scene([98, 98, 98, 98, 98, 10, 0, 0])
    below = _scene([98, 98, 98, 98, 99, 9, 0, 0])
    assert _support(*at)
    assert not _support(*below)


def test_the_object_must_lie_on_one_side_of_the_table():
    # 190 of 200 object points above the table (95 % exactly) is one side; 189 is not.
    assert _support(*_scene([50] * 8, rest=_object(below=10)))
    assert not _support(*_scene([50] * 8, rest=_object(below=11)))


def test_the_table_must_hold_a_share_of_the_points():
    # 160 table points of 1,000 (16 %) against a bar of 16 % and of 16.1 %.
    points, plane, inliers = _scene([20] * 8, rest=_object(count=840))
    assert _support(points, plane, inliers, min_share=0.16)
    assert not _support(points, plane, inliers, min_share=0.161)


def test_the_object_must_keep_five_per_cent_of_the_points():
    # 10 object points of 200 (5 % exactly) are enough; 9 of 170 are not (the bar is never below 10).
    assert _support(*_scene([24, 24, 24, 24, 24, 24, 23, 23], rest=_object(count=10)))
    assert not _support(*_scene([20] * 7 + [21], rest=_object(count=9)))


def test_the_table_must_reach_past_the_object():
    # 100 far table points and 100 inside the object's foot: 50 % beyond, against bars of 50 % and 51 %.
    points, plane, inliers = _scene([17, 17, 17, 17, 16, 16, 0, 0], near=100)
    assert _support(points, plane, inliers, min_beyond=0.5)
    assert not _support(points, plane, inliers, min_beyond=0.51)


def test_the_table_must_spread_wider_than_the_object():
    points, plane, inliers = _scene([50] * 8)
    flat = points[:, :2]
    ratio = (np.sqrt((flat[inliers] ** 2).sum(axis=1).mean())
             / np.sqrt(((flat[~inliers] - flat[~inliers].mean(axis=0)) ** 2).sum(axis=1).mean()))
    assert _support(points, plane, inliers, min_spread=ratio * (1 - 1e-9))
    assert not _support(points, plane, inliers, min_spread=ratio * (1 + 1e-9))


def test_support_plane_turns_the_normal_towards_the_object_and_takes_the_band_above():
    points, _, inliers = _scene([60] * 8, rest=_object(count=300))
    # The table seen upside down: the normal must still come back pointing at the object.
    points = points * [1, 1, -1]
    plane, on_plane = support_plane(points, rng=np.random.default_rng(0), threshold=0.01)
    assert plane is not None
    np.testing.assert_allclose(plane, [0, 0, -1, 0], atol=1e-9)
    np.testing.assert_array_equal(on_plane, inliers)
    # Points up to twice the threshold above the table are the table's too, not further.
    lifted = np.vstack([points, [[0.7, 0, -0.019], [0.7, 0, -0.021]]])
    _, on_plane = support_plane(lifted, rng=np.random.default_rng(0), threshold=0.01)
    assert on_plane[-2] and not on_plane[-1]


def test_support_plane_tries_the_next_largest_plane():
    # A wide lid is the largest plane but no support (it spreads less than what lies under it); the
    # table is the second plane fitted.
    rng = np.random.default_rng(1)
    radius, angle = 0.3 * np.sqrt(rng.uniform(0, 1, 1000)), rng.uniform(0, 2 * np.pi, 1000)
    lid = np.c_[radius * np.cos(angle), radius * np.sin(angle), np.full(1000, 0.5)]
    table = _table([60] * 8)
    points = np.vstack([table, lid])
    plane, on_plane = support_plane(points, rng=np.random.default_rng(0), threshold=0.01)
    assert plane is not None
    np.testing.assert_allclose(plane, [0, 0, 1, 0], atol=1e-9)
    assert on_plane[: len(table)].all() and not on_plane[len(table):].any()
    assert support_plane(points, rng=np.random.default_rng(0), threshold=0.01, candidates=1)[0] is None


def test_ransac_inliers_include_points_exactly_at_the_threshold():
    # A plane z = 0 of 100 points, and 20 points at exactly 0.25 above and below it, in pairs.
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 10), np.linspace(-1, 1, 10)), -1).reshape(-1, 2)
    edge = np.c_[np.repeat(np.linspace(-1, 1, 10), 2), np.zeros(20), np.tile([0.25, -0.25], 10)]
    points = np.vstack([np.c_[grid, np.zeros(100)], edge])
    plane, inliers = fit_plane(points, threshold=0.25, rng=np.random.default_rng(0))
    np.testing.assert_allclose(np.abs(plane), [0, 0, 1, 0], atol=1e-12)
    assert inliers.all()
    assert not fit_plane(points, threshold=0.2499, rng=np.random.default_rng(0))[1].all()
