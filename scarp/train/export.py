"""Ship a trained run as ``weights/<category>.safetensors`` beside its JSON card.

The card holds the model kind and config, the data recipe and seed, the
training options and steps, the evaluation figures and the sha256 of the
weights file, so a loader can refuse a file that does not match it.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from scarp import __version__
from scarp.errors import ScarpError
from scarp.inference.weights import sha256_of
from scarp.io.atomic import atomic_write


def export_weights(*, run: str | os.PathLike, evaluation: dict, out: str | os.PathLike = "weights",
                   more: list[dict] = ()) -> Path:
    """Copy a run's weights to ``out/<category>.safetensors`` and write ``out/<category>.json``.

    Args:
        run: run folder of ``scarp train`` (config.json, model.safetensors, log.jsonl).
        evaluation: the summary of ``scarp eval --json`` for this run: the card's headline figures.
        out: the weights folder.
        more: further summaries of ``scarp eval --json`` (other data, corrupted views), kept in the
            card's ``evaluations`` after the headline one.

    Returns:
        The path of the card.
    """
    folder = Path(run)
    weights = folder / "model.safetensors"
    if not weights.is_file() or not (folder / "config.json").is_file():
        raise ScarpError(f"{run}: needs model.safetensors and config.json, as `scarp train` writes them")
    saved = json.loads((folder / "config.json").read_text())
    category = saved["category"]
    for summary in (evaluation, *more):
        if summary.get("category") != category:
            raise ScarpError(f"an evaluation is of {summary.get('category')!r}, but the run is {category!r}")
    rows = [json.loads(line) for line in (folder / "log.jsonl").read_text().splitlines() if line.strip()]
    target = Path(out)
    target.mkdir(parents=True, exist_ok=True)
    destination = target / f"{category}.safetensors"

    def copy(stream) -> None:
        with open(weights, "rb") as source:
            shutil.copyfileobj(source, stream)

    atomic_write(destination, copy)
    card = dict(
        category=category, kind=saved["kind"], scarp=__version__, weights=destination.name,
        sha256=sha256_of(destination), parameters=saved["parameters"], config=saved["model"],
        symmetry=saved["symmetry"], data=dict(recipe=saved["data_recipe"]),
        training=dict(options=saved["options"], steps=rows[-1]["step"],
                      minutes=max(row.get("minutes", 0.0) for row in rows)),
        evaluation=evaluation, evaluations=[evaluation, *more],
    )
    path = target / f"{category}.json"
    atomic_write(path, lambda stream: stream.write(json.dumps(card, indent=2).encode()))
    return path
