"""Instructions per lookup on the Cortex-M3 (qemu mps2-an385), counted deterministically.

qemu runs one instruction per translation block (-singlestep) and logs every
block executed (-d exec,nochain); the count between the entries of two marker
functions, less the count of an empty marker pair, is the cost of one call
(argument set-up, call, body, return).  Same ELF, same counts: no timing, no load effects.

    python benchmarks/firmware_m3.py [--n 10] [--bits 16,16,16] [--count 200]

Prints per layout and search: median / min / max instructions per lookup, .text and
.rodata of NAME.o, and the closed-form IK in soft-float double and float (newlib libm)
on the same points, with the ratio.
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from firmware_model.m3_measure import m3_measurements  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--bits", default="16,16,16")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--exact-count", type=int, default=10)
    a = ap.parse_args()
    rw, rth, ra = (int(v) for v in a.bits.split(","))
    ws = Workspace()
    tb = build_table(ws, a.n, rw, rth, ra)
    rows, flt = m3_measurements(tb, ws, a.count, a.exact_count)
    print(f"table n={a.n} (N={tb.N}), r_w={rw} r_theta={rth} r_A={ra}; arm-none-eabi-gcc -mcpu=cortex-m3 "
          f"-mthumb -Os; qemu-system-arm -M mps2-an385")
    print(f"{'layout':>12} {'search':>6} {'median':>7} {'min':>6} {'max':>6} {'calls':>5} {'.text':>6} "
          f"{'.rodata':>8} {'image':>8} {'x fewer than double IK':>22}")
    for r in rows:
        print(f"{r['layout']:>12} {r['search']:>6} {r['median']:>7} {r['min']:>6} {r['max']:>6} {r['calls']:>5} "
              f"{r['text']:>6} {r['rodata']:>8} {r['image_bytes']:>8} {r['fewer_than_double_ik']:>22.1f}")
    for real, f in flt.items():
        print(f"closed-form IK, soft-float {real}: median {f['median']} instructions (min {f['min']}, "
              f"max {f['max']}, {f['calls']} calls); max |theta - core ik| = {f['max_err_rad']:.2e} rad")


if __name__ == "__main__":
    main()
