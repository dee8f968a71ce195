"""Completion and pose over files, folders and pipes: what ``scarp complete``, ``scarp pose``
and ``scarp canonicalize`` run.

A folder input is searched recursively (``glob``) and mirrored under the
output folder. A file that fails is reported and skipped; the caller gets
the list of failures.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from scarp.errors import ScarpError
from scarp.inference.completer import Completer, Completion

BATCH = 32


@dataclass(frozen=True)
class Item:
    """One input: its path (or ``-``) and its path relative to the folder it was found in."""

    source: str
    relative: Path


@dataclass
class Summary:
    """What a batch did: counts and the failures, each ``(file, message)``."""

    done: int = 0
    skipped: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list)


def expand_inputs(inputs: Sequence[str], *, glob: str = "*") -> list[Item]:
    """Files as given, folders searched recursively for readable files matching ``glob``, and ``-``."""
    from scarp.io import FORMATS

    items: list[Item] = []
    for text in inputs:
        path = Path(text)
        if text == "-":
            items.append(Item("-", Path("stdin")))
        elif path.is_dir():
            found = sorted(p for p in path.rglob(glob) if p.is_file() and p.suffix.lower().lstrip(".") in FORMATS)
            if not found:
                raise ScarpError(f"{text}: holds no point-cloud or mesh files matching {glob!r}")
            items += [Item(str(p), p.relative_to(path)) for p in found]
        else:
            items.append(Item(text, Path(path.name)))
    if not items:
        raise ScarpError("no inputs given")
    return items


def completers(*, category: str, weights: str | None, refine: bool = True) -> list[Completer]:
    """The models to run: ``weights`` if given, every installed one for ``auto``, else the category's;
    ``refine`` as in :class:`Completer`."""
    from scarp.inference.weights import installed_models

    if weights:
        return [Completer.load(weights, refine=refine)]
    if category == "auto":
        cards = installed_models()
        if not cards:
            raise ScarpError("--category auto: no models are installed (see `scarp models`)")
        return [Completer.load(card["path"], refine=refine) for card in cards]
    return [Completer.from_pretrained(category, refine=refine)]


def best_completions(models: Sequence[Completer], clouds: Sequence[np.ndarray]) -> list[Completion]:
    """Each cloud's completion by the model whose completion explains the observed points best."""
    runs = [model.complete(list(clouds)) for model in models]
    return [max((run[k] for run in runs), key=lambda c: c.score) for k in range(len(clouds))]


def pose_record(item: str, completion: Completion) -> dict:
    """The pose fields of ``scarp pose --json`` and of the ``--pose-json`` sidecar."""
    from scipy.spatial.transform import Rotation

    from scarp.geometry import pose_matrix

    x, y, z, w = Rotation.from_matrix(completion.rotation).as_quat()
    return dict(file=item, rotation=completion.rotation.tolist(), quaternion=[w, x, y, z],
                translation=completion.translation.tolist(), scale=completion.scale,
                matrix=pose_matrix(completion.rotation, completion.translation, completion.scale).tolist(),
                category=completion.category, score=completion.score)


def _read(item: Item, format: str | None, sample: int | None) -> np.ndarray:
    from scarp.io import read_points

    return read_points(item.source, format=format if item.source == "-" else None, sample=sample).points


def _batches(items: Sequence[Item], size: int = BATCH) -> Iterator[list[Item]]:
    for start in range(0, len(items), size):
        yield list(items[start:start + size])


def _load_batch(batch: list[Item], format: str | None, sample: int | None, summary: Summary, pool=None):
    def attempt(item: Item):
        try:
            return item, _read(item, format, sample), None
        except ScarpError as error:
            return item, None, str(error)

    loaded = []
    for item, cloud, error in (pool.map(attempt, batch) if pool else map(attempt, batch)):
        if error is None:
            loaded.append((item, cloud))
        else:
            summary.failures.append((item.source, error))
    return loaded


def complete_files(*, inputs: Sequence[str], out: str, category: str = "auto", weights: str | None = None,
                   merge: bool = False, format: str | None = None, pose_json: bool = False,
                   skip_existing: bool = False, overwrite: bool = False, glob: str = "*", sample: int | None = None,
                   workers: int = 1, refine: bool = True, progress: Callable[[int], None] | None = None) -> Summary:
    """Complete every input and write one output each (see the module docstring).

    ``workers`` threads read the files of each batch in parallel.
    """
    from scarp.io import format_of

    if skip_existing and overwrite:
        raise ScarpError("--skip-existing and --overwrite contradict each other; choose one")
    if workers < 1:
        raise ScarpError(f"--workers must be at least 1, not {workers}")
    items = expand_inputs(inputs, glob=glob)
    to_folder = len(items) > 1 or any(Path(i).is_dir() for i in inputs) or Path(out).is_dir()
    if to_folder and out == "-":
        raise ScarpError("-o - (stdout) takes one input; give a folder for several")
    if out != "-" and not to_folder:
        format_of(out, format)
    models = completers(category=category, weights=weights, refine=refine)
    summary = Summary()

    def target(item: Item) -> Path:
        if not to_folder:
            return Path(out)
        suffix = f".{format}" if format else (item.relative.suffix if item.source != "-" else ".ply")
        if suffix.lstrip(".") in ("obj", "stl", "off", "glb"):
            suffix = ".ply"
        return Path(out) / item.relative.with_suffix(suffix)

    pending = []
    for item in items:
        path = target(item)
        if out != "-" and path.exists() and not overwrite:
            if skip_existing:
                summary.skipped += 1
                continue
            summary.failures.append((item.source, f"{path} exists; pass --overwrite or --skip-existing"))
            continue
        pending.append(item)
    pool = ThreadPoolExecutor(workers) if workers > 1 else None
    try:
        for batch in _batches(pending):
            _complete_batch(batch, models, pool, summary, target=target, out=out, format=format, sample=sample,
                            merge=merge, pose_json=pose_json)
            if progress:
                progress(len(batch))
    finally:
        if pool:
            pool.shutdown()
    return summary


def _complete_batch(batch: list[Item], models: Sequence[Completer], pool, summary: Summary, *, target: Callable,
                    out: str, format: str | None, sample: int | None, merge: bool, pose_json: bool) -> None:
    from scarp.io import write_points
    from scarp.io.atomic import atomic_write

    loaded = _load_batch(batch, format, sample, summary, pool)
    try:
        results = best_completions(models, [cloud for _, cloud in loaded]) if loaded else []
    except ScarpError:
        # One bad cloud fails the whole batch: redo it cloud by cloud to find which.
        results = []
        for item, cloud in loaded:
            try:
                results.append(best_completions(models, [cloud])[0])
            except ScarpError as error:
                summary.failures.append((item.source, str(error)))
                results.append(None)
    for (item, cloud), result in zip(loaded, results):
        if result is None:
            continue
        points = np.vstack([result.points, cloud]) if merge else result.points
        path = target(item)
        try:
            if out != "-":
                path.parent.mkdir(parents=True, exist_ok=True)
            write_points("-" if out == "-" else path, points, format=format)
            if pose_json and out != "-":
                record = json.dumps(pose_record(item.source, result), indent=2).encode()
                atomic_write(path.with_suffix(path.suffix + ".pose.json"), lambda stream: stream.write(record))
            summary.done += 1
        except ScarpError as error:
            summary.failures.append((item.source, str(error)))


def pose_files(*, inputs: Sequence[str], category: str = "auto", weights: str | None = None, glob: str = "*",
               format: str | None = None, sample: int | None = None, refine: bool = True,
               summary: Summary | None = None, progress: Callable[[int], None] | None = None) -> Iterator[dict]:
    """The pose record of every input that succeeds; failures go to ``summary``."""
    summary = summary if summary is not None else Summary()
    items = expand_inputs(inputs, glob=glob)
    models = completers(category=category, weights=weights, refine=refine)
    for batch in _batches(items):
        for item, cloud in _load_batch(batch, format, sample, summary):
            try:
                completion = best_completions(models, [cloud])[0]
            except ScarpError as error:
                summary.failures.append((item.source, str(error)))
                continue
            summary.done += 1
            yield pose_record(item.source, completion)
        if progress:
            progress(len(batch))


def canonicalize_file(*, input: str, out: str, category: str = "auto", weights: str | None = None,
                      completed: bool = False, format: str | None = None, sample: int | None = None,
                      refine: bool = True) -> dict:
    """Map the observed points to the canonical frame, ``q = (x − t) R / s``; with ``completed``
    also write the canonical completion to ``<out stem>_completed<suffix>``."""
    from scarp.geometry import invert_pose
    from scarp.io import format_of, write_points

    fmt = format_of(out, format)
    cloud = _read(Item(input, Path(input).name), format, sample)
    completion = best_completions(completers(category=category, weights=weights, refine=refine), [cloud])[0]
    write_points(out, invert_pose(cloud, completion.rotation, completion.translation, completion.scale), format=format)
    if completed:
        if out == "-":
            raise ScarpError("--completed writes a second file, so -o cannot be '-'")
        path = Path(out)
        write_points(path.with_name(f"{path.stem}_completed{path.suffix}"), completion.canonical, format=fmt.name)
    return pose_record(input, completion)
