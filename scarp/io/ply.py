"""PLY point clouds and meshes (ascii, binary little- and big-endian), via plyfile."""

from __future__ import annotations

from typing import BinaryIO

import numpy as np

from scarp.errors import ScarpError
from scarp.io.cloud import PointCloud

ENCODINGS = ("binary", "binary_big_endian", "ascii")
_NORMALS = ("nx", "ny", "nz")
_COLORS = (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))


def read_ply(stream: BinaryIO, name: str) -> PointCloud | tuple[np.ndarray, np.ndarray]:
    """Read a PLY file.

    Args:
        stream: binary file object positioned at the start.
        name: file name for error messages.

    Returns:
        A PointCloud, or for a file with faces a mesh ``(vertices (V, 3),
        faces (F, 3) int64)``.
    """
    from plyfile import PlyData

    _check_counts(stream, name)
    data = PlyData.read(stream)
    names = [element.name for element in data.elements]
    if "vertex" not in names:
        raise ScarpError(f"{name}: PLY file has no 'vertex' element")
    vertex = data["vertex"].data
    fields = vertex.dtype.names or ()
    if not {"x", "y", "z"} <= set(fields):
        raise ScarpError(f"{name}: PLY vertices lack x, y and z properties (found {', '.join(fields)})")
    points = _stack(vertex, ("x", "y", "z"))
    if "face" in names and data["face"].count > 0:
        return points, _faces(data["face"].data, name)
    normals = _stack(vertex, _NORMALS).astype(np.float32) if set(_NORMALS) <= set(fields) else None
    colors = None
    for keys in _COLORS:
        if set(keys) <= set(fields):
            colors = np.clip(_stack(vertex, keys), 0, 255).astype(np.uint8)
            break
    return PointCloud(points, normals, colors)


_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
          "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}


def _check_counts(stream: BinaryIO, name: str) -> None:
    """Refuse element counts the body cannot hold, before a parser allocates for them."""
    start = stream.tell()
    head = stream.read(1 << 16)
    end = head.find(b"end_header")
    newline = head.find(b"\n", end) if end >= 0 else -1
    if newline < 0:
        stream.seek(start)
        return  # plyfile reports the malformed header
    body = stream.seek(0, 2) - start - newline - 1
    stream.seek(start)
    lines = head[:end].decode("ascii", "replace").splitlines()
    binary = any(line.startswith("format binary") for line in lines)
    least, count = 0, 0
    for line in lines:
        words = line.split()
        if words[:1] == ["element"] and len(words) == 3 and words[2].isdigit():
            count = int(words[2])
            # An ascii row takes at least a digit and a newline.
            least += 0 if binary else 2 * count
        elif words[:1] == ["property"] and binary and len(words) >= 3:
            least += count * _SIZES.get(words[2] if words[1] == "list" else words[1], 1)
    if least > body + 1:
        raise ScarpError(f"{name}: PLY header promises at least {least} bytes of data but the body holds "
                         f"{body}; the file is truncated")


def _stack(vertex: np.ndarray, keys: tuple[str, ...]) -> np.ndarray:
    dtype = np.result_type(*(vertex.dtype[k] for k in keys))
    out = np.empty((len(vertex), len(keys)), dtype=dtype if dtype.kind == "f" else np.float64)
    for i, key in enumerate(keys):
        out[:, i] = vertex[key]
    return out


def _faces(face: np.ndarray, name: str) -> np.ndarray:
    key = next((k for k in ("vertex_indices", "vertex_index") if k in (face.dtype.names or ())), None)
    if key is None:
        raise ScarpError(f"{name}: PLY faces lack a vertex_indices property")
    polygons = face[key]
    sizes = np.fromiter((len(p) for p in polygons), dtype=np.int64, count=len(polygons))
    if (sizes < 3).any():
        raise ScarpError(f"{name}: PLY has faces with fewer than three corners")
    if (sizes == 3).all():
        return np.stack(polygons).astype(np.int64)
    # Fan-triangulate polygons with more than three corners.
    triangles = [(p[0], p[k], p[k + 1]) for p in polygons for k in range(1, len(p) - 1)]
    return np.asarray(triangles, dtype=np.int64)


def write_ply(stream: BinaryIO, cloud: PointCloud, *, encoding: str = "binary") -> None:
    """Write a point cloud as PLY.

    Args:
        stream: binary file object.
        cloud: points (N, 3), with optional normals and colours.
        encoding: one of ``binary`` (little-endian), ``binary_big_endian``, ``ascii``.
    """
    from plyfile import PlyData, PlyElement

    if encoding not in ENCODINGS:
        raise ScarpError(f"PLY encoding must be one of {', '.join(ENCODINGS)}, not {encoding!r}")
    kind = "f8" if cloud.points.dtype == np.float64 else "f4"
    fields = [(k, kind) for k in ("x", "y", "z")]
    columns = [cloud.points]
    if cloud.normals is not None:
        fields += [(k, "f4") for k in _NORMALS]
        columns.append(cloud.normals)
    if cloud.colors is not None:
        fields += [(k, "u1") for k in _COLORS[0]]
        columns.append(cloud.colors)
    vertex = np.empty(len(cloud.points), dtype=fields)
    names = [f for f, _ in fields]
    start = 0
    for column in columns:
        for j in range(column.shape[1]):
            vertex[names[start + j]] = column[:, j]
        start += column.shape[1]
    element = PlyElement.describe(vertex, "vertex")
    byte_order = ">" if encoding == "binary_big_endian" else "<"
    PlyData([element], text=encoding == "ascii", byte_order=byte_order).write(stream)
