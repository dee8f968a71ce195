"""Format registry, strict reading and atomic writing of point clouds.

The format comes from ``format=`` or else the file's extension. ``-`` is
stdin or stdout and needs ``format=``. Every failure, whatever library
parsed the file, surfaces as a :class:`~scarp.errors.ScarpError` that names
the file and the problem.
"""

from __future__ import annotations

import io
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable

import numpy as np

from scarp.errors import ScarpError
from scarp.io import arrays, mesh, pcd, ply, text
from scarp.io.atomic import atomic_write
from scarp.io.cloud import PointCloud, check_points

DEFAULT_MESH_SAMPLES = 16384


@dataclass(frozen=True)
class Format:
    """One file format: how to read it, and how to write it if scarp can."""

    name: str
    description: str
    read: Callable[[BinaryIO, str], object]
    write: Callable[..., None] | None
    encodings: tuple[str, ...] = ()
    extras: bool = False


FORMATS: dict[str, Format] = {
    "ply": Format("ply", "PLY points or mesh (ascii, binary LE/BE)", ply.read_ply, ply.write_ply,
                  ply.ENCODINGS, extras=True),
    "pcd": Format("pcd", "PCD points (ascii, binary, binary_compressed)", pcd.read_pcd, pcd.write_pcd,
                  pcd.ENCODINGS, extras=True),
    "xyz": Format("xyz", "whitespace-separated text", lambda s, n: text.read_text(s, n, delimiter=None),
                  lambda s, c: text.write_text(s, c, delimiter=" "), extras=True),
    "txt": Format("txt", "whitespace-separated text", lambda s, n: text.read_text(s, n, delimiter=None),
                  lambda s, c: text.write_text(s, c, delimiter=" "), extras=True),
    "csv": Format("csv", "comma-separated text", lambda s, n: text.read_text(s, n, delimiter=","),
                  lambda s, c: text.write_text(s, c, delimiter=","), extras=True),
    "npy": Format("npy", "NumPy (N, 3) array", arrays.read_npy, arrays.write_npy),
    "npz": Format("npz", "NumPy archive: points, normals, colors", arrays.read_npz, arrays.write_npz,
                  extras=True),
    "obj": Format("obj", "Wavefront OBJ mesh (sampled)", lambda s, n: mesh.read_mesh(s, n, file_type="obj"), None),
    "stl": Format("stl", "STL mesh (sampled)", lambda s, n: mesh.read_mesh(s, n, file_type="stl"), None),
    "off": Format("off", "OFF mesh (sampled)", lambda s, n: mesh.read_mesh(s, n, file_type="off"), None),
    "glb": Format("glb", "glTF binary mesh or scene (sampled)", lambda s, n: mesh.read_mesh(s, n, file_type="glb"),
                  None),
}


def format_of(path: str | os.PathLike, format: str | None = None) -> Format:
    """The format named by ``format``, or else by the extension of ``path``.

    Args:
        path: a file path, or ``-`` for stdin/stdout.
        format: a key of :data:`FORMATS`, or None to use the extension.
    """
    path = str(path)
    key = (format or "").lower().lstrip(".")
    if not key:
        if path == "-":
            raise ScarpError("reading or writing '-' (a pipe) needs --format, e.g. --format ply")
        key = Path(path).suffix.lower().lstrip(".")
        if not key:
            raise ScarpError(f"{path}: has no extension; pass --format ({', '.join(FORMATS)})")
    if key not in FORMATS:
        raise ScarpError(f"{path}: unknown format '{key}'; scarp reads {', '.join(FORMATS)}")
    return FORMATS[key]


def read_points(path: str | os.PathLike, *, format: str | None = None, sample: int | None = None,
                seed: int = 0, min_points: int = 1) -> PointCloud:
    """Read a point cloud, or a mesh sampled uniformly to points.

    A file with faces (OBJ, STL, OFF, GLB, or PLY with a face element) is a
    mesh: ``sample`` points (default 16384) are drawn uniformly by area.

    Args:
        path: file path, or ``-`` for stdin.
        format: format key (see :data:`FORMATS`); needed for ``-``.
        sample: number of points to draw from a mesh.
        seed: seed for mesh sampling.
        min_points: fewest points accepted.

    Returns:
        PointCloud with points (N, 3), float32 or float64 as stored.

    Raises:
        ScarpError: the file is missing, unreadable, empty, truncated, not
            finite, or in an unknown format.
    """
    fmt = format_of(path, format)
    name = "<stdin>" if str(path) == "-" else str(path)
    with _open_input(path, name) as stream:
        return _parse(stream, fmt, name, sample=sample, seed=seed, min_points=min_points)


def read_mesh(path: str | os.PathLike, *, format: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh without sampling it.

    Args:
        path: an OBJ, STL, OFF, GLB file, or a PLY with faces.
        format: format key; by default the extension.

    Returns:
        vertices (V, 3) float64 and faces (F, 3) int64.
    """
    fmt = format_of(path, format)
    name = str(path)
    with _open_input(path, name) as stream:
        result = _call_reader(fmt, stream, name)
    if not isinstance(result, tuple) or len(result[1]) == 0:
        raise ScarpError(f"{name}: the mesh has no faces")
    vertices, faces = result
    if not np.isfinite(vertices).all():
        raise ScarpError(f"{name}: the mesh has NaN or Inf vertices")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise ScarpError(f"{name}: faces refer to vertices that do not exist")
    return np.asarray(vertices, dtype=np.float64), faces


def _call_reader(fmt: Format, stream: BinaryIO, name: str):
    try:
        return fmt.read(stream, name)
    except ScarpError:
        raise
    except MemoryError:
        raise ScarpError(f"{name}: too large to read into memory") from None
    except Exception as error:  # noqa: BLE001 - any parser failure is the file's fault
        text = str(error).strip()
        detail = text.splitlines()[0] if text else type(error).__name__
        raise ScarpError(f"{name}: not a valid {fmt.name.upper()} file ({detail})") from None


def read_bytes(data: bytes, *, format: str, name: str = "<bytes>", sample: int | None = None, seed: int = 0,
               min_points: int = 1) -> PointCloud:
    """Read a point cloud or mesh from the bytes of a file; see :func:`read_points`.

    Args:
        data: the file's content.
        format: format key (see :data:`FORMATS`).
        name: what to call the data in error messages.
    """
    if len(data) == 0:
        raise ScarpError(f"{name}: the file is empty")
    return _parse(io.BytesIO(data), format_of(name, format), name, sample=sample, seed=seed,
                  min_points=min_points)


def _parse(stream: BinaryIO, fmt: Format, name: str, *, sample: int | None, seed: int,
           min_points: int) -> PointCloud:
    result = _call_reader(fmt, stream, name)
    if isinstance(result, tuple):
        vertices, faces = result
        if len(faces) == 0:
            raise ScarpError(f"{name}: the mesh has no faces, so there is no surface to sample")
        count = DEFAULT_MESH_SAMPLES if sample is None else sample
        result = PointCloud(mesh.sample_mesh(vertices, faces, count, seed=seed, name=name))
    elif fmt.write is None:
        raise ScarpError(f"{name}: holds no mesh faces")
    result.points = check_points(result.points, name, min_points=min_points)
    for extra, label in ((result.normals, "normals"), (result.colors, "colours")):
        if extra is not None and extra.shape != result.points.shape:
            raise ScarpError(f"{name}: {label} have shape {extra.shape} but points have {result.points.shape}")
    return result


def _open_input(path: str | os.PathLike, name: str) -> BinaryIO:
    if str(path) == "-":
        data = sys.stdin.buffer.read()
        if not data:
            raise ScarpError(f"{name}: nothing arrived on stdin")
        return io.BytesIO(data)
    target = Path(path)
    if target.is_dir():
        raise ScarpError(f"{name}: is a folder, not a file")
    if not target.exists():
        raise ScarpError(f"{name}: no such file")
    try:
        stream = open(target, "rb")
    except OSError as error:
        raise ScarpError(f"{name}: cannot open ({error.strerror})") from None
    if os.fstat(stream.fileno()).st_size == 0:
        stream.close()
        raise ScarpError(f"{name}: the file is empty")
    return stream


def write_points(path: str | os.PathLike, cloud: PointCloud | np.ndarray, *, format: str | None = None,
                 encoding: str | None = None, dtype: str = "float32") -> None:
    """Write a point cloud atomically: to a temporary file, then renamed.

    Normals and colours are kept where the format can hold them.

    Args:
        path: output path, or ``-`` for stdout.
        cloud: a PointCloud, or (N, 3) points.
        format: format key; by default the extension of ``path``.
        encoding: format variant, e.g. ``ascii`` or ``binary_compressed``.
        dtype: ``float32`` (default) or ``float64`` coordinates.
    """
    if not isinstance(cloud, PointCloud):
        cloud = PointCloud(np.asarray(cloud))
    fmt = format_of(path, format)
    if fmt.write is None:
        raise ScarpError(f"{path}: scarp writes point clouds, not {fmt.name.upper()} meshes; "
                         f"use one of {', '.join(k for k, f in FORMATS.items() if f.write)}")
    if dtype not in ("float32", "float64"):
        raise ScarpError(f"dtype must be float32 or float64, not {dtype!r}")
    if encoding is not None and encoding not in fmt.encodings:
        choices = ", ".join(fmt.encodings) or "none"
        raise ScarpError(f"{fmt.name.upper()} has no encoding {encoding!r}; choose from {choices}")
    out = PointCloud(check_points(cloud.points, str(path)).astype(dtype), cloud.normals, cloud.colors)
    kwargs = {"encoding": encoding} if encoding else {}
    if str(path) == "-":
        buffer = io.BytesIO()
        fmt.write(buffer, out, **kwargs)
        sys.stdout.buffer.write(buffer.getvalue())
        sys.stdout.buffer.flush()
        return
    atomic_write(path, lambda stream: fmt.write(stream, out, **kwargs))
