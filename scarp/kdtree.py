"""k-nearest-neighbour queries for the work on one view at inference, from pykdtree.

A view's cleaning, refinement, free-space test and score ask a few thousand small k-nearest
queries of clouds of about a thousand points. pykdtree builds such a tree several times faster than
scipy's ``cKDTree`` and answers them in about half the time; its distances agree with
``cKDTree``'s to about 1e-9 (it sums the squares in another order). Radius and pair queries, which
it lacks, and the metrics' large clouds stay with ``cKDTree``.

pykdtree runs its queries on its own OpenMP runtime, which this module loads with one thread: a
view's queries are small, idle OpenMP threads spin on the cores the rest of the work needs, and a
process whose OpenMP runtime has started threads cannot fork safely (a pool of workers would hang).
"""

from __future__ import annotations

import functools
import os

import numpy as np


class Tree:
    """A KD-tree of ``points`` (N, D) float64, N >= 1, for k-nearest queries."""

    def __init__(self, points: np.ndarray):
        self.points = np.ascontiguousarray(points, dtype=np.float64)
        self._tree = _kdtree()(self.points)

    def query(self, queries: np.ndarray, k: int = 1, *, bound: float | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest tree points of each of ``queries`` (M, D), nearest first.

        Args:
            queries: (M, D) points.
            k: neighbours; more than the tree holds are reported missing.
            bound: only neighbours nearer than this count; the others are reported missing.

        Returns:
            distances (M,) or (M, k) float64 and indices (M,) or (M, k) int64, shaped (M,) for
            ``k == 1``; a missing neighbour has distance inf and index N, as ``cKDTree`` reports it
            (pykdtree does so beyond the bound; past the tree's size this pads).
        """
        count = len(self.points)
        queries = np.ascontiguousarray(queries, dtype=np.float64)
        found = min(k, count)
        distance, index = self._tree.query(queries, k=found, distance_upper_bound=bound)
        index = index.astype(np.int64)
        if found < k:
            missing = (len(queries), k - found)
            distance = np.concatenate([distance.reshape(len(queries), found), np.full(missing, np.inf)], axis=1)
            index = np.concatenate([index.reshape(len(queries), found), np.full(missing, count)], axis=1)
        return distance, index


@functools.cache
def _kdtree():
    """pykdtree's ``KDTree``, its OpenMP runtime (a copy of its own, in its wheel) started with one
    thread: the runtime reads ``OMP_NUM_THREADS`` once, as it loads."""
    saved = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        from pykdtree.kdtree import KDTree
    finally:
        if saved is None:
            del os.environ["OMP_NUM_THREADS"]
        else:
            os.environ["OMP_NUM_THREADS"] = saved
    return KDTree
