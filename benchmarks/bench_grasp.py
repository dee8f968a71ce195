"""Grasp proposal cost: 30 grasps on 2,048-point clouds (a box, a cylinder and the README's true
mug), beside one ``Completer.complete`` of the README's example in the same run.

Run on demand, not in CI, on an idle machine:

    python benchmarks/bench_grasp.py [--repeat 10]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

from scarp import Completer
from scarp.grasp import propose_grasps
from scarp.io import read_points
from timing import median_call

EXAMPLES = Path(__file__).parents[1] / "examples"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()
    clouds = {
        "box 5x12x20 cm": trimesh.creation.box(extents=(0.05, 0.12, 0.2)),
        "cylinder r 3 cm": trimesh.creation.cylinder(radius=0.03, height=0.15),
    }
    clouds = {name: np.asarray(trimesh.sample.sample_surface(mesh, 2048, seed=0)[0]) for name, mesh in clouds.items()}
    clouds["README mug (true shape)"] = read_points(EXAMPLES / "mug_full.ply").points.astype(np.float64)
    partial = read_points(EXAMPLES / "mug_partial.ply").points
    completer = Completer.from_pretrained("mug")
    complete = median_call(lambda: completer.complete(partial), args.repeat)
    print(f"Completer.complete, README example: median {1e3 * complete:.1f} ms")
    for name, cloud in clouds.items():
        seconds = median_call(lambda: propose_grasps(cloud, count=30), args.repeat)
        found = len(propose_grasps(cloud, count=30))
        print(f"propose_grasps, {name} ({len(cloud):,} points, {found} grasps): median {1e3 * seconds:.1f} ms "
              f"({seconds / complete:.2f}x one completion)")


if __name__ == "__main__":
    main()
