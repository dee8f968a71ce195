"""All point-cloud metrics of one pair at once, sharing the nearest neighbours."""

from __future__ import annotations

import numpy as np

from scarp.errors import ScarpError
from scarp.metrics.chamfer import chamfer_from, dcd_from, fscore_from, hausdorff_from
from scarp.metrics.emd import EXACT_LIMIT, earth_movers_distance
from scarp.metrics.neighbours import Neighbours

EMD_MODES = ("auto", "exact", "approx", "skip")

DEFINITIONS = {
    "cd_l2": "CD-L2 = mean_x nn(x,Y)^2 + mean_y nn(y,X)^2",
    "cd_l2_one_sided": "CD-L2 one-sided = mean_x nn(x,Y)^2",
    "cd_l1": "CD-L1 = (mean_x nn(x,Y) + mean_y nn(y,X)) / 2",
    "cd_l1_one_sided": "CD-L1 one-sided = mean_x nn(x,Y)",
    "dcd": "DCD (Wu et al. 2021), alpha={alpha:g}, n_lambda={n_lambda:g}",
    "emd": "EMD = min over bijections phi of mean_x ||x - phi(x)||",
    "emd_approx": "EMD upper bound from a feasible bijection (bisection, exact parts of <= {leaf} points)",
    "fscore": "F-score@{threshold:g} = 2PR/(P+R), P = mean_x [nn(x,Y) < tau], R = mean_y [nn(y,X) < tau]",
    "hausdorff": "Hausdorff = max(max_x nn(x,Y), max_y nn(y,X))",
}
"""Human-readable definitions echoed with every reported number."""


def pair_metrics(x: np.ndarray, y: np.ndarray, *, alpha: float = 1000.0, n_lambda: float = 1.0,
                 threshold: float = 0.01, emd: str = "auto", workers: int = -1) -> dict:
    """Every metric between prediction X and reference Y.

    Args:
        x: (N, 3) points.
        y: (M, 3) points.
        alpha, n_lambda: DCD parameters.
        threshold: F-score distance τ.
        emd: ``exact``; ``approx``; ``auto`` (exact up to
            :data:`~scarp.metrics.emd.EXACT_LIMIT` points, else approx); or ``skip``.
        workers: KD-tree query threads; -1 uses all cores.

    Returns:
        dict with ``cd_l2 cd_l1 dcd emd fscore hausdorff`` (``emd`` is None when
        the sizes differ or it was skipped) and ``emd_exact`` (bool or None).
    """
    if emd not in EMD_MODES:
        raise ScarpError(f"emd must be one of {', '.join(EMD_MODES)}, not {emd!r}")
    nb = Neighbours.between(x, y, workers=workers)
    row = {
        "cd_l2": chamfer_from(nb, norm=2),
        "cd_l1": chamfer_from(nb, norm=1),
        "dcd": dcd_from(nb, alpha=alpha, n_lambda=n_lambda),
        "emd": None,
        "fscore": fscore_from(nb, threshold=threshold),
        "hausdorff": hausdorff_from(nb),
        "emd_exact": None,
    }
    if emd != "skip" and len(x) == len(y):
        approximate = emd == "approx" or (emd == "auto" and len(x) > EXACT_LIMIT)
        result = earth_movers_distance(x, y, approximate=approximate)
        row["emd"], row["emd_exact"] = result.value, result.exact
    return row
