"""Make the picture grid of docs/data.md with `scarp render`.

Per category: six generated shapes (full surface in blue, one partial view in
red, both in the canonical frame), then each real object of
../shared/real_objects in that category with one partial view, made by
`scarp data from-meshes`. Run from the repository root:

    python docs/figures/make_data_grid.py [--shared ../shared]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from scarp.data.records import load_split
from scarp.data.shapes import CATEGORIES
from scarp.geometry.transforms import invert_pose
from scarp.io import write_points



Y_UP = {"bigym_wine_bottle", "urdfmodels_shampoo"}  # lie along y in their files, as their extents show


def _up(category: str, mesh: Path) -> str:
    """The up axis of a real object: Quaternius and Kenney are y-up but the cars (MANIFEST), and :data:`Y_UP`."""
    source = mesh.stem.split("_")[0]
    return "y" if (source in ("quaternius", "kenney") and category != "car") or mesh.stem in Y_UP else "z"


def _export(data: dict, k: int, folder: Path, name: str) -> str:
    partial = invert_pose(data["partial"][k].astype(np.float64), data["rotation"][k], data["translation"][k],
                          data["scale"][k])
    write_points(folder / f"{name}_full.ply", data["full"][k])
    write_points(folder / f"{name}_partial.ply", partial)
    return f"{folder / (name + '_full.ply')}+{folder / (name + '_partial.ply')}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shared", default="../shared")
    parser.add_argument("--out", default="docs/figures")
    args = parser.parse_args()
    real_root = Path(args.shared) / "real_objects"
    with tempfile.TemporaryDirectory() as temp:
        temp = Path(temp)
        for name in CATEGORIES:
            data_dir = temp / name
            subprocess.run(["scarp", "data", "synth", "--category", name, "--n", "60", "--views-per-shape", "1",
                            "--out", str(data_dir), "--seed", "7", "--pose", "tabletop"], check=True)
            data = load_split(data_dir, "train")
            panels = [_export(data, k, temp, f"{name}{k}") for k in range(6)]
            titles = [f"{name} {k + 1}" for k in range(6)]
            for mesh in sorted((real_root / name).glob("*.ply")) if real_root.is_dir() else []:
                up = _up(name, mesh)
                one = temp / "one" / mesh.stem
                one.mkdir(parents=True)
                (one / mesh.name).symlink_to(mesh.resolve())
                real_dir = temp / f"real_{mesh.stem}"
                subprocess.run(["scarp", "data", "from-meshes", str(one), "--category", name, "--out",
                                str(real_dir), "--up", up, "--views", "1", "--pose", "tabletop"], check=True)
                panels.append(_export(load_split(real_dir, "test"), 0, temp, mesh.stem))
                titles.append(f"real: {mesh.stem}")
            subprocess.run(["scarp", "render", *panels, "-o", f"{args.out}/data_{name}.png", "--grid", "5",
                            "--titles", ",".join(titles), "--elev", "25", "--azim", "-50"], check=True)


if __name__ == "__main__":
    main()
