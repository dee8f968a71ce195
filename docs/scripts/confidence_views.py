"""How `confidence` separates views of the nine categories from views of other objects.

    python docs/scripts/confidence_views.py KNOWN OTHER [--threshold 0.5]

KNOWN and OTHER are folders of ../shared/eval/make_views.py views (camera at the origin), e.g. of
../shared/train_meshes and of docs/scripts/ood_meshes.py's meshes. Prints, for the probability, the
score, the free-space share and the confidence, the quartiles on each set and the area under the ROC
curve of telling them apart; then the share of each set below the threshold.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def measures(root: str, model) -> dict[str, np.ndarray]:
    from scarp.io import read_points

    files = sorted(p for folder in sorted(Path(root).iterdir()) if folder.is_dir() for p in folder.glob("*.ply"))
    results = model.complete([read_points(p).points for p in files], viewpoint=np.zeros(3))
    return {name: np.array([np.nan if getattr(r, name) is None else getattr(r, name) for r in results])
            for name in ("probability", "score", "free_space", "typicality", "confidence")}


def auroc(high: np.ndarray, low: np.ndarray) -> float:
    """P(a value of ``high`` > one of ``low``), ties counted half; NaN (no check made) left out."""
    high, low = high[~np.isnan(high)], low[~np.isnan(low)]
    return float((high[:, None] > low[None]).mean() + 0.5 * (high[:, None] == low[None]).mean())


def main() -> None:
    from scarp.inference.batch import completers

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("known")
    parser.add_argument("other")
    parser.add_argument("--threshold", type=float, default=0.5)
    args = parser.parse_args()
    model = completers(category="auto", weights=None)[0]
    known, other = measures(args.known, model), measures(args.other, model)
    print(f"views: {len(known['score'])} known, {len(other['score'])} other")
    print("| measure | known (quartiles) | other (quartiles) | AUROC |")
    print("|---|---|---|---|")
    for name in known:
        quartiles = [" / ".join(f"{q:.2f}" for q in np.nanpercentile(x[name], [25, 50, 75])) for x in (known, other)]
        print(f"| {name} | {quartiles[0]} | {quartiles[1]} | {auroc(known[name], other[name]):.3f} |")
    below = [float(np.mean(x["confidence"][~np.isnan(x["confidence"])] < args.threshold)) for x in (known, other)]
    print(f"below {args.threshold}: known {below[0]:.3f}, other {below[1]:.3f}")


if __name__ == "__main__":
    main()
