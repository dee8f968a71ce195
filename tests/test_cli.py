"""The command line as a user runs it: outputs, keys, pipes, start-up imports."""

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, run_scarp
from scarp import __version__
from scarp.io import read_points, write_points
from scarp.metrics import chamfer_distance, earth_movers_distance

EXAMPLES = REPO / "examples"


@pytest.fixture
def pair(tmp_path, rng):
    x, y = rng.normal(size=(300, 3)), rng.normal(size=(300, 3)) + 0.1
    write_points(tmp_path / "x.ply", x, dtype="float64")
    write_points(tmp_path / "y.pcd", y, dtype="float64")
    return tmp_path / "x.ply", tmp_path / "y.pcd", x, y


def test_cd_prints_the_number_last(pair):
    a, b, x, y = pair
    done = run_scarp("cd", str(a), str(b))
    assert done.returncode == 0
    assert float(done.stdout.decode().splitlines()[-1]) == pytest.approx(chamfer_distance(x, y), rel=1e-8)
    assert "CD-L2" in done.stderr.decode()


def test_cd_options_and_json(pair):
    a, b, x, y = pair
    done = run_scarp("cd", str(a), str(b), "--l1", "--one-sided", "--scale", "1000", "--json")
    result = json.loads(done.stdout)
    assert result["cd"] == pytest.approx(1000 * chamfer_distance(x, y, norm=1, one_sided=True), rel=1e-8)
    assert "one-sided" in result["definition"] and "1000" in result["definition"]


def test_emd_json(pair):
    a, b, x, y = pair
    result = json.loads(run_scarp("emd", str(a), str(b), "--json").stdout)
    assert result["exact"] and result["emd"] == pytest.approx(earth_movers_distance(x, y).value, rel=1e-8)


def test_emd_approx_reports_bounds_that_bracket_the_exact_emd(pair):
    import re

    from scarp.metrics import earth_movers_distance

    a, b, x, y = pair
    done = run_scarp("emd", str(a), str(b), "--approx")
    found = re.search(r"lies in \[([^,]+), ([^\]]+)\]", done.stderr.decode())
    assert done.returncode == 0 and found
    lower, upper = float(found.group(1)), float(found.group(2))
    exact = earth_movers_distance(x, y).value
    # Printed to six significant digits.
    assert 0 < lower <= exact * (1 + 1e-5) and exact <= upper * (1 + 1e-5)


def test_metrics_json_keys(pair):
    a, b, _, _ = pair
    result = json.loads(run_scarp("metrics", str(a), str(b), "--json").stdout)
    assert list(result) == ["cd_l2", "cd_l1", "dcd", "emd", "fscore", "hausdorff"]
    assert all(isinstance(v, float) for v in result.values())


def test_metrics_unequal_sizes_gives_null_emd_and_a_warning(tmp_path, rng):
    write_points(tmp_path / "a.ply", rng.normal(size=(100, 3)))
    write_points(tmp_path / "b.ply", rng.normal(size=(90, 3)))
    done = run_scarp("metrics", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "--json")
    assert done.returncode == 0
    assert json.loads(done.stdout)["emd"] is None and "EMD is null" in done.stderr.decode()


@pytest.mark.parametrize("suffix", ["csv", "jsonl"])
def test_metrics_pairs(tmp_path, rng, suffix):
    a, b = tmp_path / "a", tmp_path / "b"
    for key in ("one", "sub/two"):
        (a / key).parent.mkdir(parents=True, exist_ok=True)
        (b / key).parent.mkdir(parents=True, exist_ok=True)
        write_points(a / f"{key}.ply", rng.normal(size=(64, 3)))
        write_points(b / f"{key}.xyz", rng.normal(size=(64, 3)))
    out = tmp_path / f"rows.{suffix}"
    done = run_scarp("metrics", "--pairs", str(a), str(b), "--out", str(out), "--json")
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in done.stdout.decode().splitlines()]
    assert [r["pair"] for r in rows] == ["one", "sub/two", "mean"]
    assert rows[2]["cd_l2"] == pytest.approx((rows[0]["cd_l2"] + rows[1]["cd_l2"]) / 2)
    text = out.read_text()
    assert "sub/two" in text and "mean" in text


def test_metrics_pairs_reports_unmatched_files(tmp_path, rng):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    for folder in (a, b):
        write_points(folder / "same.ply", rng.normal(size=(32, 3)))
    write_points(a / "lonely.ply", rng.normal(size=(32, 3)))
    done = run_scarp("metrics", "--pairs", str(a), str(b))
    assert done.returncode == 1 and "lonely is only in" in done.stderr.decode()


def test_examples_from_the_readme():
    done = run_scarp("cd", str(EXAMPLES / "mug_a.ply"), str(EXAMPLES / "mug_b.ply"))
    assert done.returncode == 0
    value = float(done.stdout.decode().splitlines()[-1])
    x = read_points(EXAMPLES / "mug_a.ply").points
    assert 0 < value < 5e-3 * np.ptp(x, axis=0).max() ** 2  # two samplings of one surface are close


def test_version_and_info():
    assert run_scarp("--version").stdout.decode().strip() == f"scarp {__version__}"
    info = json.loads(run_scarp("info", "--json").stdout)
    assert info["scarp"] == __version__ and info["threads"] >= 1 and "pcd" in info["formats"]


def test_help_lists_commands():
    text = run_scarp("--help").stdout.decode()
    for command in ("cd", "emd", "metrics", "info"):
        assert command in text


@pytest.mark.parametrize("argv", [["--help"], ["cd", "A.ply", "B.ply"], ["metrics", "A.ply", "B.ply"]])
def test_cli_never_imports_torch(tmp_path, rng, argv):
    write_points(tmp_path / "A.ply", rng.normal(size=(50, 3)))
    write_points(tmp_path / "B.ply", rng.normal(size=(50, 3)))
    probe = ("import sys, runpy\nsys.argv = ['scarp'] + %r\n"
             "try:\n    runpy.run_module('scarp_cli.main', run_name='__main__')\nexcept SystemExit as e:\n"
             "    assert not e.code, e.code\nprint('torch' in sys.modules, 'open3d' in sys.modules)") % argv
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path)
    assert done.stdout.strip().splitlines()[-1] == "False False", done.stderr
