"""The in-memory point cloud that every reader returns and every writer takes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scarp.errors import ScarpError


@dataclass
class PointCloud:
    """Points with optional per-point normals and colours.

    Attributes:
        points: (N, 3) float32 or float64 coordinates, row vectors.
        normals: (N, 3) float32 normals, or None.
        colors: (N, 3) uint8 RGB colours, or None.
        viewpoint: (3,) float64 position of the sensor that took the points, in their frame, where
            the file says (a PCD's ``VIEWPOINT``), or None.
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    colors: np.ndarray | None = None
    viewpoint: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.points)


def check_points(points: np.ndarray, name: str, *, min_points: int = 1) -> np.ndarray:
    """Validate a point array and return it as a C-contiguous float array.

    Args:
        points: (N, 3) array-like of coordinates.
        name: what to call the array in an error (usually the file name).
        min_points: smallest N accepted.

    Returns:
        (N, 3) float32 or float64 array, contiguous.

    Raises:
        ScarpError: wrong shape, too few points, or NaN/Inf coordinates.
    """
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ScarpError(f"{name}: expected (N, 3) points, got an array of shape {points.shape}")
    if len(points) == 0:
        raise ScarpError(f"{name}: holds zero points")
    if len(points) < min_points:
        raise ScarpError(f"{name}: holds {len(points)} point(s); at least {min_points} are needed")
    if not np.issubdtype(points.dtype, np.floating):
        points = points.astype(np.float64)
    if not np.isfinite(points).all():
        bad = int((~np.isfinite(points)).any(axis=1).sum())
        raise ScarpError(f"{name}: {bad} point(s) have NaN or Inf coordinates; remove them first")
    return np.ascontiguousarray(points)
