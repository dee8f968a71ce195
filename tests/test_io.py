"""Reading and writing every format: round trips, other writers, real meshes."""

import os
import sys

import numpy as np
import pytest

from conftest import REAL_OBJECTS, run_scarp
from scarp.open3d_import import import_open3d
from scarp.errors import ScarpError
from scarp.io import FORMATS, PointCloud, read_bytes, read_points, write_points

ROUND_TRIPS = [(k, e) for k, f in FORMATS.items() if f.write for e in (f.encodings or (None,))]


@pytest.fixture
def cloud(rng):
    return PointCloud(rng.normal(size=(200, 3)).astype(np.float32),
                      rng.normal(size=(200, 3)).astype(np.float32),
                      rng.integers(0, 256, size=(200, 3)).astype(np.uint8))


@pytest.mark.parametrize("fmt,encoding", ROUND_TRIPS, ids=lambda v: str(v))
def test_round_trip(tmp_path, cloud, fmt, encoding):
    path = tmp_path / f"cloud.{fmt}"
    write_points(path, cloud, encoding=encoding)
    back = read_points(path)
    np.testing.assert_allclose(back.points, cloud.points, rtol=1e-6, atol=1e-7)
    if FORMATS[fmt].extras:
        np.testing.assert_allclose(back.normals, cloud.normals, rtol=1e-6, atol=1e-7)
        np.testing.assert_array_equal(back.colors, cloud.colors)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary left behind


@pytest.mark.parametrize("fmt", ["ply", "pcd", "npy", "xyz"])
def test_float64_round_trip_is_exact(tmp_path, rng, fmt):
    points = rng.normal(size=(50, 3))
    write_points(tmp_path / f"c.{fmt}", points, dtype="float64")
    back = read_points(tmp_path / f"c.{fmt}").points
    np.testing.assert_allclose(back, points, rtol=1e-15 if fmt != "xyz" else 1e-8)


def test_default_write_is_float32(tmp_path, rng):
    write_points(tmp_path / "c.ply", rng.normal(size=(10, 3)))
    assert read_points(tmp_path / "c.ply").points.dtype == np.float32


def test_failed_write_leaves_nothing(tmp_path, cloud, monkeypatch):
    from scarp.io import formats, ply

    def broken(stream, cloud, **kwargs):
        stream.write(b"ply\n")
        raise RuntimeError("disk full")

    monkeypatch.setitem(formats.FORMATS, "ply", formats.Format("ply", "", ply.read_ply, broken))
    with pytest.raises(RuntimeError):
        write_points(tmp_path / "c.ply", cloud)
    assert list(tmp_path.iterdir()) == []


def test_write_refuses_mesh_format_and_missing_folder(tmp_path, cloud):
    with pytest.raises(ScarpError, match="not OBJ meshes"):
        write_points(tmp_path / "c.obj", cloud)
    with pytest.raises(ScarpError, match="does not exist"):
        write_points(tmp_path / "nope" / "c.ply", cloud)


@pytest.mark.parametrize("ascii_", [True, False])
def test_reads_open3d_ply_and_pcd(tmp_path, rng, ascii_):
    o3d = import_open3d()
    points = rng.normal(size=(100, 3))
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pc.normals = o3d.utility.Vector3dVector(rng.normal(size=(100, 3)))
    pc.colors = o3d.utility.Vector3dVector(rng.integers(0, 256, size=(100, 3)) / 255)
    for name, compressed in (("a.ply", False), ("a.pcd", False), ("b.pcd", True), ("a.xyz", False)):
        if compressed and ascii_:
            continue
        assert o3d.io.write_point_cloud(str(tmp_path / name), pc, write_ascii=ascii_, compressed=compressed)
        back = read_points(tmp_path / name)
        np.testing.assert_allclose(back.points, points, rtol=1e-5, atol=1e-6)
        if not name.endswith(".xyz"):
            np.testing.assert_allclose(back.normals, np.asarray(pc.normals), rtol=1e-5, atol=1e-6)
            np.testing.assert_array_equal(back.colors, np.round(np.asarray(pc.colors) * 255).astype(np.uint8))


def test_open3d_reads_what_we_write(tmp_path, cloud):
    o3d = import_open3d()
    for name, encoding in (("a.ply", "binary"), ("b.ply", "ascii"), ("c.pcd", "binary_compressed"),
                           ("d.pcd", "ascii")):
        write_points(tmp_path / name, cloud, encoding=encoding)
        pc = o3d.io.read_point_cloud(str(tmp_path / name))
        np.testing.assert_allclose(np.asarray(pc.points), cloud.points, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(np.asarray(pc.colors) * 255, cloud.colors, atol=1e-3)


@pytest.mark.parametrize("text,byte_order", [(True, "="), (False, "<"), (False, ">")])
def test_reads_plyfile_ply(tmp_path, rng, text, byte_order):
    from plyfile import PlyData, PlyElement

    vertex = np.empty(30, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("intensity", "u2")])
    points = rng.normal(size=(30, 3))
    vertex["x"], vertex["y"], vertex["z"] = points.T
    vertex["intensity"] = 7
    PlyData([PlyElement.describe(vertex, "vertex")], text=text, byte_order=byte_order).write(str(tmp_path / "p.ply"))
    np.testing.assert_array_equal(read_points(tmp_path / "p.ply").points, points)


def test_ply_with_faces_is_sampled_as_a_mesh(tmp_path):
    from plyfile import PlyData, PlyElement

    vertex = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    face = np.array([([0, 1, 2],)], dtype=[("vertex_indices", "i4", (3,))])
    PlyData([PlyElement.describe(vertex, "vertex"), PlyElement.describe(face, "face")]).write(str(tmp_path / "t.ply"))
    points = read_points(tmp_path / "t.ply", sample=500, seed=3).points
    assert points.shape == (500, 3)
    assert np.all(points[:, 2] == 0) and np.all(points[:, 0] + points[:, 1] <= 1 + 1e-6)
    np.testing.assert_array_equal(points, read_points(tmp_path / "t.ply", sample=500, seed=3).points)


@pytest.mark.parametrize("fmt", ["obj", "stl", "off", "glb"])
def test_mesh_formats_sample_uniformly(tmp_path, fmt):
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    box.export(tmp_path / f"box.{fmt}")
    points = read_points(tmp_path / f"box.{fmt}", sample=6000).points
    assert points.shape == (6000, 3)
    # Every sample lies on the surface of the cube, and the six faces share them evenly.
    np.testing.assert_allclose(np.abs(points).max(axis=1), 1.0, atol=1e-5)
    faces = np.argmax(np.abs(points), axis=1) * 2 + (points[np.arange(6000), np.argmax(np.abs(points), 1)] > 0)
    assert np.bincount(faces, minlength=6).min() > 800


@pytest.mark.parametrize("path", sorted(REAL_OBJECTS.glob("*/*.ply")) if REAL_OBJECTS.is_dir() else [],
                         ids=lambda p: p.name)
def test_real_meshes_load_and_sample(path):
    points = read_points(path, sample=1000).points
    assert points.shape == (1000, 3) and np.isfinite(points).all()
    assert np.ptp(points, axis=0).max() > 0


def test_real_objects_present_or_skipped():
    if not REAL_OBJECTS.is_dir():
        pytest.skip(f"{REAL_OBJECTS} is absent")
    assert len(list(REAL_OBJECTS.glob("*/*.ply"))) >= 8


def test_text_header_selects_columns():
    data = b"z,y,x,nx,ny,nz\n3,2,1,0,0,1\n6,5,4,0,1,0\n"
    cloud = read_bytes(data, format="csv")
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(cloud.normals, [[0, 0, 1], [0, 1, 0]])


def test_headerless_text_takes_first_three_columns():
    cloud = read_bytes(b"1 2 3 9\n4 5 6 9\n", format="xyz")
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])


def test_npz_needs_named_points():
    import io

    buffer = io.BytesIO()
    np.savez(buffer, a=np.zeros((3, 3)), b=np.zeros((3, 3)))
    with pytest.raises(ScarpError, match="'points'"):
        read_bytes(buffer.getvalue(), format="npz")


def test_stdin_and_stdout(tmp_path, cloud):
    write_points(tmp_path / "a.ply", cloud)
    data = (tmp_path / "a.ply").read_bytes()
    done = run_scarp("cd", "-", str(tmp_path / "a.ply"), "--format", "ply", stdin=data)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout.decode().splitlines()[-1]) == 0.0
    done = run_scarp("cd", "-", str(tmp_path / "a.ply"), stdin=data)
    assert done.returncode == 2 and b"--format" in done.stderr


def test_write_to_stdout(tmp_path, cloud):
    script = ("import sys, numpy as np; from scarp.io import write_points; "
              "write_points('-', np.arange(12.0).reshape(4, 3), format='xyz')")
    import subprocess

    out = subprocess.run([sys.executable, "-c", script], capture_output=True, check=True).stdout
    np.testing.assert_array_equal(read_bytes(out, format="xyz").points, np.arange(12.0).reshape(4, 3))


def test_written_file_has_normal_permissions(tmp_path, cloud):
    write_points(tmp_path / "a.ply", cloud)
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "a.ply").stat().st_mode & 0o777 == 0o666 & ~mask


def _polygon_area(corners):
    """Area of a planar polygon (K, 3), K >= 3, by the vector shoelace formula."""
    total = np.zeros(3)
    for k in range(len(corners)):
        total += np.cross(corners[k], corners[(k + 1) % len(corners)])
    return np.linalg.norm(total) / 2


def test_ply_quads_and_polygons_keep_their_whole_area(tmp_path):
    from scarp.io import read_mesh

    hexagon = [(2 + np.cos(a), np.sin(a), 0.5) for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
    vertices = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), *hexagon, (0, 0, 2), (1, 0, 2), (0, 3, 2)], float)
    polygons = [[0, 1, 2, 3], list(range(4, 10)), [10, 11, 12]]
    header = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}", "property float x", "property float y",
              "property float z", f"element face {len(polygons)}", "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join(map(str, v)) for v in vertices] + [" ".join(map(str, [len(p), *p])) for p in polygons]
    (tmp_path / "poly.ply").write_text("\n".join(header + rows) + "\n")
    read_vertices, faces = read_mesh(tmp_path / "poly.ply")
    triangles = read_vertices[faces]
    area = np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1).sum() / 2
    assert area == pytest.approx(sum(_polygon_area(vertices[p]) for p in polygons), rel=1e-6)
    # The samples of the square share both of its triangles' halves evenly.
    points = read_points(tmp_path / "poly.ply", sample=20000, seed=0).points
    square = points[np.abs(points[:, 2]) < 1e-6]
    assert abs(np.mean(square[:, 0] > square[:, 1]) - 0.5) < 0.03


def test_ply_diffuse_colours_keep_their_channels(tmp_path):
    colours = np.array([[10, 20, 30], [200, 100, 50], [0, 255, 128]])
    header = ["ply", "format ascii 1.0", "element vertex 3", "property float x", "property float y", "property float z",
              "property uchar diffuse_red", "property uchar diffuse_green", "property uchar diffuse_blue", "end_header"]
    rows = [f"{k} 0 0 {r} {g} {b}" for k, (r, g, b) in enumerate(colours)]
    (tmp_path / "c.ply").write_text("\n".join(header + rows) + "\n")
    np.testing.assert_array_equal(read_points(tmp_path / "c.ply").colors, colours)
