"""The tables of docs/results.md that come from the shipped cards (weights/*.json), as markdown.

    python docs/scripts/card_tables.py            # print them
    python docs/scripts/card_tables.py --write    # put them into docs/results.md
    python docs/scripts/card_tables.py --check    # exit 1 where docs/results.md differs from them

Each table sits in docs/results.md between ``<!-- cards:NAME -->`` and ``<!-- /cards -->``;
tests/test_docs.py fails when a card and the page disagree. The figures are those each card was
exported with (``scarp eval --refine --json``): its headline run, the first 150 records of its
category's generated test split, and its runs on real views (``data/real/<category>``, made by
docs/scripts/real_views.sh: 20 views of each mesh of ../shared/real_objects, in uniformly random
poses, clean, with 2 % outliers and on a table disc).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CATEGORIES = ("bowl", "bottle", "can", "mug", "basket", "plane", "car", "chair", "watercraft")


def _cell(value) -> str:
    return "—" if value is None else f"{value:.3g}"


def _cards(folder: Path) -> dict[str, dict]:
    return {name: json.loads((folder / f"{name}.json").read_text()) for name in CATEGORIES
            if (folder / f"{name}.json").is_file()}


def _mean(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def table_one(cards: dict[str, dict]) -> str:
    """Table I: each card's headline run; CD × 10³ (mean) and the pose errors."""
    columns = [("CD, SCARP", "scarp", "cd_x1e3"), ("CD, SCARP + ICP", "scarp+icp", "cd_x1e3"),
               ("CD, what `scarp complete` writes", "scarp+icp+obs", "cd_x1e3"),
               ("CD, (a) partial", "partial", "cd_x1e3"), ("EMD × 10²", "scarp", "emd_x1e2"),
               ("rotation (°), median, + ICP", "scarp+icp", "rotation_deg_median"),
               ("translation (/ s), median, + ICP", "scarp+icp", "translation_median")]
    lines = ["| category (records) | weights | " + " | ".join(c[0] for c in columns) + " |",
             "|---" * (len(columns) + 2) + "|"]
    rows = []
    for name, card in cards.items():
        run = card["evaluation"]
        cells = [run.get(method, {}).get(key) for _, method, key in columns]
        rows.append(cells)
        lines.append(f"| {name} ({run['samples']}) | `{card['sha256'][:8]}` | " + " | ".join(map(_cell, cells)) + " |")
    means = [_mean([row[k] for row in rows]) for k in range(len(columns))]
    lines.append("| **mean of the categories** | | " + " | ".join(map(_cell, means)) + " |")
    return "\n".join(lines)


def table_robustness(cards: dict[str, dict]) -> str:
    """What `scarp complete` writes over (a), on each card's real views: clean, outliers, table."""
    corrupts = ("none", "outliers", "table")
    lines = ["| category (views) | clean | 2 % outliers | table disc |", "|---|---|---|---|"]
    rows = []
    for name, card in cards.items():
        runs = {run["corrupt"]: run for run in card["evaluations"] if run["data"] == f"data/real/{name}"}
        if not runs:
            continue
        cells = [runs[c]["scarp+icp+obs"]["cd_x1e3"] / runs[c]["partial"]["cd_x1e3"] if c in runs else None
                 for c in corrupts]
        rows.append(cells)
        views = next(iter(runs.values()))["samples"]
        lines.append(f"| {name} ({views}) | " + " | ".join(map(_cell, cells)) + " |")
    means = [_mean([row[k] for row in rows]) for k in range(len(corrupts))]
    lines.append("| **mean of the categories** | " + " | ".join(map(_cell, means)) + " |")
    return "\n".join(lines)


TABLES = {"table-1": table_one, "robustness": table_robustness}


def tables(folder: Path = ROOT / "weights") -> dict[str, str]:
    """Every card table by its name in docs/results.md."""
    cards = _cards(folder)
    return {name: make(cards) for name, make in TABLES.items()}


def page_tables(text: str) -> dict[str, str]:
    """The card tables as they stand in a page."""
    return {m.group(1): m.group(2).strip() for m in re.finditer(r"<!-- cards:(\S+) -->\n(.*?)<!-- /cards -->",
                                                                  text, flags=re.S)}


def with_tables(text: str, made: dict[str, str]) -> str:
    """``text`` with each card table's block replaced by ``made``'s."""
    return re.sub(r"<!-- cards:(\S+) -->\n.*?<!-- /cards -->",
                  lambda m: f"<!-- cards:{m.group(1)} -->\n{made[m.group(1)]}\n<!-- /cards -->", text, flags=re.S)


def main() -> None:
    made = tables()
    page = ROOT / "docs" / "results.md"
    if "--write" in sys.argv[1:]:
        page.write_text(with_tables(page.read_text(), made))
        return
    if "--check" in sys.argv[1:]:
        on_page = page_tables(page.read_text())
        wrong = [name for name in made if on_page.get(name) != made[name]]
        if wrong:
            raise SystemExit(f"docs/results.md differs from the cards in: {', '.join(wrong)}")
        print("docs/results.md agrees with the cards")
        return
    for name, table in made.items():
        print(f"<!-- cards:{name} -->\n{table}\n<!-- /cards -->\n")


if __name__ == "__main__":
    main()
