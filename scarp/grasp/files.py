"""``scarp grasp``: grasps for a user's scan, written as JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from scarp.errors import ScarpError


def grasp_file(*, input: str, out: str | None = None, complete: bool = False, category: str = "auto",
               weights: str | None = None, count: int = 30, metres_per_unit: float = 1.0,
               up: tuple[float, float, float] | None = None, format: str | None = None,
               overwrite: bool = False, seed: int = 0) -> dict:
    """Propose grasps on a scan (or, with ``complete``, on its completion followed by the observed
    points, as ``scarp complete`` writes it and the grasp-error protocol scores it) and write them to
    ``out`` (default ``<input>.grasps.json``; ``-`` is stdout). A tabletop scene's grasps are
    :func:`scarp.scene.files.grasp_scene_file`'s.

    Poses and openings are written in the input's units and frame; ``metres_per_unit`` says how
    long a unit is (0.001 for millimetres), since the gripper is metric.

    Returns:
        the record written: ``file``, ``metres_per_unit``, ``completed``, ``category`` and ``grasps``
        (each ``matrix``, ``opening``, ``width``, ``score``, ``contacts``), plus ``out``.
    """
    from scarp.grasp.proposer import propose_grasps
    from scarp.inference.batch import best_completions, completers

    out = grasps_output(input, out, format=format, overwrite=overwrite, metres_per_unit=metres_per_unit)
    cloud = read_scan(input, format)
    record: dict = dict(file=input, metres_per_unit=metres_per_unit, completed=complete, category=None)
    if complete:
        completion = best_completions(completers(category=category, weights=weights), [cloud])[0]
        cloud = completion.with_observed
        record["category"] = completion.category
    record["grasps"] = grasps_in_units(propose_grasps(cloud * metres_per_unit, count=count, up=up, seed=seed),
                                       metres_per_unit)
    return write_grasps(out, record)


def grasps_output(input: str, out: str | None, *, format: str | None, overwrite: bool,
                  metres_per_unit: float) -> str:
    """Where the grasps of ``input`` go (``out``, or ``<input>.grasps.json``, or ``-`` for stdin),
    checked before any work: a positive unit, and no file replaced without ``overwrite``."""
    from scarp.inference.batch import Item
    from scarp.inference.files import default_output

    if not metres_per_unit > 0:
        raise ScarpError(f"--units must be a positive length in metres, not {metres_per_unit}")
    item = Item(input, Path("stdin" if input == "-" else Path(input).name))
    if out is None:
        out = "-" if input == "-" else str(Path(default_output(item, "grasps", format)).with_suffix(".json"))
    if out != "-" and Path(out).exists() and not overwrite:
        raise ScarpError(f"{out} exists; pass --overwrite to replace it")
    return out


def read_scan(input: str, format: str | None) -> np.ndarray:
    """(N, 3) float64 points of a file, or of stdin (``-``) in ``format``."""
    from scarp.io import read_points

    return read_points(input, format=format if input == "-" else None).points.astype(np.float64)


def write_grasps(out: str, record: dict) -> dict:
    """Write ``record`` as JSON to ``out`` (``-``: stdout), atomically; returns it with ``out``."""
    from scarp.io.atomic import atomic_write

    text = json.dumps(record, indent=2) + "\n"
    if out == "-":
        print(text, end="")
    else:
        atomic_write(out, lambda stream: stream.write(text.encode()))
    return dict(record, out=out)


def grasps_in_units(grasps, metres_per_unit: float) -> list[dict]:
    """The records of :class:`~scarp.grasp.proposer.Grasps` (metres) in the input's units."""
    records = grasps.to_records()
    for grasp in records:
        matrix = np.array(grasp["matrix"])
        matrix[:3, 3] /= metres_per_unit
        grasp["matrix"] = matrix.tolist()
        grasp["opening"] /= metres_per_unit
        grasp["width"] /= metres_per_unit
        grasp["contacts"] = (np.array(grasp["contacts"]) / metres_per_unit).tolist()
    return records


def read_grasps(path: str) -> tuple[list[np.ndarray], float]:
    """The grasp outlines of a ``scarp grasp`` JSON file, in its units: one (K, 3) array per grasp."""
    from scarp.grasp.gripper import gripper_outline

    try:
        record = json.loads(Path(path).read_text())
        metres = float(record["metres_per_unit"])
        outlines = []
        for grasp in record["grasps"]:
            matrix = np.array(grasp["matrix"], dtype=np.float64)
            matrix[:3, 3] *= metres
            outlines.append(gripper_outline(matrix, float(grasp["opening"]) * metres) / metres)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ScarpError(f"{path}: not a grasps file of `scarp grasp` ({error})") from None
    return outlines, metres
