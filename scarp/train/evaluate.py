"""``scarp eval``: a trained model, and the baselines, on the records of a dataset split.

Per sample, with s the true scale (both clouds divided by it, i.e. the
canonical scale of the conventions):

* ``cd_x1e3``: CD-L2 x 10³ between the output and the full shape, both in the observed pose;
* ``fscore``: F-score@0.01 between the same two;
* ``emd_x1e2``: exact EMD x 10² between the canonical X′ and the truth X (X resampled to |X′| points);
* ``canonical_cd_x1e3``: CD-L2 x 10³ between X′ and what the run learnt to output in the canonical
  frame: X, or the canonical view X_p for a run trained with ``--target partial`` (Table II, "w/o SC");
* ``rotation_deg``: z-axis angle for categories with continuous symmetry, geodesic angle otherwise
  (to the nearer of the two equivalent poses for basket's 2-fold symmetry about z);
  ``z_axis_deg`` is reported for every category;
* ``translation``: ‖t′ − t‖ / s; ``scale``: |s′ − s| / s.

Baselines: (a) ``partial`` outputs the observed points themselves; (b)
``naive`` and (c) ``multistage`` are run folders of ``scarp train --baseline``.
Baselines have no canonical frame or pose, so only the posed metrics apply.

With ``refine``, every learned method is also scored after the rigid ICP
refinement that ``scarp complete`` applies (rows ``<method>+icp``), with the
same cut-off for all, and with the observed points that ``scarp complete`` adds
to its output by default (rows ``<method>+icp+obs``: the completion plus the
cleaned view at the training density). With ``flips``, SCARP's refinement in a category with
a front also starts from the other front (a half turn about the predicted
up axis) and keeps the start that explains the observed points better; it
is off by default, as in ``scarp complete`` (docs/results.md says why).

Every learned method sees its input as ``scarp complete`` prepares it
(:func:`scarp.inference.completer.prepare_input`: cleaned unless ``clean``
is off, brought to the training density, farthest-point sampled).
``corrupt`` adds what real scans add first (:mod:`scarp.data.corrupt`):
``outliers`` (2 % more points, uniform in the view's box grown by 50 %) or
``table`` (a disc of 30 % more points under the object); (a) ``partial``
is then the corrupted view itself.
"""

from __future__ import annotations

import os
from typing import Callable

import numpy as np

from scarp.errors import ScarpError

METRICS = ("cd_x1e3", "fscore", "emd_x1e2", "canonical_cd_x1e3", "rotation_deg", "z_axis_deg", "translation", "scale")
CORRUPTIONS = ("none", "outliers", "table")


def corrupted(partial: np.ndarray, corrupt: str, rng: np.random.Generator) -> np.ndarray:
    """A view (N, 3) with what ``corrupt`` names added (see the module docstring)."""
    from scarp.data.corrupt import with_outliers, with_table

    if corrupt == "outliers":
        return with_outliers(partial, 0.02, rng)
    if corrupt == "table":
        return with_table(partial, rng)[0]
    return partial


HALF_TURN = np.diag([-1.0, -1.0, 1.0])
"""A half turn about the canonical z axis, which maps a 2-fold symmetric shape onto itself."""


def rotation_errors(rotation_pred: np.ndarray, rotation_true: np.ndarray, *,
                    two_fold: bool = False) -> tuple[float, float]:
    """Angles in degrees between the predicted and true z axes and geodesic, both (3, 3) rotations;
    with ``two_fold`` the geodesic angle is the smaller one to the truth or to the truth turned by
    :data:`HALF_TURN` (the two poses look the same)."""
    z = np.degrees(np.arccos(np.clip(rotation_pred[:, 2] @ rotation_true[:, 2], -1, 1)))
    truths = (rotation_true, rotation_true @ HALF_TURN) if two_fold else (rotation_true,)
    geodesic = min(np.degrees(np.arccos(np.clip((np.trace(rotation_pred.T @ t) - 1) / 2, -1, 1))) for t in truths)
    return float(z), float(geodesic)


def evaluate(*, model: str | os.PathLike, data: str | os.PathLike, split: str = "test", limit: int = 0,
             naive: str | os.PathLike | None = None, multistage: str | os.PathLike | None = None,
             refine: bool = False, flips: bool = False, corrupt: str = "none", clean: bool = True, batch: int = 32,
             progress: Callable[[int], None] | None = None) -> dict:
    """Evaluate a SCARP run folder, the partial baseline and any baseline run folders on a dataset split.

    Returns:
        ``{method: {metric: mean, metric + "_median": median}}`` and ``samples``.
    """
    import torch

    from scarp.data.records import load_split, read_meta
    from scarp.geometry import align_to_observed
    from scarp.inference.completer import prepare_inputs, training_view_points
    from scarp.inference.weights import load_run
    from scarp.metrics import chamfer_distance, earth_movers_distance, fscore
    from scarp.train.loop import canonical_partial

    if corrupt not in CORRUPTIONS:
        raise ScarpError(f"--corrupt must be one of {', '.join(CORRUPTIONS)}, not {corrupt!r}")
    meta = read_meta(data)
    records = load_split(data, split)
    count = len(records["scale"]) if not limit else min(limit, len(records["scale"]))
    runs = {"scarp": model, "naive": naive, "multistage": multistage}
    networks, configs = {}, {}
    for name, folder in runs.items():
        if folder is None:
            continue
        networks[name], saved = load_run(folder)
        configs[name] = saved
        if saved["kind"] != name:
            raise ScarpError(f"{folder} holds a {saved['kind']} model, not {name}")
        if saved["category"] != meta["category"]:
            raise ScarpError(f"{folder} was trained on {saved['category']}, but {data} holds {meta['category']}")
    network = networks["scarp"]
    learnt = canonical_partial(records) if configs["scarp"]["options"].get("target") == "partial" else records["full"]
    view_points = training_view_points(configs["scarp"])
    symmetric, two_fold = meta["symmetry"] == "continuous-z", meta["symmetry"] == "2-fold-z"
    frame_free = meta["symmetry"] != "none" or not flips
    learned = list(networks)
    names = ["scarp", "partial", *learned[1:]] + (
        [f"{name}+icp{obs}" for name in learned for obs in ("", "+obs")] if refine else [])
    rows: dict[str, list[dict]] = {name: [] for name in names}
    rng = np.random.default_rng(0)
    for start in range(0, count, batch):
        index = np.arange(start, min(start + batch, count))
        views = [corrupted(records["partial"][k].astype(np.float64), corrupt, np.random.default_rng([7, k]))
                 for k in index]
        prepared = prepare_inputs(views, size=network.config.input_points, view_points=view_points, clean=clean)
        inputs = torch.from_numpy(np.stack([p.local for p in prepared]))
        with torch.no_grad():
            out = {k: v.double().numpy() for k, v in network(inputs).items()}
            posed = {name: net(inputs)["output"].double().numpy() for name, net in networks.items() if name != "scarp"}
        posed["scarp"] = out["output"]
        for j, k in enumerate(index):
            s = records["scale"][k]
            centre, extent = prepared[j].centre, prepared[j].extent
            truth = records["full_observed"][k].astype(np.float64) / s
            canonical_truth = records["full"][k][rng.permutation(records["full"].shape[1])[: out["canonical"].shape[1]]]
            pose = dict(emd_x1e2=1e2 * earth_movers_distance(out["canonical"][j], canonical_truth).value,
                        canonical_cd_x1e3=1e3 * chamfer_distance(out["canonical"][j], learnt[k].astype(np.float64)),
                        scale=float(abs(out["scale"][j] * extent - s) / s))
            observed = prepared[j].local.astype(np.float64)
            for name in learned:
                variants = [("", np.eye(3), np.zeros(3))]
                if refine:
                    flip = (out["rotation"][j][:, 2], out["translation"][j]) if name == "scarp" and not frame_free else None
                    motion = align_to_observed(posed[name][j], observed, flip=flip)
                    variants.append(("+icp", *motion))
                for suffix, fix, shift in variants:
                    points = ((posed[name][j] @ fix.T + shift) * extent + centre) / s
                    # The pose is the same with or without the observed points in the output.
                    pose_errors = {}
                    if name == "scarp":
                        z, geodesic = rotation_errors(fix @ out["rotation"][j], records["rotation"][k],
                                                      two_fold=two_fold)
                        translation = (out["translation"][j] @ fix.T + shift) * extent + centre
                        offset = float(np.linalg.norm(translation - records["translation"][k]) / s)
                        pose_errors = dict(pose, rotation_deg=z if symmetric else geodesic, z_axis_deg=z,
                                           translation=offset)
                    outputs = [(suffix, points)]
                    if suffix:
                        outputs.append((suffix + "+obs", np.vstack([points, prepared[j].points / s])))
                    for label, output in outputs:
                        rows[name + label].append(dict(pose_errors, cd_x1e3=1e3 * chamfer_distance(output, truth),
                                                       fscore=fscore(output, truth, threshold=0.01)))
            partial = views[j] / s
            rows["partial"].append(dict(cd_x1e3=1e3 * chamfer_distance(partial, truth),
                                        fscore=fscore(partial, truth, threshold=0.01)))
        if progress:
            progress(len(index))
    summary: dict = {"samples": count, "split": split, "category": meta["category"], "data": str(data),
                     "corrupt": corrupt, "clean": clean, "refine": refine, "flips": flips}
    for method, method_rows in rows.items():
        summary[method] = {}
        for key in METRICS:
            values = [r[key] for r in method_rows if key in r]
            if values:
                summary[method][key] = float(np.mean(values))
                summary[method][key + "_median"] = float(np.median(values))
    return summary

