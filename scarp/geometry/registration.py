"""Rigid refinement of a completion against the points it has to explain.

A completion predicted in the observed pose is off by the pose error. The
observed points are part of the true surface, so the rigid motion that
puts them onto the completion (point-to-point ICP, nearest neighbours
from a KD-tree, each step solved by Kabsch) measures that error, and its
inverse moves the completion onto them.
"""

from __future__ import annotations

import numpy as np


TOLERANCE = 3e-3
"""ICP's default stopping tolerance. On 150 generated validation views each of mug, chair and bowl
(``scarp eval --split val --limit 150 --refine``) it gave CDs within 0.3 % of running to 1e-7,
no worse in any of the three, in fewer steps."""


def icp(source: np.ndarray, target: np.ndarray, *, max_distance: float, iterations: int = 30,
        tolerance: float = TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """The rigid motion that puts ``source`` onto the surface sampled by ``target``.

    Pairs farther apart than ``max_distance`` are left out of each step.

    Args:
        source: (N, 3) points to move.
        target: (M, 3) points they should lie on.
        max_distance: correspondence cut-off, in the points' units.
        iterations: at most this many steps.
        tolerance: stop when the mean pair distance improves by less than this
            fraction.

    Returns:
        ``(R, t)``: (3, 3) rotation and (3,) translation with
        ``source @ R.T + t`` on the target; identity when fewer than three
        pairs fall within ``max_distance``.
    """
    from scarp.kdtree import Tree

    source = np.asarray(source, dtype=np.float64)
    tree = Tree(target)
    target = tree.points
    rotation, translation = np.eye(3), np.zeros(3)
    previous = np.inf
    for _ in range(iterations):
        moved = source @ rotation.T + translation
        distance, index = tree.query(moved, bound=max_distance)
        keep = np.isfinite(distance)
        if keep.sum() < 3:
            break
        error = distance[keep].mean()
        if np.isfinite(previous) and previous - error <= tolerance * previous:
            break
        previous = error
        a, b = source[keep], target[index[keep]]
        a_mean, b_mean = a.sum(axis=0) / len(a), b.sum(axis=0) / len(b)
        # The centred sets' cross-covariance without centring copies of them.
        rotation = _kabsch_of(a.T @ b - len(a) * np.outer(a_mean, b_mean))
        translation = b_mean - a_mean @ rotation.T
    return rotation, translation


def kabsch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation R that minimises ``sum |a_i R^T - b_i|^2`` (Kabsch; no reflection).

    Args:
        a, b: (N, 3) paired points, each set centred on its mean.

    Returns:
        (3, 3) rotation matrix.
    """
    return _kabsch_of(a.T @ b)


def _kabsch_of(covariance: np.ndarray) -> np.ndarray:
    """The rotation of :func:`kabsch` from the (3, 3) cross-covariance ``a.T @ b``."""
    u, _, vt = np.linalg.svd(covariance)
    # Flip the least significant axis where the best orthogonal map is a reflection.
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        vt = vt * np.array([1.0, 1.0, -1.0])[:, None]
    return vt.T @ u.T


def truncated_error(source: np.ndarray, target: np.ndarray, max_distance: float) -> float:
    """Mean over ``source`` (N, 3) of the distance to the nearest ``target`` (M, 3) point, each
    capped at ``max_distance``: a robust measure of how well ``target`` explains ``source``."""
    from scarp.kdtree import Tree

    return float(np.minimum(Tree(target).query(source)[0], max_distance).mean())


def half_turn(axis: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rotation by π about the line through ``centre`` (3,) along unit ``axis`` (3,), as ``(R, t)``."""
    rotation = 2 * np.outer(axis, axis) - np.eye(3)
    return rotation, centre - centre @ rotation.T


def align_to_observed(completion: np.ndarray, observed: np.ndarray, *, reach: float = 0.5,
                      iterations: int = 30, flip: tuple[np.ndarray, np.ndarray] | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The rigid motion that moves a completion onto the points it was completed from.

    Args:
        completion: (M, 3) completed points in the observed frame.
        observed: (N, 3) observed points, part of the same surface.
        reach: correspondence cut-off, in units of the observed points' RMS radius about
            their mean, so the result does not depend on units.
        iterations: ICP steps at most.
        flip: ``(axis, centre)``, both (3,): also start ICP from the completion turned by π
            about that line (the predicted up axis through the object's centre: the other
            front), and keep whichever start explains the observed points better
            (:func:`truncated_error`).

    Returns:
        ``(R, t)``: (3, 3) and (3,) with ``completion @ R.T + t`` the refined completion; a pose
        ``(R′, t′, s′)`` of the completion becomes ``(R R′, t′ @ R.T + t, s′)``.
    """
    completion = np.asarray(completion, dtype=np.float64)
    observed = np.asarray(observed, dtype=np.float64)
    radius = np.sqrt(((observed - observed.mean(axis=0)) ** 2).sum(axis=1).mean())
    starts = [(np.eye(3), np.zeros(3))] + ([half_turn(*flip)] if flip is not None else [])
    best, best_error = None, np.inf
    for start_rotation, start_shift in starts:
        start = completion @ start_rotation.T + start_shift
        rotation, translation = icp(observed, start, max_distance=reach * radius, iterations=iterations)
        fix, shift = rotation.T, -translation @ rotation
        if len(starts) == 1:
            return fix @ start_rotation, start_shift @ fix.T + shift
        error = truncated_error(observed, start @ fix.T + shift, reach * radius)
        if error < best_error:
            best, best_error = (fix @ start_rotation, start_shift @ fix.T + shift), error
    return best
