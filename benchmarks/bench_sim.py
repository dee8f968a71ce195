"""Grasp simulation cost (``scarp grasp-eval --sim``): one trial, and the convex decomposition that
is cached, on generated meshes of the five tabletop categories at their typical size.

A trial simulates 1.9 s (close 0.5 s, lift 0.5 s, shake 0.6 s, hold 0.2 s); its figure is also
given as simulated seconds per second of the process's CPU time, which does not depend on the
machine's load. MuJoCo runs on one thread. Run on demand, not in CI:

    python benchmarks/bench_sim.py [--trials 10]

Bar (issue 26): at most 0.5 s of one core per trial.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np

from scarp.data.shapes import make_shape
from scarp.grasp.evaluate import OBJECT_RADIUS
from scarp.grasp.proposer import propose_grasps
from scarp.grasp.sim import GraspSimulator, convex_pieces
from scarp.io.mesh import sample_mesh

SIMULATED = 1.9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=10, help="grasps simulated per category")
    args = parser.parse_args()
    per_trial = []
    print("category\tpieces\tdecomposition s (CPU)\tmodel build s\ttrial s (CPU, median)\tsimulated s per CPU s")
    for category in OBJECT_RADIUS:
        shape = make_shape(category, 7)
        vertices = shape.vertices * OBJECT_RADIUS[category]
        start = time.process_time()
        pieces = convex_pieces(vertices, shape.faces, cache=tempfile.mkdtemp())
        decomposition = time.process_time() - start
        start = time.process_time()
        simulator = GraspSimulator(pieces, table=float(vertices[:, 2].min()))
        build = time.process_time() - start
        cloud = sample_mesh(vertices, shape.faces, 2048, seed=0, name=category)
        grasps = propose_grasps(cloud, count=args.trials, up=np.array([0.0, 0.0, 1.0]))
        times = []
        for k, matrix in enumerate(grasps.matrices()):
            start = time.process_time()
            simulator.trial(matrix, seed=k)
            times.append(time.process_time() - start)
        trial = statistics.median(times)
        per_trial += times
        print(f"{category}\t{len(pieces)}\t{decomposition:.2f}\t{build:.3f}\t{trial:.3f}\t{SIMULATED / trial:.1f}")
    print(f"all trials: median {statistics.median(per_trial):.3f} s of CPU, max {max(per_trial):.3f} s (bar 0.5 s)")


if __name__ == "__main__":
    main()
