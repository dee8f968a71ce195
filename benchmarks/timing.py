"""Timing helpers shared by the benchmarks (run as ``python benchmarks/<name>.py``, which puts this
folder on the path)."""

from __future__ import annotations

import statistics
import time


def median_call(call, repeat: int) -> float:
    """Median seconds of ``repeat`` calls of ``call()``, after one call to warm up."""
    call()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times)
