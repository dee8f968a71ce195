"""Details of the readers and writers that a user meets: messages, dtypes, defaults, pickles."""

import io

import numpy as np
import pytest

from conftest import feed_stdin
from scarp.errors import ScarpError
from scarp.io import read_bytes, read_mesh, read_points, write_points
from scarp.io.arrays import read_npy, read_npz
from scarp.io.cloud import PointCloud
from scarp.io.mesh import sample_mesh

TRIANGLE = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])


class _Pipe(io.RawIOBase):
    """A stream that cannot seek, like stdin."""

    def __init__(self, data: bytes):
        self._data = io.BytesIO(data)

    def readable(self):
        return True

    def seekable(self):
        return False

    def readinto(self, buffer):
        chunk = self._data.read(len(buffer))
        buffer[: len(chunk)] = chunk
        return len(chunk)


def _npy(array, **options) -> bytes:
    stream = io.BytesIO()
    np.save(stream, array, **options)
    return stream.getvalue()


def _npz(**arrays) -> bytes:
    stream = io.BytesIO()
    np.savez(stream, **arrays)
    return stream.getvalue()


def test_npy_and_npz_read_from_a_stream_that_cannot_seek():
    points = np.arange(12, dtype=np.float32).reshape(4, 3)
    assert np.array_equal(read_npy(_Pipe(_npy(points)), "p.npy").points, points)
    assert np.array_equal(read_npz(_Pipe(_npz(points=points)), "p.npz").points, points)
    seekable = io.BytesIO(_npy(points))
    seekable.seek(0)
    assert np.array_equal(read_npy(seekable, "p.npy").points, points)


def test_pickled_arrays_are_refused_not_loaded():
    pickled = _npy(np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    with pytest.raises(ScarpError, match=r"^x\.npy: not a valid NPY file \(Object arrays cannot be loaded"):
        read_bytes(pickled, format="npy", name="x.npy")
    stream = io.BytesIO()
    np.savez(stream, points=np.array([object()], dtype=object))
    with pytest.raises(ScarpError, match="Object arrays cannot be loaded"):
        read_bytes(stream.getvalue(), format="npz", name="x.npz")


def test_npz_keys():
    points = np.arange(6, dtype=np.float64).reshape(2, 3)
    assert np.array_equal(read_npz(io.BytesIO(_npz(cloud=points)), "a.npz").points, points)
    both = read_npz(io.BytesIO(_npz(other=points + 1, points=points)), "b.npz")
    assert np.array_equal(both.points, points)
    with pytest.raises(ScarpError, match=r"^c\.npz: \.npz holds \['a', 'b'\]; name the points array 'points'$"):
        read_npz(io.BytesIO(_npz(a=points, b=points)), "c.npz")
    with pytest.raises(ScarpError, match=r"^d\.npz: \.npz holds no arrays; name the points array 'points'$"):
        read_npz(io.BytesIO(_npz()), "d.npz")
    with pytest.raises(ScarpError, match=r"^e\.npz: not a valid \.npz \(zip\) archive$"):
        read_npz(io.BytesIO(b"PK\x03\x04 not a zip"), "e.npz")
    extras = read_npz(io.BytesIO(_npz(points=points, normals=points.astype(np.float64),
                                      colors=np.array([[1, 2, 3], [4, 5, 6]], dtype=np.int64))), "f.npz")
    assert extras.normals.dtype == np.float32 and extras.colors.dtype == np.uint8
    assert np.array_equal(extras.colors, [[1, 2, 3], [4, 5, 6]])
    plain = read_npz(io.BytesIO(_npz(points=points)), "g.npz")
    assert plain.normals is None and plain.colors is None


def test_read_bytes_defaults_and_messages():
    one = read_bytes(b"1 2 3\n", format="xyz")
    assert one.points.shape == (1, 3)  # one point is enough by default
    with pytest.raises(ScarpError, match=r"^<bytes>: the file is empty$"):
        read_bytes(b"", format="xyz")
    with pytest.raises(ScarpError, match=r"^scan\.xyz: cannot parse numbers"):
        read_bytes(b"a b c\n", format="xyz", name="scan.xyz")
    with pytest.raises(ScarpError, match=r"columns changed from 3 to 2 at row 2\)$") as ragged:
        read_bytes(b"1 2 3\n4 5\n", format="xyz", name="ragged.xyz")
    assert "usecols" not in str(ragged.value)
    with pytest.raises(ScarpError, match=r"^cloud\.bin: unknown format 'bin'"):
        read_bytes(b"1 2 3\n", format="", name="cloud.bin")
    assert read_bytes(b"1 2 3\n4 5 6\n", format="", name="cloud.xyz").points.shape == (2, 3)
    obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    sampled = read_bytes(obj, format="obj", sample=7, seed=5)
    assert sampled.points.shape == (7, 3)
    assert np.array_equal(sampled.points, read_bytes(obj, format="obj", sample=7, seed=5).points)
    assert not np.array_equal(sampled.points, read_bytes(obj, format="obj", sample=7, seed=6).points)
    assert np.array_equal(read_bytes(obj, format="obj", sample=7).points,
                          read_bytes(obj, format="obj", sample=7, seed=0).points)


def _obj(tmp_path, text, name="m.obj"):
    (tmp_path / name).write_text(text)
    return tmp_path / name


def test_read_mesh_checks_and_dtypes(tmp_path):
    good = _obj(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 1 0\nf 1 2 3\nf 2 1 4\n")
    vertices, faces = read_mesh(good)
    # The file's vertices stay as they are: the duplicated fourth one is not merged away.
    assert vertices.dtype == np.float64 and faces.dtype == np.int64 and vertices.shape == (4, 3)
    assert np.array_equal(faces, [[0, 1, 2], [1, 0, 3]])
    with pytest.raises(ScarpError, match=f"^{tmp_path / 'n.obj'}: the mesh has no faces$".replace("/", ".")):
        read_mesh(_obj(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "n.obj"))
    renamed = tmp_path / "mesh.dat"
    renamed.write_bytes(good.read_bytes())
    assert read_mesh(renamed, format="obj")[0].shape == (4, 3)
    with pytest.raises(ScarpError, match="unknown format 'dat'"):
        read_mesh(renamed)
    ply = tmp_path / "f.ply"
    ply.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                    b"0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")
    with pytest.raises(ScarpError, match=r"f\.ply: faces refer to vertices that do not exist$"):
        read_mesh(ply)
    ply.write_bytes(ply.read_bytes().replace(b"3 0 1 3", b"3 0 1 2").replace(b"1 0 0\n", b"nan 0 0\n"))
    with pytest.raises(ScarpError, match=r"f\.ply: the mesh has NaN or Inf vertices$"):
        read_mesh(ply)
    ply.write_bytes(ply.read_bytes().replace(b"nan 0 0\n", b"1 0 0\n"))
    vertices, _ = read_mesh(ply)
    assert vertices.dtype == np.float64  # from the file's float32
    with pytest.raises(ScarpError, match=r"c\.xyz: the mesh has no faces$"):
        read_mesh(_obj(tmp_path, "1 2 3\n", "c.xyz"))


def test_sample_mesh_checks(tmp_path):
    faces = np.array([[0, 1, 2]])
    one = sample_mesh(TRIANGLE, faces, 1)
    assert one.shape == (1, 3) and one.dtype == np.float64
    assert sample_mesh(TRIANGLE.astype(np.float32), faces, 4).dtype == np.float64
    with pytest.raises(ScarpError, match=r"^--sample must be at least 1, not 0$"):
        sample_mesh(TRIANGLE, faces, 0)
    with pytest.raises(ScarpError, match=r"^mesh: the mesh has no faces, so there is no surface to sample$"):
        sample_mesh(TRIANGLE, np.zeros((0, 3), dtype=np.int64), 5)
    for bad in ([[0, 1, 3]], [[-1, 1, 2]]):
        with pytest.raises(ScarpError, match=r"^t\.ply: faces refer to vertices that do not exist$"):
            sample_mesh(TRIANGLE, np.array(bad), 5, name="t.ply")
    with pytest.raises(ScarpError, match=r"^mesh: the mesh has NaN or Inf vertices$"):
        sample_mesh(TRIANGLE * np.array([1, np.nan, 1]), faces, 5)
    with pytest.raises(ScarpError, match=r"^mesh: the mesh has zero surface area, so there is no surface to sample$"):
        sample_mesh(np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]), faces, 5)


def test_pcd_writes_what_it_was_given(tmp_path):
    for encoding in ("ascii", "binary", "binary_compressed"):
        # pypcd4 stores a body that compression would not shrink as binary, so that one repeats.
        points = np.random.default_rng(0).normal(size=(2 if encoding == "binary_compressed" else 20, 3))
        points = np.tile(points, (10 if encoding == "binary_compressed" else 1, 1))
        normals = points / np.linalg.norm(points, axis=1, keepdims=True)
        path = tmp_path / f"{encoding}.pcd"
        write_points(path, PointCloud(points, normals.astype(np.float64)), encoding=encoding, dtype="float64")
        assert f"DATA {encoding}\n".encode() in path.read_bytes()
        back = read_points(path)
        assert back.points.dtype == np.float64
        assert np.allclose(back.points, points, rtol=1e-7, atol=0) if encoding == "ascii" else \
            np.array_equal(back.points, points)
        assert back.normals.dtype == np.float32 and np.allclose(back.normals, normals, atol=1e-7)
    write_points(tmp_path / "f.pcd", points)
    single = read_points(tmp_path / "f.pcd")
    assert single.points.dtype == np.float32 and b"DATA binary\n" in (tmp_path / "f.pcd").read_bytes()
    from scarp.io.pcd import write_pcd
    from scarp.io.ply import write_ply

    with pytest.raises(ScarpError, match=r"^PCD has no encoding 'zip'; choose from binary, binary_compressed, ascii$"):
        write_points(tmp_path / "g.pcd", points, encoding="zip")
    with pytest.raises(ScarpError, match=r"^PCD encoding must be one of binary, binary_compressed, ascii, "
                                         r"not 'zip'$"):
        write_pcd(io.BytesIO(), PointCloud(points), encoding="zip")
    with pytest.raises(ScarpError, match=r"^PLY encoding must be one of binary, binary_big_endian, ascii, "
                                         r"not 'zip'$"):
        write_ply(io.BytesIO(), PointCloud(points), encoding="zip")
    assert not (tmp_path / "g.pcd").exists()


def test_an_npz_archive_named_npy_is_refused_by_name(tmp_path):
    buffer = io.BytesIO()
    np.savez(buffer, points=TRIANGLE)
    path = tmp_path / "cloud.npy"
    path.write_bytes(buffer.getvalue())
    with pytest.raises(ScarpError, match=r"^.*cloud\.npy: expected one array in the \.npy file$"):
        read_points(path)


def test_csv_tables_end_lines_with_a_bare_newline(tmp_path):
    from scarp.io.tables import write_table

    write_table(tmp_path / "t.csv", [{"a": 1, "b": 2}, {"a": 3}])
    assert (tmp_path / "t.csv").read_bytes() == b"a,b\n1,2\n3,\n"


@pytest.mark.parametrize("make", ["missing", "folder", "empty"])
def test_read_mesh_names_the_file_it_cannot_read(tmp_path, make):
    path = tmp_path / "part.obj"
    if make == "folder":
        path.mkdir()
    elif make == "empty":
        path.write_bytes(b"")
    with pytest.raises(ScarpError, match=rf"^{path}: "):
        read_mesh(path)


def _text(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    return path


@pytest.mark.filterwarnings("ignore:loadtxt")
@pytest.mark.parametrize("content,message", [
    (b"\xff\xfe1 2 3\n", "not a text file (it is not valid UTF-8)"),
    (b"\n  \n\t\n", "holds zero points"),
    (b"x y z\n", "holds zero points"),
    (b"1 2\n3 4\n", "rows have 2 column(s); x, y and z are needed"),
    (b"x y z\n1 2 3 4\n", "the header names 3 columns but rows have 4"),
    (b"x a b\n1 2 3\n", "the header names no x, y and z columns"),
], ids=["not-utf8", "blank", "header-only", "two-columns", "header-too-short", "no-xyz"])
def test_text_messages_name_the_file(tmp_path, content, message):
    path = _text(tmp_path, "cloud.xyz", content)
    with pytest.raises(ScarpError, match=f"^{path}: " + message.replace("(", r"\(").replace(")", r"\)") + "$"):
        read_points(path)


def test_text_headers_pick_columns_by_name(tmp_path):
    # A '#' header after blank lines, names in any case and order, and colours clipped to 0–255.
    content = b"\n\n# Z, R, X, G, NZ, Y, B, NX, NY\n" + b"3, 300, 1, 7, 1, 2, -4, 0, 0\n" + b"6, 1, 4, 2, 0, 5, 3, 0, 1\n"
    cloud = read_points(_text(tmp_path, "cloud.csv", content))
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(cloud.colors, [[255, 7, 0], [1, 2, 3]])
    assert cloud.colors.dtype == np.uint8
    np.testing.assert_array_equal(cloud.normals, [[0, 0, 1], [0, 1, 0]])
    assert cloud.normals.dtype == np.float32
    # Without a header the first three columns are x, y, z; a first line of numbers is data.
    plain = read_points(_text(tmp_path, "plain.xyz", b"1 2 3 9 9\n4 5 6 9 9\n"))
    np.testing.assert_array_equal(plain.points, [[1, 2, 3], [4, 5, 6]])
    assert plain.normals is None and plain.colors is None
    # Names without an x are no header: the line is parsed as numbers and refused.
    with pytest.raises(ScarpError, match="cannot parse numbers"):
        read_points(_text(tmp_path, "names.xyz", b"a b c\n1 2 3\n"))
    # Colours as r g b; normals need all three names.
    short = read_points(_text(tmp_path, "short.txt", b"x y z r g b nx ny\n0 0 0 4 5 6 1 0\n"))
    np.testing.assert_array_equal(short.colors, [[4, 5, 6]])
    assert short.normals is None


def test_sample_mesh_draws_with_seed_0_by_default():
    square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    default = sample_mesh(square, faces, 50)
    assert np.array_equal(default, sample_mesh(square, faces, 50, seed=0))
    assert not np.array_equal(default, sample_mesh(square, faces, 50, seed=1))


def _stdout(monkeypatch):
    """A stand-in stdout whose bytes the test can read back."""
    import sys

    stream = io.TextIOWrapper(io.BytesIO())
    monkeypatch.setattr(sys, "stdout", stream)
    return stream.buffer


def test_write_points_to_stdout_writes_the_file_it_would_write(tmp_path, monkeypatch):
    cloud = PointCloud(np.array([[0.5, 1.0, 2.0], [3.0, 4.0, 5.0]]))
    write_points(tmp_path / "c.xyz", cloud)
    buffer = _stdout(monkeypatch)
    write_points("-", cloud, format="xyz")
    assert buffer.getvalue() == (tmp_path / "c.xyz").read_bytes() == b"0.5 1 2\n3 4 5\n"
    assert not list(tmp_path.glob("-*"))


def test_write_points_honours_the_format_it_is_given(tmp_path):
    write_points(tmp_path / "c.dat", TRIANGLE, format="xyz")
    np.testing.assert_array_equal(read_points(tmp_path / "c.dat", format="xyz").points, TRIANGLE)
    with pytest.raises(ScarpError, match="unknown format 'dat'"):
        write_points(tmp_path / "d.dat", TRIANGLE)


def test_write_points_messages(tmp_path):
    with pytest.raises(ScarpError, match=rf"^{tmp_path / 'm.obj'}: scarp writes point clouds, not OBJ meshes; "
                                         r"use one of ply, pcd, xyz, txt, csv, npy, npz$"):
        write_points(tmp_path / "m.obj", TRIANGLE)
    with pytest.raises(ScarpError, match=r"^dtype must be float32 or float64, not 'int8'$"):
        write_points(tmp_path / "c.ply", TRIANGLE, dtype="int8")
    with pytest.raises(ScarpError, match=r"^XYZ has no encoding 'binary'; choose from none$"):
        write_points(tmp_path / "c.xyz", TRIANGLE, encoding="binary")
    with pytest.raises(ScarpError, match=rf"^{tmp_path / 'n.ply'}: .*NaN or Inf"):
        write_points(tmp_path / "n.ply", np.array([[0.0, 0, 0], [np.nan, 0, 0]]))
    assert not list(tmp_path.iterdir())


def test_text_writers_write_exactly_this(tmp_path):
    normals = np.array([[0.0, 0.0, 1.0], [1e-10, 0.6, 0.8]], dtype=np.float32)
    colors = np.array([[255, 0, 7], [1, 2, 3]], dtype=np.uint8)
    points = np.array([[1e-10, 2.5, -3.0], [123456789.0, 0.0, 1.0]])
    write_points(tmp_path / "p.xyz", points, dtype="float64")
    assert (tmp_path / "p.xyz").read_text() == "1e-10 2.5 -3\n123456789 0 1\n"
    write_points(tmp_path / "p.csv", points, dtype="float64")
    assert (tmp_path / "p.csv").read_text() == "x,y,z\n1e-10,2.5,-3\n123456789,0,1\n"
    write_points(tmp_path / "n.txt", PointCloud(points, normals, colors), dtype="float64")
    assert (tmp_path / "n.txt").read_text() == ("# x y z nx ny nz red green blue\n"
                                                "1e-10 2.5 -3 0 0 1 255 0 7\n"
                                                "123456789 0 1 1e-10 0.6 0.8 1 2 3\n")


def test_text_readers_skip_comment_lines_and_take_headers_in_any_case(tmp_path):
    cloud = read_points(_text(tmp_path, "c.xyz", b"# scanned today\n1 2 3\n# more\n4 5 6\n"))
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    upper = read_points(_text(tmp_path, "u.csv", b"X,Y,Z\n1,2,3\n"))
    np.testing.assert_array_equal(upper.points, [[1, 2, 3]])
    normals = read_points(_text(tmp_path, "n.txt", b"x y z nx ny nz\n1 2 3 0 0 1\n"))
    np.testing.assert_array_equal(normals.normals, [[0, 0, 1]])


def test_atomic_write_uses_a_hidden_temporary_beside_the_target_with_open_permissions(tmp_path):
    import os
    import stat

    from scarp.io.atomic import atomic_write

    seen = []
    atomic_write(tmp_path / "out.bin", lambda stream: (seen.extend(os.listdir(tmp_path)), stream.write(b"ok")))
    assert len(seen) == 1 and seen[0].startswith(".out.bin.") and seen[0].endswith(".tmp")
    assert os.listdir(tmp_path) == ["out.bin"] and (tmp_path / "out.bin").read_bytes() == b"ok"
    mask = os.umask(0o027)
    try:
        atomic_write(tmp_path / "masked.bin", lambda stream: stream.write(b"x"))
    finally:
        os.umask(mask)
    assert stat.S_IMODE((tmp_path / "masked.bin").stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "out.bin").stat().st_mode) == 0o666 & ~mask


def test_atomic_write_messages(tmp_path, monkeypatch):
    import errno
    import tempfile

    from scarp.io.atomic import atomic_write

    with pytest.raises(ScarpError, match=rf"^{tmp_path / 'no' / 'f.bin'}: the folder {tmp_path / 'no'} does not exist$"):
        atomic_write(tmp_path / "no" / "f.bin", lambda stream: None)
    with pytest.raises(ScarpError, match=rf"^{tmp_path}: is a folder; give a file name$"):
        atomic_write(tmp_path, lambda stream: None)

    def full(**options):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(tempfile, "mkstemp", full)
    with pytest.raises(ScarpError, match=rf"^{tmp_path / 'f.bin'}: cannot write there \(No space left on device\)$"):
        atomic_write(tmp_path / "f.bin", lambda stream: None)


def test_format_and_point_messages_in_full(tmp_path, monkeypatch):
    from scarp.io import FORMATS
    from scarp.io.cloud import check_points
    from scarp.io.formats import format_of

    known = ", ".join(FORMATS)
    with pytest.raises(ScarpError, match=rf"^a\.foo: unknown format 'foo'; scarp reads {known}$"):
        format_of("a.foo", None)
    with pytest.raises(ScarpError, match=r"^reading or writing '-' \(a pipe\) needs --format, e\.g\. --format ply$"):
        format_of("-", None)
    with pytest.raises(ScarpError, match=rf"^noext: has no extension; pass --format \({known}\)$"):
        format_of("noext", None)
    assert format_of("-", ".PLY").name == "ply" and format_of("x.dat", "XYZ").name == "xyz"
    with pytest.raises(ScarpError, match=r"^c: expected \(N, 3\) points, got an array of shape \(3,\)$"):
        check_points(np.zeros(3), "c")
    with pytest.raises(ScarpError, match=r"^c: 2 point\(s\) have NaN or Inf coordinates; remove them first$"):
        check_points(np.array([[np.nan, 0, 0], [0, np.inf, np.nan], [0, 0, 0]]), "c")
    assert check_points(np.zeros((1, 3)), "c").shape == (1, 3)
    assert check_points(np.zeros((2, 3), dtype=int), "c").dtype == np.float64
    feed_stdin(monkeypatch, b"")
    with pytest.raises(ScarpError, match=r"^<stdin>: nothing arrived on stdin$"):
        read_points("-", format="xyz")
    feed_stdin(monkeypatch, b"1 2\n")
    with pytest.raises(ScarpError, match=r"^<stdin>: rows have 2 column\(s\)"):
        read_points("-", format="xyz")


def test_extras_of_another_length_are_refused_by_name(tmp_path):
    path = tmp_path / "c.npz"
    np.savez(path, points=np.zeros((4, 3)), normals=np.zeros((3, 3)))
    with pytest.raises(ScarpError, match=rf"^{path}: normals have shape \(3, 3\) but points have \(4, 3\)$"):
        read_points(path)
    np.savez(path, points=np.zeros((4, 3)), colors=np.zeros((5, 3), dtype=np.uint8))
    with pytest.raises(ScarpError, match=rf"^{path}: colours have shape \(5, 3\) but points have \(4, 3\)$"):
        read_points(path)
