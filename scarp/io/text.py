"""Plain-text point clouds: XYZ, TXT (whitespace) and CSV (commas).

A first line of column names (optionally after ``#``) selects columns by
name: ``x y z``, ``nx ny nz`` and ``red green blue`` (or ``r g b``). Without
one, the first three columns are x, y, z and any further columns are ignored.
"""

from __future__ import annotations

import io
from typing import BinaryIO

import numpy as np

from scarp.errors import ScarpError
from scarp.io.cloud import PointCloud


def read_text(stream: BinaryIO, name: str, *, delimiter: str | None) -> PointCloud:
    """Read a text point cloud.

    Args:
        stream: binary file object.
        name: file name for error messages.
        delimiter: ``","`` for CSV, None for any whitespace.

    Returns:
        PointCloud with points (N, 3) float64.
    """
    try:
        text = stream.read().decode("utf-8")
    except UnicodeDecodeError:
        raise ScarpError(f"{name}: not a text file (it is not valid UTF-8)") from None
    lines = text.splitlines()
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        raise ScarpError(f"{name}: holds zero points")
    header = _header(lines[first], delimiter)
    body = lines[first + 1:] if header else lines[first:]
    try:
        table = np.loadtxt(io.StringIO("\n".join(body)), delimiter=delimiter, comments="#", ndmin=2)
    except ValueError as error:
        # numpy's advice (``usecols``) is for its callers, not for someone fixing a file.
        reason = str(error).split("; use `usecols`")[0]
        raise ScarpError(f"{name}: cannot parse numbers ({reason})") from None
    if table.size == 0:
        raise ScarpError(f"{name}: holds zero points")
    if header is None:
        if table.shape[1] < 3:
            raise ScarpError(f"{name}: rows have {table.shape[1]} column(s); x, y and z are needed")
        return PointCloud(table[:, :3])
    if table.shape[1] != len(header):
        raise ScarpError(f"{name}: the header names {len(header)} columns but rows have {table.shape[1]}")
    column = {key: i for i, key in enumerate(header)}
    if not {"x", "y", "z"} <= set(column):
        raise ScarpError(f"{name}: the header names no x, y and z columns")
    pick = lambda keys: table[:, [column[k] for k in keys]]  # noqa: E731
    normals = pick(("nx", "ny", "nz")).astype(np.float32) if {"nx", "ny", "nz"} <= set(column) else None
    colors = None
    for keys in (("red", "green", "blue"), ("r", "g", "b")):
        if set(keys) <= set(column):
            colors = np.clip(pick(keys), 0, 255).astype(np.uint8)
    return PointCloud(pick(("x", "y", "z")), normals, colors)


def _header(line: str, delimiter: str | None) -> list[str] | None:
    tokens = [t.strip().lower() for t in line.lstrip("#").split(delimiter) if t.strip()]
    if not tokens:
        return None
    try:
        [float(t) for t in tokens]
    except ValueError:
        return tokens if "x" in tokens else None
    return None


def write_text(stream: BinaryIO, cloud: PointCloud, *, delimiter: str) -> None:
    """Write a text point cloud, with a header line when it is CSV or has extras.

    Args:
        stream: binary file object.
        cloud: points (N, 3), with optional normals (N, 3) and colours (N, 3).
        delimiter: column separator.
    """
    names = ["x", "y", "z"]
    columns = [cloud.points]
    formats = ["%.9g"] * 3
    if cloud.normals is not None:
        names += ["nx", "ny", "nz"]
        columns.append(cloud.normals)
        formats += ["%.7g"] * 3
    if cloud.colors is not None:
        names += ["red", "green", "blue"]
        columns.append(cloud.colors)
        formats += ["%d"] * 3
    header = ""
    if delimiter == ",":
        header = ",".join(names)
    elif len(names) > 3:
        header = "# " + " ".join(names)
    table = np.hstack([c.astype(np.float64) for c in columns])
    np.savetxt(stream, table, fmt=formats, delimiter=delimiter, header=header, comments="")
