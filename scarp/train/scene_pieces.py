"""Classifier training data cut from generated tabletop scenes, as ``scarp complete --scene`` cuts them."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, replace
from pathlib import Path
from typing import Callable

import numpy as np

from scarp.data.scene import SceneConfig, make_scene
from scarp.inference.completer import prepare_input
from scarp.io.atomic import atomic_write
from scarp.scene.segment import segment_scene
from scarp.train.loop import input_cache_name


def write_scene_pieces(*, out: str | os.PathLike, scenes: dict[str, int], seed: int = 0,
                       config: SceneConfig = SceneConfig(), input_points: int = 256,
                       library: dict[str, list[tuple[np.ndarray, np.ndarray, str]]] | None = None,
                       progress: Callable[[int], None] | None = None) -> dict[str, int]:
    """Training data for the classifier from scenes: the network input of every piece that
    :func:`~scarp.scene.segment.segment_scene` finds, and of every object's pieces together, with
    the category of the object it mostly shows.

    ``scenes`` gives the number of scenes per split, each drawn from that split's shapes, or from
    the meshes of ``library`` (:func:`~scarp.data.scene.load_library`) whatever the split. Writes
    ``out/<category>/meta.json`` and, in ``out/<category>/<split>/``, the cache
    :func:`scarp.train.loop.cached_network_inputs` reads (:func:`~scarp.train.loop.input_cache_name`),
    so that ``scarp train-classifier`` takes the folders beside the datasets of ``scarp data synth``.

    Returns:
        the number of pieces per category.
    """
    inputs: dict[tuple[str, str], list[np.ndarray]] = {}
    for split, count in scenes.items():
        split_config = replace(config, split=split).check()
        for k in range(count):
            scene = make_scene(int(np.random.SeedSequence([seed, k, 17]).generate_state(1)[0]), split_config, library)
            pieces = segment_scene(scene.points).objects
            owner = [int(np.bincount(scene.labels[p] + 1).argmax()) - 1 for p in pieces]
            groups = [p for p, o in zip(pieces, owner) if o >= 0]
            labels = [o for o in owner if o >= 0]
            for o in set(labels):
                mine = [p for p, label in zip(groups, labels) if label == o]
                if len(mine) > 1:
                    groups.append(np.concatenate(mine))
                    labels.append(o)
            for indices, label in zip(groups, labels):
                prepared = prepare_input(scene.points[indices], size=input_points)
                points = prepared.local.astype(np.float64) * prepared.extent + prepared.centre
                inputs.setdefault((scene.objects[label]["category"], split), []).append(points.astype(np.float32))
            if progress:
                progress(1)
    counts: dict[str, int] = {}
    for (name, split), views in sorted(inputs.items()):
        folder = Path(out) / name / split
        folder.mkdir(parents=True, exist_ok=True)
        stacked = np.stack(views)
        atomic_write(folder / input_cache_name(input_points), lambda stream: np.save(stream, stacked))
        counts[name] = counts.get(name, 0) + len(views)
    for name in counts:
        meta = dict(kind="scene-pieces", category=name, seed=seed, counts={
            split: len(inputs.get((name, split), [])) for split in scenes},
            recipe=dict(scenes=scenes, seed=seed, config=asdict(config), input_points=input_points,
                        library={c: [m[2] for m in meshes] for c, meshes in library.items()} if library else None))
        (Path(out) / name / "meta.json").write_text(json.dumps(meta, indent=2))
    return counts
