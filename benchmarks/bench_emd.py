"""Exact EMD timing against POT's exact ``ot.emd``, in the same run.

Uniform random clouds in the unit cube, best of ``--repeat``; also the gap
of the approximate mode at each size. Run on demand, not in CI:

    python benchmarks/bench_emd.py [--sizes 2048 8192] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from scarp.metrics import earth_movers_distance


def _best(function, repeat: int) -> tuple[float, float]:
    best, value = float("inf"), float("nan")
    for _ in range(repeat):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    return best, value


def _pot(x: np.ndarray, y: np.ndarray) -> float:
    import ot

    cost = ot.dist(x, y, metric="euclidean")
    weights = np.full(len(x), 1 / len(x))
    return float(ot.emd2(weights, weights, cost, numItermax=10_000_000))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[2048, 8192])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    for n in args.sizes:
        x, y = rng.random((n, 3)), rng.random((n, 3))
        ours, value = _best(lambda: earth_movers_distance(x, y).value, args.repeat)
        line = f"N={n:<6} scarp exact {ours:7.3f} s (EMD {value:.6f})"
        try:
            pot, pot_value = _best(lambda: _pot(x, y), args.repeat)
            line += f" | POT ot.emd {pot:7.3f} s (EMD {pot_value:.6f}) | ratio {ours / pot:.2f}"
        except ImportError:
            line += " | POT not installed"
        approx, approx_result = _best(lambda: earth_movers_distance(x, y, approximate=True), args.repeat)
        approx_result = earth_movers_distance(x, y, approximate=True)
        line += (f" | approx {approx:6.3f} s, value/exact {approx_result.value / value:.3f},"
                 f" lower/exact {approx_result.lower / value:.3f}")
        print(line, flush=True)


if __name__ == "__main__":
    main()
