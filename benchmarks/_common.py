"""Shared helpers for the benchmark scripts: machine description, median timing, the learned test tables."""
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


def learned_table(n: int, work: str):
    """The learned table ``fpsom train -n N --seed 0`` (16/16/16 bits), trained once into ``work``."""
    import subprocess
    import sys

    from fixedpoint_som.table import load_table
    path = os.path.join(work, f"learned_n{n}.npz")
    if not os.path.exists(path):
        print(f"training n={n} (fpsom train -n {n} --seed 0) into {path} ...", flush=True)
        subprocess.run([sys.executable, "-c", "from cli.main import main; main()", "train", "-n", str(n),
                        "--seed", "0", "-o", path], check=True,
                       cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return load_table(path)
