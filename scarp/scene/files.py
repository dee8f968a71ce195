"""Scenes on files: what ``scarp complete --scene`` and ``scarp pose --scene`` run.

One scene (a file or ``-``) fills the folder ``out`` itself; the scenes of a
folder input each fill ``out/<path of the scene without its suffix>/``. A
scene's folder holds ``object_NN<suffix>`` (each completion followed by the
observed points its network saw, at the training density, or with
``observed=False`` the completion alone; in the scene's frame and units),
``scene.json`` and, with ``merge``, ``scene_completed<suffix>``.
It is written whole into a temporary folder beside it, then renamed, so an
error leaves nothing half-written.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from scarp.errors import ScarpError
from scarp.inference.batch import Summary, pose_record
from scarp.inference.files import expand_inputs


def scene_models(*, category: str, weights: str | None, refine: bool = True):
    """The models of :func:`scarp.inference.batch.completers`; ``auto`` picks among the installed
    tabletop categories only, since a scene's objects stand on a table, with the scene classifier
    where it is installed."""
    from scarp.data.shapes import CATEGORIES
    from scarp.inference.batch import completers
    from scarp.inference.weights import SCENE_CLASSIFIER

    tabletop = [name for name, c in CATEGORIES.items() if c.kind == "tabletop"]
    return completers(category=category, weights=weights, refine=refine, clean=True, among=tabletop,
                      classifier=SCENE_CLASSIFIER)


def _notes(source: str, result, summary: Summary) -> None:
    from scarp.inference.batch import low_confidence_note

    if result.plane is None:
        summary.notes.append(f"{source}: no table found; its objects were split by clustering alone, "
                             "without the gravity prior")
    if not result.objects:
        summary.notes.append(f"{source}: no object found" + (" on the table" if result.plane is not None else ""))
    for k, found in enumerate(result.objects):
        note = low_confidence_note(f"{source} object {k}", found.completion)
        if note:
            summary.notes.append(note)


def scene_record(source: str, result, suffix: str) -> dict:
    """The content of ``scene.json`` for a :class:`~scarp.scene.complete.SceneResult`."""
    plane = None if result.plane is None else dict(normal=result.plane[:3].tolist(), offset=float(result.plane[3]))
    objects = []
    for k, found in enumerate(result.objects):
        c = found.completion
        objects.append(dict(id=k, category=c.category, probability=c.probability, score=c.score,
                            free_space=c.free_space, typicality=c.typicality, confidence=c.confidence,
                            points=f"object_{k:02d}{suffix}", observed_points=int(len(found.indices)),
                            rotation=c.rotation.tolist(), translation=c.translation.tolist(), scale=c.scale,
                            upright=found.upright))
    return dict(scene=source, plane=plane, objects=objects, dropped=result.dropped)


def _write_scene(folder: Path, points: np.ndarray, result, record: dict, *, suffix: str, format: str | None,
                 merge: bool, observed: bool, overwrite: bool) -> None:
    from scarp.io import write_points

    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())) and not overwrite:
        raise ScarpError(f"{folder} exists and is not empty; pass --overwrite to replace it")
    folder.parent.mkdir(parents=True, exist_ok=True)
    temporary = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.", suffix=".tmp"))
    try:
        for k, found in enumerate(result.objects):
            # As docs/scenes.md scores them: with the points the network saw, not all of its piece's.
            object_points = found.completion.with_observed if observed else found.completion.points
            write_points(temporary / f"object_{k:02d}{suffix}", object_points, format=format)
        if merge:
            everything = np.vstack([points] + [found.completion.points for found in result.objects])
            write_points(temporary / f"scene_completed{suffix}", everything, format=format)
        (temporary / "scene.json").write_text(json.dumps(record, indent=2) + "\n")
        old = None
        if folder.exists():
            old = folder.with_name(f".{folder.name}.old-{temporary.name}")
            folder.rename(old)
        temporary.rename(folder)
        if old is not None:
            shutil.rmtree(old) if old.is_dir() else old.unlink()
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise


def _scenes(items: Sequence, format: str | None, sample: int | None, summary: Summary, viewpoint: str | tuple):
    """(item, points, camera) of every scene of ``items`` (:func:`expand_inputs`) that reads, with
    the camera's position that ``viewpoint`` gives (:func:`~scarp.inference.batch.viewpoint_of`);
    failures go to ``summary``."""
    from scarp.inference.batch import viewpoint_of
    from scarp.io import read_points

    if sum(item.source == "-" for item in items) > 1:
        raise ScarpError("'-' (stdin) can be given once")
    for item in items:
        try:
            cloud = read_points(item.source, format=format if item.source == "-" else None, sample=sample)
        except ScarpError as error:
            summary.failures.append((item.source, str(error)))
            continue
        yield item, np.asarray(cloud.points, dtype=np.float64), viewpoint_of(viewpoint, cloud)


def complete_scenes(*, inputs: Sequence[str], out: str, category: str = "auto", weights: str | None = None,
                    merge: bool = False, observed: bool = True, format: str | None = None, glob: str = "*",
                    sample: int | None = None, refine: bool = True, gravity: bool = True, overwrite: bool = False,
                    viewpoint: str | tuple = "auto", progress: Callable[[int], None] | None = None) -> Summary:
    """Complete every object of every scene and write each scene's folder (see the module docstring);
    ``viewpoint`` (as ``scarp complete --viewpoint``) places the camera for the objects' ``free_space``."""
    from scarp.inference.files import output_suffix
    from scarp.io import format_of
    from scarp.scene.complete import complete_scene

    if out == "-":
        raise ScarpError("--scene writes a folder per scene (objects and scene.json); give -o FOLDER, not '-'")
    if format:
        format_of(f"x.{format}", format)
    items = expand_inputs(inputs, glob=glob)
    single = len(items) == 1 and not any(Path(i).is_dir() for i in inputs)
    models = scene_models(category=category, weights=weights, refine=refine)
    summary = Summary()
    for item, points, camera in _scenes(items, format, sample, summary, viewpoint):
        folder = Path(out) if single else Path(out) / item.relative.with_suffix("")
        suffix = output_suffix(item, format)
        try:
            result = complete_scene(points, models, gravity=gravity, viewpoint=camera)
            _notes(item.source, result, summary)
            record = scene_record(item.source, result, suffix)
            _write_scene(folder, points, result, record, suffix=suffix, format=format, merge=merge,
                         overwrite=overwrite, observed=observed)
        except ScarpError as error:
            summary.failures.append((item.source, str(error)))
        else:
            summary.done += 1
            summary.written.append(str(folder / "scene.json"))
        if progress:
            progress(1)
    return summary


def pose_scenes(*, inputs: Sequence[str], category: str = "auto", weights: str | None = None, glob: str = "*",
                format: str | None = None, sample: int | None = None, refine: bool = True, gravity: bool = True,
                viewpoint: str | tuple = "auto", summary: Summary | None = None) -> Iterator[dict]:
    """One pose record per object of every scene (``scarp pose --json`` fields plus ``id``,
    ``upright`` and ``plane``); failures go to ``summary``."""
    from scarp.scene.complete import complete_scene

    summary = summary if summary is not None else Summary()
    models = scene_models(category=category, weights=weights, refine=refine)
    for item, points, camera in _scenes(expand_inputs(inputs, glob=glob), format, sample, summary, viewpoint):
        try:
            result = complete_scene(points, models, gravity=gravity, viewpoint=camera)
        except ScarpError as error:
            summary.failures.append((item.source, str(error)))
            continue
        _notes(item.source, result, summary)
        summary.done += 1
        plane = None if result.plane is None else result.plane.tolist()
        for k, found in enumerate(result.objects):
            record = pose_record(item.source, found.completion)
            record.update(id=k, observed_points=int(len(found.indices)), input_points=len(points),
                          upright=found.upright, plane=plane)
            yield record


def grasp_scene_file(*, input: str, out: str | None = None, category: str = "auto", weights: str | None = None,
                     count: int = 30, metres_per_unit: float = 1.0, format: str | None = None,
                     overwrite: bool = False, seed: int = 0) -> dict:
    """``scarp grasp --scene --complete``: grasps proposed on each object's completion of a tabletop
    scene, kept where they clear the table and the other objects (:mod:`scarp.scene.grasp`), written
    as :func:`scarp.grasp.files.grasp_file` writes a scan's; each grasp has an ``object`` id, and
    ``objects`` lists the objects with their grasps kept and dropped."""
    from scarp.grasp.files import grasps_in_units, grasps_output, read_scan, write_grasps
    from scarp.scene.complete import complete_scene
    from scarp.scene.grasp import scene_grasps

    out = grasps_output(input, out, format=format, overwrite=overwrite, metres_per_unit=metres_per_unit)
    cloud = read_scan(input, format)
    result = complete_scene(cloud, scene_models(category=category, weights=weights))
    per_object = scene_grasps(cloud, result, metres_per_unit=metres_per_unit, count=count, seed=seed)
    grasps = [dict(g, object=o["id"]) for o in per_object for g in grasps_in_units(o["grasps"], metres_per_unit)]
    grasps.sort(key=lambda g: -g["score"])
    objects = [dict(id=o["id"], category=o["category"], grasps=len(o["grasps"]), dropped=o["dropped"])
               for o in per_object]
    plane = None if result.plane is None else result.plane.tolist()
    return write_grasps(out, dict(file=input, metres_per_unit=metres_per_unit, completed=True, category=None,
                                  scene=True, plane=plane, objects=objects, grasps=grasps))
