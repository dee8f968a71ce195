"""Minimum matching distance between two sets of shapes (Achlioptas et al. 2018)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from scarp.errors import ScarpError


def minimum_matching_distance(generated: Sequence[np.ndarray], reference: Sequence[np.ndarray], *,
                              metric: str = "cd") -> float:
    """``MMD(G, R) = mean_{r in R} min_{g in G} D(g, r)``.

    How close, on average, the best generated match of each reference shape
    is. ``D`` is CD-L2 (``metric="cd"``) or exact EMD (``metric="emd"``).

    Args:
        generated: K arrays, each (N_k, 3).
        reference: L arrays, each (M_l, 3).
        metric: ``cd`` or ``emd``.
    """
    from scarp.metrics.chamfer import chamfer_distance
    from scarp.metrics.emd import earth_movers_distance

    if not generated or not reference:
        raise ScarpError("MMD needs at least one generated and one reference shape")
    if metric == "cd":
        distance = chamfer_distance
    elif metric == "emd":
        distance = lambda g, r: earth_movers_distance(g, r).value  # noqa: E731
    else:
        raise ScarpError(f"MMD metric must be 'cd' or 'emd', not {metric!r}")
    table = np.array([[distance(g, r) for g in generated] for r in reference])
    return float(table.min(axis=1).mean())
