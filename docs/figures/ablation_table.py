"""Print Table II of docs/results.md (the mug ablation) from docs/scripts/ablation_mug.sh's output.

    python docs/figures/ablation_table.py [runs]

Reads runs/ablation/<name>/log.jsonl (steps) and runs/eval/ablation/<name>.json (`scarp eval
--refine` on the first 150 mug test records).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

# (evaluation, label, run folder under runs/)
ROWS = (("full", "SCARP, same budget", "ablation/full"), ("no_sc", "w/o SC (auto-encodes the view)", "ablation/no_sc"),
        ("no_tfn", "w/o F_X (no TFN feature)", "ablation/no_tfn"),
        ("no_pointnet", "w/o p (no PointNet++ feature)", "ablation/no_pointnet"))


def _steps(log: Path) -> int | None:
    if not log.is_file():
        return None
    return max(json.loads(line)["step"] for line in log.read_text().splitlines())


def _row(label: str, steps, run: dict) -> str:
    raw, refined = run["scarp"], run["scarp+icp"]
    cells = [raw["canonical_cd_x1e3"], raw["cd_x1e3"], refined["cd_x1e3"], raw["emd_x1e2"],
             refined["rotation_deg_median"], refined["z_axis_deg_median"], refined["translation_median"]]
    return f"| {label} | {steps if steps is not None else '—'} | " + " | ".join(f"{c:.3g}" for c in cells) + " |"


def main() -> None:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs")
    print("| model | steps | canonical CD × 10³ | CD × 10³ | CD × 10³ + ICP | EMD × 10² | rotation (°), median "
          "| z axis (°), median | translation (/ s), median |")
    print("|---" * 9 + "|")
    for name, label, folder in ROWS:
        path = root / "eval" / "ablation" / f"{name}.json"
        if path.is_file():
            print(_row(label, _steps(root / folder / "log.jsonl"), json.loads(path.read_text())))


if __name__ == "__main__":
    main()
