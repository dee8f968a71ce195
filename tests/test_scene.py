"""Tabletop scenes: the generator, segmentation, the gravity prior, scene completion and its CLI."""

import json

import numpy as np
import pytest

from conftest import run_scarp

pytest.importorskip("torch")

from scarp.data.scene import SceneConfig, load_scene, make_scene, write_scenes  # noqa: E402
from scarp.errors import ScarpError  # noqa: E402
from scarp.grasp.gripper import PANDA  # noqa: E402
from scarp.scene.evaluate import match_objects  # noqa: E402
from scarp.scene.gravity import least_rotation, upright  # noqa: E402
from scarp.scene.segment import heights, segment_scene  # noqa: E402

SMALL = SceneConfig(objects=(3, 3), width=200, height=150)
# Scene 1 of SMALL is one whose three objects the shipped models name right, as three objects (of
# scenes 0-11, so are 3-8, 10 and 11, and 31 of their 36 objects are named right); docs/scenes.md has
# the figures on generated scenes as a whole.
NAMED = 1


@pytest.fixture(scope="module")
def models():
    """The shipped models as ``--scene --category auto`` uses them, loaded once for the module."""
    from scarp.scene.files import scene_models

    return scene_models(category="auto", weights=None)


@pytest.fixture(scope="module")
def named(models):
    """Scene NAMED of SMALL and what :func:`complete_scene` finds in it."""
    from scarp.scene.complete import complete_scene

    scene = make_scene(NAMED, SMALL)
    return scene, complete_scene(scene.points, models)


def _table(rng, n=20000, size=0.5):
    xy = rng.uniform(-size, size, size=(n, 2))
    return np.column_stack([xy, rng.normal(scale=0.0005, size=n)])


def test_generated_scenes_are_reproducible_and_consistent(tmp_path):
    a, b = make_scene(3, SMALL), make_scene(3, SMALL)
    assert np.array_equal(a.points, b.points) and len(a.objects) == 3
    # The truth is in the camera's frame: the table top's points lie on the plane (its edge below), the
    # objects above it.
    table = heights(a.points[a.labels == -1].astype(np.float64), a.plane)
    assert np.mean(np.abs(table) < 0.01) > 0.95 and table.min() > -SMALL.table[2] - 0.01
    for k, o in enumerate(a.objects):
        above = heights(o["full"].astype(np.float64), a.plane)
        assert above.min() > -1e-3 and np.isclose(np.linalg.det(o["rotation"]), 1)
        seen = a.points[a.labels == k].astype(np.float64)
        assert len(seen) and np.linalg.norm(seen.mean(axis=0) - o["translation"]) < 2 * o["scale"]
    write_scenes(out=tmp_path / "s", n=2, seed=0, config=SMALL)
    again = load_scene(tmp_path / "s" / "scene_0001.npz")
    assert again.points.shape[1] == 3 and len(again.objects) == 3
    with pytest.raises(ScarpError, match="not empty"):
        write_scenes(out=tmp_path / "s", n=1, config=SMALL)
    with pytest.raises(ScarpError, match="scene categories"):
        SceneConfig(categories=("plane",)).check()


def test_scenes_draw_a_recipes_extra_families(tmp_path):
    from scarp.data.shapes import make_shape

    wide = SceneConfig(objects=(3, 3), width=200, height=150, families="wide2")
    drawn = []
    for seed in range(4):
        base, extra = make_scene(seed, SMALL), make_scene(seed, wide)
        families = [make_shape(o["category"], int(o["source"]), families="wide2").params.get("family")
                    for o in extra.objects]
        # The same objects are drawn; only those whose seed picks an extra family change the scene.
        assert [o["category"] for o in base.objects] == [o["category"] for o in extra.objects]
        assert np.array_equal(base.points, extra.points) == all(f is None for f in families)
        drawn += families
    assert any(drawn) and not all(drawn)
    with pytest.raises(ScarpError, match="--families"):
        SceneConfig(families="wide9").check()
    failed = run_scarp("data", "scene-pieces", "--out", str(tmp_path / "p"), "--families", "wide9")
    assert failed.returncode == 2 and b"--families" in failed.stderr and not (tmp_path / "p").exists()


def test_scene_pieces_of_a_mesh_library_hold_its_categories_alone(tmp_path):
    import trimesh

    from scarp.data.scene import load_library
    from scarp.data.shapes import make_shape
    from scarp.train.loop import input_cache_name
    from scarp.train.scene_pieces import write_scene_pieces

    for name in ("mug", "bowl"):
        shape = make_shape(name, 11)
        (tmp_path / "meshes" / name).mkdir(parents=True)
        trimesh.Trimesh(shape.vertices, shape.faces).export(tmp_path / "meshes" / name / f"{name}.ply")
    library = load_library(tmp_path / "meshes")
    assert sorted(library) == ["bowl", "mug"]
    counts = write_scene_pieces(out=tmp_path / "pieces", scenes={"train": 2}, seed=0, library=library,
                                config=SMALL, input_points=64)
    assert counts and set(counts) <= {"bowl", "mug"}
    for name, count in counts.items():
        meta = json.loads((tmp_path / "pieces" / name / "meta.json").read_text())
        assert meta["recipe"]["library"] == {"bowl": ["bowl.ply"], "mug": ["mug.ply"]}
        inputs = np.load(tmp_path / "pieces" / name / "train" / input_cache_name(64))
        assert inputs.shape == (count, 64, 3) and np.isfinite(inputs).all()


def test_segmentation_finds_the_table_and_pure_objects():
    scene = make_scene(2, SMALL)
    result = segment_scene(scene.points)
    angle = np.degrees(np.arccos(min(1.0, abs(result.plane[:3] @ scene.plane[:3]))))
    assert angle < 1.0 and result.plane[:3] @ scene.plane[:3] > 0
    assert result.objects
    for indices in result.objects:
        labels = scene.labels[indices]
        assert np.bincount(labels + 1).max() / len(labels) > 0.95
    # Units do not matter: the same scene in millimetres splits the same way.
    scaled = segment_scene(1000 * scene.points.astype(np.float64))
    assert [len(o) for o in scaled.objects] == [len(o) for o in result.objects]


def test_empty_table_no_table_and_bad_scenes(rng):
    empty = segment_scene(_table(rng))
    assert empty.plane is not None and empty.objects == []
    ball = rng.normal(size=(3000, 3))
    ball /= np.linalg.norm(ball, axis=1, keepdims=True)
    alone = segment_scene(ball)
    assert alone.plane is None and len(alone.objects) == 1 and len(alone.objects[0]) > 0.9 * len(ball)
    with pytest.raises(ScarpError, match="at least 64"):
        segment_scene(ball[:10])
    with pytest.raises(ScarpError, match="NaN"):
        segment_scene(np.vstack([ball, [[np.nan, 0, 0]]]))


def test_sheets_and_crumbs_are_dropped(rng):
    table = _table(rng)
    sheet = np.column_stack([rng.uniform(0, 0.1, (500, 2)), np.full(500, 0.003)])
    crumb = rng.normal(scale=0.002, size=(20, 3)) + [0.3, 0.3, 0.05]
    result = segment_scene(np.vstack([table, sheet, crumb]))
    assert result.objects == []
    assert {d["reason"].split(":")[0] for d in result.dropped} <= {"too flat", "too small"}


def test_least_rotation_matches_scipy(rng):
    from scipy.spatial.transform import Rotation

    for _ in range(5):
        a, b = rng.normal(size=(2, 3))
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        mine = least_rotation(a, b)
        assert np.allclose(mine @ a, b, atol=1e-12) and np.isclose(np.linalg.det(mine), 1)
        reference = Rotation.align_vectors([b], [a])[0].as_matrix()
        assert np.allclose(mine, reference, atol=1e-9)
    flipped = least_rotation(np.array([0.0, 0, 1]), np.array([0.0, 0, -1]))
    assert np.allclose(flipped @ [0, 0, 1], [0, 0, -1]) and np.isclose(np.linalg.det(flipped), 1)


def test_upright_turns_about_the_normal_only_and_is_equivariant(rng):
    from scipy.spatial.transform import Rotation

    from scarp.inference.completer import Completion

    canonical = rng.normal(size=(400, 3)) * [0.3, 0.3, 1.0]
    tilt = Rotation.from_rotvec([0.3, 0.1, 0.0]).as_matrix()
    plane = np.array([0.0, 0.0, 1.0, 0.0])

    def completion(turn, shift):
        rotation = turn @ tilt
        points = 2.0 * canonical @ rotation.T + shift
        return Completion(points=points, canonical=canonical, rotation=rotation, translation=shift, scale=2.0,
                          category="can", score=0.0, kept=np.ones(len(points), bool))

    observed = 2.0 * canonical[canonical[:, 0] > 0] + [0.1, 0.0, 2.0]
    stood = upright(completion(np.eye(3), np.array([0.0, 0.0, 2.0])), plane, observed)
    assert np.allclose(stood.rotation[:, 2], [0, 0, 1], atol=1e-9)
    assert np.allclose(stood.points, 2.0 * canonical @ stood.rotation.T + stood.translation, atol=1e-9)
    # Turn and move the whole world: the upright completion turns and moves with it.
    turn = Rotation.random(random_state=3).as_matrix()
    shift = np.array([0.5, -1.0, 3.0])
    moved_plane = np.append(turn @ plane[:3], -(turn @ plane[:3]) @ shift)
    moved = upright(completion(turn, np.array([0.0, 0.0, 2.0]) @ turn.T + shift), moved_plane,
                    observed @ turn.T + shift)
    assert np.abs(moved.points - (stood.points @ turn.T + shift)).max() < 1e-6
    assert np.allclose(moved.rotation, turn @ stood.rotation, atol=1e-6)


def test_matching_counts_spurious_pieces():
    labels = np.array([-1, -1, 0, 0, 0, 1, 1, 1, 1])
    found = [np.array([2, 3]), np.array([5, 6, 7]), np.array([4]), np.array([0, 1])]
    assert match_objects(labels, found, 2) == {0: 0, 1: 1}


def test_three_object_scene_is_named_and_completed(named):
    from scarp.metrics import chamfer_distance

    scene, result = named
    assert result.plane is not None and len(result.objects) == 3
    matches = match_objects(scene.labels, [o.indices for o in result.objects], 3)
    assert sorted(matches.values()) == [0, 1, 2]
    for k, j in matches.items():
        truth, found = scene.objects[k], result.objects[j]
        assert found.completion.category == truth["category"]
        assert 0 < found.completion.probability <= 1
        s = truth["scale"]
        completed = chamfer_distance(found.completion.points / s, truth["full"] / s)
        observed = chamfer_distance(scene.points[found.indices].astype(np.float64) / s, truth["full"] / s)
        assert completed < observed


def test_scene_objects_are_checked_against_the_whole_scene(named, models):
    from scarp.geometry.free_space import CAMERA_ORIGIN, scene_agreement
    from scarp.scene.complete import complete_scene

    scene, blind = named
    seen = complete_scene(scene.points, models, viewpoint=CAMERA_ORIGIN)
    assert all(o.completion.free_space is None and o.completion.confidence is None for o in blind.objects)
    assert len(seen.objects) == len(blind.objects)
    for before, after in zip(blind.objects, seen.objects):
        # The same completion, none of its points removed, now with its share that agrees.
        assert np.array_equal(before.completion.points, after.completion.points)
        assert 0.5 < after.completion.free_space <= 1 and after.completion.confidence is not None
    matches = match_objects(scene.labels, [o.indices for o in seen.objects], len(scene.objects))
    truths = scene_agreement([(scene.objects[k]["full"], scene.points[seen.objects[j].indices])
                              for k, j in matches.items()], scene.points, CAMERA_ORIGIN)
    assert min(t.mean() for t in truths) > 0.99
    # From inside the scene it is no one camera's view: no verdicts.
    inside = complete_scene(scene.points, models, viewpoint=scene.points.mean(axis=0))
    assert all(o.completion.free_space is None for o in inside.objects)


def test_scene_evaluation_counts_what_each_object_was_named(models, tmp_path):
    from scarp.scene.evaluate import evaluate_scenes

    write_scenes(out=tmp_path / "s", n=2, seed=0, config=SMALL)
    figures = evaluate_scenes(folder=tmp_path / "s", models=models)
    truths = [o["category"] for k in range(2) for o in load_scene(tmp_path / "s" / f"scene_{k:04d}.npz").objects]
    assert figures["scenes"] == 2 and figures["objects"] == len(truths) == 6
    per_category = figures["per_category"]
    assert sum(v["matched"] for v in per_category.values()) == figures["matched"] == round(figures["found"] * 6)
    right = 0
    for name, v in per_category.items():
        assert name in truths and sum(v["named"].values()) == v["matched"]
        assert v["category_accuracy"] == v["named"].get(name, 0) / v["matched"]
        right += v["named"].get(name, 0)
    assert np.isclose(figures["category_accuracy"], right / figures["matched"])
    assert figures["free_space"] is not None and 0 < figures["truth_free_space"] <= 1


def test_far_pieces_of_one_object_are_joined(models):
    from scarp.scene.complete import complete_scene

    # Scene 30 of two-object scenes: a bottle and a basket whose walls come apart, further than the
    # 20 spacings of the near rule (30, 39 and 47 are such scenes, with these models).
    scene = make_scene(30, SceneConfig(objects=(2, 2)))
    assert len(segment_scene(scene.points).objects) > 2
    near_only = complete_scene(scene.points, models, within=2.0, join_far=10.0, nested=2.0)
    result = complete_scene(scene.points, models)
    assert len(near_only.objects) > 2 and len(result.objects) == 2
    assert sorted(match_objects(scene.labels, [o.indices for o in result.objects], 2).values()) == [0, 1]


class _BallCompleter:
    """A stand-in model: completes any cloud as a sphere of ``radius`` about its centroid, explaining
    a share ``score`` of it."""

    def __init__(self, radius, score):
        self.radius, self.score = radius, score

    def complete(self, clouds, viewpoint=None):
        from scarp.inference.completer import Completion

        sphere = np.random.default_rng(0).normal(size=(256, 3))
        sphere *= self.radius / np.linalg.norm(sphere, axis=1, keepdims=True)
        return [Completion(points=cloud.mean(axis=0) + sphere, canonical=sphere, rotation=np.eye(3),
                           translation=cloud.mean(axis=0), scale=self.radius, category="basket",
                           score=self.score, kept=np.ones(len(cloud), bool)) for cloud in clouds]


def test_nested_pieces_are_one_object_whatever_the_joint_completion_explains(rng):
    from scarp.scene.complete import _join_pieces

    # Two walls 0.3 apart, far beyond the near rule's reach; every completion explains 10 % alike, so
    # only the nested rule can join them, and only when each wall lies in the other's ball.
    walls = np.vstack([rng.normal(size=(200, 3)) * 0.02 + [x, 0, 0] for x in (0.0, 0.3)])
    pieces = [np.arange(200), np.arange(200, 400)]
    for radius, expected in ((0.5, 1), (0.2, 2)):
        model = _BallCompleter(radius, 0.1)
        groups = _join_pieces(walls, pieces, model.complete([walls[p] for p in pieces]), [model], reach=0.01,
                              join=0.8, within=2.0, join_within=0.5, join_far=10.0, nested=0.95)
        assert len(groups) == expected
    assert np.array_equal(groups[0][0], pieces[0]) and np.array_equal(groups[1][0], pieces[1])


def test_a_near_piece_explained_badly_does_not_lower_the_bar_for_joining(rng):
    from scarp.scene.complete import _join_pieces

    # Two blobs 5 cm apart, their completions 1 cm balls: near, and neither inside the other's ball.
    points = np.concatenate([rng.normal(scale=0.003, size=(100, 3)), rng.normal(scale=0.003, size=(50, 3)) + [0.05, 0, 0]])
    pieces = [np.arange(100), np.arange(100, 150)]
    own = [_BallCompleter(0.01, 0.95).complete([points[pieces[0]]])[0],
           _BallCompleter(0.01, 0.3).complete([points[pieces[1]]])[0]]
    options = dict(reach=0.1, join=0.8, within=0.85, join_within=0.5, join_far=0.9, nested=0.95)
    # The pieces' own completions explain (100 * 0.95 + 50 * 0.3) / 150 = 0.73 of their points; 0.8 of
    # that (0.59) is not enough: the joint one must reach 0.8 of the better piece's 0.95 (0.76).
    assert len(_join_pieces(points, pieces, own, [_BallCompleter(0.03, 0.7)], **options)) == 2
    joined = _join_pieces(points, pieces, own, [_BallCompleter(0.03, 0.77)], **options)
    assert len(joined) == 1 and np.array_equal(joined[0][0], np.arange(150))
    # Where one piece lies in the ball of the other's completion, the share of both still sets the bar.
    inside = [_BallCompleter(0.06, 0.95).complete([points[pieces[0]]])[0], own[1]]
    assert len(_join_pieces(points, pieces, inside, [_BallCompleter(0.03, 0.4)], **options)) == 1


def test_scene_cli_writes_a_folder_per_scene(tmp_path, rng):
    write_scenes(out=tmp_path / "scenes", n=2, seed=0, config=SceneConfig(objects=(2, 2), width=160, height=120))
    one = tmp_path / "scenes" / "scene_0000.ply"
    done = run_scarp("complete", str(one), "--scene", "-o", str(tmp_path / "out"), "--merge")
    assert done.returncode == 0, done.stderr
    record = json.loads((tmp_path / "out" / "scene.json").read_text())
    assert record["plane"] and record["objects"]
    for k, o in enumerate(record["objects"]):
        assert o["points"] == f"object_{k:02d}.ply" and (tmp_path / "out" / o["points"]).is_file()
        assert {"id", "category", "probability", "score", "observed_points", "rotation", "translation",
                "scale"} <= set(o)
        assert 0 < o["free_space"] <= 1 and 0 < o["confidence"] <= 1
    assert (tmp_path / "out" / "scene_completed.ply").is_file()
    again = run_scarp("complete", str(one), "--scene", "-o", str(tmp_path / "out"))
    assert again.returncode == 2 and b"--overwrite" in again.stderr
    folder = run_scarp("complete", str(tmp_path / "scenes"), "--glob", "*.ply", "--scene", "-o", str(tmp_path / "all"))
    assert folder.returncode == 0, folder.stderr
    assert sorted(p.name for p in (tmp_path / "all").iterdir()) == ["scene_0000", "scene_0001"]
    piped = run_scarp("pose", "-", "--format", "ply", "--scene", "--json", stdin=one.read_bytes())
    lines = [json.loads(line) for line in piped.stdout.splitlines()]
    assert piped.returncode == 0 and [r["id"] for r in lines] == list(range(len(record["objects"])))
    assert all(len(r["matrix"]) == 4 and r["plane"] for r in lines)
    assert [r["free_space"] for r in lines] == [o["free_space"] for o in record["objects"]]
    blind = run_scarp("pose", str(one), "--scene", "--json", "--viewpoint", "none")
    assert blind.returncode == 0 and all(json.loads(line)["free_space"] is None for line in blind.stdout.splitlines())
    grasped = run_scarp("grasp", str(one), "--scene", "--complete", "-o", str(tmp_path / "grasps.json"))
    assert grasped.returncode == 0, grasped.stderr
    grasps = json.loads((tmp_path / "grasps.json").read_text())
    assert grasps["scene"] and len(grasps["objects"]) == len(record["objects"])
    assert all(0 <= g["object"] < len(record["objects"]) for g in grasps["grasps"])
    assert run_scarp("grasp", str(one), "--scene").returncode == 2
    no_out = run_scarp("complete", str(one), "--scene")
    assert no_out.returncode == 2 and b"-o FOLDER" in no_out.stderr
    np.savetxt(tmp_path / "table.xyz", _table(rng, 5000))
    empty = run_scarp("complete", str(tmp_path / "table.xyz"), "--scene", "-o", str(tmp_path / "empty"))
    assert empty.returncode == 0 and b"no object found on the table" in empty.stderr
    assert json.loads((tmp_path / "empty" / "scene.json").read_text())["objects"] == []


def test_grasps_under_the_table_are_found():
    from scarp.scene.grasp import below_table

    plane = np.array([0.0, 0.0, 1.0, 0.0])
    down = np.diag([1.0, -1.0, -1.0])  # approach (the gripper's z) pointing down at the table
    rotation = np.stack([down, down, np.eye(3)])
    # Fingertips 1 cm over the table; 5 mm into it; pointing up from 1 cm above (the palm is lower).
    translation = np.array([[0, 0, 0.01], [0, 0, -0.005], [0, 0, 0.01]])
    assert below_table(rotation, translation, np.full(3, 0.04), plane).tolist() == [False, True, True]


def test_scene_grasps_clear_the_table_and_the_other_objects(named):
    from scarp.scene.grasp import scene_grasps

    scene, result = named
    per_object = scene_grasps(scene.points, result, count=30)
    assert sum(len(o["grasps"]) for o in per_object) > 0
    owner = np.full(len(scene.points), -1)
    for k, found in enumerate(result.objects):
        owner[found.indices] = k
    # Checked by a naive reference, not by the filters that dropped the others: a 5 x 5 x 5 grid in
    # each finger and the palm lies above the table, and no other point lies in any of those boxes.
    grid = np.stack(np.meshgrid(*[np.linspace(0, 1, 5)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    for o in per_object:
        grasps = o["grasps"]
        others = np.vstack([scene.points[owner != o["id"]]]
                           + [p.completion.points for j, p in enumerate(result.objects) if j != o["id"]])
        for rotation, translation, opening in zip(grasps.rotation, grasps.translation, grasps.opening):
            for part in ("left", "right", "palm"):
                low, high = PANDA.boxes(opening)[part]
                inside = low + grid * (high - low)
                assert ((inside @ rotation.T + translation) @ result.plane[:3] + result.plane[3] >= -1e-9).all()
                local = (others - translation) @ rotation
                assert not np.all((local >= low) & (local <= high), axis=1).any()
