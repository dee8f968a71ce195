"""Rebuild runs/eval/nine/*.json, the input of docs/figures/nine_tables.py, from the shipped cards.

    python docs/scripts/tables_from_cards.py [runs/eval/new]
    python docs/figures/nine_tables.py

Each card keeps the evaluations it was exported with: SCARP, (c) and (a) on the generated test split
and on the real views. Runs scored again since (``scarp eval --model runs/<c> ...`` without
``--multistage``, written to ``runs/eval/new/<name>.json``) replace SCARP's and (a)'s figures and keep
the card's (c), which is only taken when (a)'s CD, computed again, is the card's: the same views.
Three things are in no card, and are taken from the tables in docs/results.md as they stand: baseline
(b), mug's row of Table I (its card holds a 300-record evaluation of other views; mug's 150-record
run and its (c) run are gone) and mug's rows of real views (its card holds those of other views).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

CATEGORIES = ("bowl", "bottle", "can", "mug", "basket", "plane", "car", "chair", "watercraft")
POSE = (("emd_x1e2", "scarp"), ("rotation_deg_median", "scarp"), ("rotation_deg_median", "scarp+icp"),
        ("rotation_deg", "scarp"), ("rotation_deg", "scarp+icp"), ("translation_median", "scarp"),
        ("translation_median", "scarp+icp"))


def _rows(markdown: str, heading: str) -> dict[str, list[float | None]]:
    section = markdown.split(heading, 1)[1].split("\n### ", 1)[0]
    rows = {}
    for line in section.splitlines():
        match = re.match(r"\| (\w+)(?: \(\d+\))? \| (.*) \|$", line)
        if match and match.group(1) in CATEGORIES:
            rows[match.group(1)] = [None if c.strip() == "—" else float(c) for c in match.group(2).split(" | ")]
    return rows


def _from_table(cd: list, pose: list) -> dict:
    """A run of 150 records from its Table I cells (SCARP, SCARP + ICP, (c), (c) + ICP, (b), (b) + ICP, (a))."""
    run = {"samples": 150}
    for key, value in zip(("scarp", "scarp+icp", "multistage", "multistage+icp", "naive", "naive+icp", "partial"), cd):
        if value is not None:
            run[key] = {"cd_x1e3": value}
    for (key, method), value in zip(POSE, pose):
        run[method][key] = value
    return run


def _real_rows(markdown: str) -> dict[str, dict]:
    """Runs from the rows of the real-object table: SCARP + ICP, (c) + ICP, (a), ratio, EMD, z-axis."""
    section = markdown.split("### Real objects, CD", 1)[1].split("\n### ", 1)[0]
    runs = {}
    for line in section.splitlines():
        match = re.match(r"\| (\w+) \((\d+)\) \| (\w+) \| (.*) \|$", line)
        if match and match.group(1) in CATEGORIES:
            scarp, multistage, partial, _, emd, z_axis = map(float, match.group(4).split(" | "))
            runs[f"real_{match.group(1)}_{match.group(3)}"] = {
                "samples": int(match.group(2)), "scarp": {"emd_x1e2": emd},
                "scarp+icp": {"cd_x1e3": scarp, "z_axis_deg_median": z_axis},
                "multistage+icp": {"cd_x1e3": multistage}, "partial": {"cd_x1e3": partial}}
    return runs


def main() -> None:
    new = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/eval/new")
    out = Path("runs/eval/nine")
    out.mkdir(parents=True, exist_ok=True)
    doc = Path("docs/results.md").read_text()
    cd, pose = _rows(doc, "### Table I: generated test split"), _rows(doc, "### Table I, continued")
    real = _real_rows(doc)
    for name in CATEGORIES:
        card = json.loads(Path(f"weights/{name}.json").read_text())
        runs = {}
        for run in card["evaluations"]:
            if run["data"] == f"data/{name}" and run["corrupt"] == "none" and run["samples"] == 150:
                runs[name] = run
            elif run["data"] == f"data/real/{name}":
                runs[f"real_{name}_{run['corrupt']}"] = run
        if name not in runs:
            runs[name] = _from_table(cd[name], pose[name])
        for corrupt in ("none", "outliers", "table"):
            key = f"real_{name}_{corrupt}"
            if key not in runs and key in real:
                runs[key] = real[key]
        for key in list(runs):
            path = new / f"{key}.json"
            if not path.is_file():
                continue
            fresh, old = json.loads(path.read_text()), runs[key]
            if abs(fresh["partial"]["cd_x1e3"] - old["partial"]["cd_x1e3"]) > 1e-9 * old["partial"]["cd_x1e3"]:
                raise SystemExit(f"{path}: (a) differs from the card's, so these are other views; not merged")
            runs[key] = dict(fresh, **{k: old[k] for k in ("multistage", "multistage+icp") if k in old})
        for key, run in runs.items():
            (out / f"{key}.json").write_text(json.dumps(run))
        if cd[name][4] is not None:
            (out / f"{name}_naive.json").write_text(json.dumps({"naive": {"cd_x1e3": cd[name][4]},
                                                                "naive+icp": {"cd_x1e3": cd[name][5]}}))
    print(f"wrote {len(list(out.glob('*.json')))} files to {out}")


if __name__ == "__main__":
    main()
