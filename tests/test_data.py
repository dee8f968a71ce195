"""Procedural shapes, ray-cast views and dataset records."""

import dataclasses
import hashlib
import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import run_scarp
from scarp.data.records import SPLITS, load_split, read_meta
from scarp.data.shapes import CATEGORIES, area_centroid, make_shape
from scarp.data.shapes.build import rotation_z
from scarp.data.synth import Recipe, from_meshes, plan, synthesize
from scarp.data.views import ViewConfig, Viewer
from scarp.errors import ScarpError
from scarp.geometry.transforms import apply_pose, invert_pose

SEEDS = range(4)


def _self_match(points: np.ndarray, moved: np.ndarray) -> float:
    return float(cKDTree(points).query(moved)[0].max())


@pytest.mark.parametrize("name", list(CATEGORIES))
def test_canonical_frame(name):
    for seed in SEEDS:
        shape = make_shape(name, seed)
        v = shape.vertices
        np.testing.assert_allclose(area_centroid(v, shape.faces), 0, atol=1e-4)
        assert np.linalg.norm(v, axis=1).max() == pytest.approx(1.0, abs=1e-12)
        # +x front on the mirror plane y = 0, which the whole shape respects.
        assert shape.front[0] > 0.2 and abs(shape.front[1]) < 1e-9
        assert _self_match(v, v * [1, -1, 1]) < 1e-6


@pytest.mark.parametrize("name", [n for n, c in CATEGORIES.items() if c.symmetry != "none"])
def test_declared_symmetry_holds(name):
    angle = np.pi if CATEGORIES[name].symmetry == "2-fold-z" else 2 * np.pi / 48
    for seed in SEEDS:
        v = make_shape(name, seed).vertices
        assert _self_match(v, v @ rotation_z(angle).T) < 1e-6


def test_shapes_vary_and_repeat():
    a, b = make_shape("mug", 1), make_shape("mug", 2)
    assert a.params != b.params
    again = make_shape("mug", 1)
    np.testing.assert_array_equal(a.vertices, again.vertices)


@pytest.mark.parametrize("pose", ["so3", "tabletop"])
def test_partial_points_lie_on_the_surface(pose):
    shape = make_shape("chair", 3)
    viewer = Viewer(shape.vertices, shape.faces, ViewConfig(pose=pose, range_noise=0, dropout=0, flying=0, stray=0))
    for k in range(5):
        view = viewer.view(np.random.default_rng(k))
        assert viewer.distance_to_surface(view.partial_canonical).max() <= 1e-5
        back = invert_pose(view.partial.astype(np.float64), view.rotation, view.translation, view.scale)
        np.testing.assert_allclose(back, view.partial_canonical, atol=1e-5 * max(1, np.abs(view.translation).max()))
        np.testing.assert_allclose(view.rotation @ view.rotation.T, np.eye(3), atol=1e-12)
        if pose == "tabletop":
            assert view.rotation[2, 2] > np.cos(np.radians(10.01))


def test_partial_view_shows_one_side():
    # A ray-cast view of a convex-ish object sees less than the whole surface.
    shape = make_shape("can", 0)
    viewer = Viewer(shape.vertices, shape.faces, ViewConfig())
    view = viewer.view(np.random.default_rng(0))
    eye_c = (view.eye - view.translation) @ view.rotation / view.scale
    facing = (view.partial_canonical @ eye_c) / np.linalg.norm(eye_c)
    assert np.mean(facing > -0.2) > 0.9


def test_flying_pixels_and_stray_points_are_off_the_surface_and_counted():
    shape = make_shape("mug", 2)
    clean = ViewConfig(range_noise=0, dropout=0, flying=0, stray=0)
    viewer = Viewer(shape.vertices, shape.faces, dataclasses.replace(clean, stray=0.2))
    for k in range(4):
        view = viewer.view(np.random.default_rng(k))
        off = viewer.distance_to_surface(view.partial_canonical) > 1e-4
        assert off.mean() <= 0.2 + 1e-9
        back = invert_pose(view.partial.astype(np.float64), view.rotation, view.translation, view.scale)
        np.testing.assert_allclose(back, view.partial_canonical, atol=1e-5 * max(1, np.abs(view.translation).max()))
        low, high = view.partial[~off].min(axis=0), view.partial[~off].max(axis=0)
        grown = 0.75 * (high - low) + 1e-6
        assert (np.abs(view.partial[off] - (low + high) / 2) <= grown * 1.01 + 1e-3).all()
    flying = Viewer(shape.vertices, shape.faces, dataclasses.replace(clean, flying=1.0))
    views = [flying.view(np.random.default_rng(k)) for k in range(4)]
    distance = np.concatenate([flying.distance_to_surface(v.partial_canonical) for v in views])
    # Every edge pixel flies, by up to one radius behind the surface; the rest stay on it.
    assert 0.02 < (distance > 1e-3).mean() < 0.6 and distance.max() <= 1.0 + 1e-3


def test_noise_and_dropout_move_points_off_the_surface():
    shape = make_shape("bowl", 0)
    viewer = Viewer(shape.vertices, shape.faces, ViewConfig(range_noise=0.01, dropout=0.3))
    view = viewer.view(np.random.default_rng(0))
    back = invert_pose(view.partial.astype(np.float64), view.rotation, view.translation, view.scale)
    assert viewer.distance_to_surface(back).max() > 1e-3


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data") / "mug"
    synthesize(recipe=Recipe(category="mug", n=60, seed=5, shard_size=16), out=out)
    return out


def test_records_hold_consistent_poses(dataset):
    for split in SPLITS:
        data = load_split(dataset, split)
        for k in range(len(data["scale"])):
            expected = apply_pose(data["full"][k].astype(np.float64), data["rotation"][k], data["translation"][k],
                                  data["scale"][k])
            np.testing.assert_allclose(data["full_observed"][k], expected, rtol=1e-6, atol=1e-6)
        assert data["partial"].shape[1:] == (1024, 3) and data["full"].shape[1:] == (2048, 3)
        assert set(data["category"]) == {"mug"}
        json.loads(data["params"][0])


def test_splits_share_no_shape(dataset):
    seeds = {split: set(load_split(dataset, split)["shape_seed"].tolist()) for split in SPLITS}
    assert not seeds["train"] & seeds["val"] and not seeds["train"] & seeds["test"] and not seeds["val"] & seeds["test"]
    meta = read_meta(dataset)
    assert sum(meta["counts"].values()) == 60
    assert meta["counts"] == {split: len(load_split(dataset, split)["scale"]) for split in SPLITS}


def test_plan_splits_by_shape():
    items = plan(Recipe(category="can", n=500, seed=1, views_per_shape=3))
    shapes = {split: {i for i, _ in v} for split, v in items.items()}
    assert sum(len(v) for v in items.values()) == 500
    assert not shapes["train"] & shapes["test"]
    assert 0.65 < len(items["train"]) / 500 < 0.95


def _digest(folder):
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*.npz"))}


def test_same_seed_same_bytes_whatever_the_workers(tmp_path):
    recipe = Recipe(category="bottle", n=24, seed=3, shard_size=8)
    synthesize(recipe=recipe, out=tmp_path / "a")
    synthesize(recipe=recipe, out=tmp_path / "b", workers=2)
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b") != {}
    synthesize(recipe=Recipe(category="bottle", n=24, seed=4, shard_size=8), out=tmp_path / "c")
    assert _digest(tmp_path / "a") != _digest(tmp_path / "c")


def test_halfspace_method_cuts_the_surface_by_a_plane_through_the_centre(tmp_path):
    from scipy.optimize import linprog
    from scipy.spatial import cKDTree

    synthesize(recipe=Recipe(category="can", n=4, view=ViewConfig(method="halfspace", stray=0.0)), out=tmp_path / "h")
    data = load_split(tmp_path / "h", "train") if (tmp_path / "h" / "train" / "shard-00000.npz").exists() \
        else load_split(tmp_path / "h", "test")
    assert data["partial"].shape[1:] == (1024, 3)
    for k in range(len(data["partial"])):
        rotation, translation, scale = data["rotation"][k], data["translation"][k], float(data["scale"][k])
        canonical = (data["partial"][k].astype(np.float64) - translation) @ rotation / scale
        full = data["full"][k].astype(np.float64)
        # On the surface: as near the full samples as they are to one another.
        spacing = np.median(cKDTree(full).query(full, k=2)[0][:, 1])
        assert np.median(cKDTree(full).query(canonical)[0]) < 2 * spacing
        # All on one side of a plane through the origin: n with q . n >= 1 for every point exists.
        found = linprog(np.zeros(3), A_ub=-canonical, b_ub=-np.ones(len(canonical)), bounds=[(None, None)] * 3)
        assert found.status == 0
        # And that side holds about half of the surface, not a cap.
        assert 0.3 < np.mean(full @ found.x > 0) < 0.7


def test_from_meshes_normalises(tmp_path):
    import trimesh

    folder = tmp_path / "meshes"
    folder.mkdir()
    box = trimesh.creation.box(extents=(4.0, 2.0, 6.0))
    box.apply_translation((10.0, 0.0, 3.0))
    box.export(folder / "box.obj")
    meta = from_meshes(folder=folder, category_name="can", out=tmp_path / "real", views=3, up="y")
    assert meta["counts"]["test"] == 3
    digest = hashlib.sha256((folder / "box.obj").read_bytes()).hexdigest()
    assert meta["recipe"]["sha256"] == [digest]
    assert meta["recipe"]["list_sha256"] == hashlib.sha256(f"{digest}  box.obj\n".encode()).hexdigest()
    data = load_split(tmp_path / "real", "test")
    full = data["full"][0].astype(np.float64)
    assert np.linalg.norm(full, axis=1).max() <= 1 + 1e-6
    np.testing.assert_allclose(full.mean(axis=0), 0, atol=0.05)
    # y-up: the 2-unit side (y) now lies along z.
    extent = np.ptp(full, axis=0)
    assert extent[2] < extent[0] and extent[2] < extent[1]

    # Per-file: the same box z-up, and a copy named to match --y-up, in one folder.
    box.export(folder / "tall_y.obj")
    from_meshes(folder=folder, category_name="can", out=tmp_path / "mixed", views=1, y_up=["*_y.obj"])
    mixed = load_split(tmp_path / "mixed", "test")
    sources = [json.loads(p)["source"] for p in mixed["params"]]
    heights = {name: np.ptp(full[:, 2]) for name, full in zip(sources, mixed["full"].astype(np.float64))}
    assert heights["box.obj"] > heights["tall_y.obj"]


def test_from_meshes_turns_matching_meshes_about_up(tmp_path):
    import trimesh

    from scarp.data.synth import record_mesh

    folder = tmp_path / "meshes"
    folder.mkdir()
    # A wedge longer along y whose thick end is at -y: turned by +90 degrees, the thick end is at +x.
    wedge = trimesh.Trimesh([[0, -2, 0], [1, -2, 0], [0, 2, 0], [0, -2, 1]],
                            [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    wedge.export(folder / "side.obj")
    wedge.export(folder / "kept.obj")
    meta = from_meshes(folder=folder, category_name="can", out=tmp_path / "t", views=1, turn=["side*=90"])
    data = load_split(tmp_path / "t", "test")
    for full, params in zip(data["full"].astype(np.float64), data["params"]):
        extent = np.ptp(full, axis=0)
        info = json.loads(params)
        if info["source"] == "side.obj":
            assert info["turn"] == 90.0 and extent[0] > 2 * extent[1]
            vertices, _ = record_mesh(meta, 0, str(params))
            # The thick end's three corners are the ones furthest along +x.
            assert np.isclose(vertices[:, 0], vertices[:, 0].max()).sum() == 3
            np.testing.assert_allclose(np.abs(vertices).max(axis=0), np.abs(full).max(axis=0), atol=0.05)
        else:
            assert "turn" not in info and extent[1] > 2 * extent[0]
    with pytest.raises(ScarpError, match="--turn takes GLOB=DEGREES"):
        from_meshes(folder=folder, category_name="can", out=tmp_path / "bad", turn=["side*"])


def test_from_meshes_stretch(tmp_path):
    import trimesh

    from scarp.data.synth import record_mesh

    folder = tmp_path / "meshes"
    folder.mkdir()
    trimesh.creation.box(extents=(2.0, 2.0, 2.0)).export(folder / "cube.obj")
    meta = from_meshes(folder=folder, category_name="can", out=tmp_path / "s", views=4, stretch=2.0)
    data = load_split(tmp_path / "s", "test")
    shapes = set()
    for full, params in zip(data["full"].astype(np.float64), data["params"]):
        factors = np.array(json.loads(params)["stretch"])
        assert np.all((factors >= 0.5) & (factors <= 2.0))
        # The cube's extents follow the factors, back at unit radius.
        np.testing.assert_allclose(np.ptp(full, axis=0) / np.ptp(full, axis=0).max(), factors / factors.max(),
                                   atol=0.03)
        assert np.linalg.norm(full, axis=1).max() <= 1 + 1e-6
        vertices, _ = record_mesh(meta, 0, str(params))
        np.testing.assert_allclose(np.abs(vertices).max(axis=0), np.abs(full).max(axis=0), atol=0.03)
        shapes.add(tuple(factors))
    assert len(shapes) == 4
    # The stretch draws apart from the poses: the same seed sees the cube from the same poses.
    from_meshes(folder=folder, category_name="can", out=tmp_path / "p", views=4)
    plain = load_split(tmp_path / "p", "test")
    np.testing.assert_array_equal(plain["rotation"], data["rotation"])
    with pytest.raises(ScarpError, match="--stretch must be at least 1"):
        from_meshes(folder=folder, category_name="can", out=tmp_path / "bad", stretch=0.5)


def test_synth_stretch(tmp_path):
    from scipy.spatial import cKDTree

    from scarp.data.synth import record_mesh
    from scarp.io.mesh import sample_mesh

    plain = Recipe(category="chair", n=8, seed=2, shard_size=8)
    synthesize(recipe=plain, out=tmp_path / "p")
    synthesize(recipe=Recipe(category="chair", n=8, seed=2, shard_size=8, stretch=1.5), out=tmp_path / "s")
    meta = json.loads((tmp_path / "s" / "meta.json").read_text())
    assert meta["recipe"]["stretch"] == 1.5
    assert "stretch" not in json.loads((tmp_path / "p" / "meta.json").read_text())["recipe"]
    fars = []
    for split in ("train", "val", "test"):
        if not (tmp_path / "p" / split / "shard-00000.npz").exists():
            continue
        a, b = load_split(tmp_path / "p", split), load_split(tmp_path / "s", split)
        np.testing.assert_array_equal(a["rotation"], b["rotation"])
        for seed, params_a, params_b, full in zip(b["shape_seed"], a["params"], b["params"], b["full"]):
            drawn, stretched = json.loads(str(params_a)), json.loads(str(params_b))
            factors = np.array(stretched.pop("stretch"))
            assert stretched == drawn and np.all((factors >= 1 / 1.5) & (factors <= 1.5))
            # The full points lie on the stretched mesh the record names, not on the one drawn.
            vertices, faces = record_mesh(meta, int(seed), str(params_b))
            assert np.linalg.norm(vertices, axis=1).max() == pytest.approx(1.0)
            near = cKDTree(sample_mesh(vertices, faces, 20000, seed=0)).query(full)[0].max()
            drawn_mesh = record_mesh(meta, int(seed), str(params_a))
            far = cKDTree(sample_mesh(*drawn_mesh, 20000, seed=0)).query(full)[0].max()
            assert near < 0.03
            fars.append(far)
    assert max(fars) > 0.1
    with pytest.raises(ScarpError, match="--stretch must be at least 1"):
        Recipe(category="chair", n=8, stretch=0.9).check()


@pytest.mark.parametrize("kwargs,words", [
    (dict(category="mug", n=-5), "--n must be a positive"),
    (dict(category="teapot", n=5), "unknown category"),
    (dict(category="mug", n=5, view=ViewConfig(n_partial=0)), "must be positive"),
    (dict(category="mug", n=5, view=ViewConfig(pose="upside")), "pose must be"),
])
def test_bad_parameters(tmp_path, kwargs, words):
    with pytest.raises(ScarpError, match=words):
        synthesize(recipe=Recipe(**kwargs), out=tmp_path / "x")


def test_unwritable_output(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ScarpError, match="cannot create|not a folder"):
        synthesize(recipe=Recipe(category="mug", n=2), out=tmp_path / "file" / "data")
    with pytest.raises(ScarpError, match="not a folder"):
        synthesize(recipe=Recipe(category="mug", n=2), out=tmp_path / "file")


@pytest.mark.parametrize("args,words", [
    (["--category", "mug", "--n", "-1"], "--n must be a positive"),
    (["--category", "teapot", "--n", "3"], "unknown category"),
])
def test_cli_bad_parameters(tmp_path, args, words):
    done = run_scarp("data", "synth", *args, "--out", str(tmp_path / "d"))
    assert done.returncode == 2 and words in done.stderr.decode() and len(done.stderr.splitlines()) == 1


def test_cli_synth_refuses_a_full_folder(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "keep.txt").write_text("mine")
    done = run_scarp("data", "synth", "--category", "can", "--n", "2", "--out", str(tmp_path / "d"))
    assert done.returncode == 2 and "--overwrite" in done.stderr.decode()
    assert (tmp_path / "d" / "keep.txt").read_text() == "mine"


def test_render_writes_a_png(tmp_path, rng):
    from scarp.io import write_points

    write_points(tmp_path / "a.ply", rng.normal(size=(300, 3)))
    write_points(tmp_path / "b.xyz", rng.normal(size=(300, 3)) + 1)
    done = run_scarp("render", str(tmp_path / "a.ply"), str(tmp_path / "b.xyz"), "-o", str(tmp_path / "p.png"))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    done = run_scarp("render", f"{tmp_path / 'a.ply'}+{tmp_path / 'b.xyz'}", str(tmp_path / "a.ply"), "--grid", "2",
                     "--titles", "one", "-o", str(tmp_path / "q.png"))
    assert done.returncode == 2 and "captions" in done.stderr.decode() and not (tmp_path / "q.png").exists()
