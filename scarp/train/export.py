"""Ship a trained run as ``weights/<category>.safetensors`` beside its JSON card.

The card holds the model kind and config, the data recipe and seed, the
training options and steps, the evaluation figures and the sha256 of the
weights file, so a loader can refuse a file that does not match it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from scarp._version import __version__
from scarp.errors import ScarpError
from scarp.inference.weights import sha256_of
from scarp.io.atomic import atomic_write


def export_weights(*, run: str | os.PathLike, evaluation: dict, out: str | os.PathLike = "weights",
                   more: list[dict] = (), float16: bool = True, name: str | None = None) -> Path:
    """Copy a run's weights to ``out/<category>.safetensors`` and write ``out/<category>.json``.

    Args:
        run: run folder of ``scarp train`` (config.json, model.safetensors, log.jsonl).
        evaluation: the summary of ``scarp eval --json`` for this run: the card's headline figures.
        out: the weights folder.
        more: further summaries of ``scarp eval --json`` (other data, corrupted views), kept in the
            card's ``evaluations`` after the headline one.
        float16: store the floating-point tensors as float16 (half the size in git; they load as
            float32), else as trained.
        name: a classifier's stem, ``classifier`` (the default) or ``classifier_scene``.

    Returns:
        The path of the card.
    """
    folder = Path(run)
    weights = folder / "model.safetensors"
    if not weights.is_file() or not (folder / "config.json").is_file():
        raise ScarpError(f"{run}: needs model.safetensors and config.json, as `scarp train` writes them")
    saved = json.loads((folder / "config.json").read_text())
    if saved["kind"] == "classifier":
        return _export_classifier(folder, saved, [evaluation, *more], Path(out), name)
    if name is not None:
        raise ScarpError("--name is for classifiers; a SCARP model is stored under its category's name")
    category = saved["category"]
    for summary in (evaluation, *more):
        if summary.get("category") != category:
            raise ScarpError(f"an evaluation is of {summary.get('category')!r}, but the run is {category!r}")
    rows = _log_rows(folder)
    target = Path(out)
    target.mkdir(parents=True, exist_ok=True)
    destination = target / f"{category}.safetensors"

    atomic_write(destination, lambda stream: stream.write(_weights_bytes(weights, float16)))
    card = dict(
        category=category, kind=saved["kind"], scarp=__version__, weights=destination.name,
        sha256=sha256_of(destination), dtype="float16" if float16 else "float32", parameters=saved["parameters"],
        config=saved["model"],
        symmetry=saved["symmetry"], data=dict(recipe=saved["data_recipe"], mixed=saved.get("mix", [])),
        training=dict(options=saved["options"], init=saved.get("init"), steps=rows[-1]["step"],
                      kept_step=rows[-1].get("kept", rows[-1]["step"]),
                      minutes=max(row.get("minutes", 0.0) for row in rows)),
        evaluation=evaluation, evaluations=[evaluation, *more],
    )
    if saved["kind"] == "scarp":
        from scarp.model import ScarpConfig

        write_pose_constants(target, ScarpConfig.from_dict(saved["model"]))
    return _write_card(target / f"{category}.json", card)


def write_pose_constants(folder: str | os.PathLike, config) -> Path | None:
    """Write the constants that let networks of ``config`` run without e3nn
    (:mod:`scarp.model.plain`) into ``folder``, unless they are there; None where the plain layers
    do not cover the network."""
    from safetensors.torch import save

    from scarp.inference.weights import pose_constants_path
    from scarp.model.config import FORMAT, supports
    from scarp.model.plain_constants import pose_constants

    if not supports(config):
        return None
    path = pose_constants_path(folder, config)
    if not path.is_file():
        data = save({k: v.contiguous() for k, v in pose_constants(config).items()}, metadata=dict(format=FORMAT))
        atomic_write(path, lambda stream: stream.write(data))
        pose = {k: config.to_dict()[k] for k in ("pose_widths", "pose_levels", "code", "rotation_head", "product")}
        _write_card(path.with_suffix(".json"), dict(kind="pose-constants", format=FORMAT, weights=path.name,
                                                    sha256=sha256_of(path), scarp=__version__, config=pose))
    return path


def _log_rows(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "log.jsonl").read_text().splitlines() if line.strip()]


def _write_card(path: Path, card: dict) -> Path:
    atomic_write(path, lambda stream: stream.write(json.dumps(card, indent=2).encode()))
    return path


def _weights_bytes(path: Path, float16: bool) -> bytes:
    """The safetensors file at ``path``, its floating-point tensors cast to float16 if asked."""
    if not float16:
        return path.read_bytes()
    from safetensors.torch import load_file, save

    state = load_file(str(path))
    return save({k: v.half() if v.is_floating_point() else v for k, v in state.items()})


def _export_classifier(folder: Path, saved: dict, evaluations: list[dict], target: Path, name: str | None) -> Path:
    """``out/<name>.safetensors`` (``classifier`` by default, or ``classifier_scene``) and its card;
    ``evaluations`` are ``scarp eval-classifier --json``'s, the first the card's headline."""
    from scarp.inference.weights import CLASSIFIER, CLASSIFIERS

    name = name or CLASSIFIER
    if name not in CLASSIFIERS:
        raise ScarpError(f"--name of a classifier must be one of {', '.join(CLASSIFIERS)}, not {name!r}")
    if any("accuracy" not in evaluation for evaluation in evaluations):
        raise ScarpError("a classifier's evaluation is the JSON of `scarp eval-classifier --json`")
    rows = _log_rows(folder)
    target.mkdir(parents=True, exist_ok=True)
    destination = target / f"{name}.safetensors"
    atomic_write(destination, lambda stream: stream.write((folder / "model.safetensors").read_bytes()))
    card = dict(kind="classifier", scarp=__version__, weights=destination.name, sha256=sha256_of(destination),
                config=saved["model"], input_points=saved["input_points"], categories=saved["model"]["categories"],
                data=dict(recipes=saved["data_recipes"], train_views=saved["train_views"]),
                training=dict(options=saved["options"], init=saved.get("init"), epochs=len(rows),
                              best=max(rows, key=lambda row: row["val_accuracy"])),
                evaluation=evaluations[0], evaluations=evaluations)
    return _write_card(target / f"{name}.json", card)
