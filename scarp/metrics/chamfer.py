"""Chamfer-family distances, F-score and Hausdorff distance.

Throughout, ``nn(x, Y) = min_{y in Y} ||x - y||`` (Euclidean), X has N
points and Y has M. Every function takes x: (N, 3) and y: (M, 3) arrays and
returns a Python float computed in float64.
"""

from __future__ import annotations

import numpy as np

from scarp.errors import ScarpError
from scarp.metrics.neighbours import Neighbours


def chamfer_distance(x: np.ndarray, y: np.ndarray, *, norm: int = 2, one_sided: bool = False,
                     workers: int = -1) -> float:
    """Chamfer distance, in the form the conventions page fixes.

    * ``norm=2`` (CD-L2, SCARP/pytorch3d): ``mean_x nn(x,Y)² + mean_y nn(y,X)²``.
    * ``norm=1`` (CD-L1, PCN/PoinTr): ``(mean_x nn(x,Y) + mean_y nn(y,X)) / 2``.
    * ``one_sided=True`` keeps only the X→Y term: ``mean_x nn(x,Y)^norm``.

    Args:
        x: (N, 3) points, e.g. a prediction.
        y: (M, 3) points, e.g. the ground truth.
        norm: 2 for squared distances, 1 for plain distances.
        one_sided: only measure X→Y.
        workers: KD-tree query threads; -1 uses all cores.
    """
    return chamfer_from(Neighbours.between(x, y, workers=workers), norm=norm, one_sided=one_sided)


def chamfer_from(nb: Neighbours, *, norm: int = 2, one_sided: bool = False) -> float:
    """:func:`chamfer_distance` from precomputed neighbour distances."""
    if norm not in (1, 2):
        raise ScarpError(f"Chamfer norm must be 1 or 2, not {norm}")
    if one_sided:
        return float(np.mean(nb.xy ** norm))
    if norm == 2:
        return float(np.mean(nb.xy ** 2) + np.mean(nb.yx ** 2))
    return float((np.mean(nb.xy) + np.mean(nb.yx)) / 2)


def density_aware_chamfer(x: np.ndarray, y: np.ndarray, *, alpha: float = 1000.0, n_lambda: float = 1.0,
                          workers: int = -1) -> float:
    """Density-aware Chamfer distance (Wu et al., NeurIPS 2021), in [0, 1].

    ``DCD = (T(X→Y) + T(Y→X)) / 2`` with, for the direction P→Q,
    ``T = mean_{p in P} (1 - exp(-alpha nn(p,Q)²) · (|P|/|Q|) / n_q^n_lambda)``,
    where ``q`` is p's nearest neighbour in Q and ``n_q`` counts the points of
    P whose nearest neighbour is q. This is the authors' released code.

    Args:
        x: (N, 3) points.
        y: (M, 3) points.
        alpha: temperature on the squared distance.
        n_lambda: exponent on the neighbour counts.
        workers: KD-tree query threads; -1 uses all cores.
    """
    return dcd_from(Neighbours.between(x, y, workers=workers), alpha=alpha, n_lambda=n_lambda)


def dcd_from(nb: Neighbours, *, alpha: float = 1000.0, n_lambda: float = 1.0) -> float:
    """:func:`density_aware_chamfer` from precomputed neighbour distances."""
    n, m = len(nb.xy), len(nb.yx)

    def term(distances: np.ndarray, index: np.ndarray, size_target: int, ratio: float) -> float:
        counts = np.bincount(index, minlength=size_target)[index].astype(np.float64)
        return float(np.mean(1.0 - np.exp(-alpha * distances ** 2) * ratio / counts ** n_lambda))

    return (term(nb.xy, nb.xy_index, m, n / m) + term(nb.yx, nb.yx_index, n, m / n)) / 2


def fscore(x: np.ndarray, y: np.ndarray, *, threshold: float = 0.01, workers: int = -1) -> float:
    """F-score at distance ``threshold`` (Tatarchenko et al. 2019).

    ``precision = mean_x [nn(x,Y) < τ]``, ``recall = mean_y [nn(y,X) < τ]``,
    ``F = 2 P R / (P + R)`` (0 when both are 0). X is the prediction.

    Args:
        x: (N, 3) predicted points.
        y: (M, 3) ground-truth points.
        threshold: τ, in the clouds' units.
        workers: KD-tree query threads; -1 uses all cores.
    """
    return fscore_from(Neighbours.between(x, y, workers=workers), threshold=threshold)


def fscore_from(nb: Neighbours, *, threshold: float = 0.01) -> float:
    """:func:`fscore` from precomputed neighbour distances."""
    if not threshold > 0:
        raise ScarpError(f"the F-score threshold must be positive, not {threshold}")
    precision = float(np.mean(nb.xy < threshold))
    recall = float(np.mean(nb.yx < threshold))
    if precision + recall == 0:
        return 0.0
    return 2 * precision * recall / (precision + recall)


def hausdorff_distance(x: np.ndarray, y: np.ndarray, *, one_sided: bool = False, workers: int = -1) -> float:
    """Hausdorff distance ``max(max_x nn(x,Y), max_y nn(y,X))``.

    Args:
        x: (N, 3) points.
        y: (M, 3) points.
        one_sided: only ``max_x nn(x,Y)``.
        workers: KD-tree query threads; -1 uses all cores.
    """
    return hausdorff_from(Neighbours.between(x, y, workers=workers), one_sided=one_sided)


def hausdorff_from(nb: Neighbours, *, one_sided: bool = False) -> float:
    """:func:`hausdorff_distance` from precomputed neighbour distances."""
    if one_sided:
        return float(nb.xy.max())
    return float(max(nb.xy.max(), nb.yx.max()))
