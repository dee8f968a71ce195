"""Make the example files from the zlib-licensed pybullet mug of ../shared/real_objects.

    python examples/make_examples.py [--shared ../shared]

- mug_a.ply, mug_b.ply: 2,048 points sampled uniformly (seeds 0 and 1) from the mesh, in metres.
- mug_partial.ply: one ray-cast depth view (1,024 points) of the mug in a random pose, in metres.
- mug_full.ply: 2,048 points of the whole mug in that same pose: the answer to `scarp complete`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from scarp.data.synth import normalise_mesh
from scarp.data.views import ViewConfig, Viewer
from scarp.geometry.transforms import apply_pose
from scarp.io import read_mesh, read_points, write_points
from scarp.io.mesh import sample_mesh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shared", default="../shared")
    args = parser.parse_args()
    mesh = Path(args.shared) / "real_objects" / "mug" / "pybullet_mug.ply"
    here = Path(__file__).parent
    for seed, name in ((0, "mug_a"), (1, "mug_b")):
        write_points(here / f"{name}.ply", read_points(mesh, sample=2048, seed=seed))
    vertices, faces = read_mesh(mesh)
    radius = np.linalg.norm(vertices - vertices.mean(axis=0), axis=1).max()
    canonical = normalise_mesh(vertices, faces, up="z")
    viewer = Viewer(canonical, faces, ViewConfig(scale=(radius, radius)))
    view = viewer.view(np.random.default_rng(2023))
    write_points(here / "mug_partial.ply", view.partial)
    full = sample_mesh(canonical, faces, 2048, seed=7)
    write_points(here / "mug_full.ply", apply_pose(full, view.rotation, view.translation, view.scale))


if __name__ == "__main__":
    main()
