"""The work of one batch of files, shared by every runner (in this process, in a pool of processes,
on Ray): the models to run, reading, completing and writing, and the records written.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from scarp.errors import ScarpError
from scarp.inference.completer import Completer, Completion


@dataclass(frozen=True)
class Item:
    """One input: its path (or ``-``), its path relative to the folder it was found in, and that
    folder (None for a file given by name)."""

    source: str
    relative: Path
    folder: str | None = None


@dataclass
class Summary:
    """What a batch did: counts, the outputs written, the failures, each ``(file, message)``, and
    notes for the user about items that succeeded."""

    done: int = 0
    skipped: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list)
    written: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def completers(*, category: str, weights: str | None, refine: bool = True, clean: bool = True,
               among: Sequence[str] | None = None, classifier: str = "classifier") -> list[Completer]:
    """The models to run: ``weights`` if given; for ``auto`` the installed classifier in front of
    the installed models (:class:`~scarp.inference.classify.AutoCompleter`), or without a classifier
    every installed model, only those of the categories ``among`` when given; else the category's.
    ``classifier`` names the classifier's card (its stem) where several are installed; without it
    the default one runs. ``refine`` and ``clean`` as in :class:`Completer`."""
    from scarp.inference.weights import CLASSIFIER, installed_models

    options = dict(refine=refine, clean=clean)
    if weights:
        return [Completer.load(weights, **options)]
    if category == "auto":
        every = installed_models(kind=None)
        cards = [card for card in every if card.get("kind") == "scarp" and (among is None or card["category"] in among)]
        classifiers = {Path(card["path"]).stem: card for card in every if card.get("kind") == "classifier"}
        chosen = classifiers.get(classifier) or classifiers.get(CLASSIFIER)
        if not cards:
            raise ScarpError("--category auto: no models are installed (see `scarp models`)"
                             + (f" among {', '.join(among)}" if among else ""))
        if chosen and len(cards) > 1:
            from scarp.inference.classify import AutoCompleter, Classifier

            return [AutoCompleter(Classifier.from_card(chosen), {card["category"]: card for card in cards},
                                  **options)]
        return [Completer.from_card(card, **options) for card in cards]
    return [Completer.from_pretrained(category, **options)]


def best_completions(models: Sequence[Completer], clouds: Sequence[np.ndarray],
                     viewpoints: Sequence[np.ndarray | None] | None = None) -> list[Completion]:
    """Each cloud's completion by the model whose completion explains the observed points best;
    ``viewpoints`` (one (3,) or None per cloud; None: none at all) as in :meth:`Completer.complete`."""
    runs = [model.complete(list(clouds), viewpoint=viewpoints) for model in models]
    return [max((run[k] for run in runs), key=lambda c: c.score) for k in range(len(clouds))]


def pose_record(item: str, completion: Completion) -> dict:
    """The pose fields of ``scarp pose --json`` and of the ``--pose-json`` sidecar."""
    from scipy.spatial.transform import Rotation

    from scarp.geometry import pose_matrix

    x, y, z, w = Rotation.from_matrix(completion.rotation).as_quat()
    return dict(file=item, rotation=completion.rotation.tolist(), quaternion=[w, x, y, z],
                translation=completion.translation.tolist(), scale=completion.scale,
                matrix=pose_matrix(completion.rotation, completion.translation, completion.scale).tolist(),
                category=completion.category, probability=completion.probability, score=completion.score,
                free_space=completion.free_space, typicality=completion.typicality, confidence=completion.confidence,
                observed_points=int(completion.kept.sum()), input_points=len(completion.kept))


def viewpoint_of(option: str | tuple, cloud) -> np.ndarray | None:
    """The camera position to check a completion of ``cloud`` (a :class:`~scarp.io.PointCloud`)
    against: ``auto`` takes the file's own (a PCD's ``VIEWPOINT``) or else the origin of its frame,
    where a depth camera puts itself; ``none`` gives None; ``(x, y, z)`` that point."""
    from scarp.geometry.free_space import CAMERA_ORIGIN

    if option == "none":
        return None
    if option == "auto":
        return CAMERA_ORIGIN if cloud.viewpoint is None else cloud.viewpoint
    return np.asarray(option, dtype=np.float64)


def read_item(item: Item, format: str | None, sample: int | None):
    from scarp.io import read_points

    return read_points(item.source, format=format if item.source == "-" else None, sample=sample)


def load_batch(batch: list[Item], format: str | None, sample: int | None, summary: Summary, pool=None):
    """``(item, cloud)`` for each file of ``batch`` that reads, ``cloud`` a :class:`~scarp.io.PointCloud`;
    failures go to ``summary``."""

    def attempt(item: Item):
        try:
            return item, read_item(item, format, sample), None
        except ScarpError as error:
            return item, None, str(error)

    loaded = []
    for item, cloud, error in (pool.map(attempt, batch) if pool else map(attempt, batch)):
        if error is None:
            loaded.append((item, cloud))
        else:
            summary.failures.append((item.source, error))
    return loaded


def written_points(result: Completion, cloud: np.ndarray, *, observed: bool = True) -> np.ndarray:
    """What ``scarp complete`` writes for ``result``, the completion of ``cloud`` (N, 3): with
    ``observed`` the completion (M, 3) followed by every input point of the object's measured surface
    (:attr:`Completion.surface`) at the camera's own density (on real camera views it comes closer to
    the object than the network's at most 1,024 points of :attr:`Completion.with_observed`,
    docs/results.md), else the completion alone."""
    if not observed:
        return result.points
    return np.vstack([result.points, cloud[result.kept if result.surface is None else result.surface]])


LOW_CONFIDENCE = 0.5
"""Below this :attr:`~scarp.inference.completer.Completion.confidence` a completion is reported as
doubtful: under ``--category auto``, on camera views of six shapes of none of the nine categories it
flagged 57 % of them, on those of the held-out meshes of ``../shared/train_meshes`` 12 %
(docs/results.md)."""


def low_confidence_note(source: str, completion: Completion, advice: str = "",
                        below: float = LOW_CONFIDENCE) -> str | None:
    """The note for the user about a completion whose confidence is below ``below``, ``advice``
    appended; None for one above it or without a confidence (no viewpoint applied)."""
    if completion.confidence is None or completion.confidence >= below:
        return None
    evidence = f"score {completion.score:.2f}"
    if completion.probability is not None:
        evidence = f"probability {completion.probability:.2f}, " + evidence
    if completion.free_space is not None:
        evidence += f", free space {completion.free_space:.2f}"
    if completion.typicality is not None:
        evidence += f", typicality {completion.typicality:.2f}"
    return (f"{source}: low confidence {completion.confidence:.2f} ({evidence}) as {completion.category}: "
            "the object may be none of the installed categories" + (f"; {advice}" if advice else ""))


def complete_batch(batch: list[Item], models: Sequence[Completer], summary: Summary, *, target: Callable,
                   format: str | None, sample: int | None, observed: bool, pose_json: bool,
                   workers: int = 1, viewpoint: str | tuple = "auto", min_confidence: float = 0.0) -> None:
    """Complete and write one batch of files, adding to ``summary``; a completion whose confidence
    is below ``min_confidence`` is written as the input cloud, unchanged (its pose JSON says so);
    one without a confidence (no viewpoint applied) is written as it is."""
    from scarp.io import write_points
    from scarp.io.atomic import atomic_write

    if workers > 1:
        with ThreadPoolExecutor(workers) as pool:
            loaded = load_batch(batch, format, sample, summary, pool)
    else:
        loaded = load_batch(batch, format, sample, summary)
    try:
        results = best_completions(models, [cloud.points for _, cloud in loaded],
                                   [viewpoint_of(viewpoint, cloud) for _, cloud in loaded]) if loaded else []
    except ScarpError:
        # One bad cloud fails the whole batch: redo it cloud by cloud to find which.
        results = []
        for item, cloud in loaded:
            try:
                results.append(best_completions(models, [cloud.points], [viewpoint_of(viewpoint, cloud)])[0])
            except ScarpError as error:
                summary.failures.append((item.source, str(error)))
                results.append(None)
    for (item, cloud), result in zip(loaded, results):
        if result is None:
            continue
        fallback = result.confidence is not None and result.confidence < min_confidence
        advice = "wrote the scan unchanged" if fallback else "--min-confidence writes such scans unchanged"
        note = low_confidence_note(item.source, result, advice, below=max(LOW_CONFIDENCE, min_confidence))
        if note:
            summary.notes.append(note)
        points = cloud.points if fallback else written_points(result, cloud.points, observed=observed)
        path = target(item)
        try:
            if path != "-":
                Path(path).parent.mkdir(parents=True, exist_ok=True)
            write_points(path, points, format=format)
            if pose_json and path != "-":
                path = Path(path)
                record = dict(pose_record(item.source, result), written="scan" if fallback else "completion")
                record = json.dumps(record, indent=2).encode()
                atomic_write(path.with_suffix(path.suffix + ".pose.json"), lambda stream: stream.write(record))
            summary.done += 1
            summary.written.append(str(path))
        except ScarpError as error:
            summary.failures.append((item.source, str(error)))
