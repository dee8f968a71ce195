"""The grasp simulation (scarp.grasp.sim, the ``sim`` extra): grasps that must hold, drop or never start."""

import importlib.util

import numpy as np
import pytest

pytest.importorskip("mujoco")
# Found, not imported: coacd loaded before open3d breaks open3d (scarp.grasp.sim loads them in order).
if importlib.util.find_spec("coacd") is None:
    pytest.skip("the sim extra is not installed", allow_module_level=True)

from scarp.errors import ScarpError  # noqa: E402
from scarp.grasp.gripper import PANDA  # noqa: E402
from scarp.grasp.sim import GraspSimulator, SimConfig, convex_pieces  # noqa: E402


def _grasp(centre, approach, closing, depth=0.02):
    """A grasp pose (4, 4) whose fingertips lie ``depth`` beyond ``centre`` along ``approach``."""
    z = np.asarray(approach, dtype=np.float64) / np.linalg.norm(approach)
    x = np.asarray(closing, dtype=np.float64) / np.linalg.norm(closing)
    matrix = np.eye(4)
    matrix[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    matrix[:3, 3] = np.asarray(centre, dtype=np.float64) + depth * z
    return matrix


def _box(extents, centre=(0.0, 0.0, 0.0)):
    import trimesh

    return [np.asarray(trimesh.creation.box(extents=extents).vertices) + centre]


@pytest.fixture(scope="module")
def cylinder_pieces(tmp_path_factory):
    import trimesh

    cylinder = trimesh.creation.cylinder(radius=0.03, height=0.12, sections=32)
    return convex_pieces(cylinder.vertices, cylinder.faces, cache=tmp_path_factory.mktemp("convex"))


@pytest.mark.parametrize("table", [None, -0.06])
def test_a_box_grasped_across_holds_and_is_lifted(table):
    simulator = GraspSimulator(_box((0.05, 0.06, 0.12)), table=table)
    for approach, closing in [((0, 0, -1), (1, 0, 0)), ((1, 0, 0), (0, 1, 0)), ((0, 1, 0), (1, 0, 0))]:
        trial = simulator.trial(_grasp((0, 0, 0.05 if approach[2] else 0), approach, closing, depth=0.01))
        assert trial.outcome == "held", (approach, trial)
        assert trial.lifted == pytest.approx(SimConfig().lift, abs=0.01)


def test_a_cylinder_grasped_across_holds(cylinder_pieces):
    assert len(cylinder_pieces) >= 1
    simulator = GraspSimulator(cylinder_pieces, table=-0.06)
    for angle in np.linspace(0, np.pi, 4, endpoint=False):
        closing = (np.cos(angle), np.sin(angle), 0.0)
        side = (-np.sin(angle), np.cos(angle), 0.0)
        assert simulator.trial(_grasp((0, 0, 0.01), side, closing, depth=0.01)).held
        assert simulator.trial(_grasp((0, 0, 0.06), (0, 0, -1), closing, depth=0.03)).held


def test_a_grasp_closing_on_nothing_fails():
    simulator = GraspSimulator(_box((0.05, 0.06, 0.12)), table=None)
    trial = simulator.trial(_grasp((0, 0, 0.2), (0, 0, -1), (1, 0, 0)))
    assert trial.outcome == "dropped" and trial.lifted < -0.5  # it fell once the hand had closed and left


def test_a_box_too_wide_for_the_hand_or_the_hand_inside_fails():
    wide = GraspSimulator(_box((PANDA.max_opening + 0.02, 0.06, 0.12)), table=None)
    assert wide.trial(_grasp((0, 0, 0.03), (0, 0, -1), (1, 0, 0))).outcome == "starts in collision"
    simulator = GraspSimulator(_box((0.05, 0.06, 0.12)), table=-0.06)
    assert simulator.trial(_grasp((0, 0, -0.02), (0, 0, -1), (1, 0, 0), depth=0.0)).outcome == "starts in collision"
    # A hand whose fingertips would reach below the table top starts in collision too.
    assert simulator.trial(_grasp((0.2, 0, -0.05), (0, 0, -1), (1, 0, 0))).outcome == "starts in collision"
    assert GraspSimulator(_box((0.05, 0.06, 0.12)), table=None).trial(
        _grasp((0.2, 0, -0.05), (0, 0, -1), (1, 0, 0))).outcome == "dropped"


def test_the_same_seed_gives_the_same_outcome(cylinder_pieces):
    simulator = GraspSimulator(cylinder_pieces, table=None)
    # An off-centre grasp near the end of the cylinder, so that the shake matters.
    matrix = _grasp((0.0, 0.0, 0.045), (0, 1, 0), (1, 0, 0), depth=0.005)
    first = [simulator.trial(matrix, seed=s) for s in range(3)]
    again = [GraspSimulator(cylinder_pieces, table=None).trial(matrix, seed=s) for s in range(3)]
    assert first == again
    assert simulator.trial(matrix, seed=1) == first[1]


def test_the_simulated_hand_is_the_grippers():
    import mujoco

    simulator = GraspSimulator(_box((0.05, 0.06, 0.12)), table=None)
    model, data = simulator.model, simulator.data
    size = {name: model.geom_size[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)] * 2
            for name in ("left", "right", "palm")}
    for finger in ("left", "right"):
        assert size[finger] == pytest.approx([PANDA.finger_thickness, PANDA.finger_width, PANDA.finger_length])
    assert size["palm"] == pytest.approx(PANDA.palm)
    simulator.trial(_grasp((0, 0, 0.5), (0, 0, -1), (1, 0, 0)))
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)

    def inner_gap():
        left, right = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("left", "right"))
        return np.linalg.norm(data.geom_xpos[right] - data.geom_xpos[left]) - PANDA.finger_thickness

    assert inner_gap() == pytest.approx(PANDA.max_opening)
    data.qpos[-2:] = model.jnt_range[-2:, 1]
    mujoco.mj_forward(model, data)
    assert inner_gap() == pytest.approx(0.0, abs=1e-9)
    assert model.actuator_forcerange[:, 1] == pytest.approx([SimConfig().force] * 2)


def test_convex_pieces_are_cached_and_cover_the_mesh(tmp_path, monkeypatch):
    import trimesh

    import scarp.grasp.sim as sim

    # An arch: two legs and a bar over them. Its convex hull would fill the gap between the legs.
    parts = [trimesh.creation.box(extents=e, transform=trimesh.transformations.translation_matrix(c))
             for e, c in [((0.02, 0.02, 0.06), (-0.03, 0, 0)), ((0.02, 0.02, 0.06), (0.03, 0, 0)),
                          ((0.08, 0.02, 0.02), (0, 0, 0.04))]]
    mesh = trimesh.util.concatenate(parts)
    pieces = convex_pieces(mesh.vertices, mesh.faces, cache=tmp_path)
    assert len(pieces) >= 3
    union = np.vstack(pieces)
    assert union.min(axis=0) == pytest.approx(mesh.bounds[0], abs=1e-3)
    assert union.max(axis=0) == pytest.approx(mesh.bounds[1], abs=1e-3)
    gap = np.array([[0.0, 0.0, 0.0], [0.015, 0.0, -0.02], [-0.015, 0.0, 0.02]])
    for piece in pieces:
        assert (trimesh.convex.convex_hull(piece).contains(gap) == False).all()  # noqa: E712
    monkeypatch.setattr(sim, "_decompose_apart", lambda *args: pytest.fail("the cache was not used"))
    again = convex_pieces(mesh.vertices, mesh.faces, cache=tmp_path)
    assert len(again) == len(pieces) and all(np.array_equal(a, b) for a, b in zip(pieces, again))
    with pytest.raises(ScarpError, match="faces"):
        convex_pieces(mesh.vertices, np.zeros((0, 3)), cache=tmp_path)


def test_grasp_eval_sim_reports_success_rates(tmp_path, monkeypatch, observed_only):
    from scarp.data.synth import Recipe, synthesize
    from scarp.data.views import ViewConfig
    from scarp.grasp.evaluate import grasp_eval

    view = ViewConfig(n_partial=512, n_full=1024, pose="tabletop")
    synthesize(recipe=Recipe(category="can", n=40, seed=3, view=view),
               out=tmp_path / "can")
    monkeypatch.setenv("SCARP_CACHE", str(tmp_path / "cache"))
    summary = grasp_eval(data=tmp_path / "can", limit=2, sim=True)
    for method in ("partial", "scarp", "ground_truth"):
        assert set(summary[method]) == {"ge", "c", "i", "success_1", "success_5"}
        assert 0 <= summary[method]["success_5"] <= 1
        assert summary[method]["success_1"] in (0.0, 0.5, 1.0)
    assert summary["scarp"] == summary["partial"]
    assert len(list((tmp_path / "cache" / "convex").glob("*.npz"))) >= 1


def test_without_mujoco_or_coacd_the_error_says_what_to_install(monkeypatch):
    import sys

    import scarp.grasp.sim as sim

    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ScarpError, match=r"^the grasp simulation needs CoACD; install it with pip install "
                                         r"'scarp\[sim\]'$"):
        sim.require()
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ScarpError, match=r"needs MuJoCo .*pip install 'scarp\[sim\]'$"):
        sim.require()
