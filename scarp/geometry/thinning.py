"""Thinning a dense cloud to an even spacing, as a sparser camera would have seen it.

A 640x480 camera sees the same surface as a 160x120 one with 16 times the
points. A random subsample of it has the sparse camera's count but clumps
and holes; :func:`even_thinning` keeps points no closer than a radius
instead, so the spacing is even like the sparse camera's. It depends only on
distances and on the order of the points, so it commutes with rotating,
moving and scaling the cloud.
"""

from __future__ import annotations

import numpy as np


def even_thinning(points: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray]:
    """Keep points, in their order, that lie further than a radius from every point kept before.

    The radius is the cloud's median neighbour spacing times ``sqrt(2 N / target)``, so about
    ``target`` points remain on a surface (not exactly: it depends on the shape).

    Args:
        points: (N, 3) points.
        target: about how many to keep; N <= target keeps them all.

    Returns:
        ``kept`` (K,) int64 indices of the points kept, increasing, and ``owner`` (N,) int64: for
        each point, the index of the kept point within the radius that removed it (its own index
        for a kept point).
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    count = len(points)
    if count <= target:
        return np.arange(count), np.arange(count)
    tree = cKDTree(points)
    spacing = float(np.median(tree.query(points, k=2)[0][:, 1]))
    if not spacing > 0:
        return np.arange(count), np.arange(count)
    # Discs of this radius about the kept points cover a surface about ``target`` times over.
    radius = spacing * np.sqrt(2 * count / target)
    owner = np.full(count, -1, dtype=np.int64)
    for index in range(count):
        if owner[index] < 0:
            near = np.asarray(tree.query_ball_point(points[index], r=radius), dtype=np.int64)
            owner[near[owner[near] < 0]] = index
    kept = np.flatnonzero(owner == np.arange(count))
    return kept, owner
