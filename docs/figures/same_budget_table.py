"""Print the same-budget table of docs/results.md from docs/scripts/same_budget.sh's runs.

    python docs/figures/same_budget_table.py [runs]

Reads runs/eval/same/<run>.json (`scarp eval --multistage --refine` on the first 150 test records),
the runs' log.jsonl (steps) and runs/same/<run>.time* (user and system CPU seconds of each
invocation, from /usr/bin/time).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

# (category, SCARP's run, (c)'s run, label)
PAIRS = (("mug", "mug_s0", "mug_pca_s0", "mug, seed 0"), ("mug", "mug_s1", "mug_pca_s1", "mug, seed 1"),
         ("plane", "plane", "plane_pca", "plane, from the mug runs"),
         ("chair", "chair", "chair_pca", "chair, from the mug runs"))


def _steps(run: Path) -> int:
    return max(json.loads(line)["step"] for line in (run / "log.jsonl").read_text().splitlines())


def _core_minutes(root: Path, name: str) -> float:
    return sum(sum(map(float, path.read_text().split())) for path in root.glob(f"same/{name}.time*")) / 60


def main() -> None:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "runs")
    print("| run | steps, SCARP / (c) | core-minutes, SCARP / (c) | SCARP + ICP | (c) + ICP | ratio "
          "| what `scarp complete` writes, SCARP | the same, (c) | ratio |")
    print("|---" * 9 + "|")
    ratios = {}
    for category, scarp, baseline, label in PAIRS:
        path = root / "eval" / "same" / f"{scarp}.json"
        if not path.is_file():
            continue
        run = json.loads(path.read_text())
        a, b = run["scarp+icp"]["cd_x1e3"], run["multistage+icp"]["cd_x1e3"]
        a_obs, b_obs = run["scarp+icp+obs"]["cd_x1e3"], run["multistage+icp+obs"]["cd_x1e3"]
        ratios.setdefault(category, []).append(a / b)
        steps = f"{_steps(root / 'same' / scarp)} / {_steps(root / 'same' / baseline)}"
        minutes = f"{_core_minutes(root, scarp):.1f} / {_core_minutes(root, baseline):.1f}"
        print(f"| {label} | {steps} | {minutes} | {a:.3g} | {b:.3g} | {a / b:.3f} | {a_obs:.3g} | {b_obs:.3g} "
              f"| {a_obs / b_obs:.3f} |")
    means = [sum(values) / len(values) for values in ratios.values()]
    if means:
        print(f"\nmean over the categories of SCARP + ICP / (c) + ICP (mug: the mean of its seeds): "
              f"{sum(means) / len(means):.3f}")


if __name__ == "__main__":
    main()
