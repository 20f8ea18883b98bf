"""The certified bound of the vertex kinds against the largest error a search finds (docs/certify.md section 9).

    python benchmarks/kinds_certify.py [--random 100000]

For the tables ``fpsom optimize --kinds`` chose at 1 mm and 0.2 mm by the measured e_max
(issue 13's comparison) and a few more, prints: the certified bound e_bound, the largest exact
code error the branch and bound's search found (``found``), the protocol's e_max (samples and
the worst-code ascent) and an adversarial climb (+-4 LSB, 30 steps,
:func:`fixedpoint_som.certify.vertex.vertex_adversarial_max`) from the found code; the ratio
e_bound / max(found, adversarial) (the goal, every kind: <= 1.10) and the time of the certificate.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks._common import machine
from fixedpoint_som.certify.vertex import vertex_adversarial_max
from fixedpoint_som.robot import Workspace
from fixedpoint_som.kinds import build_kind_table, get_kind

TABLES = [("trilinear", 10, 16, 13, 2), ("trilinear", 24, 16, 14, 2), ("curvature", 3, 16, 11, 6),
          ("blend", 3, 16, 12, 8), ("curvature", 5, 16, 14, 7), ("blend", 5, 16, 14, 10)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--random", type=int, default=100_000)
    a = ap.parse_args()
    ws = Workspace()
    print(machine())
    print(f"{'kind':>10} {'n':>3} {'r_w/r_th/r_A':>13} {'e_max mm':>9} {'found mm':>9} {'advers. mm':>10} "
          f"{'e_bound mm':>10} {'bound/found':>11} {'time s':>7} {'load':>5}")
    worst = 0.0
    for kind, n, rw, rth, ra in TABLES:
        tb = build_kind_table(ws, kind, n, rw, rth, ra)
        e = get_kind(kind).evaluate(tb, n_random=a.random, seed=0)["e_max_mm"]
        t0 = time.perf_counter()
        c = get_kind(kind).certify(tb)
        dt = time.perf_counter() - t0
        adv, _ = vertex_adversarial_max(tb, c.found_code[None])
        lower = max(c.found, adv)
        ratio = c.bound / lower
        worst = max(worst, ratio)
        res = f"{rw}/{rth}" + (f"/{ra}" if kind != "trilinear" else "")
        print(f"{kind:>10} {n:>3} {res:>13} {e:>9.4f} {c.found * 1e3:>9.4f} {adv * 1e3:>10.4f} {c.bound * 1e3:>10.4f} "
              f"{ratio:>11.3f} {dt:>7.1f} {os.getloadavg()[0]:>5.1f}", flush=True)
    print(f"every kind: bound / largest found <= {worst:.3f} ({'<= 1.10 holds' if worst <= 1.10 else 'MISSED'})")
    return 0 if worst <= 1.10 else 1


if __name__ == "__main__":
    sys.exit(main())
