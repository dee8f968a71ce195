"""Rebuild runs/eval/nine/*.json, the input of docs/figures/nine_tables.py, from the shipped cards.

    python docs/scripts/tables_from_cards.py [runs/eval/new]
    python docs/figures/nine_tables.py

Each card keeps the evaluations it was exported with: SCARP, (c) and (a) on the generated test split
and on the real views. Runs scored again since (``scarp eval --model runs/<c> ...`` without
``--multistage``, written to ``runs/eval/new/<name>.json``) replace SCARP's and (a)'s figures and keep
the card's (c), which is only taken when (a)'s CD, computed again, is the card's (to the three
digits of the doc's tables, for rows read from there): the same views.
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


TABLE_I = {"SCARP": "scarp", "SCARP + ICP": "scarp+icp", "SCARP + ICP + observed": "scarp+icp+obs",
           "(c)": "multistage", "(c) + ICP": "multistage+icp", "(b)": "naive", "(b) + ICP": "naive+icp",
           "(a) partial": "partial"}


def _rows(markdown: str, heading: str) -> dict[str, dict[str, float | None]]:
    """``{category: {column heading: value}}`` of the table under ``heading``."""
    section = markdown.split(heading, 1)[1].split("\n### ", 1)[0]
    lines = [line for line in section.splitlines() if line.startswith("| ")]
    header = [cell.strip() for cell in lines[0].strip("|").split("|")]
    rows = {}
    for line in lines[1:]:
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        name = cells[0].split(" ")[0]
        if name in CATEGORIES:
            key = name if header[1] != "corrupt" else f"real_{name}_{cells[1]}"
            rows[key] = {h: None if c == "—" else float(c) for h, c in zip(header, cells)
                         if not h.startswith("category") and h != "corrupt"} | {"samples": cells[0]}
    return rows


def _from_table(cd: dict, pose: dict) -> dict:
    """A run of 150 records from its cells in Table I and in its continuation."""
    run = {"samples": 150, "from_doc": True}
    for label, key in TABLE_I.items():
        if cd.get(label) is not None:
            run[key] = {"cd_x1e3": cd[label]}
    for (key, method), value in zip(POSE, [v for k, v in pose.items() if k != "samples"]):
        run[method][key] = value
    return run


def _real_rows(markdown: str) -> dict[str, dict]:
    """Runs from the rows of the real-object table: the CDs, SCARP's EMD and z-axis error."""
    runs = {}
    for key, cells in _rows(markdown, "### Real objects, CD").items():
        runs[key] = {"samples": int(re.search(r"\((\d+)\)", cells["samples"]).group(1)), "from_doc": True,
                     "scarp": {"emd_x1e2": cells["SCARP EMD × 10²"]},
                     "scarp+icp": {"cd_x1e3": cells["SCARP + ICP"],
                                   "z_axis_deg_median": cells["SCARP + ICP z-axis (°), median"]},
                     "multistage+icp": {"cd_x1e3": cells["(c) + ICP"]}, "partial": {"cd_x1e3": cells["(a) partial"]}}
        if cells.get("SCARP + ICP + observed") is not None:
            runs[key]["scarp+icp+obs"] = {"cd_x1e3": cells["SCARP + ICP + observed"]}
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
            a, b = fresh["partial"]["cd_x1e3"], old["partial"]["cd_x1e3"]
            # Rows read back from the doc's tables hold three significant digits.
            if (f"{a:.3g}" != f"{b:.3g}") if old.get("from_doc") else abs(a - b) > 1e-9 * b:
                raise SystemExit(f"{path}: (a) differs from the card's, so these are other views; not merged")
            runs[key] = dict(fresh, **{k: old[k] for k in ("multistage", "multistage+icp") if k in old})
        for key, run in runs.items():
            (out / f"{key}.json").write_text(json.dumps(run))
        if cd[name].get("(b)") is not None:
            (out / f"{name}_naive.json").write_text(json.dumps({"naive": {"cd_x1e3": cd[name]["(b)"]},
                                                                "naive+icp": {"cd_x1e3": cd[name]["(b) + ICP"]}}))
    print(f"wrote {len(list(out.glob('*.json')))} files to {out}")


if __name__ == "__main__":
    main()
