"""Grasp proposals on known shapes, the collision and validity checks on hand-built cases, the CLI."""

import json

import numpy as np
import pytest

from conftest import run_scarp
from scarp.errors import ScarpError
from scarp.grasp import PANDA, grasp_outcomes, propose_grasps
from scarp.grasp.checks import gripper_gap
from scarp.io import write_points


def _surface(mesh, count=2048):
    import trimesh

    return np.asarray(trimesh.sample.sample_surface(mesh, count, seed=0)[0])


def test_a_box_is_grasped_across_its_width():
    import trimesh

    points = _surface(trimesh.creation.box(extents=(0.05, 0.12, 0.2)))
    grasps = propose_grasps(points)
    assert len(grasps) >= 10
    # The only side that fits an 8 cm hand is the 5 cm one, along x.
    assert (np.abs(grasps.rotation[:, 0, 0]) > 0.95).all()
    assert np.allclose(np.linalg.norm(grasps.contacts[:, 0] - grasps.contacts[:, 1], axis=1), 0.05, atol=0.006)
    collides, invalid = grasp_outcomes(grasps.rotation, grasps.translation, grasps.opening, points)
    assert not collides.any() and not invalid.any()
    np.testing.assert_allclose(grasps.rotation @ grasps.rotation.transpose(0, 2, 1), np.tile(np.eye(3), (len(grasps), 1, 1)),
                               atol=1e-9)
    assert (np.diff(grasps.score) <= 0).all()


def test_a_cylinder_is_grasped_across_its_diameter():
    import trimesh

    points = _surface(trimesh.creation.cylinder(radius=0.03, height=0.15))
    grasps = propose_grasps(points)
    assert len(grasps) >= 5
    closing = grasps.rotation[:, :, 0]
    assert (np.abs(closing[:, 2]) < 0.2).all()  # across the axis, not along it
    centres = grasps.contacts.mean(axis=1)
    assert (np.linalg.norm(centres[:, :2], axis=1) < 0.01).all()  # through the axis
    np.testing.assert_allclose(grasps.width, 0.06, atol=0.006)
    assert (grasps.opening == PANDA.max_opening).all()  # the hand approaches open


def test_checking_the_best_bounds_first_finds_the_grasps_that_checking_all_finds():
    import trimesh

    points = _surface(trimesh.creation.annulus(r_min=0.03, r_max=0.035, height=0.08))
    everything = propose_grasps(points, chunk=1_000_000)
    stepwise = propose_grasps(points, chunk=4)
    assert len(everything) == 30
    np.testing.assert_array_equal(stepwise.score, everything.score)
    np.testing.assert_array_equal(stepwise.translation, everything.translation)


def test_too_wide_an_object_has_no_grasp_across_it():
    import trimesh

    points = _surface(trimesh.creation.box(extents=(0.12, 0.12, 0.12)))
    grasps = propose_grasps(points)
    # What is left are pinches of its edges, where the estimated normals blur: no closing axis runs
    # along a face's normal, through the 12 cm body.
    assert (np.abs(grasps.rotation[:, :, 0]).max(axis=1) < 0.95).all()
    assert (grasps.width < 0.02).all()


def _frame(opening=0.04):
    return np.eye(3)[None], np.zeros((1, 3)), np.array([opening])


@pytest.mark.parametrize("point,collides,invalid", [
    ((0.0, 0.0, -0.02), False, False),     # between the fingers
    ((0.025, 0.0, -0.02), True, True),     # inside the right finger
    ((-0.025, 0.0, -0.02), True, True),    # inside the left finger
    ((0.0, 0.0, -0.07), True, True),       # inside the palm
    ((0.0, 0.05, -0.02), False, True),     # beside the closing region
    ((0.0, 0.0, 0.01), False, True),       # beyond the fingertips
])
def test_collision_and_validity_on_single_points(point, collides, invalid):
    c, i = grasp_outcomes(*_frame(), np.array([point]))
    assert bool(c[0]) == collides and bool(i[0]) == invalid


def test_checks_follow_the_grasp_pose():
    from scipy.spatial.transform import Rotation

    r = Rotation.random(random_state=3).as_matrix()
    t = np.array([0.3, -0.1, 0.5])
    point = np.array([[0.0, 0.0, -0.02]]) @ r.T + t
    c, i = grasp_outcomes(r[None], t[None], np.array([0.04]), point)
    assert not c[0] and not i[0]
    c, i = grasp_outcomes(r[None], t[None], np.array([0.04]), point + 0.025 * r[:, 0])
    assert c[0]


def test_gripper_gap_matches_a_naive_box_reference(rng):
    local = rng.uniform(-0.12, 0.12, size=(40, 200, 3))
    opening = rng.uniform(0.01, 0.08, size=40)
    expected = []
    for g in range(40):
        boxes = PANDA.boxes(opening[g])
        expected.append(min(np.maximum(low - local[g], local[g] - high).max(axis=1).min()
                            for low, high in (boxes[part] for part in ("left", "right", "palm"))))
    np.testing.assert_allclose(gripper_gap(local, opening, PANDA), expected, atol=1e-15)


@pytest.mark.parametrize("points,words", [(np.zeros((5, 3)), "N >= 16"), (np.full((40, 3), np.nan), "NaN")])
def test_bad_clouds_are_rejected(points, words):
    with pytest.raises(ScarpError, match=words):
        propose_grasps(points)


def test_cli_grasp_writes_json_and_render_draws_it(tmp_path):
    import trimesh

    write_points(tmp_path / "box.ply", 1000 * _surface(trimesh.creation.box(extents=(0.05, 0.12, 0.2))))
    done = run_scarp("grasp", "box.ply", "--units", "0.001", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    record = json.loads((tmp_path / "box.grasps.json").read_text())
    assert record["metres_per_unit"] == 0.001 and len(record["grasps"]) >= 10
    assert record["grasps"][0]["opening"] > 50  # millimetres, like the input
    again = run_scarp("grasp", "box.ply", "--units", "0.001", cwd=tmp_path)
    assert again.returncode == 2 and "--overwrite" in again.stderr.decode()
    drawn = run_scarp("render", "box.ply", "--grasps", "box.grasps.json", "-o", "g.png", cwd=tmp_path)
    assert drawn.returncode == 0 and (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"
    bad = run_scarp("grasp", "box.ply", "--up", "0,0", "-o", "x.json", cwd=tmp_path)
    assert bad.returncode == 2 and "--up" in bad.stderr.decode()


def test_grasp_eval_proposes_on_what_scarp_complete_writes(tmp_path, observed_only):
    from scarp.data.synth import Recipe, synthesize
    from scarp.data.views import ViewConfig
    from scarp.grasp.evaluate import grasp_eval

    synthesize(recipe=Recipe(category="mug", n=40, seed=3, view=ViewConfig(n_partial=512, n_full=1024)),
               out=tmp_path / "mug")
    summary = grasp_eval(data=tmp_path / "mug", limit=3)
    assert summary["samples"] == 3
    assert summary["scarp"] == summary["partial"]
