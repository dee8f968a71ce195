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

With ``sim``, the top ``k`` grasps of each input (k in :data:`TOP`) are also
executed in physics (:mod:`scarp.grasp.sim`) on the true mesh the record
was drawn from; ``success_k`` is the share of them that hold, a missing
grasp counting as a failure. Records of a tabletop recipe stand on a table
(its top at the mesh's lowest point) and are proposed on with +z up, for GE
as for the simulation.
"""

from __future__ import annotations

import os
from typing import Callable

import numpy as np

from scarp.errors import ScarpError

OBJECT_RADIUS = {"mug": 0.06, "bowl": 0.08, "bottle": 0.11, "can": 0.065, "basket": 0.12}
"""Max radius about the centroid, metres, of a typical object of each tabletop category."""

METHODS = ("partial", "scarp", "ground_truth")

TOP = (1, 5)
"""The k of the simulated success rates: the best grasp, and the best five."""


def grasp_eval(*, data: str | os.PathLike, split: str = "test", limit: int = 0, weights: str | None = None,
               count: int = 30, seed: int = 0, sim: bool = False,
               progress: Callable[[int], None] | None = None) -> dict:
    """Grasp error of the three methods on one dataset split.

    Args:
        data: a dataset folder of a tabletop category.
        split: its split.
        limit: the first ``limit`` records only (0: all).
        weights: SCARP's model (card, .safetensors or run folder); default the installed one.
        count: N, the proposals per instance.
        seed: seed of the proposer and of the simulated trials.
        sim: also execute the top grasps in physics.
        progress: called with the number of records done.

    Returns:
        ``{"category", "samples", method: {"ge", "c", "i"}}`` with ``c`` and ``i`` the mean counts per
        instance and ``ge`` the mean grasp error; with ``sim`` each method also has ``success_k`` for k
        in :data:`TOP`.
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
    tabletop = meta.get("recipe", {}).get("view", {}).get("pose") == "tabletop"
    up = np.array([0.0, 0.0, 1.0]) if tabletop else None
    rows: dict[str, list[tuple[float, ...]]] = {method: [] for method in METHODS}
    for k in range(total):
        metres = OBJECT_RADIUS[category] / float(records["scale"][k])
        partial = records["partial"][k].astype(np.float64)
        truth = records["full_observed"][k].astype(np.float64) * metres
        completed = completer.complete(partial, viewpoint=None).with_observed
        clouds = {"partial": partial * metres, "scarp": completed * metres, "ground_truth": truth}
        simulator = _simulator(meta, records, k, metres, tabletop) if sim else None
        for method, cloud in clouds.items():
            grasps = propose_grasps(cloud, count=count, seed=seed, up=up)
            held = _held(simulator, grasps, seed) if simulator else ()
            if not len(grasps):
                rows[method].append((1.0, 0, 0, *held))
                continue
            collides, invalid = grasp_outcomes(grasps.rotation, grasps.translation, grasps.opening, truth)
            c, i = int(collides.sum()), int(invalid.sum())
            rows[method].append(((c + i) / len(grasps), c, i, *held))
        if progress:
            progress(1)
    summary: dict = {"category": category, "samples": total, "split": split}
    keys = ("ge", "c", "i") + (tuple(f"success_{top}" for top in TOP) if sim else ())
    for method, values in rows.items():
        summary[method] = {key: float(column.mean()) for key, column in zip(keys, np.array(values, dtype=np.float64).T)}
    return summary


def _simulator(meta: dict, records: dict, k: int, metres: float, tabletop: bool):
    """The physics of record ``k``'s true mesh, in its observed pose, in metres."""
    from scarp.data.synth import record_mesh
    from scarp.geometry.transforms import apply_pose
    from scarp.grasp.sim import GraspSimulator, convex_pieces

    vertices, faces = record_mesh(meta, records["shape_seed"][k], str(records["params"][k]))
    pose = records["rotation"][k], records["translation"][k], float(records["scale"][k])
    pieces = [metres * apply_pose(piece, *pose) for piece in convex_pieces(vertices, faces)]
    table = min(float(piece[:, 2].min()) for piece in pieces) if tabletop else None
    return GraspSimulator(pieces, table=table)


def _held(simulator, grasps, seed: int) -> tuple[float, ...]:
    """For each k of :data:`TOP`, the share of the top k grasps that hold."""
    held = [simulator.trial(matrix, seed=seed + j).held for j, matrix in enumerate(grasps.matrices()[: max(TOP)])]
    return tuple(sum(held[:top]) / top for top in TOP)


def average(summaries: list[dict]) -> dict:
    """The mean over categories of :func:`grasp_eval`'s figures, as one more row."""
    out: dict = {"category": "average", "samples": sum(s["samples"] for s in summaries)}
    for method in METHODS:
        out[method] = {key: float(np.mean([s[method][key] for s in summaries])) for key in summaries[0][method]}
    return out
