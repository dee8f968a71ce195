"""Dataset records: sharded ``.npz`` files that numpy alone can read.

A dataset folder holds ``meta.json`` and ``<split>/shard-NNNNN.npz`` for the
splits ``train``, ``val`` and ``test``. Each shard stacks B samples:

==================  ====================  =========================================
key                 shape, dtype          meaning
==================  ====================  =========================================
``partial``         (B, P, 3) float32     observed partial points
``full``            (B, F, 3) float32     full surface points, canonical frame
``full_observed``   (B, F, 3) float32     ``s * full @ R.T + t``
``rotation``        (B, 3, 3) float64     R
``translation``     (B, 3) float64        t
``scale``           (B,) float64          s
``shape_seed``      (B,) int64            seed of the generated shape
``view_seed``       (B,) int64            seed of the view
``params``          (B,) str              JSON of the generator parameters
``category``        (B,) str              category key
==================  ====================  =========================================

Shards are written with fixed zip timestamps, so equal seeds give equal bytes.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path
from typing import Iterator

import numpy as np

from scarp.errors import ScarpError
from scarp.io.atomic import atomic_write

SPLITS = ("train", "val", "test")
KEYS = ("partial", "full", "full_observed", "rotation", "translation", "scale", "shape_seed", "view_seed",
        "params", "category")


def write_shard(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """Write one shard atomically, byte-for-byte reproducibly.

    Args:
        path: ``.npz`` file.
        arrays: the :data:`KEYS`, each with leading dimension B.
    """
    missing = set(KEYS) - set(arrays)
    if missing:
        raise ScarpError(f"shard is missing {sorted(missing)}")

    def write(stream):
        with zipfile.ZipFile(stream, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for key in KEYS:
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, np.ascontiguousarray(arrays[key]), allow_pickle=False)
                info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                archive.writestr(info, buffer.getvalue())

    atomic_write(path, write)


def read_shard(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a shard into a dict of arrays (no pickle)."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            return {key: archive[key] for key in archive.files}
    except (OSError, ValueError, zipfile.BadZipFile) as error:
        raise ScarpError(f"{path}: not a scarp shard ({error})") from None


def read_meta(folder: str | os.PathLike) -> dict:
    """The ``meta.json`` of a dataset folder."""
    path = Path(folder) / "meta.json"
    if not path.is_file():
        raise ScarpError(f"{folder}: no meta.json; is this a dataset made by `scarp data synth`?")
    return json.loads(path.read_text())


def iter_shards(folder: str | os.PathLike, split: str) -> Iterator[dict[str, np.ndarray]]:
    """Every shard of one split of a dataset folder, in order."""
    if split not in SPLITS:
        raise ScarpError(f"split must be one of {', '.join(SPLITS)}, not {split!r}")
    for path in sorted((Path(folder) / split).glob("shard-*.npz")):
        yield read_shard(path)


def has_split(folder: str | os.PathLike, split: str) -> bool:
    """Whether a dataset folder holds shards of ``split``."""
    return any((Path(folder) / split).glob("shard-*.npz"))


def load_split(folder: str | os.PathLike, split: str) -> dict[str, np.ndarray]:
    """All shards of a split concatenated into one dict of arrays."""
    shards = list(iter_shards(folder, split))
    if not shards:
        raise ScarpError(f"{folder}: split '{split}' holds no shards")
    return {key: np.concatenate([s[key] for s in shards]) for key in shards[0]}
