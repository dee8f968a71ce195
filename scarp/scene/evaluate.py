"""Scene completion scored against the truth of ``scarp data scene``.

Each true object is matched to the found object holding most of its
points. A true object nobody holds is missed; a found object matched to no
true object (a second piece of one, or a piece of table) is spurious. For a
matched object: whether its category is right, and the CD-L2 x 10³ (both
clouds divided by the true scale, as in the conventions) of its completion,
of what ``object_NN`` files hold (the completion and its observed points) and
of its observed points against its full truth. The scenes are in their camera's
frame, so each completion's ``free_space`` is measured from the origin; the same
test of the true surface, which should agree wholly, checks the test.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from scarp.errors import ScarpError


def match_objects(labels: np.ndarray, found: Sequence[np.ndarray], count: int) -> dict[int, int]:
    """True object k -> the index of the found object holding most of its points.

    Args:
        labels: (N,) int, the true label of each scene point (-1 the table).
        found: per found object, (K_i,) indices of its points.
        count: true objects.
    """
    overlap = np.zeros((count, len(found)), dtype=np.int64)
    for j, indices in enumerate(found):
        hits = labels[indices]
        overlap[:, j] = np.bincount(hits[hits >= 0], minlength=count)[:count]
    matches: dict[int, int] = {}
    for k in np.argsort(-overlap.max(axis=1, initial=0)):
        free = [j for j in np.argsort(-overlap[k]) if overlap[k, j] > 0 and j not in matches.values()]
        if free:
            matches[int(k)] = int(free[0])
    return matches


def evaluate_scenes(*, folder: str | os.PathLike, models: Sequence, limit: int = 0, gravity: bool = True,
                    progress: Callable[[int], None] | None = None) -> dict:
    """Complete every scene of a ``scarp data scene`` folder and score it (module docstring).

    Returns:
        ``scenes``, ``objects``, ``found`` and ``spurious`` (shares of the true and of the found
        objects), ``category_accuracy``, ``cd_x1e3``, ``written_cd_x1e3`` (completion and observed
        points) and ``observed_cd_x1e3`` (means over the matched objects), ``cd_ratio`` and
        ``written_cd_ratio`` (over the observed one), ``free_space`` and ``truth_free_space`` (mean
        shares of the completions' and of the true surfaces' points that the scene does not
        contradict; None for scenes that are not one view), ``seconds_per_scene`` and ``per_category``
        (the same figures over each true category's objects, and ``named``: how many of them were
        named each category, most first).
    """
    from scarp.data.scene import load_scene
    from scarp.geometry.free_space import CAMERA_ORIGIN, scene_agreement
    from scarp.metrics import chamfer_distance
    from scarp.scene.complete import complete_scene

    paths = sorted(Path(folder).glob("scene_*.npz"))
    if not paths:
        raise ScarpError(f"{folder}: holds no scene_*.npz; make scenes with `scarp data scene`")
    paths = paths[:limit] if limit else paths
    rows, truths, found_count, seconds = [], 0, 0, []
    for path in paths:
        scene = load_scene(path)
        start = time.perf_counter()
        result = complete_scene(scene.points, models, gravity=gravity, viewpoint=CAMERA_ORIGIN)
        seconds.append(time.perf_counter() - start)
        matches = match_objects(scene.labels, [o.indices for o in result.objects], len(scene.objects))
        truth_agreement = scene_agreement([(scene.objects[k]["full"], scene.points[result.objects[j].indices])
                                           for k, j in matches.items()], scene.points, CAMERA_ORIGIN)
        truths += len(scene.objects)
        found_count += len(result.objects)
        for n, (k, j) in enumerate(matches.items()):
            truth, found = scene.objects[k], result.objects[j]
            s = truth["scale"]
            full = np.asarray(truth["full"], dtype=np.float64) / s
            rows.append(dict(category=truth["category"], named=found.completion.category,
                             right=found.completion.category == truth["category"],
                             cd=1e3 * chamfer_distance(found.completion.points / s, full),
                             written=1e3 * chamfer_distance(found.completion.with_observed / s, full),
                             observed=1e3 * chamfer_distance(scene.points[found.indices].astype(np.float64) / s, full),
                             upright=found.upright, free_space=found.completion.free_space,
                             truth_free_space=None if truth_agreement is None else float(truth_agreement[n].mean())))
        if progress:
            progress(1)

    def summary(selected: list[dict]) -> dict:
        cd, observed = np.mean([r["cd"] for r in selected]), np.mean([r["observed"] for r in selected])
        written = np.mean([r["written"] for r in selected])
        return dict(matched=len(selected), category_accuracy=float(np.mean([r["right"] for r in selected])),
                    cd_x1e3=float(cd), observed_cd_x1e3=float(observed), cd_ratio=float(cd / observed),
                    written_cd_x1e3=float(written), written_cd_ratio=float(written / observed),
                    upright=float(np.mean([r["upright"] for r in selected])),
                    free_space=_mean([r["free_space"] for r in selected]),
                    truth_free_space=_mean([r["truth_free_space"] for r in selected]))

    def of_category(name: str) -> dict:
        mine = [r for r in rows if r["category"] == name]
        return dict(summary(mine), named=dict(Counter(r["named"] for r in mine).most_common()))

    if not rows:
        raise ScarpError(f"{folder}: no object was found in any scene")
    return dict(scenes=len(paths), objects=truths, found=len(rows) / truths,
                spurious=(found_count - len(rows)) / max(found_count, 1), gravity=gravity,
                seconds_per_scene=float(np.mean(seconds)), **summary(rows),
                per_category={c: of_category(c) for c in sorted({r["category"] for r in rows})})


def _mean(values: list) -> float | None:
    """The mean of the values that are not None; None where all are."""
    known = [v for v in values if v is not None]
    return float(np.mean(known)) if known else None
