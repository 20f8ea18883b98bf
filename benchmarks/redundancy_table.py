"""A redundant arm's converged k-joint table against today's held table, at the same n and bits.

Usage:  PYTHONPATH=. python benchmarks/redundancy_table.py [--n 8] [--bits 12,12,12] [--random 100000]

Arm: the PincherX 150 (tests/redundancy/px150.dh; waist, shoulder, elbow, wrist pitch to the gripper point), its
default cube.  Tables, each evaluated by the error protocol (``fixedpoint_som.measure.evaluate``: corners, centres,
--random points, the worst-case candidates) with the certified bound:

  held:       the three-joint table (the wrist held at 0, the arm file's hold), ``fpsom build``'s table;
  k = 4:      ``fixedpoint_som.redundancy.build_resolved`` of the four joints (``with_table_joints((0, 1, 2, 3))``,
              the same cube), continuation from the held posture at the cube centre, for each criterion
              (``posture``: the shoulder expected at 0, the other joints free; ``limits``: Liegeois' cost) and each
              gain (``pinv``: J^+ at the posture; ``derivative``: d q*/d x of the resolved solution).

Printed per table: e_max, e_mean, e_bound (mm), the bits per neuron of (5.1), the largest joint step between lattice
neighbours (deg), the share of 2 x 10^4 random points where the table's answer leaves a joint's limits (the linear
output (4.1) beyond a neuron whose resolved posture sits on a limit), the largest gain |A_ij| (rad/m) and the wrist's
range over the lattice (deg).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.lookup import lookup  # noqa: E402
from fixedpoint_som.measure import evaluate  # noqa: E402
from fixedpoint_som.redundancy import build_resolved  # noqa: E402
from fixedpoint_som.robot import Workspace, load_arm  # noqa: E402
from fixedpoint_som.table import build_table, quantise_table  # noqa: E402

ARM_FILE = os.path.join(os.path.dirname(__file__), "..", "tests", "redundancy", "px150.dh")
CRITERIA = (("posture", {"expected": [np.nan, 0.0, np.nan, np.nan]}), ("limits", {}))


def outside_limits(tb, arm, x) -> float:
    """The share of the points ``x`` whose answer puts a table joint outside its limits."""
    q, _ = lookup(tb, x)
    lim = arm.table_chain.limits
    return float(np.any((q < lim[:, 0]) | (q > lim[:, 1]), axis=1).mean())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--bits", default="12,12,12", help="r_w,r_theta,r_A")
    ap.add_argument("--random", type=int, default=100_000)
    a = ap.parse_args(argv)
    bits = tuple(int(v) for v in a.bits.split(","))
    print(machine())
    arm = load_arm(ARM_FILE)
    ws3 = Workspace.for_arm(arm)
    arm4 = arm.with_table_joints((0, 1, 2, 3))
    ws4 = Workspace.for_arm(arm4)
    x = ws3.origin + ws3.edge * np.random.default_rng(11).random((20_000, 3))
    print(f"arm {arm.name}, cube centre {ws3.centre} m edge {ws3.edge} m; n = {a.n}, r_w,r_theta,r_A = {a.bits}; "
          f"protocol with {a.random} random points")
    print(f"{'table':28s} {'bits/neuron':>11s} {'e_max mm':>9s} {'e_mean mm':>9s} {'e_bound mm':>10s} "
          f"{'step deg':>8s} {'outside limits':>14s} {'max |A| rad/m':>13s} {'wrist deg':>13s} {'build s':>7s}")
    t0 = time.perf_counter()
    held = build_table(ws3, a.n, *bits)
    dt = time.perf_counter() - t0
    st = evaluate(held, n_random=a.random, bound=True)
    g = held.theta.reshape(a.n, a.n, a.n, 3).astype(np.float64) * np.array([f.scale for f in held.fmt.joints])
    step = max(np.abs(np.diff(g, axis=ax)).max() for ax in range(3))
    print(f"{'held (wrist 0)':28s} {held.fmt.bits_per_neuron:11d} {st['e_max_mm']:9.4f} {st['e_mean_mm']:9.4f} "
          f"{st['e_bound_mm']:10.4f} {np.degrees(step):8.2f} {outside_limits(held, arm, x):14.2%} "
          f"{np.abs(held.dequantised().A).max():13.2f} {'held at 0':>13s} {dt:7.1f}")
    for crit, args in CRITERIA:
        for gain in ("pinv", "derivative"):
            t0 = time.perf_counter()
            rt = build_resolved(ws4, a.n, crit, arguments=args, gain=gain)
            tb = quantise_table(rt.table, *bits)
            dt = time.perf_counter() - t0
            st = evaluate(tb, n_random=a.random, bound=True)
            name = f"k = 4, {crit}, {gain}"
            print(f"{name:28s} {tb.fmt.bits_per_neuron:11d} {st['e_max_mm']:9.4f} {st['e_mean_mm']:9.4f} "
                  f"{st['e_bound_mm']:10.4f} {np.degrees(rt.record['neighbour_step_rad']):8.2f} "
                  f"{outside_limits(tb, arm4, x):14.2%} {np.abs(rt.table.A).max():13.2f} "
                  f"{np.degrees(rt.table.theta[:, 3].min()):6.1f}..{np.degrees(rt.table.theta[:, 3].max()):5.1f} {dt:7.1f}"
                  + (f"  ({rt.unconverged} neurons still descending)" if rt.unconverged else ""))


if __name__ == "__main__":
    main()
