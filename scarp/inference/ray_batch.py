"""Completion and pose over many files on a Ray cluster (``--ray``), for archives that outgrow one machine.

Ray Data carries the list of inputs in blocks to a pool of actors, one
:class:`~scarp.inference.completer.Completer` set per actor, so each model
loads once per actor, not once per file. Each actor reads its files, runs
the same code as the local path (the same names, the mirrored tree, atomic
writes) and returns what it wrote and what failed; a crashed actor is
restarted by Ray and its block retried. Ray is an optional extra:
``pip install 'scarp[ray]'``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

from scarp.cluster import start_ray
from scarp.errors import ScarpError

BLOCK = 32


def _workers(ray) -> int:
    return max(1, int(ray.available_resources().get("CPU", 1)))


class _CompleteActor:
    """Holds the models; completes and writes the files of each block it is given."""

    def __init__(self, *, category, weights, refine, clean, format, sample, observed, pose_json, viewpoint,
                 among, min_confidence=0.0):
        from scarp.inference.batch import completers

        self.models = completers(category=category, weights=weights, refine=refine, clean=clean, among=among)
        self.options = dict(format=format, sample=sample, observed=observed, pose_json=pose_json,
                            viewpoint=viewpoint, min_confidence=min_confidence)

    def __call__(self, block: dict) -> dict:
        import numpy as np

        from scarp.inference.batch import Item, Summary, complete_batch

        items = [Item(str(s), Path(str(r)), None if not f else str(f))
                 for s, r, f in zip(block["source"], block["relative"], block["folder"])]
        targets = dict(zip((str(s) for s in block["source"]), (str(t) for t in block["target"])))
        summary = Summary()
        complete_batch(items, self.models, summary, target=lambda item: targets[item.source], **self.options)
        failed = dict(summary.failures)
        # Each note starts with its file's name: it goes back with that file.
        notes = {i.source: "\n".join(n for n in summary.notes if n.startswith(f"{i.source}: ")) for i in items}
        return {"source": np.array([i.source for i in items]),
                "message": np.array([failed.get(i.source, "") for i in items]),
                "note": np.array([notes[i.source] for i in items])}


class _PoseActor:
    """Holds the models; returns the pose record of each file of a block, as JSON."""

    def __init__(self, *, category, weights, refine, clean, format, sample, viewpoint, among):
        from scarp.inference.batch import completers

        self.models = completers(category=category, weights=weights, refine=refine, clean=clean, among=among)
        self.format, self.sample, self.viewpoint = format, sample, viewpoint

    def __call__(self, block: dict) -> dict:
        import json

        import numpy as np

        from scarp.inference.batch import (Item, best_completions, low_confidence_note, pose_record, read_item,
                                           viewpoint_of)

        records, messages, notes = [], [], []
        for source in (str(s) for s in block["source"]):
            try:
                cloud = read_item(Item(source, Path(source).name), self.format, self.sample)
                completion = best_completions(self.models, [cloud.points], [viewpoint_of(self.viewpoint, cloud)])[0]
                records.append(json.dumps(pose_record(source, completion)))
                messages.append("")
                notes.append(low_confidence_note(source, completion) or "")
            except ScarpError as error:
                records.append("")
                messages.append(str(error))
                notes.append("")
        return {"source": np.array(list(block["source"])), "record": np.array(records),
                "message": np.array(messages), "note": np.array(notes)}


def _dataset(ray, rows: list[dict], actor, options: dict):
    return ray.data.from_items(rows, override_num_blocks=max(1, -(-len(rows) // BLOCK))).map_batches(
        actor, batch_size=BLOCK, batch_format="numpy", fn_constructor_kwargs=options,
        concurrency=(1, _workers(ray)), num_cpus=1, max_restarts=3, max_task_retries=3)


def complete_on_ray(*, address: str, items: Sequence, target: Callable, summary, progress=None, **options) -> None:
    """Complete ``items`` (:class:`~scarp.inference.batch.Item`) on Ray, writing each to ``target(item)``;
    counts, failures and notes go to ``summary`` as on the local path."""
    ray = start_ray(address)
    rows = [dict(source=i.source, relative=str(i.relative), folder=i.folder or "", target=target(i)) for i in items]
    if not rows:
        return
    targets = {row["source"]: row["target"] for row in rows}
    for block in _dataset(ray, rows, _CompleteActor, options).iter_batches(batch_size=None, batch_format="numpy"):
        for source, message, note in zip(block["source"], block["message"], block["note"]):
            if note:
                summary.notes += str(note).split("\n")
            if message:
                summary.failures.append((str(source), str(message)))
            else:
                summary.done += 1
                summary.written.append(targets[str(source)])
        if progress:
            progress(len(block["source"]))


def pose_on_ray(*, address: str, items: Sequence, summary, progress=None, **options):
    """The pose records of ``items`` computed on Ray, in the order they finish; failures and notes go to
    ``summary``."""
    import json

    ray = start_ray(address)
    rows = [dict(source=i.source) for i in items]
    if not rows:
        return
    for block in _dataset(ray, rows, _PoseActor, options).iter_batches(batch_size=None, batch_format="numpy"):
        for source, record, message, note in zip(block["source"], block["record"], block["message"], block["note"]):
            if note:
                summary.notes.append(str(note))
            if message:
                summary.failures.append((str(source), str(message)))
            else:
                summary.done += 1
                yield json.loads(str(record))
        if progress:
            progress(len(block["source"]))
