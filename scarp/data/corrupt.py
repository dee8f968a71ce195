"""What real scans add to a clean view: stray points and a table, for robustness tests and rows.

The protocols follow the robustness issue: outliers uniform in the view's
bounding box grown by 50 %, and a table disc of 1.5 times the object's
radius touching the object's lowest point along a random direction.
"""

from __future__ import annotations

import numpy as np


def with_outliers(points: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """The view with ``fraction`` · N more points, uniform in its bounding box grown by 50 %.

    Args:
        points: (N, 3).

    Returns:
        (N + round(fraction N), 3), the original points first.
    """
    low, high = points.min(axis=0), points.max(axis=0)
    middle, half = (low + high) / 2, 0.75 * (high - low)
    extra = rng.uniform(middle - half, middle + half, size=(int(round(fraction * len(points))), 3))
    return np.vstack([points, extra.astype(points.dtype)])


def with_table(points: np.ndarray, rng: np.random.Generator, *, share: float = 0.3,
               radius: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """The view standing on a table disc of ``share`` · N uniform points.

    The disc is normal to a random direction ``u``, touches the view's lowest
    point along ``u`` and is centred below the view's centroid; its radius is
    ``radius`` times the view's largest distance from its centroid.

    Args:
        points: (N, 3).

    Returns:
        the points (N + round(share N), 3), originals first, and the plane (4,) ``(n, d)``
        with ``x · n + d = 0`` and ``n = -u`` pointing up, to the object.
    """
    centre = points.mean(axis=0)
    reach = radius * np.linalg.norm(points - centre, axis=1).max()
    down = rng.normal(size=3)
    down /= np.linalg.norm(down)
    lowest = (points @ down).max()
    a = np.cross(down, [1.0, 0.0, 0.0] if abs(down[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(down, a)
    count = int(round(share * len(points)))
    r, angle = reach * np.sqrt(rng.random(count)), rng.uniform(0, 2 * np.pi, count)
    foot = centre + (lowest - centre @ down) * down
    disc = foot + np.outer(r * np.cos(angle), a) + np.outer(r * np.sin(angle), b)
    return np.vstack([points, disc.astype(points.dtype)]), np.append(-down, lowest)
