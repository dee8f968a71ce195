"""Completer API and the complete / pose / canonicalize commands, with a small random model."""

import json
import os

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("e3nn")

from conftest import run_scarp  # noqa: E402
from scarp import Completer, ScarpError  # noqa: E402
from scarp.io import read_points, write_points  # noqa: E402
from scarp.model import Scarp, ScarpConfig  # noqa: E402

SMALL = ScarpConfig(input_points=64, pose_levels=(32, 16, 8), pose_widths=(8, 4, 2), neighbours=8, code=16,
                    shape_features=32, pointnet_width=8, generator_features=(32, 32, 16, 3),
                    generator_degrees=(2, 4, 8))


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    from safetensors.torch import save_file

    from scarp.inference.weights import sha256_of

    folder = tmp_path_factory.mktemp("weights")
    torch.manual_seed(0)
    save_file(Scarp(SMALL).state_dict(), str(folder / "mug.safetensors"))
    card = dict(category="mug", kind="scarp", weights="mug.safetensors", sha256=sha256_of(folder / "mug.safetensors"),
                parameters=0, config=SMALL.to_dict(), evaluation={"scarp": {"cd_x1e3": 1.0}})
    (folder / "mug.json").write_text(json.dumps(card))
    return folder


@pytest.fixture
def env(weights, monkeypatch):
    monkeypatch.setenv("SCARP_WEIGHTS", str(weights))
    return dict(os.environ)


def _cloud(seed=0, n=300):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)) * [0.05, 0.03, 0.02]


@pytest.mark.parametrize("refine", [True, False])
def test_completion_is_consistent_with_its_pose(env, refine):
    result = Completer.from_pretrained("mug", refine=refine).complete(_cloud())
    assert result.points.shape == (64, 3) and result.category == "mug" and 0 <= result.score <= 1
    expected = result.scale * result.canonical @ result.rotation.T + result.translation
    np.testing.assert_allclose(result.points, expected, atol=1e-6)


def test_observed_points_are_kept_input_points_after_the_completion(env):
    cloud = np.vstack([_cloud(2, 3000), [[5.0, 5.0, 5.0]]])  # denser than a training view, one stray point
    completer = Completer.from_pretrained("mug")
    result = completer.complete(cloud)
    observed = result.observed
    assert len(observed) <= completer.view_points < result.kept.sum()
    assert np.isin(observed, cloud[result.kept]).all(axis=1).all()
    assert not np.isclose(observed, 5.0).all(axis=1).any()
    np.testing.assert_array_equal(result.with_observed, np.vstack([result.points, observed]))


@pytest.mark.parametrize("factor,shift", [(1e3, 0.0), (1e-3, 0.0), (1.0, 1e4)])
def test_units_and_position_do_not_change_the_completion(env, factor, shift):
    completer = Completer.from_pretrained("mug")
    x = _cloud(1)
    a, b = completer.complete(x), completer.complete(factor * x + shift)
    np.testing.assert_allclose(b.points, factor * a.points + shift, rtol=1e-5, atol=1e-5 * factor)
    np.testing.assert_allclose(b.scale, factor * a.scale, rtol=1e-5)
    np.testing.assert_allclose(b.canonical, a.canonical, atol=1e-5)


def test_completion_rotates_with_the_input(env):
    from scipy.spatial.transform import Rotation

    completer = Completer.from_pretrained("mug")
    x = _cloud(5)
    r = Rotation.random(random_state=5).as_matrix()
    a, b = completer.complete(x), completer.complete(x @ r.T)
    np.testing.assert_allclose(b.points, a.points @ r.T, atol=1e-5)
    np.testing.assert_allclose(b.rotation, r @ a.rotation, atol=1e-4)


def test_refinement_is_a_rigid_motion_of_the_network_output(env):
    x = _cloud(4)
    raw = Completer.from_pretrained("mug", refine=False).complete(x)
    refined = Completer.from_pretrained("mug").complete(x)
    fix = refined.rotation @ raw.rotation.T
    shift = refined.translation - raw.translation @ fix.T
    np.testing.assert_allclose(fix @ fix.T, np.eye(3), atol=1e-6)
    np.testing.assert_allclose(raw.points @ fix.T + shift, refined.points, atol=1e-6)
    np.testing.assert_allclose(refined.canonical, raw.canonical)
    assert refined.scale == raw.scale


def test_clouds_prepared_together_are_prepared_as_alone():
    from scarp.inference.completer import prepare_input, prepare_inputs

    clouds = [_cloud(11, 300), _cloud(12, 2000), _cloud(13, 100), _cloud(14, 700)]
    together = prepare_inputs(clouds, size=128, view_points=1024)
    for cloud, prepared in zip(clouds, together):
        alone = prepare_input(cloud, size=128, view_points=1024)
        assert np.array_equal(prepared.local, alone.local) and np.array_equal(prepared.points, alone.points)
    assert together[2].local.shape == (128, 3)  # fewer points than the network takes: some repeat


def test_a_prepared_cloud_drawn_at_another_size_is_drawn_as_at_that_size():
    from scarp.inference.completer import prepare_input

    cloud = _cloud(15, 900)
    prepared = prepare_input(cloud, size=128, view_points=1024)
    assert prepared.sampled(128) is prepared.local
    for size in (256, 2000):
        np.testing.assert_array_equal(prepared.sampled(size), prepare_input(cloud, size=size, view_points=1024).local)
    # Naive: every drawn point is one of the cleaned points, normalised as local is.
    normalised = ((prepared.points - prepared.centre) / prepared.extent).astype(np.float32)
    drawn = prepared.sampled(256)
    assert drawn.dtype == np.float32 and drawn.shape == (256, 3)
    assert all((normalised == row).all(axis=1).any() for row in drawn)


def test_batches_and_sizes(env):
    completer = Completer.from_pretrained("mug")
    results = completer.complete([_cloud(2, 64), _cloud(3, 1000)])
    assert len(results) == 2 and all(r.points.shape == (64, 3) for r in results)


@pytest.mark.parametrize("cloud,words", [(np.zeros((30, 3)), "at least 64"), (np.ones((100, 3)), "identical")])
def test_unusable_inputs_are_rejected(env, cloud, words):
    with pytest.raises(ScarpError, match=words):
        Completer.from_pretrained("mug").complete(cloud)


def test_checksum_and_card_are_enforced(weights, tmp_path):
    import shutil

    shutil.copy(weights / "mug.safetensors", tmp_path / "mug.safetensors")
    with pytest.raises(ScarpError, match="no card"):
        Completer.load(tmp_path / "mug.safetensors")
    card = json.loads((weights / "mug.json").read_text())
    (tmp_path / "mug.json").write_text(json.dumps(dict(card, sha256="0" * 64)))
    with pytest.raises(ScarpError, match="sha256"):
        Completer.load(tmp_path / "mug.json")


def test_cli_complete_file_folder_and_pipe(env, tmp_path):
    scans = tmp_path / "scans"
    (scans / "shelf").mkdir(parents=True)
    write_points(scans / "a.ply", _cloud(4))
    write_points(scans / "shelf" / "b.pcd", _cloud(5))
    done = run_scarp("complete", str(scans / "a.ply"), "-o", str(tmp_path / "one.ply"), "--category", "mug",
                     "--pose-json")
    assert done.returncode == 0, done.stderr
    written = read_points(tmp_path / "one.ply").points
    kept = json.loads((tmp_path / "one.ply.pose.json").read_text())["observed_points"]
    # The completion, then the input's measured surface in its order: every point the cleaning kept
    # (more than the card's view size: the network saw a subsample of them) and any it dropped that
    # is not isolated.
    assert 64 + kept <= len(written) <= 64 + 300 and kept > 128
    source = _cloud(4)
    rows = [np.flatnonzero(np.all(np.isclose(source, point, atol=1e-6), axis=1)) for point in written[64:]]
    assert all(len(r) == 1 for r in rows) and np.all(np.diff([r[0] for r in rows]) > 0)
    alone = run_scarp("complete", str(scans / "a.ply"), "-o", str(tmp_path / "alone.ply"), "--category", "mug",
                      "--completion-only")
    assert alone.returncode == 0, alone.stderr
    assert np.array_equal(read_points(tmp_path / "alone.ply").points, written[:64])
    assert set(json.loads((tmp_path / "one.ply.pose.json").read_text())) >= {"rotation", "quaternion", "scale"}
    merged = run_scarp("complete", str(scans), "-o", str(tmp_path / "out"), "--merge")
    assert merged.returncode == 2 and b"--merge is for --scene" in merged.stderr and not (tmp_path / "out").exists()
    done = run_scarp("complete", str(scans), "-o", str(tmp_path / "out"), "--workers", "2", "--pose-json")
    assert done.returncode == 0, done.stderr
    kept = json.loads((tmp_path / "out" / "shelf" / "b.pcd.pose.json").read_text())["observed_points"]
    assert 0.8 * 300 <= kept <= 300
    assert 64 + kept <= len(read_points(tmp_path / "out" / "shelf" / "b.pcd").points) <= 64 + 300
    again = run_scarp("complete", str(scans), "-o", str(tmp_path / "out"), "--skip-existing")
    assert again.returncode == 0 and "2 skipped" in again.stderr.decode()
    piped = run_scarp("complete", "-", "-o", "-", "--format", "ply", stdin=(scans / "a.ply").read_bytes())
    assert piped.returncode == 0 and piped.stdout.startswith(b"ply")


def test_cli_complete_reports_failures_and_exits_1(env, tmp_path):
    scans = tmp_path / "scans"
    scans.mkdir()
    write_points(scans / "good.ply", _cloud(6))
    write_points(scans / "tiny.ply", _cloud(7, 10))
    done = run_scarp("complete", str(scans), "-o", str(tmp_path / "out"))
    assert done.returncode == 1
    assert "tiny.ply" in done.stderr.decode() and "1 completed" in done.stderr.decode()
    assert (tmp_path / "out" / "good.ply").exists() and not (tmp_path / "out" / "tiny.ply").exists()


def test_processes_write_what_one_process_writes(env, tmp_path):
    from scarp.inference.files import BATCH, complete_files

    scans = tmp_path / "scans"
    scans.mkdir()
    for k in range(BATCH + 8):
        write_points(scans / f"s{k:02d}.ply", _cloud(100 + k))
    write_points(scans / "tiny.ply", _cloud(1, 10))
    alone = complete_files(inputs=[str(scans)], out=str(tmp_path / "one"), category="mug", jobs=1)
    # In a fresh process the workers fork; in this one, which has run torch, they spawn.
    forked = run_scarp("complete", str(scans), "-o", str(tmp_path / "forked"), "--category", "mug", "--jobs", "2")
    spawned = complete_files(inputs=[str(scans)], out=str(tmp_path / "spawned"), category="mug", jobs=2)
    assert forked.returncode == 1 and f"{BATCH + 8} completed" in forked.stderr.decode()
    assert (alone.done, spawned.done) == (BATCH + 8, BATCH + 8)
    assert [source for source, _ in spawned.failures] == [str(scans / "tiny.ply")] == [s for s, _ in alone.failures]
    assert sorted(spawned.written) == sorted(p.replace("/one/", "/spawned/") for p in alone.written)
    for k in range(BATCH + 8):
        own = read_points(tmp_path / "one" / f"s{k:02d}.ply").points
        for other in ("forked", "spawned"):
            np.testing.assert_allclose(read_points(tmp_path / other / f"s{k:02d}.ply").points, own, atol=1e-5)
    with pytest.raises(ScarpError, match="--jobs"):
        complete_files(inputs=[str(scans)], out=str(tmp_path / "no"), category="mug", jobs=-1)


def test_cli_pose_json_and_canonicalize(env, tmp_path):
    write_points(tmp_path / "a.ply", _cloud(8))
    done = run_scarp("pose", str(tmp_path / "a.ply"), "--json")
    record = json.loads(done.stdout)
    assert list(record) == ["file", "rotation", "quaternion", "translation", "scale", "matrix", "category",
                            "probability", "score", "free_space", "typicality", "confidence", "observed_points", "input_points"]
    assert record["probability"] is None  # one model and no classifier: nothing was predicted
    assert record["input_points"] == 300 and record["observed_points"] <= 300
    matrix = np.array(record["matrix"])
    np.testing.assert_allclose(matrix[:3, :3], record["scale"] * np.array(record["rotation"]), atol=1e-9)
    done = run_scarp("canonicalize", str(tmp_path / "a.ply"), "-o", str(tmp_path / "c.ply"), "--completed")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "c.ply").exists() and (tmp_path / "c_completed.ply").exists()


def test_cli_bare_forms_write_beside_the_input(env, tmp_path):
    write_points(tmp_path / "scan.ply", _cloud(9))
    done = run_scarp("complete", "scan.ply", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    written = read_points(tmp_path / "scan.completed.ply").points
    assert written.shape[0] > 64 and written.shape[1] == 3
    assert "scan.completed.ply" in done.stderr.decode()
    again = run_scarp("complete", "scan.ply", cwd=tmp_path)
    assert again.returncode == 2 and "--overwrite" in again.stderr.decode()
    assert run_scarp("complete", "scan.ply", "--overwrite", cwd=tmp_path).returncode == 0
    assert run_scarp("complete", "scan.ply", "--format", "xyz", cwd=tmp_path).returncode == 0
    np.testing.assert_allclose(read_points(tmp_path / "scan.completed.xyz").points, written, atol=1e-5)
    piped = run_scarp("complete", "-", "--format", "ply", stdin=(tmp_path / "scan.ply").read_bytes(), cwd=tmp_path)
    assert piped.returncode == 0 and piped.stdout.startswith(b"ply")
    done = run_scarp("canonicalize", "scan.ply", cwd=tmp_path)
    assert done.returncode == 0 and (tmp_path / "scan.canonical.ply").exists()
    assert run_scarp("canonicalize", "scan.ply", cwd=tmp_path).returncode == 2
    piped = run_scarp("canonicalize", "-", "--format", "ply", stdin=(tmp_path / "scan.ply").read_bytes())
    assert piped.returncode == 0 and piped.stdout.startswith(b"ply")


def test_cli_bare_folder_mirrors_into_a_sibling(env, tmp_path):
    scans = tmp_path / "scans"
    (scans / "shelf").mkdir(parents=True)
    write_points(scans / "a.ply", _cloud(10))
    write_points(scans / "shelf" / "b.pcd", _cloud(11))
    done = run_scarp("complete", str(scans))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "scans.completed" / "a.ply").exists()
    assert (tmp_path / "scans.completed" / "shelf" / "b.pcd").exists()
    assert sorted(p.name for p in scans.rglob("*") if p.is_file()) == ["a.ply", "b.pcd"]


def test_cli_models_lists_installed(env):
    done = run_scarp("models", "--json")
    assert json.loads(done.stdout.decode().splitlines()[0])["category"] == "mug"


def test_explained_fraction_against_its_definition():
    from scarp.inference.completer import explained_fraction

    grid = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0), [0.0]), -1).reshape(-1, 3)
    assert explained_fraction(grid[:30] + [0.0, 0.0, 0.5], grid) == 1.0  # spacing 1: within reach
    assert explained_fraction(grid[:30] + [0.0, 0.0, 1.5], grid) == 0.0
    half = np.vstack([grid[:20], grid[:20] + [0.0, 0.0, 5.0]])
    assert explained_fraction(half, grid) == 0.5


def test_a_run_folder_loads_with_its_training_density(weights, tmp_path):
    import shutil

    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(weights / "mug.safetensors", run / "model.safetensors")
    # A run's config.json names its dataset by path under "data" and keeps the recipe apart.
    (run / "config.json").write_text(json.dumps(dict(kind="scarp", model=SMALL.to_dict(), category="mug",
                                                     symmetry="none", data="data/mug",
                                                     data_recipe={"view": {"n_partial": 512}})))
    completer = Completer.load(run)
    assert completer.view_points == 512
    assert completer.complete(_cloud(12, 2000)).points.shape == (64, 3)
