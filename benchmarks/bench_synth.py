"""Dataset generation speed: samples per second with 1,024 partial and 2,048 full points.

Runs `synthesize` for each category with the given workers, timing the whole
call (process start-up of the workers included). Run on demand, not in CI:

    python benchmarks/bench_synth.py [--n 1000] [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time

from scarp.data.shapes import CATEGORIES
from scarp.data.synth import Recipe, synthesize


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES))
    args = parser.parse_args()
    rates = []
    for name in args.categories:
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            synthesize(recipe=Recipe(category=name, n=args.n, seed=0), out=folder, workers=args.workers)
            seconds = time.perf_counter() - start
        rates.append(args.n / seconds)
        print(f"{name:<11} {args.n / seconds:7.1f} samples/s  ({seconds:.1f} s for {args.n})", flush=True)
    print(f"slowest     {min(rates):7.1f} samples/s (target 100)")


if __name__ == "__main__":
    main()
