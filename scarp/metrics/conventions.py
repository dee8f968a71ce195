"""Other libraries' "Chamfer distance", computed from the same neighbours.

Each library reports a different number under the same name; see the
table in ``docs/metrics.md``. With ``d_xy = nn(x, Y)``, ``N = |X|``,
``M = |Y|``:

=====================  ===================================================  ==========================
convention             value                                                in scarp's terms
=====================  ===================================================  ==========================
``pytorch3d``          ``mean d_xy² + mean d_yx²`` (default arguments)      CD-L2
``kaolin``             ``mean d_xy² + mean d_yx²`` (``squared=True``)       CD-L2
``point-cloud-utils``  ``mean d_xy + mean d_yx``                            2 × CD-L1
``open3d``             per-point ``d_xy``; PCN/PoinTr average both means    CD-L1
``pdal``               ``sum d_xy² + sum d_yx²``                            N·CD-L2 when N = M
=====================  ===================================================  ==========================
"""

from __future__ import annotations

import numpy as np

from scarp.errors import ScarpError
from scarp.metrics.neighbours import Neighbours

CONVENTIONS = ("pytorch3d", "kaolin", "point-cloud-utils", "open3d", "pdal")


def chamfer_as(x: np.ndarray, y: np.ndarray, convention: str, *, workers: int = -1) -> float:
    """The Chamfer value another library would report for X and Y.

    Args:
        x: (N, 3) points.
        y: (M, 3) points.
        convention: one of :data:`CONVENTIONS`.
        workers: KD-tree query threads; -1 uses all cores.
    """
    if convention not in CONVENTIONS:
        raise ScarpError(f"unknown convention {convention!r}; choose from {', '.join(CONVENTIONS)}")
    nb = Neighbours.between(x, y, workers=workers)
    if convention in ("pytorch3d", "kaolin"):
        return float(np.mean(nb.xy ** 2) + np.mean(nb.yx ** 2))
    if convention == "point-cloud-utils":
        return float(np.mean(nb.xy) + np.mean(nb.yx))
    if convention == "open3d":
        return float((np.mean(nb.xy) + np.mean(nb.yx)) / 2)
    return float(np.sum(nb.xy ** 2) + np.sum(nb.yx ** 2))
