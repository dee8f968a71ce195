"""Does storing a model as float16 move its figures? The refined posed CD of a run folder's float32
weights against its float16 export, on the first test views of a dataset. Run on demand:

    python benchmarks/check_float16.py --run runs/mug --data data/mug [--views 60]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from scarp import Completer
from scarp.data.records import load_split
from scarp.metrics.chamfer import chamfer_distance
from scarp.train.export import export_weights


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", required=True)
    parser.add_argument("--data", required=True)
    parser.add_argument("--views", type=int, default=60)
    args = parser.parse_args()
    category = json.loads((Path(args.run) / "config.json").read_text())["category"]
    with tempfile.TemporaryDirectory() as folder:
        card = export_weights(run=args.run, evaluation={"category": category}, out=folder)
        full, half = Completer.load(args.run), Completer.load(card)
        data = load_split(args.data, "test")
        cds, moved = {"float32": [], "float16": []}, []
        for k in range(min(args.views, len(data["scale"]))):
            view, truth, scale = data["partial"][k], data["full_observed"][k].astype(np.float64), float(data["scale"][k])
            a, b = full.complete(view), half.complete(view)
            cds["float32"].append(chamfer_distance(a.points / scale, truth / scale))
            cds["float16"].append(chamfer_distance(b.points / scale, truth / scale))
            moved.append(np.abs(a.points - b.points).max() / scale)
    print(", ".join(f"{k}: CD x10^3 {1e3 * np.mean(v):.4g}" for k, v in cds.items()) +
          f"; point displacement / scale: median {np.median(moved):.2g}, max {np.max(moved):.2g} ({len(moved)} views)")


if __name__ == "__main__":
    main()
