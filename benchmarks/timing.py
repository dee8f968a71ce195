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


def median_calls(calls, repeat: int) -> list[float]:
    """Median seconds of ``repeat`` calls of each of ``calls``, taken in turn (one of each per round,
    after a round to warm up), so that a machine whose speed drifts slows them alike and their
    ratios hold."""
    times = [[] for _ in calls]
    for lap in range(repeat + 1):
        for call, kept in zip(calls, times):
            start = time.perf_counter()
            call()
            if lap:
                kept.append(time.perf_counter() - start)
    return [statistics.median(kept) for kept in times]
