"""PLY and PCD files as other tools write them: headers, element kinds, property types, messages."""

import struct

import numpy as np
import pytest

from scarp.errors import ScarpError
from scarp.io import read_mesh, read_points, write_points

_XYZ = "property float x\nproperty float y\nproperty float z\n"
_FACES = "element face {}\nproperty list uchar int {}\n"


def _write(tmp_path, name, content: bytes):
    (tmp_path / name).write_bytes(content)
    return tmp_path / name


def _ply(tmp_path, name, header: str, body: bytes = b""):
    return _write(tmp_path, name, ("ply\nformat ascii 1.0\n" + header + "end_header\n").encode() + body)


def test_ply_messages_name_the_file(tmp_path):
    only_faces = _ply(tmp_path, "a.ply", _FACES.format(1, "vertex_indices"), b"3 0 1 2\n")
    with pytest.raises(ScarpError, match=f"^{only_faces}: PLY file has no 'vertex' element$"):
        read_points(only_faces)
    no_z = _ply(tmp_path, "b.ply", "element vertex 1\nproperty float x\nproperty float y\nproperty float w\n",
                b"1 2 3\n")
    with pytest.raises(ScarpError, match=f"^{no_z}: PLY vertices lack x, y and z properties \\(found x, y, w\\)$"):
        read_points(no_z)
    bad_faces = _ply(tmp_path, "c.ply", "element vertex 3\n" + _XYZ + _FACES.format(1, "corners"),
                     b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    with pytest.raises(ScarpError, match=f"^{bad_faces}: PLY faces lack a vertex_indices property$"):
        read_mesh(bad_faces)
    two = _ply(tmp_path, "d.ply", "element vertex 3\n" + _XYZ + _FACES.format(1, "vertex_indices"),
               b"0 0 0\n1 0 0\n0 1 0\n2 0 1\n")
    with pytest.raises(ScarpError, match=f"^{two}: PLY has faces with fewer than three corners$"):
        read_mesh(two)
    short = _write(tmp_path, "e.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 4\n" + _XYZ.encode()
                   + b"end_header\n" + b"\x00" * 20)
    with pytest.raises(ScarpError, match=f"^{short}: PLY header promises at least 48 bytes"):
        read_points(short)


def test_ply_face_element_with_no_faces_is_a_cloud(tmp_path):
    path = _ply(tmp_path, "p.ply", "element vertex 2\n" + _XYZ + _FACES.format(0, "vertex_indices"),
                b"1 2 3\n4 5 6\n")
    assert np.array_equal(read_points(path).points, [[1, 2, 3], [4, 5, 6]])


def test_ply_property_types_and_the_vertex_index_name(tmp_path):
    ints = _ply(tmp_path, "i.ply", "element vertex 2\nproperty int x\nproperty int y\nproperty int z\n"
                "property double nx\nproperty double ny\nproperty double nz\n", b"1 2 3 0 0 1\n4 5 6 1 0 0\n")
    cloud = read_points(ints)
    assert cloud.points.dtype == np.float64 and np.array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    assert cloud.normals.dtype == np.float32
    mesh = _ply(tmp_path, "m.ply", "element vertex 3\n" + _XYZ + _FACES.format(1, "vertex_index"),
                b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    vertices, faces = read_mesh(mesh)
    assert faces.dtype == np.int64 and np.array_equal(faces, [[0, 1, 2]])


def test_ply_quads_become_two_triangles_each(tmp_path):
    quads = _ply(tmp_path, "q.ply", "element vertex 6\n" + _XYZ + _FACES.format(2, "vertex_indices"),
                 b"0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n4 0 1 2 3\n4 1 4 5 2\n")
    vertices, faces = read_mesh(quads)
    assert faces.dtype == np.int64
    assert np.array_equal(faces, [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])


@pytest.mark.parametrize("encoding, header", [("ascii", b"format ascii 1.0"),
                                              ("binary", b"format binary_little_endian 1.0"),
                                              ("binary_big_endian", b"format binary_big_endian 1.0")])
def test_ply_is_written_in_the_encoding_asked_for(tmp_path, encoding, header):
    points = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    write_points(tmp_path / "w.ply", points, encoding=encoding)
    assert header in (tmp_path / "w.ply").read_bytes().split(b"end_header")[0]
    assert np.array_equal(read_points(tmp_path / "w.ply").points, points)


def _pcd_header(fields="x y z", size="4 4 4", types="F F F", count="1 1 1", points=2, data="ascii",
                version=True) -> bytes:
    lines = (["VERSION 0.7"] if version else []) + [
        f"FIELDS {fields}", f"SIZE {size}", f"TYPE {types}", f"COUNT {count}", f"WIDTH {points}", "HEIGHT 1",
        "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {points}", f"DATA {data}"]
    return ("\n".join(lines) + "\n").encode()


def test_pcd_messages_name_the_file(tmp_path):
    fewer = _write(tmp_path, "a.pcd", _pcd_header(points=5) + b"1.000000000 2.000000000 3.000000000\n"
                   b"4.000000000 5.000000000 6.000000000\n")
    with pytest.raises(ScarpError, match=f"^{fewer}: PCD header promises 5 points but the body holds 2$"):
        read_points(fewer)
    no_z = _write(tmp_path, "b.pcd", _pcd_header(fields="x y w") + b"1 2 3\n4 5 6\n")
    with pytest.raises(ScarpError, match=f"^{no_z}: PCD file lacks x, y and z fields \\(found x, y, w\\)$"):
        read_points(no_z)
    wide_rgb = _write(tmp_path, "c.pcd", _pcd_header("x y z rgb", "4 4 4 8", "F F F F", "1 1 1 1")
                      + b"1 2 3 0\n4 5 6 0\n")
    with pytest.raises(ScarpError, match=f"^{wide_rgb}: PCD rgb field must be 4 bytes, not 8$"):
        read_points(wide_rgb)
    zero = _write(tmp_path, "d.pcd", _pcd_header(points=0))
    with pytest.raises(ScarpError, match=f"^{zero}: holds zero points$"):
        read_points(zero)
    short = _write(tmp_path, "e.pcd", _pcd_header(data="binary") + b"\x00" * 23)
    with pytest.raises(ScarpError, match=f"^{short}: PCD header promises 2 points \\(24 bytes\\)"):
        read_points(short)


def test_pcd_integer_fields_read_as_float64(tmp_path):
    path = _write(tmp_path, "i.pcd", _pcd_header(size="4 4 4", types="I I I") + b"1 2 3\n4 5 6\n")
    points = read_points(path).points
    assert points.dtype == np.float64 and np.array_equal(points, [[1, 2, 3], [4, 5, 6]])


def test_pcd_without_a_version_line_stops_at_data(tmp_path):
    body = np.arange(6, dtype="<f4").tobytes()
    path = _write(tmp_path, "v.pcd", _pcd_header(data="binary", version=False) + body)
    assert np.array_equal(read_points(path).points, np.arange(6).reshape(2, 3))


def _compressed(tmp_path, name, size: str, points: int, compressed: int, uncompressed: int) -> ScarpError:
    header = _pcd_header(size=size, types="U U U", points=points, data="binary_compressed")
    path = _write(tmp_path, name, header + struct.pack("<II", compressed, uncompressed) + b"\x00" * 8)
    with pytest.raises(ScarpError) as error:
        read_points(path)
    return error.value


def test_pcd_compressed_claims_at_the_lzf_bound(tmp_path):
    # At most 100 x compressed + 64 bytes may be claimed. Rows of 1 + 1 + 2 bytes.
    at = _compressed(tmp_path, "a.pcd", "1 1 2", 41, 1, 164)  # 164 = 100 + 64: past the check
    assert "cannot unpack" not in str(at)
    over = _compressed(tmp_path, "b.pcd", "1 1 1", 55, 1, 165)  # 165 > 164: refused
    assert str(over).endswith("PCD compressed body of 1 bytes cannot unpack to 165 bytes")


def test_pcd_compressed_sizes_are_unsigned(tmp_path):
    error = _compressed(tmp_path, "h.pcd", "4 4 4", 2, 0xFFFFFFF0, 24)
    assert str(error).endswith(f"PCD compressed body is truncated (8 of {0xFFFFFFF0} bytes)")
