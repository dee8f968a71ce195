"""Make the pictures of the wide recipes' families in docs/data.md with `scarp render`.

Per category: eight shapes of its extra families (`make_shape(..., families=RECIPE)`,
the first seeds that draw one), then two base shapes bent by `--deform 0.05`, each
as points sampled on the canonical surface. Run from the repository root:

    python docs/figures/make_family_grid.py                    # families_<c>.png
    python docs/figures/make_family_grid.py --families wide2   # families2_<c>.png
    python docs/figures/make_family_grid.py --families wide3   # families3_<c>.png
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

from scarp.data.deform import deform_coefficients, deform_mesh
from scarp.data.shapes import CATEGORIES, make_shape, wide
from scarp.io import write_points
from scarp.io.mesh import sample_mesh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="docs/figures")
    parser.add_argument("--families", choices=tuple(wide.RECIPES), default="wide")
    args = parser.parse_args()
    prefix = "families" + args.families[len("wide"):]
    with tempfile.TemporaryDirectory() as temp:
        for name in wide.RECIPES[args.families]:
            panels, titles, seed = [], [], 0
            while len(panels) < 8:
                shape = make_shape(name, seed, families=args.families)
                if "family" in shape.params:
                    path = Path(temp) / f"{name}{seed}.ply"
                    write_points(path, sample_mesh(shape.vertices, shape.faces, 2000, seed=seed))
                    panels.append(str(path))
                    kind = next((str(shape.params[key]) for key in ("kind", "top", "rig", "extras", "sections")
                                 if key in shape.params), "")
                    titles.append(f"{shape.params['family']} {kind}".strip())
                seed += 1
            for seed in range(2):
                shape = make_shape(name, seed)
                bent = deform_mesh(shape.vertices, shape.faces,
                                   deform_coefficients(0.05, CATEGORIES[name].symmetry, seed=0, index=seed, view=0))
                path = Path(temp) / f"{name}_deformed{seed}.ply"
                write_points(path, sample_mesh(bent, shape.faces, 2000, seed=seed))
                panels.append(str(path))
                titles.append("base deformed 0.05")
            subprocess.run(["scarp", "render", *panels, "-o", f"{args.out}/{prefix}_{name}.png", "--grid", "5",
                            "--titles", ",".join(titles), "--elev", "25", "--azim", "-50"], check=True)


if __name__ == "__main__":
    main()
