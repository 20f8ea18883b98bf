"""Issue 10, points 1 and 3: the certificate on the issue's whole test grid, on non-PUMA arms, and its speed.

1. **Soundness over the grid** n in {6, 10, 20} x r in {8, 10, 12, 16} (r_w = r_theta = r_A = r) x
   {grid (converged), learned (``train``, int mode at r bits, seed 0)} on the PUMA's default cube:
   per table e_bound, the largest error found -- every position code (``exhaustive_cell_errors``)
   where r_w <= 9 and n <= 6, otherwise ``certify.adversarial_max`` (a +-4 LSB hill climb from
   2000 seeded random codes, the protocol's 200 worst points and the certificate's worst code)
   -- and their ratio found / e_bound (<= 1: sound).
2. **Non-PUMA arms**: the same on n = 6 at 8/8/8 (exhaustive) and the tightness e_bound /
   adversarial max at n = 20, 12/12/12, for every built-in arm.
3. **Speed**: certify n = 40 at 12/12/12 and 16/16/12 on the PUMA's closed form and on the
   generic chain of the same arm (``as_chain()``; identical tables), side by side.

    python benchmarks/certify_arms.py            # all three
    python benchmarks/certify_arms.py --quick    # n in {6, 10}, r in {8, 12}; arms at n = 6 only; no n = 40

Prints the load (os.getloadavg) before and after.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from fixedpoint_som.certify import adversarial_max, certify, exhaustive_cell_errors
from fixedpoint_som.lookup import encode_positions
from fixedpoint_som.measure import errors_fixed
from fixedpoint_som.measure import test_points as protocol_points
from fixedpoint_som.robot import BUILTINS, Workspace, builtin
from fixedpoint_som.table import build_table


def learned(ws, n, r):
    from fixedpoint_som.learning import config_from_options, train
    return train(ws, config_from_options((n, n, n), mode="int", r_w=r, r_theta=r, r_A=r)).table


def worst_found(tb, cert, exhaustive_max_rw=9, exhaustive_max_n=6, seed=0):
    """(largest error found (m), how): every code for small tables, else the adversarial search."""
    if tb.fmt.r_w <= exhaustive_max_rw and max(tb.shape) <= exhaustive_max_n:
        return float(exhaustive_cell_errors(tb).max()), "exhaustive"
    rng = np.random.default_rng(seed)
    ts = protocol_points(tb.workspace, tb.shape, 20000, seed)
    cart, _ = errors_fixed(tb, ts)
    q, _ = encode_positions(tb, ts.points[np.argsort(-cart)[:200]])
    starts = np.concatenate([rng.integers(0, 1 << tb.fmt.r_w, (2000, 3)), q, cert.found_code[None]])
    e, _ = adversarial_max(tb, starts)
    return max(e, cert.found), "adversarial"


def row(name, tb):
    t0 = time.perf_counter()
    cert = certify(tb)
    tc = time.perf_counter() - t0
    found, how = worst_found(tb, cert)
    print(f"{name}: e_bound {cert.bound * 1e3:.4f} mm, {how} max {found * 1e3:.4f} mm, "
          f"found/e_bound {found / cert.bound:.4f}, e_bound/found {cert.bound / found:.3f}; certify {tc:.1f} s",
          flush=True)
    return found / cert.bound


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    print(f"load before: {os.getloadavg()}", flush=True)
    ws = Workspace()
    ns, rs = ((6, 10), (8, 12)) if args.quick else ((6, 10, 20), (8, 10, 12, 16))
    worst = 0.0
    for n in ns:
        for r in rs:
            worst = max(worst, row(f"grid n={n} r={r}", build_table(ws, n, r, r, r)))
            worst = max(worst, row(f"learned n={n} r={r}", learned(ws, n, r)))
    print(f"grid: largest found/e_bound {worst:.4f} (<= 1: no search found an error above the bound)", flush=True)
    for name in BUILTINS:
        aws = Workspace.for_arm(builtin(name))
        row(f"{name} n=6 8/8/8", build_table(aws, 6, 8, 8, 8))
        if not args.quick:
            row(f"{name} n=20 12/12/12", build_table(aws, 20, 12, 12, 12))
    if not args.quick:
        puma = builtin("puma560")
        gws = Workspace.for_arm(puma.as_chain(), posture=(-1.2, 0.9, -3.1))
        certify(build_table(gws, 4, 8, 8, 8))          # compile the chain kernels outside the timings
        for bits in ((12, 12, 12), (16, 16, 12)):
            a, b = build_table(ws, 40, *bits), build_table(gws, 40, *bits)
            times = []
            for tb in (a, b):
                t0 = time.perf_counter()
                c = certify(tb)
                times.append((time.perf_counter() - t0, c.bound))
            print(f"n=40 {'/'.join(map(str, bits))}: certify closed form {times[0][0]:.1f} s (e_bound "
                  f"{times[0][1] * 1e3:.4f} mm), generic chain {times[1][0]:.1f} s (e_bound {times[1][1] * 1e3:.4f} mm), "
                  f"ratio {times[1][0] / times[0][0]:.2f}; load {os.getloadavg()[0]:.2f}", flush=True)
    print(f"load after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
