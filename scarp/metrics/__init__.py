"""Distances between point clouds, as ``docs/metrics.md`` and the conventions define them.

All take (N, 3) and (M, 3) arrays and return floats computed in float64.
Nearest neighbours come from scipy's KD-tree: no CUDA, no O(N·M) memory
(except exact EMD, which needs the dense cost matrix).
"""

from scarp.metrics.chamfer import (
    chamfer_distance,
    density_aware_chamfer,
    fscore,
    hausdorff_distance,
)
from scarp.metrics.conventions import CONVENTIONS, chamfer_as
from scarp.metrics.emd import EMDResult, earth_movers_distance, emd_lower_bound
from scarp.metrics.mmd import minimum_matching_distance
from scarp.metrics.report import DEFINITIONS, pair_metrics

__all__ = [
    "CONVENTIONS", "DEFINITIONS", "EMDResult", "chamfer_as", "chamfer_distance", "density_aware_chamfer",
    "earth_movers_distance", "emd_lower_bound", "fscore", "hausdorff_distance", "minimum_matching_distance",
    "pair_metrics",
]
