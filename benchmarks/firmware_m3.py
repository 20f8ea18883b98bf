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
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from firmware_model import toolchain as tc  # noqa: E402
from firmware_model.codegen import Export  # noqa: E402
from firmware_model.vectors import in_range_inputs  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402
from fixedpoint_som.workspace import Workspace  # noqa: E402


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
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        x = in_range_inputs(tb, a.count, seed=0)
        for layout, W in (("native", 32), ("words", 32), ("bitpacked", 32), ("bitpacked", 8)):
            for search in ("grid", "exact"):
                if layout == "words" and max(rw, rth, ra) > W:
                    continue
                name = f"t_{layout}{W}_{search}"
                ex = Export(tb, name, layout=layout, word_bits=W, search=search, golden=8)
                d = os.path.join(tmp, name)
                ex.write(d)
                rep = tc.m3_object(d, name)
                xx = x if search == "grid" else x[:a.exact_count]
                elf = tc.m3_bench_lookup_elf(d, name, xx, os.path.join(d, "bench"))
                c = tc.count_instructions(elf, os.path.join(d, "bench", "trace.log"))
                os.unlink(os.path.join(d, "bench", "trace.log"))
                rows.append((f"{layout}/{W}" if layout != "native" else "native", search, int(np.median(c)),
                             int(c.min()), int(c.max()), len(c), rep.text, rep.rodata, ex.image_bytes))
        pts = ws.origin + ws.edge * np.random.default_rng(0).random((min(a.count, 50), 3))
        flt = {}
        for single in (False, True):
            real = "float" if single else "double"
            d = os.path.join(tmp, f"ik_{real}")
            elf = tc.m3_bench_float_elf(ws.robot, ws.config, pts, d, single)
            c = tc.count_instructions(elf, os.path.join(d, "trace.log"))
            out = np.array(tc.qemu_run(elf).split(), dtype=np.int64).reshape(-1, 3) * 1e-6
            err = float(np.abs(out - ws.robot.ik(pts, ws.config)).max())
            flt[real] = (int(np.median(c)), int(c.min()), int(c.max()), len(c), err)
    print(f"table n={a.n} (N={tb.N}), r_w={rw} r_theta={rth} r_A={ra}; arm-none-eabi-gcc -mcpu=cortex-m3 "
          f"-mthumb -Os; qemu-system-arm -M mps2-an385")
    print(f"{'layout':>12} {'search':>6} {'median':>7} {'min':>6} {'max':>6} {'calls':>5} {'.text':>6} "
          f"{'.rodata':>8} {'image':>8} {'x fewer than double IK':>22}")
    for r in rows:
        print(f"{r[0]:>12} {r[1]:>6} {r[2]:>7} {r[3]:>6} {r[4]:>6} {r[5]:>5} {r[6]:>6} {r[7]:>8} {r[8]:>8} "
              f"{flt['double'][0] / r[2]:>22.1f}")
    for real, (med, lo, hi, n, err) in flt.items():
        print(f"closed-form IK, soft-float {real}: median {med} instructions (min {lo}, max {hi}, {n} calls); "
              f"max |theta - core ik| = {err:.2e} rad")


if __name__ == "__main__":
    main()
