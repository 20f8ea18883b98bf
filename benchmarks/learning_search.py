"""Exact bucket winner search vs brute force for an off-grid table at N = 64000 (issue 3, point 9).

Usage:  PYTHONPATH=. python benchmarks/learning_search.py [--queries 20000] [--repeats 5]

The table is the converged 40^3 table at 16/16/16 with every prototype code moved by a seeded
uniform offset of up to +-1/4 cell per axis (off the grid, as a learned table is).  Both searches
run the core's integer lookup through ``lookup_codes`` (search='exact' and 'brute'), side by side
in this run; the outputs are checked identical.  Medians of ``--repeats`` runs (after one warm-up).
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from fixedpoint_som.lookup import api as L
from fixedpoint_som.table import FixedTable, build_table  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--queries", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    import numba
    print(f"load average {os.getloadavg()}, numba threads {numba.get_num_threads()}")
    ws = Workspace()
    tb = build_table(ws, 40, 16, 16, 16)
    rng = np.random.default_rng(0)
    cell = 65535 // 40
    w = np.clip(tb.w.astype(np.int64) + rng.integers(-cell // 4, cell // 4 + 1, tb.w.shape), 0, 65535)
    off = FixedTable(ws, tb.shape, tb.fmt, w.astype(tb.w.dtype), tb.theta, tb.A, {"source": "benchmark"})
    assert not off.grid and off.N == 64000
    xq = rng.integers(0, 65536, (a.queries, 3))
    res = {}
    times = {}
    for search in ("exact", "brute"):
        res[search] = L.lookup_codes(off, xq[:100], search)      # warm-up / compile
        ts = []
        for _ in range(a.repeats):
            t = time.perf_counter()
            res[search] = L.lookup_codes(off, xq, search)
            ts.append(time.perf_counter() - t)
        times[search] = float(np.median(ts))
        print(f"{search:5s}: median {times[search] * 1e3:.2f} ms for {a.queries} queries "
              f"({a.queries / times[search]:.0f} queries/s; all: {', '.join(f'{v * 1e3:.1f}' for v in ts)} ms)")
    same = np.array_equal(res["exact"][0], res["brute"][0]) and np.array_equal(res["exact"][1], res["brute"][1])
    print(f"identical outputs: {same}")
    print(f"speed-up exact / brute: {times['brute'] / times['exact']:.0f}x (goal >= 100x)")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
