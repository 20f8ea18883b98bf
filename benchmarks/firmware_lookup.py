"""Instructions per lookup on a target of ``firmware_model.targets`` (default the Cortex-M3, qemu
mps2-an385), counted deterministically.

qemu runs one instruction per translation block (-singlestep) and logs every
block executed (-d exec,nochain); the count between the entries of two marker
functions, less the count of an empty marker pair, is the cost of one call
(argument set-up, call, body, return).  Same ELF, same counts: no timing, no load effects.

    python benchmarks/firmware_lookup.py [--target cortex-m3] [--n 10] [--bits 16,16,16] [--count 200]
                                         [--learned 10,20] [--work DIR] [--skip-layouts]

Prints per layout and search: median / min / max instructions per lookup, .text and
.rodata of NAME.o, and the closed-form IK in double and float (the target's libm)
on the same points, with the ratio.  Then, for each n of ``--learned``: a learned table
(``fpsom train -n N``, seed 0, 16/16/16 bits; trained once into ``--work``) looked up with
the exact search through its static bucket index, next to the grid lookup of the converged
table of the same n and to brute force: instructions, index bytes, and the ratios the
issue-11 goals name (learned <= 3x grid at n = 10, <= 4x at n = 20, >= 20x fewer than the
double IK).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks._common import learned_table  # noqa: E402
from firmware_model import targets  # noqa: E402
from firmware_model.counts import lookup_counts, measurements  # noqa: E402
from firmware_model.vectors import in_range_inputs  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--target", choices=targets.names(), default=targets.DEFAULT)
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--bits", default="16,16,16")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--exact-count", type=int, default=10)
    ap.add_argument("--learned", default="10,20", help="n of the learned tables ('' for none)")
    ap.add_argument("--learned-count", type=int, default=100)
    ap.add_argument("--work", default=os.path.join(tempfile.gettempdir(), "fpsom_firmware"))
    ap.add_argument("--skip-layouts", action="store_true", help="only the learned-table comparison")
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} (instruction counts do not depend on it)")
    rw, rth, ra = (int(v) for v in a.bits.split(","))
    ws = Workspace()
    os.makedirs(a.work, exist_ok=True)
    tb = build_table(ws, a.n, rw, rth, ra)
    t = targets.get(a.target)
    rows, flt = measurements(tb, ws, a.count, a.exact_count,
                             layouts=(("native", 32),) if a.skip_layouts else
                             (("native", 32), ("words", 32), ("bitpacked", 32), ("bitpacked", 8)),
                             searches=("grid",) if a.skip_layouts else ("grid", "exact", "brute"), target=t)
    double_ik = flt["double"]["median"]
    print(f"table n={a.n} (N={tb.N}), r_w={rw} r_theta={rth} r_A={ra}; {t.prefix}gcc {' '.join(t.cflags)} "
          f"-Os; {t.board}")
    print(f"{'layout':>12} {'search':>6} {'median':>7} {'min':>6} {'max':>6} {'calls':>5} {'.text':>6} "
          f"{'.rodata':>8} {'image':>8} {'index':>7} {'x fewer than double IK':>22}")
    for r in rows:
        print(f"{r['layout']:>12} {r['search']:>6} {r['median']:>7} {r['min']:>6} {r['max']:>6} {r['calls']:>5} "
              f"{r['text']:>6} {r['rodata']:>8} {r['image_bytes']:>8} {r['index_bytes']:>7} "
              f"{r['fewer_than_double_ik']:>22.1f}")
    for real, f in flt.items():
        print(f"closed-form IK, soft-float {real}: median {f['median']} instructions (min {f['min']}, "
              f"max {f['max']}, {f['calls']} calls); max |theta - core ik| = {f['max_err_rad']:.2e} rad")
    ns = [int(v) for v in a.learned.split(",") if v.strip()]
    if not ns:
        return
    print("\nlearned tables (exact search through the static bucket index) vs the converged grid lookup, "
          "native layout, 16/16/16 bits:")
    print(f"{'n':>3} {'table':>9} {'search':>6} {'median':>7} {'mean':>7} {'min':>5} {'max':>6} {'calls':>5} "
          f"{'.text':>6} {'image':>8} {'index':>7} {'cand/bucket':>11} {'x grid (median, mean)':>22} "
          f"{'x fewer than double IK':>22}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in ns:
            conv = build_table(ws, n, 16, 16, 16)
            learned = learned_table(n, a.work)
            xg = in_range_inputs(conv, a.learned_count, seed=0)
            xl = in_range_inputs(learned, a.learned_count, seed=0)
            g = lookup_counts(conv, f"c{n}", tmp, xg, "native", 32, "grid", target=t)
            out = [("converged", g)]
            out.append(("learned", lookup_counts(learned, f"l{n}", tmp, xl, "native", 32, "exact", target=t)))
            out.append(("learned", lookup_counts(learned, f"b{n}", tmp, xl[:5], "native", 32, "brute", target=t)))
            for kind, r in out:
                cand = f"{r['mean_candidates']:.2f}" if r["mean_candidates"] is not None else "-"
                ratio = f"{r['median'] / g['median']:.2f}, {r['mean'] / g['mean']:.2f}"
                print(f"{n:>3} {kind:>9} {r['search']:>6} {r['median']:>7} {r['mean']:>7.1f} {r['min']:>5} "
                      f"{r['max']:>6} {r['calls']:>5} {r['text']:>6} {r['image_bytes']:>8} {r['index_bytes']:>7} "
                      f"{cand:>11} {ratio:>22} {double_ik / r['median']:>22.1f}")
    print(f"goals: learned n=10 <= 3x grid, n=20 <= 4x grid; both >= 20x fewer than the double IK "
          f"({double_ik} instructions)")


if __name__ == "__main__":
    main()
