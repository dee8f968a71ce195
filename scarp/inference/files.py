"""Completion and pose over files, folders and pipes: what ``scarp complete``, ``scarp pose``
and ``scarp canonicalize`` run.

A folder input is searched recursively (``glob``) and mirrored under the
output folder. Without an output, ``scan.ply`` gives ``scan.completed.ply``
beside it, a folder ``scans/`` gives ``scans.completed/`` and ``-`` gives
stdout (``.canonical`` for ``scarp canonicalize``). A file that fails is
reported and skipped; the caller gets the list of failures.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from scarp.errors import ScarpError
from scarp.inference.batch import (Item, Summary, best_completions, complete_batch, completers, load_batch,
                                   low_confidence_note, pose_record, read_item, viewpoint_of)

BATCH = 32

MESH_SUFFIXES = (".obj", ".stl", ".off", ".glb")


def output_suffix(item: Item, format: str | None) -> str:
    """``.<format>``, or the input's own suffix; meshes and stdin give ``.ply``."""
    if format:
        return f".{format}"
    suffix = item.relative.suffix if item.source != "-" else ".ply"
    return ".ply" if suffix.lower() in MESH_SUFFIXES else suffix


def default_output(item: Item, tag: str, format: str | None) -> str:
    """Where an input's result goes when no output is given: ``-`` (stdout) for stdin,
    ``<name>.<tag><suffix>`` beside a file, the same path under ``<folder>.<tag>/`` for a folder's."""
    if item.source == "-":
        return "-"
    suffix = output_suffix(item, format)
    if item.folder is None:
        return str(Path(item.source).with_name(item.relative.with_suffix("").name + f".{tag}{suffix}"))
    return str(Path(item.folder.rstrip("/\\") + f".{tag}") / item.relative.with_suffix(suffix))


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
            items += [Item(str(p), p.relative_to(path), text) for p in found]
        else:
            items.append(Item(text, Path(path.name)))
    if not items:
        raise ScarpError("no inputs given")
    return items


def check_among(category: str, weights: str | None, among: Sequence[str] | None) -> None:
    """``--categories``: known names, and only with ``--category auto`` and no ``--weights``."""
    from scarp.data.shapes import CATEGORIES

    if among is None:
        return
    unknown = sorted(set(among) - set(CATEGORIES))
    if unknown or not among:
        raise ScarpError(f"--categories: {'unknown ' + ', '.join(unknown) if unknown else 'name at least one'}; "
                         f"choose from {', '.join(CATEGORIES)}")
    if category != "auto" or weights:
        raise ScarpError("--categories narrows --category auto; it takes no --category or --weights")


def parse_viewpoint(text: str) -> str | tuple[float, float, float]:
    """``--viewpoint``: ``auto``, ``none`` or ``X,Y,Z``, checked."""
    if text in ("auto", "none"):
        return text
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not np.isfinite(values).all():
        raise ScarpError(f"--viewpoint: expected auto, none or X,Y,Z (three numbers), not {text!r}")
    return values


def _batches(items: Sequence[Item], size: int = BATCH) -> Iterator[list[Item]]:
    for start in range(0, len(items), size):
        yield list(items[start:start + size])


def complete_files(*, inputs: Sequence[str], out: str | None = None, category: str = "auto",
                   weights: str | None = None, observed: bool = True,
                   format: str | None = None, pose_json: bool = False, skip_existing: bool = False,
                   overwrite: bool = False, glob: str = "*", sample: int | None = None, workers: int = 1,
                   jobs: int = 0, refine: bool = True, clean: bool = True, ray: str | None = None,
                   viewpoint: str | tuple = "auto", among: Sequence[str] | None = None, min_confidence: float = 0.0,
                   progress: Callable[[int], None] | None = None) -> Summary:
    """Complete every input and write one output each (see the module docstring).

    ``out`` None writes each result where :func:`default_output` says. Each output is the
    completion followed by the input's measured surface
    (:func:`~scarp.inference.batch.written_points`); ``observed=False`` writes the completion alone.
    ``viewpoint`` (``auto``, ``none`` or ``(x, y, z)``, see :func:`viewpoint_of`) says
    where the camera was, so that completion points in space it saw to be empty are dropped.
    ``among`` narrows ``auto`` to those categories. A completion whose
    :attr:`~scarp.inference.completer.Completion.confidence` is below ``min_confidence`` is written
    as the input cloud unchanged; every one below it or below
    :data:`~scarp.inference.batch.LOW_CONFIDENCE` gets a note in the summary.
    ``workers`` threads read the files of each batch in parallel. ``jobs``
    processes complete batches side by side (0: one per core; a single batch,
    stdin and stdout stay in this process). ``ray`` (``local``, ``auto`` or
    ``ray://host:port``) runs the completions on Ray instead
    (:mod:`scarp.inference.ray_batch`).
    """
    from scarp.io import format_of

    check_among(category, weights, among)
    if not 0.0 <= min_confidence <= 1.0:
        raise ScarpError(f"--min-confidence must lie in [0, 1], not {min_confidence}")
    if skip_existing and overwrite:
        raise ScarpError("--skip-existing and --overwrite contradict each other; choose one")
    if workers < 1:
        raise ScarpError(f"--workers must be at least 1, not {workers}")
    if jobs < 0:
        raise ScarpError(f"--jobs must be 0 (one per core) or more, not {jobs}")
    items = expand_inputs(inputs, glob=glob)
    if sum(item.source == "-" for item in items) > 1:
        raise ScarpError("'-' (stdin) can be given once")
    to_folder = out is not None and (len(items) > 1 or any(Path(i).is_dir() for i in inputs) or Path(out).is_dir())
    if to_folder and out == "-":
        raise ScarpError("-o - (stdout) takes one input; give a folder for several")
    if out is not None and out != "-" and not to_folder:
        format_of(out, format)
    if out is None and len(items) > 1 and any(item.source == "-" for item in items):
        raise ScarpError("stdin goes to stdout, which takes one input; give -o FOLDER for several")
    if ray and (out == "-" or any(item.source == "-" for item in items)):
        raise ScarpError("--ray reads and writes files on the cluster's nodes: stdin and stdout cannot take part")

    def target(item: Item) -> str:
        if out is None:
            return default_output(item, "completed", format)
        if not to_folder:
            return out
        return str(Path(out) / item.relative.with_suffix(output_suffix(item, format)))

    summary = Summary()
    pending = []
    for item in items:
        path = target(item)
        if path != "-" and Path(path).exists() and not overwrite:
            if skip_existing:
                summary.skipped += 1
                continue
            summary.failures.append((item.source, f"{path} exists; pass --overwrite or --skip-existing"))
            continue
        pending.append(item)
    if ray:
        from scarp.inference.ray_batch import complete_on_ray

        complete_on_ray(address=ray, items=pending, target=target, summary=summary, progress=progress,
                        category=category, weights=weights, refine=refine, clean=clean, format=format,
                        sample=sample, observed=observed, pose_json=pose_json, viewpoint=viewpoint,
                        among=among, min_confidence=min_confidence)
        return summary
    batches = list(_batches(pending))
    jobs = min(jobs or _cores(), len(batches))
    options = dict(category=category, weights=weights, refine=refine, clean=clean,
                   among=tuple(among) if among is not None else None)
    writing = dict(format=format, sample=sample, observed=observed, pose_json=pose_json,
                   workers=workers, viewpoint=viewpoint, min_confidence=min_confidence)
    if jobs > 1 and out != "-" and not any(item.source == "-" for item in pending):
        _complete_in_processes(batches, jobs, summary, options=options, writing=writing, target=target,
                               progress=progress)
        return summary
    models = completers(**options)
    for batch in batches:
        complete_batch(batch, models, summary, target=target, **writing)
        if progress:
            progress(len(batch))
    return summary


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _complete_in_processes(batches: list[list[Item]], jobs: int, summary: Summary, *, options: dict, writing: dict,
                           target: Callable, progress: Callable[[int], None] | None) -> None:
    """Complete ``batches`` in ``jobs`` processes, each with its own models and a share of the cores.

    Much of a file's cost (cleaning, sampling, ICP) runs in one thread, so processes use the
    cores where one process with a multi-threaded network would leave them idle.
    """
    import multiprocessing
    import sys

    # fork starts a worker in milliseconds, but forking a process whose torch has run its OpenMP
    # threads can hang the children; spawn imports scarp again instead.
    fork = "fork" in multiprocessing.get_all_start_methods() and "torch" not in sys.modules
    context = multiprocessing.get_context("fork" if fork else "spawn")
    tasks = [(batch, [target(item) for item in batch], options, writing) for batch in batches]
    with context.Pool(jobs, initializer=_start_worker, initargs=(max(1, _cores() // jobs),)) as pool:
        for part in pool.imap_unordered(_worker_batch, tasks):
            summary.done += part.done
            summary.failures += part.failures
            summary.written += part.written
            summary.notes += part.notes
            if progress:
                progress(part.done + len(part.failures))
        # Done: let the workers end by themselves; leaving the block would terminate them.
        pool.close()
        pool.join()


_worker_models: dict = {}


def _start_worker(threads: int) -> None:
    import signal

    # The numpy networks need no torch; a model that does imports it later, with this share of threads.
    os.environ["OMP_NUM_THREADS"] = str(threads)
    # The pool ends its workers with SIGTERM after a Ctrl-C: let a file being written clean up.
    signal.signal(signal.SIGTERM, _interrupt)


_busy = False
_stopping = False


def _interrupt(signum, frame) -> None:
    global _stopping
    # Between batches a worker has nothing to clean up; in one, unwinding removes what it was writing.
    if not _busy:
        os._exit(130)
    _stopping = True
    raise KeyboardInterrupt


def _worker_batch(task: tuple) -> Summary:
    global _busy
    batch, paths, options, writing = task
    key = tuple(sorted(options.items()))
    targets = {item.source: path for item, path in zip(batch, paths)}
    summary = Summary()
    _busy = True
    try:
        if key not in _worker_models:
            _worker_models[key] = completers(**options)
        complete_batch(batch, _worker_models[key], summary, target=lambda item: targets[item.source], **writing)
    except KeyboardInterrupt:
        # Interrupted, and what it was writing is gone: the main process reports it, once.
        os._exit(130)
    finally:
        _busy = False
        # Code that swallows exceptions (a __del__, a C callback) can lose the interrupt; a worker
        # told to stop must still never wait for more work, as the pool holds the task queue's lock
        # and waits for it to end.
        if _stopping:
            os._exit(130)
    return summary


def pose_files(*, inputs: Sequence[str], category: str = "auto", weights: str | None = None, glob: str = "*",
               format: str | None = None, sample: int | None = None, refine: bool = True, clean: bool = True,
               ray: str | None = None, viewpoint: str | tuple = "auto", among: Sequence[str] | None = None,
               summary: Summary | None = None,
               progress: Callable[[int], None] | None = None) -> Iterator[dict]:
    """The pose record of every input that succeeds; failures go to ``summary``. ``ray`` and
    ``viewpoint`` as in :func:`complete_files` (on Ray, records come in the order they finish)."""
    check_among(category, weights, among)
    summary = summary if summary is not None else Summary()
    items = expand_inputs(inputs, glob=glob)
    if ray:
        if any(item.source == "-" for item in items):
            raise ScarpError("--ray reads files on the cluster's nodes: stdin cannot take part")
        from scarp.inference.ray_batch import pose_on_ray

        yield from pose_on_ray(address=ray, items=items, summary=summary, progress=progress, category=category,
                               weights=weights, refine=refine, clean=clean, format=format, sample=sample,
                               viewpoint=viewpoint, among=among)
        return
    models = completers(category=category, weights=weights, refine=refine, clean=clean, among=among)
    for batch in _batches(items):
        for item, cloud in load_batch(batch, format, sample, summary):
            try:
                completion = best_completions(models, [cloud.points], [viewpoint_of(viewpoint, cloud)])[0]
            except ScarpError as error:
                summary.failures.append((item.source, str(error)))
                continue
            summary.done += 1
            note = low_confidence_note(item.source, completion)
            if note:
                summary.notes.append(note)
            yield pose_record(item.source, completion)
        if progress:
            progress(len(batch))


def canonicalize_file(*, input: str, out: str | None = None, category: str = "auto", weights: str | None = None,
                      completed: bool = False, format: str | None = None, sample: int | None = None,
                      refine: bool = True, clean: bool = True, overwrite: bool = False,
                      viewpoint: str | tuple = "auto") -> dict:
    """Map the observed points to the canonical frame, ``q = (x − t) R / s``; with ``completed``
    also write the canonical completion to ``<out stem>_completed<suffix>``. ``out`` None writes
    ``<input>.canonical<suffix>`` beside the input, or stdout for ``-``. The record's ``out`` says where."""
    from scarp.geometry import invert_pose
    from scarp.io import format_of, write_points

    item = Item(input, Path("stdin" if input == "-" else Path(input).name))
    out = out if out is not None else default_output(item, "canonical", format)
    if out != "-" and Path(out).exists() and not overwrite:
        raise ScarpError(f"{out} exists; pass --overwrite to replace it")
    fmt = format_of(out, format)
    read = read_item(item, format, sample)
    cloud = read.points
    models = completers(category=category, weights=weights, refine=refine, clean=clean)
    completion = best_completions(models, [cloud], [viewpoint_of(viewpoint, read)])[0]
    write_points(out, invert_pose(cloud, completion.rotation, completion.translation, completion.scale), format=format)
    if completed:
        if out == "-":
            raise ScarpError("--completed writes a second file, so -o cannot be '-'")
        path = Path(out)
        write_points(path.with_name(f"{path.stem}_completed{path.suffix}"), completion.canonical, format=fmt.name)
    return dict(pose_record(input, completion), out=out)
