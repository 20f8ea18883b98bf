"""A learned map resampled into the vertex kinds (docs/kinds.md, "Learned maps").

    python benchmarks/kinds_resample.py LEARNED.npz [--grids 6,10,14]

LEARNED.npz is an ``llm`` table, e.g. ``fpsom train -n 10 -o LEARNED.npz`` (seed 0, 16/16/16 bits).
Theta at each vertex is the learned table's own integer answer there (the winner's local linear
model (4.1)); ``blend`` takes the winner's A as the vertex gradient.  Prints, under the protocol
(10^5 random points, seed 0), the learned table's e_max and bytes next to each resampled table's,
and the same grid built from the exact IK for comparison.
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks._common import machine
from fixedpoint_som.measure import evaluate
from fixedpoint_som.table import load_table
from fixedpoint_som.kinds import build_kind_table, kind_of
from fixedpoint_som.lookup import resample_llm


def _bytes(tb) -> int:
    return -(-int(tb.storage_bits) // 32) * 4


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("table")
    ap.add_argument("--grids", default="6,10,14")
    ap.add_argument("--rth", type=int, default=16)
    ap.add_argument("--rA", type=int, default=10)
    a = ap.parse_args()
    print(machine())
    tb = load_table(a.table)
    f = tb.fmt
    e = evaluate(tb)["e_max_mm"]
    print(f"learned llm table {a.table}: n={tb.shape}, {f.r_w}/{f.r_theta}/{f.r_A} bits, "
          f"{kind_of(tb).image_bytes(tb.shape, f.r_w, f.r_theta, f.r_A)} bytes, e_max {e:.4f} mm "
          f"(source {tb.meta.get('source')}, seed {tb.meta.get('seed')})")
    print(f"{'kind':>10} {'cells':>5} {'bytes':>8} {'e_max resampled':>16} {'e_max from exact IK':>20}")
    for n in (int(v) for v in a.grids.split(",")):
        for kind in ("trilinear", "blend"):
            v = resample_llm(tb, kind, n, r_theta=a.rth, r_A=a.rA)
            exact = build_kind_table(tb.workspace, kind, n, v.fmt.r_w, a.rth, a.rA)
            print(f"{kind:>10} {n:>5} {_bytes(v):>8} {kind_of(v).evaluate(v)['e_max_mm']:>16.4f} "
                  f"{kind_of(exact).evaluate(exact)['e_max_mm']:>20.4f}")
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
