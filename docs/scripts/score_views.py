"""Score `--category auto` on views made by ../shared/eval/make_views.py, in one process.

    python docs/scripts/score_views.py VIEWS [--viewpoint none] [--given] [--only c1,c2] [--json]

The figure is the one ../shared/eval/score.py gives for what `scarp complete` writes (the
completion followed by the measured surface; CD-L2 x 10^3 in the true scale, against the scan's
own), per category and as the mean of the category ratios, with the category `auto` named
(rows: true category; columns: named). ``--given`` completes each folder with its own category's
model instead (``--category <c>``); ``--only`` scores those category folders alone.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    from scarp.inference.batch import completers, written_points
    from scarp.io import read_points
    from scarp.metrics import chamfer_distance

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("views")
    parser.add_argument("--viewpoint", choices=("origin", "none"), default="origin")
    parser.add_argument("--given", action="store_true")
    parser.add_argument("--only")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    auto = completers(category="auto", weights=None)[0]
    classes = list(auto.classifier.categories)
    viewpoint = np.zeros(3) if args.viewpoint == "origin" else None
    rows = {}
    for folder in sorted(p for p in Path(args.views).iterdir() if p.is_dir()):
        if args.only and folder.name not in args.only.split(","):
            continue
        truths = sorted(folder.glob("*.npz"))
        clouds = [read_points(t.with_suffix(".ply")).points for t in truths]
        model = completers(category=folder.name, weights=None)[0] if args.given else auto
        results = model.complete(clouds, viewpoint=viewpoint)
        scan, output, named = [], [], [0] * len(classes)
        for truth, cloud, result in zip(truths, clouds, results):
            record = np.load(truth)
            s, full = float(record["s"]), record["full"] / float(record["s"])
            scan.append(chamfer_distance(cloud / s, full) * 1e3)
            output.append(chamfer_distance(written_points(result, cloud) / s, full) * 1e3)
            named[classes.index(result.category)] += 1
        rows[folder.name] = dict(views=len(truths), scan=float(np.mean(scan)), output=float(np.mean(output)),
                                 ratio=float(np.mean(output) / np.mean(scan)), named=named)
    summary = dict(classes=classes, categories=rows, mean_ratio=float(np.mean([r["ratio"] for r in rows.values()])),
                   right=sum(r["named"][classes.index(c)] for c, r in rows.items()) / sum(r["views"] for r in rows.values()))
    if args.json:
        print(json.dumps(summary))
        return
    print("| category (views) | output / scan | " + " | ".join(classes) + " |")
    print("|---|---|" + "---|" * len(classes))
    for name, row in rows.items():
        print(f"| {name} ({row['views']}) | {row['ratio']:.3f} | " + " | ".join(str(n) for n in row["named"]) + " |")
    print(f"mean of the ratios {summary['mean_ratio']:.3f}, named right {summary['right']:.3f}")


if __name__ == "__main__":
    main()
