"""The readers' guards, called in-process: every bad file of tests/test_bad_input.py raises ScarpError
with its message, and the size checks hold at their exact boundaries."""

import struct

import numpy as np
import pytest

from scarp.errors import ScarpError
from scarp.io import read_points
from test_bad_input import CASES, _pcd, _ply_ascii, bad_file


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_every_bad_file_raises_its_message(tmp_path, case):
    bad, words = bad_file(tmp_path, case)
    with pytest.raises(ScarpError, match=words):
        read_points(bad, min_points=2)


def _read(tmp_path, name, content):
    (tmp_path / name).write_bytes(content)
    return read_points(tmp_path / name)


def _ply_header(binary: bool, elements: list[tuple[str, int, list[str]]]) -> bytes:
    lines = ["ply", "format " + ("binary_little_endian" if binary else "ascii") + " 1.0"]
    for element, count, properties in elements:
        lines += [f"element {element} {count}"] + [f"property {p}" for p in properties]
    return ("\n".join(lines + ["end_header"]) + "\n").encode()


@pytest.mark.parametrize("kind", ["float", "double", "uchar", "short", "int"])
def test_ply_binary_size_check_at_the_boundary(tmp_path, kind):
    dtype = {"float": "<f4", "double": "<f8", "uchar": "u1", "short": "<i2", "int": "<i4"}[kind]
    points = np.arange(30, dtype=np.float64).reshape(10, 3)
    body = points.astype(dtype).tobytes()
    header = _ply_header(True, [("vertex", 10, [f"{kind} {axis}" for axis in "xyz"])])
    assert _read(tmp_path, "whole.ply", header + body).points == pytest.approx(points)
    # One byte short still reaches plyfile; two bytes short are refused before it, as truncated.
    with pytest.raises(ScarpError) as one_short:
        _read(tmp_path, "one.ply", header + body[:-1])
    assert "promises" not in str(one_short.value)
    with pytest.raises(ScarpError, match=f"promises at least {len(body)} bytes of data but the body holds "
                                         f"{len(body) - 2}; the file is truncated"):
        _read(tmp_path, "two.ply", header + body[:-2])


def test_ply_size_check_counts_every_element_and_list_property(tmp_path):
    vertices = np.eye(3, dtype="<f4")
    faces = struct.pack("<B3i", 3, 0, 1, 2) * 2
    header = _ply_header(True, [("vertex", 3, ["float x", "float y", "float z"]),
                                ("face", 2, ["list uchar int vertex_indices"])])
    points = _read(tmp_path, "mesh.ply", header + vertices.tobytes() + faces)
    assert len(points.points) > 3  # a mesh is sampled
    # Each face needs at least its one-byte count: two faces, 2 bytes, beyond the 36 of the vertices.
    with pytest.raises(ScarpError, match="at least 38 bytes of data but the body holds 36"):
        _read(tmp_path, "nofaces.ply", header + vertices.tobytes())


def test_ply_ascii_size_check_allows_a_missing_last_newline(tmp_path):
    rows = ["1 2 3", "4 5 6", "7 8 9"]
    whole = _ply_ascii(3, rows)
    assert len(_read(tmp_path, "a.ply", whole).points) == 3
    assert len(_read(tmp_path, "b.ply", whole[:-1]).points) == 3
    header = _ply_ascii(3, [])
    # Three rows need at least 2 bytes each (a digit and a newline); 6 bytes pass the check, 4 do not.
    with pytest.raises(ScarpError, match="at least 6 bytes of data but the body holds 4"):
        _read(tmp_path, "c.ply", header + b"1 2\n")
    with pytest.raises(ScarpError) as passed_the_check:
        _read(tmp_path, "d.ply", header + b"1 2 3\n")
    assert "promises" not in str(passed_the_check.value)


def test_ply_without_end_header_is_left_to_plyfile(tmp_path):
    with pytest.raises(ScarpError, match="PLY"):
        _read(tmp_path, "h.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n")


@pytest.mark.parametrize("count", [1, 3])
def test_pcd_binary_size_check_at_the_boundary(tmp_path, count):
    points = np.arange(24, dtype="<f4").reshape(8, 3)
    if count == 1:
        header = _pcd(8, b"", "binary")
        body = points.tobytes()
    else:
        header = ("VERSION 0.7\nFIELDS x y z w\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 3\nWIDTH 8\nHEIGHT 1\n"
                  "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 8\nDATA binary\n").encode()
        body = np.hstack([points, points]).astype("<f4").tobytes()
    row = 4 * (3 if count == 1 else 3 + count)
    read = _read(tmp_path, "whole.pcd", header + body)
    assert read.points == pytest.approx(points)
    with pytest.raises(ScarpError, match=f"promises 8 points \\({8 * row} bytes\\) but the body holds "
                                         f"{8 * row - 1} bytes; the file is truncated"):
        _read(tmp_path, "short.pcd", header + body[:-1])


def test_pcd_ascii_size_check(tmp_path):
    assert len(_read(tmp_path, "a.pcd", _pcd(2, b"1 2 3\n4 5 6")).points) == 2
    # Two points of three values need at least 2 * 2 * 3 = 12 bytes; 11 pass (a last newline may be
    # missing), 10 do not.
    with pytest.raises(ScarpError, match="promises 2 points but the body is too short"):
        _read(tmp_path, "b.pcd", _pcd(2, b"1 2 3 4 5\n"))
    with pytest.raises(ScarpError) as passed_the_check:
        _read(tmp_path, "c.pcd", _pcd(2, b"1 2 3 4 5 \n"))
    assert "too short" not in str(passed_the_check.value)


def test_pcd_header_field_lists_must_agree(tmp_path):
    header = ("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
              "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n").encode()
    with pytest.raises(ScarpError, match="lists 3 fields but 2 sizes and 3 counts"):
        _read(tmp_path, "f.pcd", header + b"1 2 3\n")


def test_pcd_compressed_size_checks(tmp_path):
    from scarp.io import write_points

    points = np.tile(np.float32([1, 2, 3]), (50, 1))  # repeats, so pypcd4 keeps it compressed
    write_points(tmp_path / "good.pcd", points, encoding="binary_compressed")
    assert read_points(tmp_path / "good.pcd").points == pytest.approx(points)
    good = (tmp_path / "good.pcd").read_bytes()
    start = good.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
    compressed, uncompressed = struct.unpack("<II", good[start:start + 8])
    assert uncompressed == 50 * 12
    with pytest.raises(ScarpError, match="ends before its compressed sizes"):
        _read(tmp_path, "a.pcd", good[:start + 7])
    with pytest.raises(ScarpError, match=r"promises 50 points \(600 bytes\) but the compressed body unpacks "
                                         r"to 601 bytes"):
        _read(tmp_path, "b.pcd", good[:start] + struct.pack("<II", compressed, 601) + good[start + 8:])
    with pytest.raises(ScarpError, match=f"truncated \\({compressed - 1} of {compressed} bytes\\)"):
        _read(tmp_path, "c.pcd", good[:-1])
    assert len(_read(tmp_path, "d.pcd", good + b"\n").points) == 50
    # A claim beyond what LZF can expand to: 100 x compressed + 64 bytes at most.
    tiny = _pcd(100, b"", "binary_compressed") + struct.pack("<II", 5, 1200) + b"\x00" * 5
    with pytest.raises(ScarpError, match="body of 5 bytes cannot unpack to 1200 bytes"):
        _read(tmp_path, "e.pcd", tiny)
    edge = _pcd(46, b"", "binary_compressed") + struct.pack("<II", 5, 552) + b"\x00" * 5
    with pytest.raises(ScarpError) as passed_the_check:
        _read(tmp_path, "f.pcd", edge)  # 552 = 46 x 12 <= 100 x 5 + 64: past the check, not LZF
    assert "cannot unpack" not in str(passed_the_check.value)


def test_pcd_comments_and_blank_lines_in_the_header(tmp_path):
    body = b"# a comment\n\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n" \
           b"HEIGHT 1\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n"
    read = _read(tmp_path, "c.pcd", body)
    assert read.points == pytest.approx(np.array([[1, 2, 3], [4, 5, 6]]))
    assert read.viewpoint == pytest.approx([1, 2, 3])
