"""Nearest neighbours between two clouds, from scipy's KD-tree.

Memory is O(N + M) and any size works; queries use every core by default.
Queries are issued in the leaf order of a KD-tree over the query points:
neighbouring queries then walk the same branches of the target tree, which
is several times faster than file order on large clouds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _tree(points: np.ndarray):
    from scipy.spatial import cKDTree

    # Sliding-midpoint trees build about 1.6x faster than median splits and query as fast.
    return cKDTree(points, balanced_tree=False, compact_nodes=False)


def _query(target_tree, query: np.ndarray, order: np.ndarray, workers: int) -> tuple[np.ndarray, np.ndarray]:
    distances = np.empty(len(query))
    indices = np.empty(len(query), dtype=np.int64)
    found, index = target_tree.query(query[order], k=1, workers=workers)
    distances[order] = found
    indices[order] = index
    return distances, indices


def nearest(query: np.ndarray, target: np.ndarray, *, workers: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each query point to its nearest target point.

    Args:
        query: (N, 3) points.
        target: (M, 3) points.
        workers: threads for the query; -1 uses all cores.

    Returns:
        distances (N,) float64, ``nn(x, target)``, and indices (N,) int64 into ``target``.
    """
    return _query(_tree(target), query, _tree(query).indices, workers)


@dataclass(frozen=True)
class Neighbours:
    """Nearest-neighbour distances both ways between clouds X and Y.

    Attributes:
        xy: (N,) ``nn(x, Y)`` for each x in X.
        yx: (M,) ``nn(y, X)`` for each y in Y.
        xy_index: (N,) index into Y of each x's nearest neighbour.
        yx_index: (M,) index into X of each y's nearest neighbour.
    """

    xy: np.ndarray
    yx: np.ndarray
    xy_index: np.ndarray
    yx_index: np.ndarray

    @classmethod
    def between(cls, x: np.ndarray, y: np.ndarray, *, workers: int = -1) -> "Neighbours":
        """Compute both directions for x: (N, 3) and y: (M, 3)."""
        if workers == 1:
            tree_x, tree_y = _tree(x), _tree(y)
        else:
            # Tree construction releases the GIL, so the two trees build in parallel.
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(2) as pool:
                tree_x, tree_y = pool.map(_tree, (x, y))
        xy, xy_index = _query(tree_y, x, tree_x.indices, workers)
        yx, yx_index = _query(tree_x, y, tree_y.indices, workers)
        return cls(xy, yx, xy_index, yx_index)
