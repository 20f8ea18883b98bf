"""Shared helpers for the benchmark scripts: machine description and median timing."""
from __future__ import annotations

import os
import platform
import statistics
import time


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    import numba
    import numpy
    return (f"{cpu}, {os.cpu_count()} logical cores, load average {load:.2f}; "
            f"Python {platform.python_version()}, numpy {numpy.__version__}, numba {numba.__version__}")


def median_time(fn, repeats: int = 5) -> float:
    """Median wall time (s) of ``repeats`` calls of ``fn`` (after one warm-up call)."""
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)
