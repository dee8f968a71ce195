"""Make the picture of docs/data.md's training meshes with `scarp render`.

Per category, four training views of ../shared/train_meshes as
docs/scripts/mesh_views.sh records them (full surface of the stretched mesh
in blue, the partial view in red, both in the canonical frame: +z up, +x the
front), each of another mesh where the category has several. Run from the
repository root after the script:

    python docs/figures/make_mesh_grid.py [--data data/meshes1400/train]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from scarp.data.records import load_split
from scarp.geometry.transforms import invert_pose
from scarp.io import write_points

CATEGORIES = ("bowl", "bottle", "can", "mug", "plane", "car", "chair", "watercraft")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default="data/meshes1400/train")
    parser.add_argument("--out", default="docs/figures/data_train_meshes.png")
    args = parser.parse_args()
    panels, titles = [], []
    with tempfile.TemporaryDirectory() as temp:
        temp = Path(temp)
        for name in CATEGORIES:
            data = load_split(Path(args.data) / name, "train")
            sources = [json.loads(p)["source"] for p in data["params"]]
            # One record of each mesh in turn, then more of the first ones.
            order = sorted(range(len(sources)), key=lambda k: (sources[:k].count(sources[k]), k))[:4]
            for k in order:
                partial = invert_pose(data["partial"][k].astype(np.float64), data["rotation"][k],
                                      data["translation"][k], data["scale"][k])
                full, view = temp / f"{name}{k}_full.ply", temp / f"{name}{k}_partial.ply"
                write_points(full, data["full"][k])
                write_points(view, partial)
                panels.append(f"{full}+{view}")
                stretch = json.loads(data["params"][k])["stretch"]
                titles.append(f"{Path(sources[k]).stem[:22]} x{'/'.join(f'{f:.2f}' for f in stretch)}")
        subprocess.run(["scarp", "render", *panels, "--grid", "4", "--titles", ",".join(titles), "-o", args.out,
                        "--point-size", "0.6"], check=True)


if __name__ == "__main__":
    main()
