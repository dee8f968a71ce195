"""The --ray paths on a local Ray of 2 CPUs: the same outputs as the local path, failures, resumption,
and synth bytes."""

import hashlib
import json

import numpy as np
import pytest

pytest.importorskip("ray")
pytest.importorskip("torch")
pytestmark = pytest.mark.ray

from test_inference import _cloud, weights  # noqa: E402, F401

from scarp.io import read_points, write_points  # noqa: E402


@pytest.fixture(scope="module")
def cluster(weights):
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"SCARP_WEIGHTS": str(weights), "OMP_NUM_THREADS": "1"}})
    yield weights
    ray.shutdown()


@pytest.fixture
def scans(tmp_path):
    folder = tmp_path / "scans"
    (folder / "shelf").mkdir(parents=True)
    for k in range(200):
        write_points(folder / ("shelf" if k % 4 == 0 else "") / f"s{k:03d}.ply", _cloud(k, 200) + k)
    return folder


def test_ray_gives_the_local_outputs_and_reports_a_corrupt_file(cluster, scans, tmp_path, monkeypatch):
    from scarp.inference.files import complete_files

    monkeypatch.setenv("SCARP_WEIGHTS", str(cluster))
    (scans / "bad.ply").write_text("ply\nformat ascii 1.0\nelement vertex 5\n")
    local = complete_files(inputs=[str(scans)], out=str(tmp_path / "local"), category="mug")
    remote = complete_files(inputs=[str(scans)], out=str(tmp_path / "ray"), category="mug", ray="local",
                            pose_json=True)
    assert local.done == remote.done == 200
    assert [f for f, _ in remote.failures] == [str(scans / "bad.ply")] and not (tmp_path / "ray" / "bad.ply").exists()
    for path in sorted((tmp_path / "local").rglob("*.ply")):
        a = read_points(path).points
        b = read_points(tmp_path / "ray" / path.relative_to(tmp_path / "local")).points
        extent = np.abs(a - a.mean(axis=0)).max()
        assert np.abs(a - b).max() <= 1e-6 * extent
    assert (tmp_path / "ray" / "shelf" / "s000.ply.pose.json").exists()


def test_ray_skip_existing_resumes(cluster, scans, tmp_path, monkeypatch):
    from scarp.inference.files import complete_files

    monkeypatch.setenv("SCARP_WEIGHTS", str(cluster))
    out = tmp_path / "out"
    first = complete_files(inputs=[str(scans / "shelf")], out=str(out), category="mug", ray="local")
    assert first.done == 50
    (out / "s004.ply").unlink()
    again = complete_files(inputs=[str(scans / "shelf")], out=str(out), category="mug", ray="local",
                           skip_existing=True)
    assert (again.done, again.skipped) == (1, 49) and (out / "s004.ply").exists()


def test_ray_pose_records_match_the_local_ones(cluster, scans, monkeypatch):
    from scarp.inference.files import pose_files

    monkeypatch.setenv("SCARP_WEIGHTS", str(cluster))
    inputs = [str(scans / "shelf")]
    local = {r["file"]: r for r in pose_files(inputs=inputs, category="mug")}
    remote = {r["file"]: r for r in pose_files(inputs=inputs, category="mug", ray="local")}
    assert local.keys() == remote.keys()
    for name, record in local.items():
        np.testing.assert_allclose(remote[name]["matrix"], record["matrix"], atol=1e-6 * (1 + np.abs(record["matrix"]).max()))


def test_ray_returns_the_low_confidence_notes(cluster, tmp_path, monkeypatch):
    from test_free_space import _camera_frame_view

    from scarp.inference.files import complete_files, pose_files
    from scarp.inference.batch import Summary

    monkeypatch.setenv("SCARP_WEIGHTS", str(cluster))
    (tmp_path / "views").mkdir()
    for seed in (5, 6):
        write_points(tmp_path / "views" / f"v{seed}.ply", _camera_frame_view(seed=seed)[0])
    inputs = [str(tmp_path / "views")]
    local = complete_files(inputs=inputs, out=str(tmp_path / "local"), category="mug", min_confidence=1.0)
    remote = complete_files(inputs=inputs, out=str(tmp_path / "ray"), category="mug", min_confidence=1.0, ray="local")
    assert len(local.notes) == 2 and sorted(remote.notes) == sorted(local.notes)
    notes = {}
    for ray in (None, "local"):
        summary = Summary()
        list(pose_files(inputs=inputs, category="mug", ray=ray, summary=summary))
        notes[ray] = sorted(summary.notes)
    assert notes[None] == notes["local"]


def test_ray_synth_gives_the_local_bytes(cluster, tmp_path):
    from scarp.data.synth import Recipe, synthesize

    recipe = Recipe(category="can", n=40, seed=2, shard_size=8)
    synthesize(recipe=recipe, out=tmp_path / "local", workers=1)
    synthesize(recipe=recipe, out=tmp_path / "ray", ray="local")

    def digest(folder):
        return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in sorted(folder.rglob("*")) if p.is_file()}

    assert digest(tmp_path / "local") == digest(tmp_path / "ray")


def test_without_ray_the_message_says_how_to_install(monkeypatch):
    import builtins

    from scarp.errors import ScarpError
    from scarp.cluster import import_ray

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray" or name.startswith("ray."):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(ScarpError, match=r"pip install 'scarp\[ray\]'"):
        import_ray()
