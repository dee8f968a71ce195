"""Start-up cost of the CLI: `scarp --help` and a metric command, as whole processes.

Checks too that neither imports torch. Run on demand, not in CI:

    python benchmarks/bench_startup.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PROBE = ("import sys, runpy; sys.argv = {argv!r}\n"
         "try:\n    runpy.run_module('scarp_cli.main', run_name='__main__')\n"
         "except SystemExit:\n    pass\n"
         "print('torch imported' if 'torch' in sys.modules else 'torch not imported', file=sys.stderr)")


def _best(command: list[str], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(command, capture_output=True, check=False)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    from scarp.io import write_points

    with tempfile.TemporaryDirectory() as folder:
        a, b = Path(folder, "a.ply"), Path(folder, "b.ply")
        rng = np.random.default_rng(0)
        write_points(a, rng.random((2048, 3)))
        write_points(b, rng.random((2048, 3)))
        baseline = _best([sys.executable, "-c", "pass"], args.repeat)
        print(f"python -c pass          {baseline:6.3f} s")
        for label, argv in (("scarp --help", ["scarp", "--help"]),
                            ("scarp cd (2048 pts)", ["scarp", "cd", str(a), str(b)]),
                            ("scarp metrics (2048)", ["scarp", "metrics", str(a), str(b)])):
            seconds = _best(["scarp", *argv[1:]], args.repeat)
            probe = subprocess.run([sys.executable, "-c", PROBE.format(argv=argv)], capture_output=True, text=True)
            print(f"{label:<23} {seconds:6.3f} s  ({seconds / baseline:.1f}x bare python)  "
                  f"{probe.stderr.strip().splitlines()[-1]}")


if __name__ == "__main__":
    main()
