"""PCD point clouds (ascii, binary, binary_compressed), via pypcd4."""

from __future__ import annotations

from typing import BinaryIO

import numpy as np

from scarp.errors import ScarpError
from scarp.io.cloud import PointCloud

ENCODINGS = ("binary", "binary_compressed", "ascii")
_NORMALS = ("normal_x", "normal_y", "normal_z")


def read_pcd(stream: BinaryIO, name: str) -> PointCloud:
    """Read a PCD file.

    Args:
        stream: binary file object positioned at the start.
        name: file name for error messages.

    Returns:
        PointCloud with points (N, 3), normals and colours when present, and the sensor's
        position: the translation of ``VIEWPOINT`` (tx ty tz qw qx qy qz; its rotation turns the
        sensor, not the points, so it does not enter).
    """
    from pypcd4 import PointCloud as Pcd

    _check_sizes(stream, name)
    pcd = Pcd.from_fileobj(stream)
    declared = pcd.metadata.points
    if len(pcd.pc_data) != declared:
        raise ScarpError(f"{name}: PCD header promises {declared} points but the body holds {len(pcd.pc_data)}")
    fields = pcd.fields
    if not {"x", "y", "z"} <= set(fields):
        raise ScarpError(f"{name}: PCD file lacks x, y and z fields (found {', '.join(fields)})")
    points = pcd.numpy(("x", "y", "z"))
    if points.dtype.kind != "f":
        points = points.astype(np.float64)
    normals = pcd.numpy(_NORMALS).astype(np.float32) if set(_NORMALS) <= set(fields) else None
    colors = None
    if "rgb" in fields:
        packed = np.ascontiguousarray(pcd.pc_data["rgb"])
        if packed.dtype.itemsize != 4:
            raise ScarpError(f"{name}: PCD rgb field must be 4 bytes, not {packed.dtype.itemsize}")
        colors = Pcd.decode_rgb(packed.view(np.float32))
    viewpoint = np.asarray(pcd.metadata.viewpoint[:3], dtype=np.float64)
    return PointCloud(points, normals, colors, viewpoint)


def _check_sizes(stream: BinaryIO, name: str) -> None:
    """Refuse a header whose point count the body cannot hold, before anything is allocated."""
    import struct

    from pypcd4.pypcd4 import MetaData

    lines = []
    for raw in stream:
        line = raw.decode("utf-8").strip()
        if line and not line.startswith("#"):
            lines.append(line)
            if line.startswith("DATA") or len(lines) >= 10:
                break
    metadata = MetaData.parse_header(lines)
    header_end = stream.tell()
    body = stream.seek(0, 2) - header_end
    stream.seek(header_end)
    if metadata.points == 0:
        raise ScarpError(f"{name}: holds zero points")
    if len(metadata.size) != len(metadata.fields) or len(metadata.count) != len(metadata.fields):
        raise ScarpError(f"{name}: PCD header lists {len(metadata.fields)} fields but {len(metadata.size)} sizes "
                         f"and {len(metadata.count)} counts")
    # Sizes come from the header alone: pypcd4 would build one dtype field per COUNT.
    row = sum(size * count for size, count in zip(metadata.size, metadata.count))
    need = metadata.points * row
    if metadata.data == "binary_compressed":
        sizes = stream.read(8)
        if len(sizes) < 8:
            raise ScarpError(f"{name}: PCD body ends before its compressed sizes")
        compressed, uncompressed = struct.unpack("<II", sizes)
        stream.seek(-8, 1)
        if uncompressed != need:
            raise ScarpError(f"{name}: PCD header promises {metadata.points} points ({need} bytes) but the "
                             f"compressed body unpacks to {uncompressed} bytes")
        # LZF expands at most about 90-fold, so a larger claim is corruption, not data.
        if need > 100 * compressed + 64:
            raise ScarpError(f"{name}: PCD compressed body of {compressed} bytes cannot unpack to {need} bytes")
        if compressed > body - 8:
            raise ScarpError(f"{name}: PCD compressed body is truncated ({body - 8} of {compressed} bytes)")
    elif metadata.data == "binary" and body < need:
        raise ScarpError(f"{name}: PCD header promises {metadata.points} points ({need} bytes) but the "
                         f"body holds {body} bytes; the file is truncated")
    elif metadata.data == "ascii" and body + 1 < 2 * metadata.points * sum(metadata.count):
        raise ScarpError(f"{name}: PCD header promises {metadata.points} points but the body is too short")
    stream.seek(0)


def write_pcd(stream: BinaryIO, cloud: PointCloud, *, encoding: str = "binary") -> None:
    """Write a point cloud as PCD.

    Args:
        stream: binary file object.
        cloud: points (N, 3), with optional normals and colours.
        encoding: one of ``binary``, ``binary_compressed``, ``ascii``.
    """
    from pypcd4 import Encoding
    from pypcd4 import PointCloud as Pcd

    if encoding not in ENCODINGS:
        raise ScarpError(f"PCD encoding must be one of {', '.join(ENCODINGS)}, not {encoding!r}")
    kind = cloud.points.dtype.type if cloud.points.dtype == np.float64 else np.float32
    arrays = list(cloud.points.T.astype(kind))
    fields = ["x", "y", "z"]
    types = [kind] * 3
    if cloud.normals is not None:
        arrays += list(cloud.normals.T.astype(np.float32))
        fields += list(_NORMALS)
        types += [np.float32] * 3
    if cloud.colors is not None:
        # Packed as uint32 rather than PCL's float, so ascii files keep the exact bits.
        arrays.append(Pcd.encode_rgb(cloud.colors).view(np.uint32))
        fields.append("rgb")
        types.append(np.uint32)
    pcd = Pcd.from_points(arrays, fields, types)
    pcd.save(stream, encoding=Encoding(encoding))
