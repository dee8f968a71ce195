"""Bad input: one line on stderr naming the file and the problem, exit 2, nothing written."""

import numpy as np
import pytest

from conftest import run_scarp
from scarp.io import write_points


def _ply_ascii(n_declared: int, rows: list[str]) -> bytes:
    header = f"ply\nformat ascii 1.0\nelement vertex {n_declared}\nproperty float x\nproperty float y\n" \
             "property float z\nend_header\n"
    return (header + "".join(r + "\n" for r in rows)).encode()


def _ply_binary(points: np.ndarray) -> bytes:
    header = f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\nproperty float x\n" \
             "property float y\nproperty float z\nend_header\n"
    return header.encode() + points.astype("<f4").tobytes()


def _pcd(n_declared: int, body: bytes, data: str = "ascii") -> bytes:
    header = (f"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n_declared}\nHEIGHT 1\n"
              f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n_declared}\nDATA {data}\n")
    return header.encode() + body


POINTS = np.random.default_rng(0).normal(size=(64, 3))

# name -> (file name, content or None, expected words in the message)
CASES = {
    "missing file": ("gone.ply", None, "no such file"),
    "folder as file": ("folder.ply", "DIR", "is a folder"),
    "empty file": ("empty.ply", b"", "empty"),
    "zero points": ("zero.ply", _ply_ascii(0, []), "zero points"),
    "header promises more (ply)": ("short.ply", _ply_ascii(5, ["1 2 3", "4 5 6"]), "not a valid PLY"),
    "header promises more (pcd)": ("short.pcd", _pcd(5, b"1 2 3\n4 5 6\n"), "promises 5 points"),
    "truncated binary body (ply)": ("trunc.ply", _ply_binary(POINTS)[:-37], "truncated"),
    "truncated binary body (pcd)": ("trunc.pcd", _pcd(64, POINTS.astype("<f4").tobytes()[:-40], "binary"),
                                    "truncated"),
    "nan coordinates": ("nan.xyz", b"1 2 3\nnan 0 0\n4 5 6\n", "NaN or Inf"),
    "inf coordinates": ("inf.ply", _ply_binary(np.array([[0, 0, 0], [np.inf, 1, 1], [1, 2, 3]])), "NaN or Inf"),
    "text for numbers": ("words.xyz", b"1 2 3\none two three\n", "cannot parse numbers"),
    "unknown extension": ("cloud.foo", b"1 2 3\n", "unknown format"),
    "mesh with no faces": ("verts.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
    "one-point cloud": ("one.xyz", b"1 2 3\n", "at least 2"),
}


def bad_file(folder, case):
    """The file of ``CASES[case]`` made in ``folder``: its path and the words its message must hold."""
    name, content, words = CASES[case]
    bad = folder / name
    if content == "DIR":
        bad.mkdir()
    elif content is not None:
        bad.write_bytes(content)
    return bad, words


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
@pytest.mark.parametrize("command", ["cd", "metrics"])
def test_bad_input_is_one_clear_line_and_exit_2(tmp_path, case, command):
    bad, words = bad_file(tmp_path, case)
    good = tmp_path / "good.ply"
    write_points(good, POINTS)
    before = sorted(p.name for p in tmp_path.iterdir())
    done = run_scarp(command, str(bad), str(good), "--json")
    stderr = done.stderr.decode()
    assert done.returncode == 2, stderr
    assert len(stderr.strip().splitlines()) == 1, stderr
    assert "Traceback" not in stderr
    assert str(bad) in stderr and words in stderr, stderr
    assert done.stdout == b""
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_unequal_sizes_for_exact_emd(tmp_path):
    write_points(tmp_path / "a.ply", POINTS)
    write_points(tmp_path / "b.ply", POINTS[:50])
    done = run_scarp("emd", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"))
    stderr = done.stderr.decode()
    assert done.returncode == 2 and len(stderr.strip().splitlines()) == 1
    assert "a.ply has 64 points" in stderr and "b.ply has 50" in stderr and "equal sizes" in stderr
    assert done.stdout == b""


def test_bad_pair_in_a_batch_gives_exit_1_and_rest_written(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    for folder in (a, b):
        write_points(folder / "good.ply", POINTS)
    (a / "bad.xyz").write_bytes(b"1 2 nan\n3 4 5\n")
    write_points(b / "bad.ply", POINTS)
    out = tmp_path / "rows.csv"
    done = run_scarp("metrics", "--pairs", str(a), str(b), "--out", str(out))
    assert done.returncode == 1, done.stderr
    assert "bad.xyz" in done.stderr.decode()
    lines = out.read_text().splitlines()
    assert lines[0].startswith("pair,cd_l2,cd_l1,dcd,emd,fscore,hausdorff")
    assert [line.split(",")[0] for line in lines[1:]] == ["bad", "good", "mean"]


def test_batch_where_every_pair_fails_writes_nothing(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    (a / "x.xyz").write_bytes(b"nan 0 0\n")
    write_points(b / "x.ply", POINTS)
    done = run_scarp("metrics", "--pairs", str(a), str(b), "--out", str(tmp_path / "rows.jsonl"))
    assert done.returncode == 2
    assert not (tmp_path / "rows.jsonl").exists()


@pytest.mark.parametrize("args,words", [
    (["cd", "A.ply", "B.ply", "--scale", "-1"], "--scale"),
    (["metrics", "A.ply", "B.ply", "--emd", "fast"], "emd must be"),
    (["metrics", "A.ply", "B.ply", "--out", "x.csv"], "--pairs"),
])
def test_bad_options(tmp_path, args, words):
    write_points(tmp_path / "A.ply", POINTS)
    write_points(tmp_path / "B.ply", POINTS)
    done = run_scarp(*args, cwd=tmp_path)
    assert done.returncode == 2 and words in done.stderr.decode()
