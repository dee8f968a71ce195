"""Print the Markdown tables of docs/results.md from the JSON files of `scarp eval --json`.

    python docs/figures/results_tables.py runs/eval/new_test.json [more.json ...]

Each file gives one table: a column per method, a row per metric (mean, and median where useful).
"""

from __future__ import annotations

import json
import sys

ROWS = [
    ("cd_x1e3", "", "CD × 10³, mean"), ("cd_x1e3", "_median", "CD × 10³, median"),
    ("fscore", "", "F-score@0.01, mean"), ("emd_x1e2", "", "EMD × 10² (canonical), mean"),
    ("z_axis_deg", "_median", "z-axis error (°), median"), ("rotation_deg", "_median", "rotation error (°), median"),
    ("rotation_deg", "", "rotation error (°), mean"), ("translation", "_median", "translation error (/ s), median"),
    ("scale", "_median", "scale error (relative), median"),
]
NAMES = {"scarp": "SCARP", "scarp+icp": "SCARP + ICP", "partial": "(a) partial", "naive": "(b) naive",
         "naive+icp": "(b) + ICP", "multistage": "(c) multi-stage", "multistage+icp": "(c) + ICP"}


def table(summary: dict) -> str:
    methods = [m for m in NAMES if m in summary]
    lines = [f"| {summary['samples']} records of {summary['data']}, corrupt {summary['corrupt']} | "
             + " | ".join(NAMES[m] for m in methods) + " |", "|---" * (len(methods) + 1) + "|"]
    for key, suffix, label in ROWS:
        cells = [summary[m].get(key + suffix) for m in methods]
        if all(c is None for c in cells):
            continue
        lines.append(f"| {label} | " + " | ".join("—" if c is None else f"{c:.3g}" for c in cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    for path in sys.argv[1:]:
        print(table(json.load(open(path))) + "\n")
