"""Metrics between files and between folders of files: what ``scarp cd``,
``scarp emd`` and ``scarp metrics`` run."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from scarp.errors import ScarpError
from scarp.io import FORMATS, read_points
from scarp.metrics.chamfer import chamfer_distance
from scarp.metrics.emd import earth_movers_distance
from scarp.metrics.report import DEFINITIONS, EMD_MODES, pair_metrics

METRIC_KEYS = ("cd_l2", "cd_l1", "dcd", "emd", "fscore", "hausdorff")


def _load_pair(a: str, b: str, *, format: str | None, sample: int | None, seed: int) -> tuple[np.ndarray, np.ndarray]:
    if a == "-" and b == "-":
        raise ScarpError("only one of the two inputs can be '-' (stdin)")
    x = read_points(a, format=format if a == "-" else None, sample=sample, seed=seed, min_points=2).points
    y = read_points(b, format=format if b == "-" else None, sample=sample, seed=seed, min_points=2).points
    return x, y


def chamfer_files(*, a: str, b: str, l1: bool = False, one_sided: bool = False, scale: float = 1.0,
                  format: str | None = None, sample: int | None = None, seed: int = 0, workers: int = -1) -> dict:
    """Chamfer distance between two files.

    Returns:
        ``{"cd", "definition", "scale", "a", "b", "n_a", "n_b"}``; ``cd`` is
        the distance multiplied by ``scale``.
    """
    if not np.isfinite(scale) or scale <= 0:
        raise ScarpError(f"--scale must be a positive number, not {scale}")
    x, y = _load_pair(a, b, format=format, sample=sample, seed=seed)
    value = chamfer_distance(x, y, norm=1 if l1 else 2, one_sided=one_sided, workers=workers)
    key = ("cd_l1" if l1 else "cd_l2") + ("_one_sided" if one_sided else "")
    definition = DEFINITIONS[key] + (f", times {scale:g}" if scale != 1 else "")
    return {"cd": value * scale, "definition": definition, "scale": scale, "a": a, "b": b,
            "n_a": len(x), "n_b": len(y)}


def emd_files(*, a: str, b: str, approximate: bool = False, format: str | None = None, sample: int | None = None,
              seed: int = 0) -> dict:
    """Earth Mover's distance between two files of equal point count.

    Returns:
        ``{"emd", "exact", "lower", "upper", "definition", "a", "b", "n"}``.
    """
    x, y = _load_pair(a, b, format=format, sample=sample, seed=seed)
    if len(x) != len(y):
        raise ScarpError(f"{a} has {len(x)} points and {b} has {len(y)}; exact EMD needs equal sizes "
                         "(resample one, or use `scarp cd`)")
    result = earth_movers_distance(x, y, approximate=approximate)
    definition = DEFINITIONS["emd_approx" if approximate else "emd"].format(leaf=1024)
    return {"emd": result.value, "exact": result.exact, "lower": result.lower, "upper": result.upper,
            "definition": definition, "a": a, "b": b, "n": len(x)}


def metrics_files(*, a: str, b: str, alpha: float = 1000.0, n_lambda: float = 1.0, threshold: float = 0.01,
                  emd: str = "auto", format: str | None = None, sample: int | None = None, seed: int = 0,
                  workers: int = -1) -> dict:
    """Every metric between two files; see :func:`scarp.metrics.pair_metrics`."""
    if emd not in EMD_MODES:
        raise ScarpError(f"emd must be one of {', '.join(EMD_MODES)}, not {emd!r}")
    x, y = _load_pair(a, b, format=format, sample=sample, seed=seed)
    return pair_metrics(x, y, alpha=alpha, n_lambda=n_lambda, threshold=threshold, emd=emd, workers=workers)


@dataclass(frozen=True)
class Pairing:
    """Files of two folders matched by relative path, extension ignored.

    Attributes:
        pairs: (key, file in A, file in B), sorted by key.
        only_a: keys found only in folder A.
        only_b: keys found only in folder B.
    """

    pairs: list[tuple[str, Path, Path]]
    only_a: list[str]
    only_b: list[str]


def match_folders(dir_a: str | os.PathLike, dir_b: str | os.PathLike) -> Pairing:
    """Match the readable files of two folders by relative path without extension."""
    index_a, index_b = _index(Path(dir_a)), _index(Path(dir_b))
    keys = sorted(set(index_a) & set(index_b))
    return Pairing([(k, index_a[k], index_b[k]) for k in keys], sorted(set(index_a) - set(index_b)),
                   sorted(set(index_b) - set(index_a)))


def _index(folder: Path) -> dict[str, Path]:
    if not folder.is_dir():
        raise ScarpError(f"{folder}: is not a folder; --pairs compares two folders")
    index: dict[str, Path] = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.suffix.lower().lstrip(".") in FORMATS:
            key = path.relative_to(folder).with_suffix("").as_posix()
            if key in index:
                raise ScarpError(f"{folder}: both {index[key].name} and {path.name} match '{key}'; keep one")
            index[key] = path
    return index


def pair_rows(pairing: Pairing, **options) -> Iterator[dict]:
    """One row per pair: ``pair``, the metric keys, and ``error`` (None or the message).

    Args:
        pairing: from :func:`match_folders`.
        options: keyword arguments of :func:`metrics_files` other than ``a``, ``b``.
    """
    for key, path_a, path_b in pairing.pairs:
        row = {"pair": key}
        try:
            values = metrics_files(a=str(path_a), b=str(path_b), **options)
            row.update({k: values[k] for k in METRIC_KEYS}, error=None)
        except ScarpError as error:
            row.update(dict.fromkeys(METRIC_KEYS), error=str(error))
        yield row


def mean_row(rows: list[dict]) -> dict:
    """The mean of each metric over the rows that have it."""
    mean = {"pair": "mean"}
    for key in METRIC_KEYS:
        values = [row[key] for row in rows if row.get(key) is not None]
        mean[key] = float(np.mean(values)) if values else None
    mean["error"] = None
    return mean
