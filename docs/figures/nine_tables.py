"""Print the nine-category tables of docs/results.md from the JSON of docs/scripts/eval_nine.sh.

    python docs/figures/nine_tables.py [runs/eval/nine]

Table I (generated test split): CD x 10^3 of every method, then SCARP's EMD and pose errors.
Real objects: CD x 10^3 of SCARP, (c) and (a) on clean views, with outliers and with a table.
"+ observed" is what ``scarp complete`` writes: the completion followed by the observed points.
Then the classifier's confusion matrices, where their JSON is there.
Averages are over the categories present, each category weighing the same.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

CATEGORIES = ("bowl", "bottle", "can", "mug", "basket", "plane", "car", "chair", "watercraft")
METHODS = (("scarp", "SCARP"), ("scarp+icp", "SCARP + ICP"), ("scarp+icp+obs", "SCARP + ICP + observed"),
           ("multistage", "(c)"), ("multistage+icp", "(c) + ICP"),
           ("naive", "(b)"), ("naive+icp", "(b) + ICP"), ("partial", "(a) partial"))
POSE = (("emd_x1e2", "", "EMD × 10²"), ("rotation_deg", "_median", "rotation (°), median"),
        ("rotation_deg", "", "rotation (°), mean"), ("translation", "_median", "translation (/ s), median"))


def _cell(value) -> str:
    return "—" if value is None else f"{value:.3g}"


def _mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def cd_table(runs: dict[str, dict], methods=METHODS) -> str:
    methods = [(key, label) for key, label in methods if any(key in run for run in runs.values())]
    lines = ["| category | " + " | ".join(label for _, label in methods) + " | SCARP+ICP / (c)+ICP |",
             "|---" * (len(methods) + 2) + "|"]
    rows = {name: [run.get(key, {}).get("cd_x1e3") for key, _ in methods] for name, run in runs.items()}
    for name, cells in rows.items():
        run = runs[name]
        ratio = _ratio(run, "multistage+icp")
        lines.append(f"| {name} ({run['samples']}) | " + " | ".join(map(_cell, cells)) + f" | {_cell(ratio)} |")
    averages = [_mean(cells[j] for cells in rows.values()) for j in range(len(methods))]
    average = dict(zip([key for key, _ in methods], averages))
    ratio = _ratio({k: {"cd_x1e3": v} for k, v in average.items()}, "multistage+icp")
    lines.append("| **average** | " + " | ".join(map(_cell, averages)) + f" | {_cell(ratio)} |")
    return "\n".join(lines)


def _ratio(run: dict, other: str) -> float | None:
    a, b = run.get("scarp+icp", {}).get("cd_x1e3"), run.get(other, {}).get("cd_x1e3")
    return a / b if a and b else None


def pose_table(runs: dict[str, dict]) -> str:
    # ICP moves the completion rigidly: the canonical shape, and so its EMD, stays.
    columns = [(method, key, suffix, f"{label}{' + ICP' if method.endswith('icp') else ''}")
               for key, suffix, label in POSE for method in ("scarp", "scarp+icp")
               if key != "emd_x1e2" or method == "scarp"]
    lines = ["| category | " + " | ".join(c[-1] for c in columns) + " |", "|---" * (len(columns) + 1) + "|"]
    rows = {name: [run[m].get(k + s) for m, k, s, _ in columns] for name, run in runs.items()}
    for name, cells in rows.items():
        lines.append(f"| {name} | " + " | ".join(map(_cell, cells)) + " |")
    lines.append("| **average** | " + " | ".join(_cell(_mean(c[j] for c in rows.values())) for j in range(len(columns))) + " |")
    return "\n".join(lines)


def real_table(folder: Path) -> str:
    # Real meshes keep their own front, so only SCARP's up axis has a truth to compare with.
    methods = ("scarp+icp", "scarp+icp+obs", "multistage+icp", "partial")
    lines = ["| category (views) | corrupt | SCARP + ICP | SCARP + ICP + observed | (c) + ICP | (a) partial "
             "| SCARP / (a) | SCARP + observed / (a) | SCARP EMD × 10² | SCARP + ICP z-axis (°), median |",
             "|---" * 10 + "|"]
    averages: dict[str, list] = {}
    for name in CATEGORIES:
        for corrupt in ("none", "outliers", "table"):
            path = folder / f"real_{name}_{corrupt}.json"
            if not path.is_file():
                continue
            run = json.loads(path.read_text())
            cells = [run.get(m, {}).get("cd_x1e3") for m in methods]
            ratios = [cells[k] / cells[3] if cells[k] and cells[3] else None for k in (0, 1)]
            row = [*cells, *ratios, run["scarp"].get("emd_x1e2"), run["scarp+icp"].get("z_axis_deg_median")]
            averages.setdefault(corrupt, []).append(row)
            lines.append(f"| {name} ({run['samples']}) | {corrupt} | " + " | ".join(map(_cell, row)) + " |")
    for corrupt, rows in averages.items():
        means = [_mean(row[j] for row in rows) for j in range(len(rows[0]))]
        lines.append(f"| **average** ({len(rows)} categories) | {corrupt} | " + " | ".join(map(_cell, means)) + " |")
    return "\n".join(lines)


def confusion_table(result: dict) -> str:
    """Rows: true category (views), columns: predicted; the diagonal in bold."""
    classes = result["classes"]
    lines = [f"| {result['split']} views | " + " | ".join(classes) + " | accuracy |", "|---" * (len(classes) + 2) + "|"]
    for name, row, count in zip(result["categories"], result["confusion"], result["counts"]):
        cells = [f"**{v}**" if c == name else str(v) for c, v in zip(classes, row)]
        lines.append(f"| {name} ({count}) | " + " | ".join(cells) + f" | {row[classes.index(name)] / count:.3f} |")
    balanced = _mean(row[classes.index(n)] / c for n, row, c in zip(result["categories"], result["confusion"], result["counts"]))
    lines.append(f"| **all** | " + " | ".join("" for _ in classes) + f" | {result['accuracy']:.4f} (per category {balanced:.4f}) |")
    return "\n".join(lines)


def main() -> None:
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/eval/nine")
    runs = {name: json.loads((folder / f"{name}.json").read_text()) for name in CATEGORIES
            if (folder / f"{name}.json").is_file()}
    for name, run in runs.items():
        # Baseline (b) was scored in a run of its own, on the same test views.
        naive = folder / f"{name}_naive.json"
        if naive.is_file():
            extra = json.loads(naive.read_text())
            run.update({k: extra[k] for k in ("naive", "naive+icp") if k in extra})
    print("CD × 10³ (mean), generated test split:\n")
    print(cd_table(runs) + "\n")
    print("SCARP's shape and pose errors:\n")
    print(pose_table(runs) + "\n")
    print("Real objects, CD × 10³ (mean):\n")
    print(real_table(folder))
    for name in ("classifier_test", "classifier_real", "classifier_pipeline"):
        if (folder / f"{name}.json").is_file():
            print(f"\n{name}:\n\n" + confusion_table(json.loads((folder / f"{name}.json").read_text())))


if __name__ == "__main__":
    main()
