"""Rules for which input points `scarp complete` writes after the completion, scored on views made
by ../shared/eval/make_views.py (and perturb.py): how ``SURFACE_SPREAD`` and ``SURFACE_GAP``
(scarp.geometry.cleaning) were chosen.

    python docs/scripts/surface_rules.py VIEWS [VIEWS ...] [--clean CLEAN_VIEWS]

Each view is completed once (``--category auto``, camera at the origin); each rule then writes the
completion with the points the cleaning kept and the other points the rule admits (off the
support, as ``Cleaned.surface``); "the network's points" writes what
``Completion.with_observed`` holds (at most 1,024 points). Printed per folder: the mean of the
category ratios (output / scan CD, as docs/scripts/score_views.py) and, with ``--clean`` (the folder
perturb.py started from, whose views are the first points of each perturbed one), the share of the
added points that each rule writes.
A rule ``spread S, gap G`` is ``Cleaned.surface`` of ``clean_cloud(cloud, surface_spread=S,
surface_gap=G)``: a point whose mean distance to its 20 nearest others is at most S times the median
of it and whose distance to its nearest other is at most G times the median of that.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

RULES = {"the network's points": None, "kept only": (0.0, 0.0), "spread 3": (3.0, np.inf), "spread 6": (6.0, np.inf),
         "gap 3": (np.inf, 3.0), "spread 6, gap 4": (6.0, 4.0), "spread 6, gap 6": (6.0, 6.0)}


def main() -> None:
    from scarp.geometry import clean_cloud
    from scarp.inference.batch import completers
    from scarp.io import read_points
    from scarp.metrics import chamfer_distance

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("views", nargs="+")
    parser.add_argument("--clean")
    args = parser.parse_args()
    auto = completers(category="auto", weights=None)[0]
    print("| views | " + " | ".join(RULES) + " |")
    print("|---|" + "---|" * len(RULES))
    for views in args.views:
        outputs = {name: {} for name in RULES}
        scans, added = {}, {name: [] for name in RULES}
        for folder in sorted(p for p in Path(views).iterdir() if p.is_dir()):
            truths = sorted(folder.glob("*.npz"))
            clouds = [read_points(t.with_suffix(".ply")).points for t in truths]
            results = auto.complete(clouds, viewpoint=np.zeros(3))
            for truth, cloud, result in zip(truths, clouds, results):
                record = np.load(truth)
                s, full = float(record["s"]), record["full"] / float(record["s"])
                scans.setdefault(folder.name, []).append(chamfer_distance(cloud / s, full))
                start = (len(read_points(Path(args.clean) / folder.name / truth.with_suffix(".ply").name).points)
                         if args.clean else len(cloud))
                for name, limits in RULES.items():
                    if limits is None:
                        # What Completion.with_observed holds: at most the training view's count.
                        written = result.with_observed
                    else:
                        spread, gap = limits
                        mask = result.kept if spread == 0 else clean_cloud(
                            cloud, surface_spread=spread, surface_gap=gap).surface
                        written = np.vstack([result.points, cloud[mask]])
                        if start < len(cloud):
                            added[name].append(mask[start:].mean())
                    outputs[name].setdefault(folder.name, []).append(chamfer_distance(written / s, full))
        cells = []
        for name in RULES:
            ratio = np.mean([np.mean(outputs[name][c]) / np.mean(scans[c]) for c in scans])
            cells.append(f"{ratio:.3f}" + (f" ({np.mean(added[name]):.2f})" if added[name] else ""))
        print(f"| {views} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
