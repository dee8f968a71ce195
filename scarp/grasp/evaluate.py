"""``scarp grasp-eval``: the paper's grasp error, on the partial view, SCARP's completion and the truth.

For each test record, grasps are proposed (:func:`propose_grasps`) on
(1) the partial view, (2) SCARP's completion of it as ``scarp complete``
writes it (cleaning, the network, the refinement; the completion followed
by the observed points) and (3) the true full shape. Each grasp is
checked against the true full shape (:func:`grasp_outcomes`): C counts
the grasps that collide with it, I those whose closing region holds none
of it (a grasp can be both, and then counts twice, as in the paper). The
grasp error of an instance is ``(C + I) / G`` over its G proposals
(G = N = 30 unless fewer fit; an instance with none has GE 1), averaged
over instances.

Records have unit max radius times a random scale; the gripper is metric,
so every instance is brought to the typical size of its category
(:data:`OBJECT_RADIUS`, metres).
"""

from __future__ import annotations

import os
from typing import Callable

import numpy as np

from scarp.errors import ScarpError

OBJECT_RADIUS = {"mug": 0.06, "bowl": 0.08, "bottle": 0.11, "can": 0.065, "basket": 0.12}
"""Max radius about the centroid, metres, of a typical object of each tabletop category."""

METHODS = ("partial", "scarp", "ground_truth")


def grasp_eval(*, data: str | os.PathLike, split: str = "test", limit: int = 0, weights: str | None = None,
               count: int = 30, seed: int = 0, progress: Callable[[int], None] | None = None) -> dict:
    """Grasp error of the three methods on one dataset split.

    Args:
        data: a dataset folder of a tabletop category.
        split: its split.
        limit: the first ``limit`` records only (0: all).
        weights: SCARP's model (card, .safetensors or run folder); default the installed one.
        count: N, the proposals per instance.
        seed: seed of the proposer.
        progress: called with the number of records done.

    Returns:
        ``{"category", "samples", method: {"ge", "c", "i"}}`` with ``c`` and ``i`` the mean counts per
        instance and ``ge`` the mean grasp error.
    """
    from scarp.data.records import load_split, read_meta
    from scarp.grasp.checks import grasp_outcomes
    from scarp.grasp.proposer import propose_grasps
    from scarp.inference.completer import Completer

    meta = read_meta(data)
    category = meta["category"]
    if category not in OBJECT_RADIUS:
        raise ScarpError(f"{data} holds {category} records; grasp-eval takes the tabletop categories "
                         f"{', '.join(OBJECT_RADIUS)}")
    completer = Completer.load(weights) if weights else Completer.from_pretrained(category)
    records = load_split(data, split)
    total = len(records["scale"]) if not limit else min(limit, len(records["scale"]))
    rows: dict[str, list[tuple[float, int, int]]] = {method: [] for method in METHODS}
    for k in range(total):
        metres = OBJECT_RADIUS[category] / float(records["scale"][k])
        partial = records["partial"][k].astype(np.float64)
        truth = records["full_observed"][k].astype(np.float64) * metres
        clouds = {"partial": partial * metres, "scarp": completer.complete(partial, viewpoint=None).with_observed * metres,
                  "ground_truth": truth}
        for method, cloud in clouds.items():
            grasps = propose_grasps(cloud, count=count, seed=seed)
            if not len(grasps):
                rows[method].append((1.0, 0, 0))
                continue
            collides, invalid = grasp_outcomes(grasps.rotation, grasps.translation, grasps.opening, truth)
            c, i = int(collides.sum()), int(invalid.sum())
            rows[method].append(((c + i) / len(grasps), c, i))
        if progress:
            progress(1)
    summary: dict = {"category": category, "samples": total, "split": split}
    for method, values in rows.items():
        ge, c, i = np.array(values, dtype=np.float64).T
        summary[method] = {"ge": float(ge.mean()), "c": float(c.mean()), "i": float(i.mean())}
    return summary


def average(summaries: list[dict]) -> dict:
    """The mean over categories of :func:`grasp_eval`'s figures, as one more row."""
    out: dict = {"category": "average", "samples": sum(s["samples"] for s in summaries)}
    for method in METHODS:
        out[method] = {key: float(np.mean([s[method][key] for s in summaries])) for key in ("ge", "c", "i")}
    return out
