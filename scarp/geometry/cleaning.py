"""Robust inputs: what a real scan holds besides the object, found and removed.

A depth camera's view of an object comes with stray points, flying pixels at
depth edges, and often the table it stands on. :func:`clean_cloud` removes
them in three steps, each on an even thinning to about ``max_points``
(:func:`scarp.geometry.thinning.even_thinning`), so a 640x480 view costs
what a 160x120 one does and its spacing is as even:

1. statistical outliers (:func:`statistical_inliers`, open3d's rule, with a looser limit
   :data:`OUTLIER_STD` for what the object keeps);
2. a dominant plane, when it looks like a support (:func:`support_plane`);
3. everything but the object's cluster (:func:`object_cluster`).

Beside what the network takes (``kept``), it marks what is worth writing out as measured surface
(``surface``): the kept points and every other point off the support that is not isolated. The
first step drops about 2 % of a clean camera view, the sparsest ends of grazing surfaces and thin
parts, which are real surface and where a completion is weakest; on a view with stray points the
first step keeps more of those and the third drops them as small groups.

KD-trees (pykdtree's for the neighbours, scipy's for the pairs) and scipy's sparse graph
routines do the work rather than open3d's ``remove_statistical_outlier``, ``segment_plane``
and ``cluster_dbscan``: importing open3d costs more than a second of every ``scarp complete``
start, and its RANSAC is not seeded. The tests check the first step against open3d's. The third
step reads its groups off the first step's neighbour lists where those are sure to show every
link between groups (:func:`cluster_labels`), and searches pairs only where they are not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Cleaned:
    """What :func:`clean_cloud` kept.

    Attributes:
        points: (K, 3) the object's points, a subsample of the input when it had more than ``max_points``.
        kept: (N,) bool, the input points that belong to the object (each within reach of a kept point).
        plane: (4,) ``(n, d)`` with ``x · n + d = 0`` of the support removed, ``n`` pointing to the
            object's side; None when no support was found.
        surface: (N,) bool, ``kept`` and the other points that are measured surface too: not
            isolated (:data:`SURFACE_SPREAD`, :data:`SURFACE_GAP`) and farther than three spacings from
            the support.
    """

    points: np.ndarray
    kept: np.ndarray
    plane: np.ndarray | None
    surface: np.ndarray


SURFACE_SPREAD, SURFACE_GAP = 6.0, 4.0
"""A point is not isolated (:attr:`Cleaned.surface`) where its mean distance to its 20 nearest
others is at most ``SURFACE_SPREAD`` times the median of that distance, and its distance to the
nearest other at most ``SURFACE_GAP`` times the median of that. Chosen on camera views of
../shared/train_meshes, clean, with 2 % and 5 % outliers and with a table (docs/results.md): the
lowest mean output / scan ratio of what ``scarp complete`` writes among the rules that wrote back
at most a tenth of the 5 % outliers (it writes back 10.1 % of them, docs/results.md)."""


OUTLIER_STD = 4.0
"""The first step of :func:`clean_cloud` drops points whose mean distance to their 20 nearest
others exceeds the cloud's mean of it by this many standard deviations. open3d's usual 2 (the
default of :func:`statistical_inliers`, which still sets the spacing and the points a support is
sought among) drops a twentieth of a clean view: the sparse ends of grazing surfaces and thin parts
(a bottle's neck, a mug's handle, a chair's legs at 160x120), which tell the categories apart.
Chosen on camera views of ../shared/train_meshes, clean, with 2 % outliers and with a table
(docs/results.md): the lowest mean output / scan ratio of ``scarp complete --category auto`` over
the three among 2, 3, 4, 6 and no limit."""


def statistical_inliers(points: np.ndarray, *, neighbours: int = 20, std_ratio: float = 2.0) -> np.ndarray:
    """Points whose mean distance to their ``neighbours`` nearest others is at most the mean of
    that distance over the cloud plus ``std_ratio`` standard deviations.

    Args:
        points: (N, 3).

    Returns:
        (N,) bool.
    """
    return _inliers_and_spacing(points, neighbours=neighbours, std_ratio=std_ratio)[0]


def _inliers_and_spacing(points: np.ndarray, *, neighbours: int = 20, std_ratio: float = 2.0
                         ) -> tuple[np.ndarray, float, tuple[np.ndarray, np.ndarray] | None]:
    """:func:`statistical_inliers` of ``points`` (N, 3), the median distance of an inlier to its
    nearest other inlier, read off the same neighbour lists (the KD-tree is built once), and those
    lists: distances and indices (N, neighbours + 1), each point itself among them; None for N < 2."""
    from scarp.kdtree import Tree

    k = min(neighbours, len(points) - 1)
    if k < 1:
        return np.ones(len(points), dtype=bool), 0.0, None
    distance, index = Tree(points).query(points, k=k + 1)
    inliers = _within(distance[:, 1:].mean(axis=1), std_ratio)
    # Each inlier's nearest inlier is the first inlier in its list; one with none listed asks anew.
    listed = inliers[index[inliers, 1:]]
    found = listed.any(axis=1)
    nearest = distance[inliers, 1:][np.arange(len(listed)), listed.argmax(axis=1)]
    if not found.all():
        kept = points[inliers]
        nearest[~found] = Tree(kept).query(kept[~found], k=2)[0][:, 1]
    return inliers, float(np.median(nearest)) if len(nearest) else 0.0, (distance, index)


def _within(spread: np.ndarray, std_ratio: float) -> np.ndarray:
    """The statistical rule on each point's mean distance to its neighbours ``spread`` (N,): at most
    the mean of it plus ``std_ratio`` standard deviations, (N,) bool."""
    return spread <= spread.mean() + std_ratio * spread.std()


def fit_plane(points: np.ndarray, *, threshold: float, rng: np.random.Generator,
              iterations: int = 200, scored: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """The plane through most points: RANSAC on point triples, each counted on a random subset of
    the points, then least squares on the best one's inliers among all of them.

    Args:
        points: (N, 3), N >= 3.
        threshold: largest distance of an inlier to the plane.
        rng: draws the triples and the subset (with replacement).
        iterations: triples tried.
        scored: points the triples are counted on (all where N is at most this).

    Returns:
        ``plane`` (4,) as ``(n, d)`` with unit ``n``, and ``inliers`` (N,) bool.
    """
    # Drawn with replacement, in one call: a triple that repeats a point has no normal and is skipped.
    draws = rng.integers(len(points), size=3 * iterations + scored)
    triples = points[draws[:3 * iterations]].reshape(iterations, 3, 3)
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    length = np.linalg.norm(normals, axis=1)
    usable = length > 1e-12
    if not usable.any():
        return np.zeros(4), np.zeros(len(points), dtype=bool)
    normals = normals[usable] / length[usable, None]
    offsets = -np.einsum("ij,ij->i", triples[usable, 0], normals)
    # A plane worth finding holds a good share of the points, so a subset, in float32, ranks the
    # triples as all of them would; the least squares below sees every point in float64.
    counted = points if len(points) <= scored else points[draws[3 * iterations:]]
    distances = counted.astype(np.float32) @ normals.T.astype(np.float32)
    distances += offsets.astype(np.float32)
    # In place, and counted by count_nonzero: a boolean sum along an axis costs several times more.
    counts = np.count_nonzero(np.abs(distances, out=distances) <= threshold, axis=0)
    k = int(np.argmax(counts))
    best = (normals[k], offsets[k])
    inliers = np.abs(points @ best[0] + best[1]) <= threshold
    centroid = points[inliers].mean(axis=0)
    normal = np.linalg.svd(points[inliers] - centroid, full_matrices=False)[2][-1]
    plane = np.append(normal, -centroid @ normal)
    return plane, np.abs(points @ normal + plane[3]) <= threshold


def support_plane(points: np.ndarray, *, rng: np.random.Generator, threshold: float, min_share: float = 0.15,
                  min_spread: float = 1.2, one_side: float = 0.95, min_beyond: float = 0.3,
                  candidates: int = 3) -> tuple[np.ndarray | None, np.ndarray]:
    """The plane an object stands on, if the cloud shows one.

    A flat face of the object (a can's lid, a chair's seat) is a plane too,
    so a plane is taken for a support only when all of this holds: it has at
    least ``min_share`` of the points; the rest lie on one side of it (at
    least ``one_side`` of them); within the plane its points spread at least
    ``min_spread`` times as far as the rest's shadow on it (RMS radii); at
    least ``min_beyond`` of them lie beyond the object's foot (the shadow of
    the rest's lowest tenth), and those surround it in at least six of eight
    directions, as a table reaching past the object does, where an object's
    face (a bowl's bottom, a chair's seat) ends where the rest begins. The ``candidates``
    largest planes are tried in turn, each fitted to the points the earlier ones left.

    Args:
        points: (N, 3).
        rng: draws the RANSAC triples.
        threshold: inlier distance.

    Returns:
        ``plane`` (4,) with its normal towards the object, or None; ``on_plane`` (N,) bool.
    """
    none = np.zeros(len(points), dtype=bool)
    left = np.ones(len(points), dtype=bool)
    for _ in range(candidates):
        if left.sum() < max(20, min_share * len(points)):
            break
        plane, _ = fit_plane(points[left], threshold=threshold, rng=rng)
        inliers = np.abs(points @ plane[:3] + plane[3]) <= threshold
        left &= ~inliers
        if _is_support(points, plane, inliers, min_share=min_share, min_spread=min_spread, one_side=one_side,
                       min_beyond=min_beyond):
            if np.median(points[~inliers] @ plane[:3] + plane[3]) < 0:
                plane = -plane
            # Points just above the fitted band are still the table's (noise, a thick top).
            return plane, (points @ plane[:3] + plane[3]) <= 2 * threshold
    return None, none


def _is_support(points: np.ndarray, plane: np.ndarray, inliers: np.ndarray, *, min_share: float,
                min_spread: float, one_side: float, min_beyond: float) -> bool:
    rest = points[~inliers]
    if inliers.mean() < min_share or len(rest) < max(10, 0.05 * len(points)):
        return False
    side = rest @ plane[:3] + plane[3]
    if max((side > 0).mean(), (side < 0).mean()) < one_side:
        return False

    def flat(x: np.ndarray) -> np.ndarray:
        return x - np.outer(x @ plane[:3] + plane[3], plane[:3])

    def in_plane_radius(x: np.ndarray) -> float:
        shadow = flat(x)
        return float(np.sqrt(((shadow - shadow.mean(axis=0)) ** 2).sum(axis=1).mean()))

    if in_plane_radius(points[inliers]) < min_spread * in_plane_radius(rest):
        return False
    height = np.abs(side)
    foot = flat(rest[height <= np.quantile(height, 0.1)])
    centre = foot.mean(axis=0)
    reach = np.quantile(np.linalg.norm(foot - centre, axis=1), 0.9)
    around = flat(points[inliers]) - centre
    far = np.linalg.norm(around, axis=1) > reach
    if far.mean() < min_beyond:
        return False
    u = np.cross(plane[:3], [1.0, 0.0, 0.0] if abs(plane[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    angle = np.arctan2(around[far] @ np.cross(plane[:3], u), around[far] @ u)
    sectors = np.bincount(np.floor((angle + np.pi) / (np.pi / 4)).astype(int) % 8, minlength=8)
    return int((sectors >= 0.02 * far.sum()).sum()) >= 6


def cluster_labels(points: np.ndarray, *, radius: float,
                   listed: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Labels (N,) int of the groups of points (N, 3) linked by steps of at most ``radius``.

    ``listed`` may give each point's k nearest neighbours in the cloud the points were taken from,
    nearest first, as distances and indices (N, k) into ``points`` (-1 for a neighbour that is not
    one of them). Where their links alone are sure to give the groups, no radius search runs.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    if listed is not None:
        labels = _listed_labels(*listed, radius=radius)
        if labels is not None:
            return labels
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points),) * 2)
    return connected_components(graph, directed=False)[1]


def _listed_labels(distance: np.ndarray, index: np.ndarray, *, radius: float) -> np.ndarray | None:
    """:func:`cluster_labels` from the links of neighbour lists (N, k) alone, or None where those may
    miss a link between two groups."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    link = (distance <= radius) & (index >= 0)
    rows = np.concatenate([[0], np.cumsum(np.count_nonzero(link, axis=1))])
    graph = csr_matrix((np.ones(rows[-1], dtype=np.int8), index[link], rows), shape=(len(index),) * 2)
    labels = connected_components(graph, directed=False)[1]
    # A link that no list shows joins two points whose lists lie wholly within reach: while such
    # points all fall in one group, no link between groups is missing.
    full = distance[:, -1] <= radius
    return labels if len(np.unique(labels[full])) <= 1 else None


def object_cluster(points: np.ndarray, *, radius: float, min_share: float = 0.02,
                   listed: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The object's points: the largest group of points linked by steps of at most ``radius``, and
    every other group holding at least ``min_share`` of the points (a handle seen apart from the body).

    Args:
        points: (N, 3).
        listed: neighbour lists that may spare the radius search, as in :func:`cluster_labels`.

    Returns:
        (N,) bool.
    """
    labels = cluster_labels(points, radius=radius, listed=listed)
    sizes = np.bincount(labels)
    keep = (sizes == sizes.max()) | (sizes >= min_share * len(points))
    return keep[labels]


def clean_cloud(points: np.ndarray, *, seed: int = 0, max_points: int = 4096, surface_spread: float = SURFACE_SPREAD,
                surface_gap: float = SURFACE_GAP, outlier_std: float | None = None) -> Cleaned:
    """The object's points of a scan: stray points, a support plane and loose clusters removed.

    Distances are set by the cloud's own median point spacing, so units,
    density and size do not matter.

    Args:
        points: (N, 3) a view of one object, possibly with outliers and a table.
        seed: seed of the subsample and of RANSAC.
        max_points: the steps run on an even thinning to about this many points where there are more.
        surface_spread, surface_gap: the limits of :attr:`Cleaned.surface` (docs/scripts/surface_rules.py
            scores others).
        outlier_std: the first step's limit (None: :data:`OUTLIER_STD`).

    Returns:
        a :class:`Cleaned`. Where the cleaning would leave less than 5 % of the
        points, the input is kept whole instead (``kept`` all true).
    """
    from scarp.geometry.thinning import even_thinning
    from scarp.kdtree import Tree

    points = np.asarray(points, dtype=np.float64)
    rng = np.random.default_rng(seed)
    # A dense camera's view is thinned evenly, as a sparser camera would have seen it: a random
    # subsample's clumps and holes set the spacing-based steps off.
    sample = points if len(points) <= max_points else points[even_thinning(points, max_points)[0]]
    everything = Cleaned(sample, np.ones(len(points), dtype=bool), None, np.ones(len(points), dtype=bool))
    strict, spacing, neighbours = _inliers_and_spacing(sample)
    if not spacing > 0:
        return everything
    spread, gap = neighbours[0][:, 1:].mean(axis=1), neighbours[0][:, 1]
    surface = (spread <= surface_spread * np.median(spread)) & (gap <= surface_gap * np.median(gap))
    mask = _within(spread, OUTLIER_STD if outlier_std is None else outlier_std)
    # Sought among the strict inliers: a grazing face's sparse end makes a flat face look like a table.
    plane, _ = support_plane(sample[strict], rng=rng, threshold=1.5 * spacing)
    if plane is not None:
        height = sample @ plane[:3] + plane[3]
        mask &= height > 3 * spacing
        surface &= np.abs(height) > 3 * spacing
    if mask.sum() < 3:
        return everything
    rows = np.flatnonzero(mask)
    renumbered = np.full(len(sample), -1)
    renumbered[rows] = np.arange(len(rows))
    listed = neighbours[0][rows], renumbered[neighbours[1][rows]]
    mask[rows[~object_cluster(sample[mask], radius=3 * spacing, listed=listed)]] = False
    if mask.sum() < max(3, 0.05 * len(sample)):
        return everything
    kept_points = sample[mask]
    surface |= mask
    if len(sample) == len(points):
        kept = mask
    else:
        # An input point belongs to the object when a kept sample point is within reach of it
        # and nearer than any dropped one.
        distance, index = Tree(sample).query(points)
        near = distance <= 3 * spacing
        kept, surface = mask[index] & near, surface[index] & near
    return Cleaned(kept_points, kept, plane, surface)
