"""Whole-process Chamfer timing: `scarp cd` against open3d and point-cloud-utils.

Each contender runs as its own process on the same two 1,048,576-point
binary PLY files, best of ``--repeat`` runs. Prints seconds and the ratio of
scarp to the fastest anchor. Run on demand, not in CI:

    python benchmarks/bench_cd.py [--points 1048576] [--repeat 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

OPEN3D = """
import sys, numpy as np
from scarp.open3d_import import import_open3d
o3d = import_open3d()
a = o3d.io.read_point_cloud(sys.argv[1]); b = o3d.io.read_point_cloud(sys.argv[2])
d1 = np.asarray(a.compute_point_cloud_distance(b)); d2 = np.asarray(b.compute_point_cloud_distance(a))
print((d1 ** 2).mean() + (d2 ** 2).mean())
"""

PCU = """
import sys, point_cloud_utils as pcu
a = pcu.load_mesh_v(sys.argv[1]); b = pcu.load_mesh_v(sys.argv[2])
print(pcu.chamfer_distance(a, b))
"""


def _time(command: list[str], repeat: int) -> tuple[float, str]:
    best, output = float("inf"), ""
    for _ in range(repeat):
        start = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, check=True)
        best = min(best, time.perf_counter() - start)
        output = done.stdout.strip().splitlines()[-1]
    return best, output


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=1_048_576)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from scarp.io import write_points

    with tempfile.TemporaryDirectory() as folder:
        rng = np.random.default_rng(0)
        a, b = Path(folder, "a.ply"), Path(folder, "b.ply")
        write_points(a, rng.normal(size=(args.points, 3)))
        write_points(b, rng.normal(size=(args.points, 3)))
        contenders = {
            "scarp cd": ["scarp", "cd", str(a), str(b)],
            "open3d": [sys.executable, "-c", OPEN3D, str(a), str(b)],
            "point-cloud-utils": [sys.executable, "-c", PCU, str(a), str(b)],
        }
        times = {}
        for name, command in contenders.items():
            try:
                times[name], value = _time(command, args.repeat)
            except (subprocess.CalledProcessError, FileNotFoundError) as error:
                print(f"{name:<18} failed: {error}")
                continue
            print(f"{name:<18} {times[name]:6.2f} s   (printed {value})")
    anchors = [t for name, t in times.items() if name != "scarp cd"]
    if "scarp cd" in times and anchors:
        print(f"scarp / fastest anchor = {times['scarp cd'] / min(anchors):.2f}  (bar 1.00, goal 0.70)")


if __name__ == "__main__":
    main()
