"""Earth Mover's distance between equal-size clouds.

``EMD(X, Y) = min over bijections φ: X → Y of mean_x ||x - φ(x)||``.

The exact value solves the assignment problem (scipy's
``linear_sum_assignment`` on the dense N×N cost), O(N²) memory. The
approximate mode splits both clouds together into equal-count halves along
the widest axis until the parts are small, then solves each part exactly.
That gives a feasible bijection, hence an upper bound; lower bounds come
from nearest-neighbour distances, 1-D sliced transport and the centroids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scarp.errors import ScarpError

EXACT_LIMIT = 16384
"""Largest N solved exactly: its cost matrix takes 8 N² bytes (2 GiB here)."""


@dataclass(frozen=True)
class EMDResult:
    """An EMD value with the interval that holds the exact value.

    Attributes:
        value: the cost of the bijection found; the exact EMD when ``exact``.
        lower: a proven lower bound on the exact EMD.
        upper: a proven upper bound (equal to ``value``).
        exact: whether ``value`` is the exact minimum.
        assignment: (N,) int64, ``φ(x_i) = y[assignment[i]]``.
    """

    value: float
    lower: float
    upper: float
    exact: bool
    assignment: np.ndarray


def earth_movers_distance(x: np.ndarray, y: np.ndarray, *, approximate: bool = False,
                          leaf_size: int = 1024, seed: int = 0) -> EMDResult:
    """Earth Mover's distance between two clouds of the same size.

    Args:
        x: (N, 3) points.
        y: (N, 3) points.
        approximate: use the bisection bound instead of the exact solver.
        leaf_size: largest part solved exactly in approximate mode.
        seed: seed of the projection directions of the sliced lower bound.

    Returns:
        EMDResult; ``result.value`` is the EMD.

    Raises:
        ScarpError: sizes differ, or N is too large for the exact solver.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if len(x) != len(y):
        raise ScarpError(f"exact EMD needs clouds of equal size, got {len(x)} and {len(y)} points; "
                         "resample one of them (e.g. --sample N for meshes)")
    if not approximate:
        if len(x) > EXACT_LIMIT:
            raise ScarpError(f"exact EMD for {len(x)} points needs {8 * len(x) ** 2 / 2 ** 30:.1f} GiB; "
                             f"use the approximate mode (--approx) above {EXACT_LIMIT} points")
        assignment = _assign(x, y)
        value = float(np.linalg.norm(x - y[assignment], axis=1).mean())
        return EMDResult(value, value, value, True, assignment)
    assignment = np.empty(len(x), dtype=np.int64)
    _bisect(x, y, np.arange(len(x)), np.arange(len(y)), assignment, max(2, leaf_size))
    value = float(np.linalg.norm(x - y[assignment], axis=1).mean())
    return EMDResult(value, min(value, emd_lower_bound(x, y, seed=seed)), value, False, assignment)


def _assign(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    from scipy.optimize import linear_sum_assignment
    from scipy.spatial.distance import cdist

    rows, cols = linear_sum_assignment(cdist(x, y))
    assignment = np.empty(len(x), dtype=np.int64)
    assignment[rows] = cols
    return assignment


def _bisect(x: np.ndarray, y: np.ndarray, ix: np.ndarray, iy: np.ndarray, out: np.ndarray, leaf: int) -> None:
    if len(ix) <= leaf:
        out[ix] = iy[_assign(x[ix], y[iy])]
        return
    both = np.concatenate([x[ix], y[iy]])
    axis = int(np.argmax(both.max(axis=0) - both.min(axis=0)))
    half = len(ix) // 2
    ox = ix[np.argsort(x[ix, axis], kind="stable")]
    oy = iy[np.argsort(y[iy, axis], kind="stable")]
    _bisect(x, y, ox[:half], oy[:half], out, leaf)
    _bisect(x, y, ox[half:], oy[half:], out, leaf)


def emd_lower_bound(x: np.ndarray, y: np.ndarray, *, directions: int = 64, seed: int = 0) -> float:
    """A lower bound on the exact EMD of equal-size clouds, in O(N log N).

    The largest of: ``mean_x nn(x,Y)`` and ``mean_y nn(y,X)`` (no match is
    shorter than the nearest neighbour); the 1-D EMD of projections onto
    random unit directions (projection does not lengthen distances); and
    the distance between centroids (Jensen).

    Args:
        x: (N, 3) points.
        y: (N, 3) points.
        directions: number of random projection directions.
        seed: seed of the directions.
    """
    from scarp.metrics.neighbours import Neighbours

    nb = Neighbours.between(x, y)
    rng = np.random.default_rng(seed)
    units = rng.normal(size=(directions, 3))
    units = np.vstack([np.eye(3), units / np.linalg.norm(units, axis=1, keepdims=True)])
    sliced = np.abs(np.sort(x @ units.T, axis=0) - np.sort(y @ units.T, axis=0)).mean(axis=0).max()
    centroid = np.linalg.norm(x.mean(axis=0) - y.mean(axis=0))
    return float(max(nb.xy.mean(), nb.yx.mean(), sliced, centroid))
