"""Every object of a tabletop scene: found, joined from its pieces, named, completed and posed.

:func:`complete_scene` runs :func:`~scarp.scene.segment.segment_scene`,
completes every piece in one batch, then joins pieces with the shape prior.
One object often comes in pieces: the two sides of an object another one
hides in part, a mug's handle seen apart from its body. Two pieces near each
other (``reach`` point spacings) are completed as one; where that one
completion explains their points nearly as well (``join``) as the
better-explained piece's own completion explains it, they are one object
(a piece explained badly must not lower the bar). Pieces further apart are tried too where
one lies in the ball that holds the other's completion, or nearer than
that ball's radius; pieces that each lie in the other's ball are one
object outright. Two objects do not fit one shape, so the joint
completion explains much less of them. Nearest pairs go first, until
no pair joins. Where the scene has a table, tabletop categories then get
the gravity prior of :mod:`scarp.scene.gravity`. Given the camera's
position, each completion's ``free_space`` is the share of its points that
the whole scene does not contradict (:func:`~scarp.geometry.free_space.scene_agreement`);
none is removed, since on generated validation scenes removing them raised
the CD (docs/scenes.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from scarp.inference.completer import Completion


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene.

    Attributes:
        indices: (K,) int, the scene points it was completed from.
        completion: its :class:`~scarp.inference.completer.Completion`, in the scene's frame and units.
        upright: the gravity prior gave its pose.
    """

    indices: np.ndarray
    completion: Completion
    upright: bool = False


@dataclass(frozen=True)
class SceneResult:
    """What :func:`complete_scene` found.

    Attributes:
        plane: (4,) ``(n, d)``, ``x · n + d = 0``, ``n`` up; None without a table.
        objects: the :class:`SceneObject` list, largest first.
        dropped: ``{"points", "reason"}`` per cluster left out.
    """

    plane: np.ndarray | None
    objects: list[SceneObject] = field(default_factory=list)
    dropped: list[dict] = field(default_factory=list)


def complete_scene(points: np.ndarray, models: Sequence, *, gravity: bool = True, join: float = 0.8,
                   reach: float = 20.0, within: float = 0.85, join_within: float = 0.5, join_far: float = 0.9,
                   nested: float = 0.95, seed: int = 0, min_points: int = 64,
                   viewpoint: np.ndarray | None = None) -> SceneResult:
    """Segment a scene and complete each object.

    Args:
        points: (N, 3) the scene, any units and frame.
        models: what :func:`scarp.inference.batch.completers` returns.
        gravity: use the table's normal as the up axis of tabletop objects where it explains them.
        join, reach: two pieces less than ``reach`` point spacings apart are one object when one
            completion of both explains a share of their points at least ``join`` times the share
            of the better-explained piece's points that its own completion explains.
        within, join_within: at any distance, where a share ``within`` of one piece lies in the other's
            :func:`completed_ball`, ``join_within`` times the share of both pieces' points that their
            own completions explain is enough: the shape prior already says that the object reaches
            there.
        join_far: the multiple, of the better-explained piece's share as for ``join``, needed by
            pieces further apart than ``reach`` but nearer than the radius of either's
            :func:`completed_ball`.
        nested: where a share ``nested`` of each piece lies in the other's completed ball, they are
            one object whatever the joint completion explains: each piece's shape prior already
            holds the other (the walls of a basket whose floor went with the table).
        seed, min_points: as in :func:`~scarp.scene.segment.segment_scene`.
        viewpoint: (3,) the camera's position in the scene's frame, for each completion's
            ``free_space``; None (or a scene that is not one view from it) leaves them None.
    """
    from scarp.data.shapes import CATEGORIES
    from scarp.inference.batch import best_completions
    from scarp.scene.gravity import with_gravity
    from scarp.scene.segment import segment_scene

    points = np.asarray(points, dtype=np.float64)
    segmentation = segment_scene(points, seed=seed, min_points=min_points)
    pieces = list(segmentation.objects)
    if not pieces:
        return SceneResult(segmentation.plane, [], segmentation.dropped)
    completions = best_completions(models, [points[p] for p in pieces])
    objects = _join_pieces(points, pieces, completions, models, reach=reach * segmentation.spacing, join=join,
                           within=within, join_within=join_within, join_far=join_far, nested=nested)
    result = []
    for indices, completion in objects:
        stood = False
        kind = CATEGORIES[completion.category].kind if completion.category in CATEGORIES else None
        if gravity and segmentation.plane is not None and kind == "tabletop":
            completion, stood = with_gravity(completion, segmentation.plane, points[indices][completion.kept])
        result.append(SceneObject(indices, completion, stood))
    result.sort(key=lambda o: len(o.indices), reverse=True)
    if viewpoint is not None and result:
        result = _with_free_space(points, result, viewpoint)
    return SceneResult(segmentation.plane, result, segmentation.dropped)


def _with_free_space(points: np.ndarray, objects: list[SceneObject], viewpoint: np.ndarray) -> list[SceneObject]:
    """``objects`` whose completions carry the share of their points that the scene ``points`` (N, 3),
    seen from ``viewpoint`` (3,), does not contradict; as they were where it is not one view."""
    from dataclasses import replace

    from scarp.geometry.free_space import scene_agreement

    agreements = scene_agreement([(o.completion.points, points[o.indices]) for o in objects], points, viewpoint)
    if agreements is None:
        return objects
    return [replace(o, completion=replace(o.completion, free_space=float(a.mean())))
            for o, a in zip(objects, agreements)]


def _join_pieces(points: np.ndarray, pieces: list[np.ndarray], completions: list[Completion], models: Sequence, *,
                 reach: float, join: float, within: float, join_within: float, join_far: float,
                 nested: float) -> list[tuple[np.ndarray, Completion]]:
    """Pieces joined, nearest pairs first, while one completion explains a pair nearly as well as its
    pieces' own completions do (:func:`complete_scene` says how nearly, and against which)."""
    from scipy.spatial import cKDTree

    from scarp.inference.batch import best_completions

    groups = list(zip(pieces, completions))
    rejected: set[tuple[int, ...]] = set()
    while True:
        trees = [cKDTree(points[g]) for g, _ in groups]
        balls = [completed_ball(c.points) for _, c in groups]
        pairs = []
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                key = (int(groups[i][0][0]), len(groups[i][0]), int(groups[j][0][0]), len(groups[j][0]))
                if key in rejected:
                    continue
                gap = float(trees[i].query(points[groups[j][0]], k=1)[0].min())
                (ci, ri), (cj, rj) = balls[i], balls[j]
                shares = (_inside(points[groups[j][0]], ci, ri), _inside(points[groups[i][0]], cj, rj))
                # The last field: joined by nearness alone, not because the shape prior reaches there.
                if min(shares) >= nested:
                    pairs.append((gap, i, j, key, 0.0, False))
                elif max(shares) >= within:
                    pairs.append((gap, i, j, key, join_within, False))
                elif gap <= reach:
                    pairs.append((gap, i, j, key, join, True))
                elif gap <= max(ri, rj):
                    pairs.append((gap, i, j, key, join_far, True))
        for _, i, j, key, needed, near in sorted(pairs):
            (a, first), (b, second) = groups[i], groups[j]
            union = np.sort(np.concatenate([a, b]))
            both = best_completions(models, [points[union]])[0]
            # By nearness, a piece that its own completion explains badly must not lower the bar: the
            # joint completion is held to the better-explained piece.
            reference = (max(first.score, second.score) if near else
                         (len(a) * first.score + len(b) * second.score) / len(union))
            if both.score >= needed * reference:
                groups[i] = (union, both)
                del groups[j]
                break
            rejected.add(key)
        else:
            return groups


def completed_ball(completion: np.ndarray) -> tuple[np.ndarray, float]:
    """The centroid (3,) of a completion (M, 3) and the radius of the ball about it that holds it all:
    how far the object reaches, by the shape prior."""
    centre = completion.mean(axis=0)
    return centre, float(np.linalg.norm(completion - centre, axis=1).max())


def _inside(observed: np.ndarray, centre: np.ndarray, radius: float) -> float:
    """The share of ``observed`` (K, 3) within ``radius`` of ``centre`` (3,)."""
    return float(np.mean(np.linalg.norm(observed - centre, axis=1) <= radius))
