"""Issue 10: the certificate's tightness and speed, and the cost of the protocol's extra points.

For each table: the certified bound e_bound, the largest error an adversarial search finds
(the certificate's own branch-and-bound lower bound and worst code, then from 2000 seeded
random codes, the codes of the protocol's 200 worst samples and the certificate's worst code
both a +-4 LSB hill climb and a pattern search from 1/4 of the code range down to 1 LSB),
their ratio (goal <= 1.25), the protocol's e_max (goal: >= 0.97 of the adversarial maximum;
the adversarial search does not see the protocol's own candidates, so the ratio can exceed
1), and the times: certify
(goal <= 30 s at n = 40), and a sweep row's protocol work -- the samples' errors and
statistics -- beside the extra points of protocol 2 (goal: extra <= 50 %).  Prints the load (os.getloadavg) before and after.

    python benchmarks/certify_speed.py            # the four tables of issue 10, point 4
    python benchmarks/certify_speed.py --quick    # n = 20 only
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from fixedpoint_som.certify import certify, hill_climb, pattern_climb
from fixedpoint_som.lookup import encode_positions
from fixedpoint_som.measure import errors_fixed, evaluate, summarise
from fixedpoint_som.measure.protocol import worst_case_ascent
from fixedpoint_som.measure import test_points as protocol_points
from fixedpoint_som.robot import Workspace
from fixedpoint_som.table import build_table


def learned_table(ws, n):
    from fixedpoint_som.learning import config_from_options, train
    cfg = config_from_options((n, n, n), mode="int", r_w=12, r_theta=12, r_A=12)
    return train(ws, cfg).table


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    ws = Workspace()
    print(f"load before: {os.getloadavg()}")
    cases = [("n=20 12/12/12", lambda: build_table(ws, 20, 12, 12, 12))]
    if not args.quick:
        cases = [("n=40 12/12/12", lambda: build_table(ws, 40, 12, 12, 12)),
                 ("n=40 16/16/12", lambda: build_table(ws, 40, 16, 16, 12)),
                 ("n=40 18/19/14", lambda: build_table(ws, 40, 18, 19, 14)),
                 ("learned n=10 int 12/12/12", lambda: learned_table(ws, 10))]
    certify(build_table(ws, 4, 8, 8, 8))            # compile outside the timings
    ratios = []
    for name, make in cases:
        tb = make()
        t0 = time.perf_counter()
        cert = certify(tb)
        t_cert = time.perf_counter() - t0
        rng = np.random.default_rng(0)
        ts = protocol_points(ws, tb.shape)
        evaluate(tb, ts)                              # warm
        t_row, t_extra = [], []
        for _ in range(5):                            # a sweep row: the samples' errors and statistics, then the extras
            t0 = time.perf_counter()
            cart, joint = errors_fixed(tb, ts)
            summarise(cart, joint)
            t1 = time.perf_counter()
            worst_case_ascent(tb, ts, cart)
            t_row.append(t1 - t0)
            t_extra.append(time.perf_counter() - t1)
        st = evaluate(tb, ts)
        worst = ts.points[np.argsort(-cart)[:200]]
        q, _ = encode_positions(tb, worst)
        starts = np.concatenate([rng.integers(0, 1 << tb.fmt.r_w, (2000, 3)), q, cert.found_code[None]])
        _, err = hill_climb(tb, starts)
        _, err2 = pattern_climb(tb, starts, 1 << (tb.fmt.r_w - 2))
        adv = max(float(err.max()), float(err2.max()), cert.found)
        ratios.append((name, st['e_max_mm'] / (adv * 1e3), np.median(t_extra) / np.median(t_row)))
        print(f"{name}: e_bound {cert.bound * 1e3:.4f} mm, adversarial max {adv * 1e3:.4f} mm, "
              f"ratio {cert.bound / adv:.3f}; protocol e_max {st['e_max_mm']:.4f} mm "
              f"({st['e_max_mm'] / (adv * 1e3):.3f} of adversarial); certify {t_cert:.1f} s "
              f"({cert.boxes} boxes, {cert.levels} levels); protocol row {np.median(t_row) * 1e3:.0f} ms + extra points "
              f"{np.median(t_extra) * 1e3:.0f} ms ({np.median(t_extra) / np.median(t_row) * 100:.0f} %, medians of 5); "
              f"joint bound {np.degrees(cert.joint_bound):.4f} deg vs protocol {st['e_joint_max_deg']:.4f} deg",
              flush=True)
    for name, r, x in ratios:
        print(f"  {name}: protocol e_max / adversarial max {r:.3f} (goal >= 0.97), "
              f"extra points / sweep row {x * 100:.0f} % (goal <= 50 %)")
    print(f"load after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
