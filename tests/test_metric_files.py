"""What ``scarp cd``, ``emd`` and ``metrics`` run, called in-process, against naive references."""

import csv
import itertools
import json

import numpy as np
import pytest

from conftest import feed_stdin
from scarp.errors import ScarpError
from scarp.io import read_points, write_points
from scarp.io.tables import write_table
from scarp.metrics.files import (METRIC_KEYS, chamfer_files, emd_files, match_folders, mean_row, metrics_files,
                                 pair_rows)
from scarp.metrics.neighbours import nearest


def _naive_nn(x, y):
    return np.sqrt(((x[:, None] - y[None]) ** 2).sum(-1)).min(axis=1)


@pytest.fixture
def pair(tmp_path, rng):
    x, y = rng.normal(size=(40, 3)), rng.normal(size=(25, 3)) + 0.3
    write_points(tmp_path / "a.xyz", x, dtype="float64")
    write_points(tmp_path / "b.xyz", y, dtype="float64")
    return str(tmp_path / "a.xyz"), str(tmp_path / "b.xyz"), x, y


def test_nearest_against_brute_force(rng):
    query, target = rng.normal(size=(300, 3)), rng.normal(size=(70, 3))
    distances, index = nearest(query, target, workers=1)
    full = np.sqrt(((query[:, None] - target[None]) ** 2).sum(-1))
    assert distances == pytest.approx(full.min(axis=1), abs=1e-12)
    assert np.array_equal(index, full.argmin(axis=1))


# A list, not the generator itself: pytest would use a generator up on the first collection.
@pytest.mark.parametrize("l1, one_sided", list(itertools.product([False, True], repeat=2)))
def test_chamfer_files_against_naive(pair, l1, one_sided):
    a, b, x, y = pair
    xy, yx = _naive_nn(x, y), _naive_nn(y, x)
    norm = 1 if l1 else 2
    if one_sided:
        expected = np.mean(xy ** norm)
    else:
        expected = (np.mean(xy) + np.mean(yx)) / 2 if l1 else np.mean(xy ** 2) + np.mean(yx ** 2)
    result = chamfer_files(a=a, b=b, l1=l1, one_sided=one_sided, scale=1000.0, workers=1)
    assert result["cd"] == pytest.approx(1000 * expected, rel=1e-6)  # the files hold 9 digits
    assert (result["n_a"], result["n_b"], result["a"], result["b"], result["scale"]) == (40, 25, a, b, 1000.0)
    assert result["definition"].startswith("CD-L1" if l1 else "CD-L2")
    assert ("one-sided" in result["definition"]) == one_sided and result["definition"].endswith("times 1000")
    assert "times" not in chamfer_files(a=a, b=b)["definition"]


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan"), float("inf")])
def test_chamfer_files_rejects_a_bad_scale(pair, scale):
    with pytest.raises(ScarpError, match="--scale"):
        chamfer_files(a=pair[0], b=pair[1], scale=scale)


def test_two_stdin_inputs_are_an_error(pair):
    with pytest.raises(ScarpError, match="stdin"):
        chamfer_files(a="-", b="-")


def test_sample_draws_that_many_points_from_a_mesh(tmp_path):
    import trimesh

    trimesh.creation.box(extents=(1, 2, 3)).export(tmp_path / "box.obj")
    trimesh.creation.icosphere(radius=1.5).export(tmp_path / "ball.obj")
    a, b = str(tmp_path / "box.obj"), str(tmp_path / "ball.obj")
    result = chamfer_files(a=a, b=b, sample=300, seed=3)
    assert (result["n_a"], result["n_b"]) == (300, 300)
    assert result == chamfer_files(a=a, b=b, sample=300, seed=3)
    assert result["cd"] != chamfer_files(a=a, b=b, sample=300, seed=4)["cd"]


def test_emd_files_against_every_bijection(tmp_path, rng):
    x, y = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    write_points(tmp_path / "x.xyz", x, dtype="float64")
    write_points(tmp_path / "y.xyz", y, dtype="float64")
    best = min(np.linalg.norm(x - y[list(p)], axis=1).mean() for p in itertools.permutations(range(6)))
    result = emd_files(a=str(tmp_path / "x.xyz"), b=str(tmp_path / "y.xyz"))
    assert result["emd"] == pytest.approx(best, rel=1e-9) and result["exact"] and result["n"] == 6
    assert result["lower"] == pytest.approx(best) and result["upper"] == pytest.approx(best)
    approx = emd_files(a=str(tmp_path / "x.xyz"), b=str(tmp_path / "y.xyz"), approximate=True)
    assert approx["definition"].startswith("EMD upper bound") and "1024" in approx["definition"]
    assert approx["emd"] >= best - 1e-12


def test_emd_files_needs_equal_sizes(pair):
    with pytest.raises(ScarpError, match="40 points .* 25"):
        emd_files(a=pair[0], b=pair[1])


def test_metrics_files_gives_every_metric_and_checks_the_emd_mode(pair):
    a, b, x, y = pair
    values = metrics_files(a=a, b=b, threshold=0.5, emd="skip", workers=1)
    xy, yx = _naive_nn(x, y), _naive_nn(y, x)
    assert values["cd_l2"] == pytest.approx(np.mean(xy ** 2) + np.mean(yx ** 2))
    assert values["hausdorff"] == pytest.approx(max(xy.max(), yx.max()))
    precision, recall = np.mean(xy < 0.5), np.mean(yx < 0.5)
    assert values["fscore"] == pytest.approx(2 * precision * recall / (precision + recall))
    with pytest.raises(ScarpError, match="emd must be one of"):
        metrics_files(a=a, b=b, emd="fast")


def _folder(root, names, rng):
    root.mkdir()
    for name in names:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        write_points(root / name, rng.normal(size=(12, 3)))
    return root


def test_match_folders_pairs_by_relative_path_without_extension(tmp_path, rng):
    a = _folder(tmp_path / "a", ["one.ply", "sub/two.pcd", "only_a.xyz"], rng)
    b = _folder(tmp_path / "b", ["one.xyz", "sub/two.ply", "only_b.ply", "sub/three.ply"], rng)
    (a / "notes.md").write_text("not a cloud")
    pairing = match_folders(a, b)
    found = [(k, p.name, q.name) for k, p, q in pairing.pairs]
    assert found == [("one", "one.ply", "one.xyz"), ("sub/two", "two.pcd", "two.ply")]
    assert pairing.only_a == ["only_a"] and pairing.only_b == ["only_b", "sub/three"]
    with pytest.raises(ScarpError, match="not a folder"):
        match_folders(a / "one.ply", b)
    write_points(a / "one.xyz", rng.normal(size=(12, 3)))
    with pytest.raises(ScarpError, match="one.ply and one.xyz"):
        match_folders(a, b)


def test_pair_rows_report_each_pair_and_keep_going_past_a_bad_one(tmp_path, rng):
    a = _folder(tmp_path / "a", ["p.ply", "q.ply"], rng)
    b = _folder(tmp_path / "b", ["p.ply", "q.ply"], rng)
    (b / "q.ply").write_bytes(b"ply\nnot really\n")
    rows = list(pair_rows(match_folders(a, b), emd="skip", workers=1))
    assert [row["pair"] for row in rows] == ["p", "q"]
    direct = metrics_files(a=str(a / "p.ply"), b=str(b / "p.ply"), emd="skip", workers=1)
    assert rows[0]["error"] is None and all(rows[0][k] == direct[k] for k in METRIC_KEYS)
    assert "q.ply" in rows[1]["error"] and all(rows[1][k] is None for k in METRIC_KEYS)
    mean = mean_row(rows + [{"pair": "r", **dict.fromkeys(METRIC_KEYS, 1.0), "error": None}])
    assert mean["pair"] == "mean" and mean["error"] is None
    assert mean["cd_l2"] == pytest.approx((direct["cd_l2"] + 1.0) / 2)
    assert mean_row(rows[1:])["cd_l2"] is None


def test_write_table_round_trips_csv_and_jsonl(tmp_path):
    rows = [{"pair": "a", "cd": 1.5, "error": None}, {"pair": "b", "cd": None, "error": "bad", "extra": 2}]
    write_table(tmp_path / "t.jsonl", rows)
    assert [json.loads(line) for line in (tmp_path / "t.jsonl").read_text().splitlines()] == rows
    write_table(tmp_path / "t.CSV", rows)
    with open(tmp_path / "t.CSV", newline="") as stream:
        read = list(csv.DictReader(stream))
    assert list(read[0]) == ["pair", "cd", "error", "extra"]
    assert read == [{"pair": "a", "cd": "1.5", "error": "", "extra": ""},
                    {"pair": "b", "cd": "", "error": "bad", "extra": "2"}]
    with pytest.raises(ScarpError, match=r"\.csv or \.jsonl, not '\.txt'"):
        write_table(tmp_path / "t.txt", rows)
    assert not (tmp_path / "t.txt").exists()


def test_fscore_counts_a_point_at_exactly_tau_as_a_miss():
    from scarp.metrics import fscore

    x, y = np.zeros((1, 3)), np.array([[0.5, 0.0, 0.0]])  # 0.5 apart, exactly in binary
    assert fscore(x, y, threshold=0.5) == 0.0
    assert fscore(x, y, threshold=0.5 + 1e-9) == 1.0
    x2 = np.array([[0.0, 0, 0], [3.0, 0, 0]])
    assert fscore(x2, y, threshold=0.6) == pytest.approx(2 * 0.5 * 1.0 / 1.5)  # P 1/2, R 1


def test_hausdorff_one_sided_and_both_ways_against_naive(rng):
    from scarp.metrics import hausdorff_distance

    x, y = rng.normal(size=(30, 3)), rng.normal(size=(20, 3)) * 3
    xy, yx = _naive_nn(x, y), _naive_nn(y, x)
    assert xy.max() != yx.max()
    assert hausdorff_distance(x, y, one_sided=True) == pytest.approx(xy.max())
    assert hausdorff_distance(x, y) == pytest.approx(max(xy.max(), yx.max()))


def test_mmd_refuses_an_empty_set_or_an_unknown_metric(rng):
    from scarp.metrics import minimum_matching_distance

    shape = [rng.normal(size=(8, 3))]
    for generated, reference in [([], shape), (shape, []), ([], [])]:
        with pytest.raises(ScarpError, match=r"^MMD needs at least one generated and one reference shape$"):
            minimum_matching_distance(generated, reference)
    with pytest.raises(ScarpError, match=r"^MMD metric must be 'cd' or 'emd', not 'l1'$"):
        minimum_matching_distance(shape, shape, metric="l1")


def test_pair_metrics_emd_modes(rng, monkeypatch):
    import scarp.metrics.report as report
    from scarp.metrics import earth_movers_distance, pair_metrics

    x, y = rng.normal(size=(9, 3)), rng.normal(size=(9, 3))
    exact = earth_movers_distance(x, y).value
    keys = {"cd_l2", "cd_l1", "dcd", "emd", "fscore", "hausdorff", "emd_exact"}
    row = pair_metrics(x, y, emd="exact")
    assert set(row) == keys and row["emd"] == pytest.approx(exact) and row["emd_exact"] is True
    assert pair_metrics(x, y, emd="approx")["emd_exact"] is False
    skipped = pair_metrics(x, y, emd="skip")
    assert skipped["emd"] is None and skipped["emd_exact"] is None and skipped["cd_l2"] == row["cd_l2"]
    assert pair_metrics(x, y[:8])["emd"] is None
    monkeypatch.setattr(report, "EXACT_LIMIT", 9)
    assert pair_metrics(x, y)["emd_exact"] is True  # auto: exact up to the limit, inclusive
    monkeypatch.setattr(report, "EXACT_LIMIT", 8)
    assert pair_metrics(x, y)["emd_exact"] is False
    with pytest.raises(ScarpError, match=r"^emd must be one of auto, exact, approx, skip, not 'fast'$"):
        pair_metrics(x, y, emd="fast")


def test_metrics_files_passes_every_option_on(pair):
    from scarp.metrics import density_aware_chamfer, pair_metrics

    from scarp.io import read_points

    a, b = pair[:2]
    x, y = read_points(a).points, read_points(b).points
    assert metrics_files(a=a, b=b) == pair_metrics(x, y)
    options = dict(alpha=3.0, n_lambda=0.5, threshold=0.7, emd="skip")
    values = metrics_files(a=a, b=b, **options)
    assert values == pair_metrics(x, y, **options)
    assert values["dcd"] == pytest.approx(density_aware_chamfer(x, y, alpha=3.0, n_lambda=0.5))
    assert values["dcd"] != pair_metrics(x, y)["dcd"]


def test_emd_files_names_its_inputs_and_samples_meshes_with_seed_0(tmp_path):
    import trimesh

    trimesh.creation.box(extents=(1, 2, 3)).export(tmp_path / "box.obj")
    trimesh.creation.icosphere(radius=1.5).export(tmp_path / "ball.obj")
    a, b = str(tmp_path / "box.obj"), str(tmp_path / "ball.obj")
    result = emd_files(a=a, b=b, sample=64)
    assert (result["a"], result["b"], result["n"]) == (a, b, 64)
    assert result["definition"] == "EMD = min over bijections phi of mean_x ||x - phi(x)||"
    assert result == emd_files(a=a, b=b, sample=64, seed=0) != emd_files(a=a, b=b, sample=64, seed=1)
    assert metrics_files(a=a, b=b, sample=64) == metrics_files(a=a, b=b, sample=64, seed=0)
    with pytest.raises(ScarpError, match=r"has 64 points and .* has 32; exact EMD needs equal sizes "
                                         r"\(resample one, or use `scarp cd`\)$"):
        emd_files(a=a, b=str(_cloud(tmp_path, 32)), sample=64)


def _cloud(tmp_path, n):
    write_points(tmp_path / f"c{n}.xyz", np.random.default_rng(n).normal(size=(n, 3)))
    return tmp_path / f"c{n}.xyz"


def test_match_folders_skips_folders_with_a_cloud_suffix(tmp_path, rng):
    a = _folder(tmp_path / "a", ["p.ply"], rng)
    b = _folder(tmp_path / "b", ["p.ply"], rng)
    (a / "dir.ply").mkdir()
    (a / "noext").write_bytes(b"1 2 3\n")
    assert [k for k, _, _ in match_folders(a, b).pairs] == ["p"] and match_folders(a, b).only_a == []


@pytest.fixture
def equal_pair(tmp_path, rng, monkeypatch):
    """Two clouds of 30 points: the first arrives on stdin as .xyz text (its format given, as a
    pipe needs), the second is a file."""
    x, y = rng.normal(size=(30, 3)), rng.normal(size=(30, 3)) + 0.2
    write_points(tmp_path / "a.xyz", x, dtype="float64")
    write_points(tmp_path / "b.xyz", y, dtype="float64")
    feed_stdin(monkeypatch, (tmp_path / "a.xyz").read_bytes())
    return "-", str(tmp_path / "b.xyz"), x, y


def test_emd_files_approximates_only_when_asked(equal_pair, monkeypatch):
    import sys

    a, b, x, y = equal_pair
    data = sys.stdin.buffer.getvalue()
    exact = emd_files(a=a, b=b, format="xyz")
    feed_stdin(monkeypatch, data)
    approx = emd_files(a=a, b=b, format="xyz", approximate=True)
    assert exact["exact"] is True and approx["exact"] is False
    assert approx["lower"] > 0 and approx["lower"] <= exact["emd"] <= approx["upper"]
    assert approx["definition"] != exact["definition"]


@pytest.mark.parametrize("run", ["emd", "metrics"])
def test_metrics_and_emd_files_read_stdin_in_the_format_given(equal_pair, run):
    a, b, x, y = equal_pair
    if run == "emd":
        assert emd_files(a=a, b=b, format="xyz")["n"] == 30
    else:
        values = metrics_files(a=a, b=b, format="xyz", emd="skip")
        assert values["emd"] is None
        assert values["cd_l1"] == pytest.approx((_naive_nn(x, y).mean() + _naive_nn(y, x).mean()) / 2)


def test_metrics_files_passes_the_emd_mode_on(pair):
    a, b, x, y = pair
    assert metrics_files(a=a, b=a, emd="skip")["emd"] is None
    same = metrics_files(a=a, b=a, emd="exact")
    assert same["emd_exact"] is True and same["emd"] == pytest.approx(0, abs=1e-12)
    assert metrics_files(a=a, b=a, emd="approx")["emd_exact"] is False


def test_metrics_files_names_the_emd_modes():
    with pytest.raises(ScarpError, match=r"^emd must be one of auto, exact, approx, skip, not 'fast'$"):
        metrics_files(a="a.xyz", b="b.xyz", emd="fast")


def test_dcd_default_temperature_is_a_thousand(rng):
    from scarp.metrics import density_aware_chamfer
    from scarp.metrics.chamfer import dcd_from
    from scarp.metrics.neighbours import Neighbours

    # At this scale alpha d² is near 1, so a temperature of 1,001 would move the value by ~1e-4.
    x, y = 0.03 * rng.normal(size=(50, 3)), 0.03 * rng.normal(size=(40, 3))
    expected = density_aware_chamfer(x, y, alpha=1000.0, n_lambda=1.0)
    assert density_aware_chamfer(x, y) == expected
    assert dcd_from(Neighbours.between(x, y)) == expected
    assert abs(density_aware_chamfer(x, y, alpha=1001.0) - expected) > 1e-6


def test_chamfer_files_defaults_and_the_second_input_on_stdin(tmp_path, rng, monkeypatch):
    from scarp.metrics import chamfer_distance
    from scarp.metrics.report import DEFINITIONS

    x, y = rng.normal(size=(40, 3)), rng.normal(size=(25, 3)) + 0.3
    write_points(tmp_path / "a.xyz", x, dtype="float64")
    write_points(tmp_path / "b.xyz", y, dtype="float64")
    feed_stdin(monkeypatch, (tmp_path / "b.xyz").read_bytes())
    result = chamfer_files(a=str(tmp_path / "a.xyz"), b="-", format="xyz")
    x, y = (read_points(tmp_path / name).points for name in ("a.xyz", "b.xyz"))
    assert result["cd"] == pytest.approx(chamfer_distance(x, y, norm=2), rel=1e-12)
    assert result["definition"] == DEFINITIONS["cd_l2"] and (result["n_a"], result["n_b"]) == (40, 25)
    with pytest.raises(ScarpError, match=r"^only one of the two inputs can be '-' \(stdin\)$"):
        chamfer_files(a="-", b="-", format="xyz")


def test_metric_files_take_two_point_clouds_and_sample_meshes_with_the_seed(tmp_path):
    two = tmp_path / "two.xyz"
    write_points(two, np.array([[0.0, 0, 0], [1.0, 0, 0]]), dtype="float64")
    assert chamfer_files(a=str(two), b=str(two))["cd"] == 0.0
    import trimesh

    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "ball.obj")
    ball = str(tmp_path / "ball.obj")
    first = chamfer_files(a=ball, b=str(two), sample=200)
    assert first == chamfer_files(a=ball, b=str(two), sample=200, seed=0)
    assert first["cd"] != chamfer_files(a=ball, b=str(two), sample=200, seed=1)["cd"]
    assert chamfer_files(a=str(two), b=ball, sample=200)["cd"] != chamfer_files(a=str(two), b=ball, sample=200,
                                                                               seed=1)["cd"]
