"""Sweep throughput at n = 40 with 10^5 random test points per configuration.

Usage: python benchmarks/sweep_throughput.py [--configs 1000]

Runs a real sweep of ``--configs`` configurations at n = 40 (r_w, r_theta, r_A on a
grid) on all cores and prints the wall time, the time per configuration and
the projection of neither: the full count is run.  The goal: 1000
configurations in under 5 minutes on 2 cores.
"""
from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import machine  # noqa: E402
from fixedpoint_som.sweep import run_sweep  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--configs", type=int, default=1000)
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--random", type=int, default=100_000)
    a = ap.parse_args()
    ws = Workspace()
    grid = list(itertools.product(range(8, 33), range(10, 26, 2), range(8, 28, 4)))  # 25*8*5 = 1000
    cfgs = [(a.n, *g) for g in grid][: a.configs]
    print(f"machine: {machine()}")
    # warm up the kernels (compilation is not sweep throughput)
    list(run_sweep(ws, [(4, 10, 10, 10)], n_random=100))
    times = []
    t0 = time.perf_counter()
    last = t0
    for _row in run_sweep(ws, cfgs, n_random=a.random):
        now = time.perf_counter()
        times.append(now - last)
        last = now
    total = time.perf_counter() - t0
    print(f"{len(cfgs)} configurations at n={a.n} with {a.random} random points (+ all corners and centres): "
          f"{total:.1f} s wall, median {statistics.median(times) * 1e3:.1f} ms per configuration "
          f"(first, with the n = {a.n} float table and test set: {times[0]:.2f} s)")
    print(f"goal: 1000 configurations in under 300 s -> {'met' if total * 1000 / len(cfgs) < 300 else 'NOT met'}")


if __name__ == "__main__":
    main()
