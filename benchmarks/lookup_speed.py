"""Lookups per second of the integer lookup on a regular n = 40 table, grid vs brute-force search.

Usage: python benchmarks/lookup_speed.py [--n 40] [--queries 10000000]

Prints medians of 5 timed runs, per core (1 numba thread) and on all cores, for
raw-code input and metre input; and the brute-force nearest-prototype search
(2.1) over all N prototypes on a subset, side by side in the same run.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from _common import machine, median_time  # noqa: E402
from fixedpoint_som.lookup import lookup, lookup_codes  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402
from fixedpoint_som.workspace import Workspace  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--queries", type=int, default=10_000_000)
    ap.add_argument("--brute-queries", type=int, default=20_000)
    ap.add_argument("--bits", type=int, default=16)
    a = ap.parse_args()
    ws = Workspace()
    tb = build_table(ws, a.n, a.bits, a.bits, a.bits)
    rng = np.random.default_rng(0)
    top = (1 << a.bits) - 1
    xq = rng.integers(0, top + 1, (a.queries, 3), dtype=np.int64)
    xm = ws.origin + ws.edge * rng.random((a.queries, 3))
    print(f"machine: {machine()}")
    print(f"table: n={a.n} (N={tb.N}), r_w=r_theta=r_A={a.bits}; {a.queries} uniform random queries")
    all_threads = numba.config.NUMBA_NUM_THREADS
    res = {}
    for threads in (1, all_threads):
        numba.set_num_threads(threads)
        t_raw = median_time(lambda: lookup_codes(tb, xq, "grid"))
        t_m = median_time(lambda: lookup(tb, xm, "grid"))
        sub = xq[: a.brute_queries]
        t_b = median_time(lambda: lookup_codes(tb, sub, "brute"), repeats=3)
        res[threads] = (a.queries / t_raw, a.queries / t_m, a.brute_queries / t_b)
        print(f"threads={threads}: grid raw {a.queries / t_raw / 1e6:8.1f} M lookups/s | "
              f"grid metres {a.queries / t_m / 1e6:8.1f} M/s | brute force {a.brute_queries / t_b / 1e3:8.2f} k/s "
              f"| grid/brute {t_b / a.brute_queries / (t_raw / a.queries):9.0f}x")
    numba.set_num_threads(all_threads)
    a1 = res[1][0] / 1e6
    print(f"per core (1 thread), raw codes: {a1:.1f} M lookups/s (goal >= 50)")


if __name__ == "__main__":
    main()
