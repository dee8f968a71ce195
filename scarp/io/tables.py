"""Result tables (one dict per row) written as CSV or JSON Lines, atomically."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Sequence

from scarp.errors import ScarpError
from scarp.io.atomic import atomic_write

TABLE_FORMATS = ("csv", "jsonl")


def write_table(path: str | os.PathLike, rows: Sequence[dict]) -> None:
    """Write rows to ``.csv`` (header from the union of keys) or ``.jsonl``.

    Args:
        path: output file; its extension picks the format.
        rows: one dict per row; None becomes an empty CSV cell / JSON null.
    """
    kind = Path(path).suffix.lower().lstrip(".")
    if kind not in TABLE_FORMATS:
        raise ScarpError(f"{path}: results are written as .csv or .jsonl, not '.{kind}'")
    text = io.StringIO()
    if kind == "jsonl":
        for row in rows:
            text.write(json.dumps(row) + "\n")
    else:
        fields = list(dict.fromkeys(key for row in rows for key in row))
        writer = csv.DictWriter(text, fieldnames=fields, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    atomic_write(path, lambda stream: stream.write(text.getvalue().encode("utf-8")))
