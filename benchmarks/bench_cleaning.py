"""How the cleaning of ``scarp complete`` behaves on generated views of the nine categories.

For each category: 60 views (``scarp data synth --n 120 --seed 3``, the default camera
imperfections), cleaned as they are (how many are wrongly given a support plane, and the
share of points kept), then standing on a table disc (``scarp.data.corrupt.with_table``:
how often the table is found, and the shares of table and object points kept), and the
time per view.

    python benchmarks/bench_cleaning.py [--share 0.3] [--radius 1.5] [--views 60]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from scarp.data.corrupt import with_table
from scarp.data.records import load_split
from scarp.data.shapes import CATEGORIES
from scarp.data.synth import Recipe, synthesize
from scarp.geometry.cleaning import clean_cloud


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--share", type=float, default=0.3, help="table points, as a share of the view's")
    parser.add_argument("--radius", type=float, default=1.5, help="table radius, in object radii")
    parser.add_argument("--views", type=int, default=60)
    args = parser.parse_args()
    print("| category | clean views: a plane removed | kept (mean, min) | on a table: table found | "
          "table points kept | object points kept | ms per view |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for name in CATEGORIES:
            out = Path(folder) / name
            synthesize(recipe=Recipe(category=name, n=2 * args.views, seed=3), out=out, workers=2)
            views = np.concatenate([load_split(out, split)["partial"] for split in ("train", "val", "test")])
            rng = np.random.default_rng(0)
            planes = found = 0
            kept, table_kept, object_kept, seconds = [], [], [], []
            for view in views[: args.views].astype(np.float64):
                start = time.perf_counter()
                cleaned = clean_cloud(view)
                seconds.append(time.perf_counter() - start)
                planes += cleaned.plane is not None
                kept.append(cleaned.kept.mean())
                cloud, _ = with_table(view, rng, share=args.share, radius=args.radius)
                on_table = clean_cloud(cloud)
                found += on_table.plane is not None
                table_kept.append(on_table.kept[len(view):].mean())
                object_kept.append(on_table.kept[: len(view)].mean())
            n = min(args.views, len(views))
            print(f"| {name} | {planes}/{n} | {np.mean(kept):.3f}, {np.min(kept):.2f} | {found}/{n} | "
                  f"{np.mean(table_kept):.3f} | {np.mean(object_kept):.3f} | {1e3 * np.median(seconds):.1f} |")


if __name__ == "__main__":
    main()
