"""Pose helpers against their defining formulas, and ICP against a naive reference, in float64."""

import numpy as np
import pytest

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


@pytest.mark.parametrize("case", ["general", "noisy", "reflected", "planar"])
def test_kabsch_matches_scipy(case):
    from scipy.spatial.transform import Rotation

    from scarp.geometry.registration import kabsch

    rng = np.random.default_rng(["general", "noisy", "reflected", "planar"].index(case))
    a = rng.normal(size=(50, 3)) * [1.0, 0.6, 0.0 if case == "planar" else 0.3]
    truth = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    b = a @ truth.T
    if case == "noisy":
        b = b + rng.normal(scale=0.05, size=b.shape)
    if case == "reflected":
        b = b * [1.0, 1.0, -1.0]
    a, b = a - a.mean(axis=0), b - b.mean(axis=0)
    rotation = kabsch(a, b)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation, Rotation.align_vectors(b, a)[0].as_matrix(), atol=1e-9)
    if case in ("general", "planar"):
        np.testing.assert_allclose(rotation, truth, atol=1e-9)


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


def _naive_icp_with_stop(source, target, max_distance, iterations, tolerance):
    """Reference ICP with the early stop: brute-force pairs; stop when fewer than three pairs are in
    reach, or when the mean pair distance improved by at most ``tolerance`` of the one before."""
    rotation, translation, errors = np.eye(3), np.zeros(3), []
    for _ in range(iterations):
        moved = source @ rotation.T + translation
        distance = np.linalg.norm(moved[:, None] - target[None], axis=-1)
        nearest = distance.argmin(axis=1)
        near = distance[np.arange(len(source)), nearest]
        keep = near <= max_distance
        if keep.sum() < 3:
            break
        errors.append(near[keep].mean())
        if len(errors) > 1 and errors[-2] - errors[-1] <= tolerance * errors[-2]:
            break
        a, b = source[keep], target[nearest[keep]]
        a0, b0 = a - a.mean(axis=0), b - b.mean(axis=0)
        u, _, vt = np.linalg.svd(b0.T @ a0)
        rotation = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
        translation = b.mean(axis=0) - a.mean(axis=0) @ rotation.T
    return rotation, translation, len(errors)


def test_icp_stops_where_the_improvement_falls_below_the_tolerance():
    from scipy.spatial.transform import Rotation

    from scarp.geometry import icp

    rng = np.random.default_rng(5)
    target = rng.uniform(-1, 1, size=(300, 3)) * [1.0, 0.7, 0.4]
    truth = Rotation.from_rotvec([0.5, -0.3, 0.4]).as_matrix()
    source = (target[:200] - [0.2, 0.0, -0.1]) @ truth
    steps = set()
    for tolerance in (0.0, 0.015, 0.03, 0.045, 0.06):
        rotation, translation = icp(source, target, max_distance=0.8, iterations=40, tolerance=tolerance)
        expected, shift, count = _naive_icp_with_stop(source, target, 0.8, 40, tolerance)
        np.testing.assert_allclose(rotation, expected, atol=1e-9)
        np.testing.assert_allclose(translation, shift, atol=1e-9)
        steps.add(count)
    # The tolerances stop it after different numbers of steps, so each one is a different check.
    assert len(steps) >= 4


def test_icp_needs_three_pairs_in_reach():
    from scarp.geometry import icp

    # Three source points each a small step from a target point, and the rest out of reach.
    target = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [20, 20, 20]])
    shift = np.array([0.01, -0.02, 0.005])
    source = np.vstack([target[:3] - shift, [[-30.0, 0, 0]]])
    rotation, translation = icp(source, target, max_distance=0.1)
    np.testing.assert_allclose(source[:3] @ rotation.T + translation, target[:3], atol=1e-9)
    rotation, translation = icp(source[1:], target, max_distance=0.1)
    assert np.array_equal(rotation, np.eye(3)) and np.array_equal(translation, np.zeros(3))


def test_icp_runs_thirty_steps_by_default():
    from scipy.spatial.transform import Rotation

    from scarp.geometry import icp

    # Far from the answer, ICP still improves at every step past 30, so the cap on steps decides.
    rng = np.random.default_rng(1)
    target = rng.uniform(-1, 1, size=(300, 3)) * [1.0, 0.7, 0.4]
    source = (target[:200] - [0.3, 0.0, -0.1]) @ Rotation.from_rotvec([0.8, -0.5, 0.6]).as_matrix()
    _, translation = icp(source, target, max_distance=0.8, tolerance=0.0)
    for iterations, same in ((30, True), (29, False), (31, False)):
        other = icp(source, target, max_distance=0.8, iterations=iterations, tolerance=0.0)
        assert np.allclose(other[1], translation, atol=1e-12, rtol=0) == same


def test_align_to_observed_does_not_depend_on_units():
    from scipy.spatial.transform import Rotation

    from scarp.geometry import align_to_observed

    rng = np.random.default_rng(7)
    surface = rng.normal(size=(400, 3)) * [1.0, 0.6, 0.3]
    # Stray observed points 3 away from the surface, beyond the reach of half the RMS radius: were
    # the reach measured in other units (or about another centre), they would pull the fit off.
    stray = rng.normal(size=(30, 3)) * 0.05 + [3.5, 0.0, 0.0]
    error = Rotation.from_rotvec([0.0, 0.05, -0.04]).as_matrix()
    completion = surface @ error.T + [0.03, 0.0, -0.02]
    observed = np.vstack([surface[:150], stray])
    for scale, offset in ((1e-3, 0.0), (1.0, 0.0), (40.0, 0.0), (1.0, 20.0)):
        move = np.array([offset, 0.0, 0.0])
        fix, shift = align_to_observed(scale * completion + move, scale * observed + move, iterations=60)
        np.testing.assert_allclose((scale * completion + move) @ fix.T + shift, scale * surface + move,
                                   atol=1e-6 * scale)
        again = align_to_observed(scale * completion + move, scale * observed + move, reach=0.5, iterations=60)
        assert np.array_equal(fix, again[0]) and np.array_equal(shift, again[1])


def test_align_to_observed_defaults_and_its_steps():
    from scipy.spatial.transform import Rotation

    from scarp.geometry import align_to_observed

    rng = np.random.default_rng(10)
    surface = rng.uniform(-1, 1, size=(300, 3)) * [1.0, 0.7, 0.4]
    completion = (surface - [0.3, 0.0, -0.1]) @ Rotation.from_rotvec([0.8, -0.5, 0.6]).as_matrix()
    observed = surface[:200]
    default = align_to_observed(completion, observed)
    for options, same in (({"reach": 0.5, "iterations": 30}, True), ({"reach": 1.5}, False),
                          ({"iterations": 2}, False), ({"iterations": 1}, False)):
        other = align_to_observed(completion, observed, **options)
        assert (np.allclose(other[0], default[0], atol=1e-12, rtol=0)
                and np.allclose(other[1], default[1], atol=1e-12, rtol=0)) == same, options


def test_icp_stops_at_its_tolerance():
    from scarp.geometry import icp
    from scarp.geometry.registration import TOLERANCE

    rng = np.random.default_rng(10)
    # Two samplings of one ellipsoid: point-to-point ICP slides along it slowly.
    target, source = (rng.normal(size=(n, 3)) for n in (400, 200))
    target, source = (x / np.linalg.norm(x, axis=1, keepdims=True) * [1.0, 0.7, 0.4] for x in (target, source))
    source = source @ np.array([[0.955, -0.296, 0.0], [0.296, 0.955, 0.0], [0.0, 0.0, 1.0]]).T + 0.05
    default = icp(source, target, max_distance=0.5)
    assert all(np.array_equal(a, b) for a, b in zip(default, icp(source, target, max_distance=0.5,
                                                                 tolerance=TOLERANCE)))
    tight = icp(source, target, max_distance=0.5, tolerance=0.0)
    assert not np.allclose(default[0], tight[0], atol=1e-9, rtol=0)
    # Stopping early leaves the points within a fraction of their spacing (about 0.1) of the tight run's.
    assert np.abs(source @ default[0].T + default[1] - (source @ tight[0].T + tight[1])).max() < 0.05


def test_registration_measures_float32_points_in_float64():
    from scarp.geometry import align_to_observed, icp
    from scarp.geometry.registration import truncated_error

    rng = np.random.default_rng(11)
    target = rng.normal(size=(300, 3)).astype(np.float32)
    source = (target[:200] + 0.05).astype(np.float32)
    wide = icp(source.astype(np.float64), target.astype(np.float64), max_distance=0.5)
    assert all(np.array_equal(a, b) for a, b in zip(icp(source, target, max_distance=0.5), wide))
    wide = align_to_observed(target.astype(np.float64), source.astype(np.float64))
    assert all(np.array_equal(a, b) for a, b in zip(align_to_observed(target, source), wide))
    assert truncated_error(source, target, 0.3) == truncated_error(source.astype(np.float64), target, 0.3)


def test_truncated_error_against_a_naive_reference(rng):
    from scarp.geometry.registration import truncated_error

    source, target = rng.normal(size=(60, 3)), rng.normal(size=(80, 3)) + 0.5
    nearest = np.linalg.norm(source[:, None] - target[None], axis=-1).min(axis=1)
    for cap in (0.2, 0.6, 10.0):
        assert truncated_error(source, target, cap) == pytest.approx(np.minimum(nearest, cap).mean(), rel=1e-12)


def test_the_flip_is_judged_where_the_fit_puts_the_completion():
    from scipy.spatial.transform import Rotation

    from conftest import REPO
    from scarp.geometry import align_to_observed
    from scarp.io import read_points

    # The right front, far from the origin, a few degrees off: the start without the turn must win,
    # which it does only where its error is measured on the completion as the fit moves it.
    full = read_points(REPO / "examples" / "mug_full.ply").points.astype(np.float64)
    observed = read_points(REPO / "examples" / "mug_partial.ply").points.astype(np.float64)
    centre = full.mean(axis=0)
    turn = Rotation.from_rotvec([0.0, 0.0, 0.1]).as_matrix()
    for offset in (0.0, 30.0):
        move = np.array([offset, 0.0, 0.0])
        completion = (full - centre) @ turn.T + centre + move
        up = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])
        fix, shift = align_to_observed(completion, observed + move, flip=(up, centre + move))
        assert np.abs(completion @ fix.T + shift - (full + move)).max() < 0.05 * np.abs(full - centre).max()


def test_align_to_observed_keeps_the_unturned_start_when_both_explain_equally():
    from scarp.geometry import align_to_observed

    # A shape unchanged by the half turn about z: both starts fit as well, and the prediction stands.
    rng = np.random.default_rng(8)
    half = rng.normal(size=(200, 3)) * [1.0, 0.5, 0.3]
    completion = np.vstack([half, half * [-1, -1, 1]])
    fix, shift = align_to_observed(completion, completion[:150], flip=(np.array([0.0, 0, 1]), np.zeros(3)))
    np.testing.assert_allclose(fix, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(shift, np.zeros(3), atol=1e-9)


def test_random_rotation_draws_from_the_generator_it_is_given():
    first = random_rotation(np.random.default_rng(11))
    assert np.array_equal(first, random_rotation(np.random.default_rng(11)))
    assert not np.allclose(first, random_rotation(np.random.default_rng(12)))

