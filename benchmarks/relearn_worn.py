"""Relearning after a worn joint or a longer link (issue 16, point 5).

Usage:  PYTHONPATH=. python benchmarks/relearn_worn.py [--n 20] [--moves 20] [--arm puma560] [--joints 1,2,3]

Start: the converged table of the nominal arm (n^3, 16/16/16), stored with the recipe's joint
headroom (``with_headroom``).  Change: joint ``--joint``'s zero offset by delta = 1, 3, 7.5 degrees
(``ArmModel.with_offset``) and, separately, link ``--joint`` 1 % longer (``with_link_scale``).
Relearning: the recipe of ``fixedpoint_som.learning.relearn`` -- phase 1, the robot in the loop on the
changed arm (``relearn_config``: one move a step, Theta only), phase 2, A from the correction's
lattice gradient (``correction_gradient``) -- in float and in integer arithmetic.  Printed: the
Cartesian error (mean / max, mm) through the changed arm's FK against moves per neuron (the table as
it would be if phase 1 stopped there and phase 2 ran), unadapted and relearned, and the ratios to the
nominal table's error on the nominal arm; the last row is checked to equal ``relearn()``'s result.  Test set: uniform random points (seed
12345) plus every cell corner and centre.  Goal (n = 20, <= 20 moves per neuron): mean <= 1.2x,
max <= 1.5x.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.learning import (RELEARN_HEADROOM, Learner, arm_errors, correction_gradient, relearn,  # noqa: E402
                                     relearn_config, with_headroom)
from fixedpoint_som.measure import test_points  # noqa: E402
from fixedpoint_som.robot import Workspace, WorkspaceError, builtin  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402


def workspace(arm):
    if arm.name == "puma560":
        return Workspace()
    return Workspace.for_arm(arm)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--moves", type=int, default=20, help="moves per neuron (one per step)")
    ap.add_argument("--points", type=int, default=20000, help="random test points")
    ap.add_argument("--arm", default="puma560")
    ap.add_argument("--joints", default="2", help="joints to wear, e.g. 1,2,3")
    ap.add_argument("--marks", type=int, default=5, help="curve points")
    a = ap.parse_args(argv)
    print(machine())
    arm = builtin(a.arm)
    ws = workspace(arm)
    n = a.n
    t0 = time.perf_counter()
    nominal = with_headroom(build_table(ws, n, 16, 16, 16), RELEARN_HEADROOM)
    ts = test_points(ws, (n, n, n), a.points, 12345)
    c0, _ = arm_errors(nominal, arm, ts.points)
    m0, x0 = c0.mean() * 1e3, c0.max() * 1e3
    print(f"arm {arm.name}, cube centre {ws.centre} m edge {ws.edge} m, n={n} (N={n ** 3}), 16/16/16, "
          f"headroom {math.degrees(RELEARN_HEADROOM):.0f} deg; {len(ts.points)} test points")
    print(f"nominal table on the nominal arm: mean {m0:.4f} mm, max {x0:.4f} mm (built in {time.perf_counter() - t0:.1f} s)")
    cases = []
    for j in (int(v) for v in a.joints.split(",")):
        cases += [(f"joint {j} zero +{d:g} deg", arm.with_offset(j, math.radians(d))) for d in (1, 3, 7.5)]
        cases.append((f"link {j} +1 %", arm.with_link_scale(j, 1.01)))
    summary = []
    for name, changed in cases:
        cu, _ = arm_errors(nominal, changed, ts.points)
        print(f"\n== {name}: unadapted mean {cu.mean() * 1e3:.3f} mm ({cu.mean() * 1e3 / m0:.1f}x), "
              f"max {cu.max() * 1e3:.3f} mm ({cu.max() * 1e3 / x0:.1f}x)")
        print("mode   moves/neuron  unadapted mean/max mm  relearned mean/max mm  ratio mean  ratio max")
        for mode in ("float", "int"):
            cfg = relearn_config((n, n, n), ws.edge, a.moves, mode=mode)
            lr = Learner(ws, cfg, start=nominal, arm=changed)
            marks = [round(cfg.steps * k / a.marks) for k in range(a.marks + 1)]
            t1 = time.perf_counter()
            for k, m in enumerate(marks):
                if k:
                    lr.run(m - marks[k - 1])
                tb = correction_gradient(lr.table(), nominal)
                cr, _ = arm_errors(tb, changed, ts.points)
                mv = m / n ** 3
                print(f"{mode:6s} {mv:12.1f}  {cu.mean() * 1e3:9.3f} / {cu.max() * 1e3:7.3f}    "
                      f"{cr.mean() * 1e3:9.4f} / {cr.max() * 1e3:7.4f}    {cr.mean() * 1e3 / m0:9.3f}  "
                      f"{cr.max() * 1e3 / x0:9.3f}")
            try:
                ref = relearn(nominal, changed, a.moves, mode=mode)
                same = bool((ref.theta == tb.theta).all() and (ref.A == tb.A).all())
            except WorkspaceError as exc:      # the cube fails the changed arm's checks: relearn() refuses
                print(f"       relearn() refuses: {exc}")
                same = "refused"
            ok = cr.mean() * 1e3 <= 1.2 * m0 and cr.max() * 1e3 <= 1.5 * x0 and same is not False
            summary.append((name, mode, cr.mean() * 1e3 / m0, cr.max() * 1e3 / x0, ok))
            print(f"       ({cfg.steps} steps = {cfg.steps} moves in {time.perf_counter() - t1:.1f} s incl. evaluation; "
                  f"last row equals relearn(): {same})")
    met = sum(1 for *_, ok in summary if ok)
    print(f"\nsummary: {met} of {len(summary)} met (goal: mean <= 1.2x, max <= 1.5x of the nominal table's)")
    for name, mode, rm, rx, ok in summary:
        print(f"  {name:24s} {mode:5s} mean {rm:.3f}x  max {rx:.3f}x  {'met' if ok else 'NOT met'}")
    print(machine())


if __name__ == "__main__":
    main()
