"""A tabletop scene split into pieces of objects: the support plane found and removed, the rest clustered.

:func:`segment_scene` works in four steps, every distance set by the
scene's own median point spacing, so units and sensor density do not matter:

1. stray points out (:func:`~scarp.geometry.cleaning.statistical_inliers`);
2. the support: the largest plane (RANSAC, :func:`~scarp.geometry.cleaning.fit_plane`)
   when it holds at least ``min_plane_share`` of the points and the rest lie
   on one side of it. Its points, a band of three spacings above it, and
   everything below it (the table's edge, the floor) go;
3. the rest linked into clusters by steps of three point spacings;
4. clusters too small to complete, or too flat to be an object (a sheet of
   paper, a strip of table left over), are dropped, and said so.

A cluster is a piece of one object: an object that another one hides in
part, or a mug whose handle is seen apart from its body, comes out in
several pieces, and :mod:`scarp.scene.complete` joins them with the shape
prior. Objects that touch come apart where they meet within the band above
the table; objects pressed together above it stay one cluster.

Without a support plane the scene is clustered as it is, and ``plane`` is None.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scarp.errors import ScarpError


@dataclass(frozen=True)
class Segmentation:
    """The objects of a scene.

    Attributes:
        plane: (4,) ``(n, d)`` with ``x · n + d = 0``, unit ``n`` pointing up to the objects; None
            when no support was found.
        objects: one (K_i,) int array per object, indices of its points in the scene.
        dropped: one ``{"points", "reason"}`` per cluster left out.
        spacing: the median distance of a scene point to its nearest neighbour.
    """

    plane: np.ndarray | None
    objects: list[np.ndarray]
    dropped: list[dict] = field(default_factory=list)
    spacing: float = 0.0


def heights(points: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """Signed distances (N,) of points (N, 3) above ``plane`` (4,)."""
    return points @ plane[:3] + plane[3]


def find_support(points: np.ndarray, *, threshold: float, rng: np.random.Generator, min_plane_share: float = 0.1,
                 one_side: float = 0.6, max_points: int = 20000) -> np.ndarray | None:
    """The plane (4,) the objects stand on, its normal towards them, or None.

    Args:
        points: (N, 3) the scene.
        threshold: inlier distance.
        rng: draws the RANSAC triples and the subsample.
        min_plane_share: the fewest of the points the plane must hold.
        one_side: the share of the points off it that must lie on one side, the objects' (the
            other side may show the table's edge, its legs, the floor).
        max_points: RANSAC runs on a random subsample of at most this many points.
    """
    from scarp.geometry.cleaning import fit_plane

    sample = points if len(points) <= max_points else points[rng.choice(len(points), max_points, replace=False)]
    if len(sample) < 3:
        return None
    plane, inliers = fit_plane(sample, threshold=threshold, rng=rng)
    if not inliers.any() or inliers.mean() < min_plane_share:
        return None
    side = heights(sample[~inliers], plane)
    side = side[np.abs(side) > 2 * threshold]
    if len(side) == 0:
        return plane
    if (side > 0).mean() < 0.5:
        plane, side = -plane, -side
    return plane if (side > 0).mean() >= one_side else None


def segment_scene(points: np.ndarray, *, seed: int = 0, min_points: int = 64, min_plane_share: float = 0.1,
                  max_objects: int = 64) -> Segmentation:
    """Find the support plane and the objects on it.

    Args:
        points: (N, 3) a scene, any units.
        seed: seed of RANSAC and of the subsamples.
        min_points: smaller clusters are dropped (completion needs 64 points).
        min_plane_share: the fewest of the points a support plane holds.
        max_objects: at most this many objects are kept, the largest.

    Raises:
        ScarpError: a scene of fewer than ``min_points`` points, or with NaN or Inf coordinates.
    """
    from scipy.spatial import cKDTree

    from scarp.geometry.cleaning import cluster_labels, statistical_inliers
    from scarp.io import check_points

    points = check_points(points, "the scene", min_points=min_points).astype(np.float64)
    rng = np.random.default_rng(seed)
    keep = np.flatnonzero(statistical_inliers(points))
    spacing = float(np.median(cKDTree(points[keep]).query(points[keep], k=2)[0][:, 1]))
    if not spacing > 0:
        raise ScarpError("the scene's points all coincide; there is nothing to segment")
    threshold = 1.5 * spacing
    plane = find_support(points[keep], threshold=threshold, rng=rng, min_plane_share=min_plane_share)
    if plane is not None:
        # The plane's noise band and whatever lies under the table (its edge, the floor) go.
        keep = keep[heights(points[keep], plane) > 2 * threshold]
    dropped: list[dict] = []
    if len(keep) == 0:
        return Segmentation(plane, [], dropped, spacing)
    rest = points[keep]
    # Objects stand nearer the camera than most of the table, so their own spacing sets the links.
    near = float(np.median(cKDTree(rest).query(rest, k=2)[0][:, 1])) if len(rest) > 1 else spacing
    radius = 3 * min(near, spacing)
    labels = cluster_labels(rest, radius=radius)
    clusters = [keep[labels == k] for k in np.argsort(-np.bincount(labels))]
    objects: list[np.ndarray] = []
    for cluster in clusters:
        reason = _drop_reason(points[cluster], plane, threshold, min_points)
        if reason:
            dropped.append(dict(points=int(len(cluster)), reason=reason))
        else:
            objects.append(cluster)
    for extra in objects[max_objects:]:
        dropped.append(dict(points=int(len(extra)), reason=f"beyond the {max_objects} largest objects"))
    return Segmentation(plane, objects[:max_objects], dropped, spacing)


def _drop_reason(points: np.ndarray, plane: np.ndarray | None, threshold: float, min_points: int) -> str | None:
    if len(points) < min_points:
        return f"too small: {len(points)} points, fewer than {min_points}"
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False) / np.sqrt(len(points))
    if spread[2] < 0.02 * spread[0]:
        return "too flat: a sheet, not an object"
    if plane is not None and heights(points, plane).max() < 4 * threshold:
        return "too flat: it barely rises above the table"
    return None
