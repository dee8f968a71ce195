"""NumPy point clouds: ``.npy`` holds one (N, 3) array; ``.npz`` holds
``points`` and optionally ``normals`` and ``colors`` (or a single array)."""

from __future__ import annotations

import io
import zipfile
from typing import BinaryIO

import numpy as np

from scarp.errors import ScarpError
from scarp.io.cloud import PointCloud


def read_npy(stream: BinaryIO, name: str) -> PointCloud:
    """Read an ``.npy`` file holding an (N, 3) array; pickles are refused."""
    array = np.load(_seekable(stream), allow_pickle=False)
    if not isinstance(array, np.ndarray):
        raise ScarpError(f"{name}: expected one array in the .npy file")
    return PointCloud(array)


def read_npz(stream: BinaryIO, name: str) -> PointCloud:
    """Read an ``.npz`` file with ``points`` (N, 3) and optional ``normals``/``colors``."""
    try:
        archive = np.load(_seekable(stream), allow_pickle=False)
    except zipfile.BadZipFile:
        raise ScarpError(f"{name}: not a valid .npz (zip) archive") from None
    with archive:
        keys = list(archive.keys())
        if "points" in keys:
            points = archive["points"]
        elif len(keys) == 1:
            points = archive[keys[0]]
        else:
            raise ScarpError(f"{name}: .npz holds {keys or 'no arrays'}; name the points array 'points'")
        normals = archive["normals"].astype(np.float32) if "normals" in keys else None
        colors = archive["colors"].astype(np.uint8) if "colors" in keys else None
    return PointCloud(points, normals, colors)


def _seekable(stream: BinaryIO) -> BinaryIO:
    return stream if stream.seekable() else io.BytesIO(stream.read())


def write_npy(stream: BinaryIO, cloud: PointCloud) -> None:
    """Write the points (N, 3) as ``.npy``; normals and colours do not fit."""
    np.save(stream, cloud.points, allow_pickle=False)


def write_npz(stream: BinaryIO, cloud: PointCloud) -> None:
    """Write points (N, 3) and any normals and colours as a compressed ``.npz``."""
    arrays = {"points": cloud.points}
    if cloud.normals is not None:
        arrays["normals"] = cloud.normals
    if cloud.colors is not None:
        arrays["colors"] = cloud.colors
    np.savez_compressed(stream, **arrays)
