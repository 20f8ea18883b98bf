"""The changed (2.4): a redundant arm's table learned with a criterion, against the converged k-joint table and today's
held learned table, at the same n, bits and learning steps.

Usage:  PYTHONPATH=. python benchmarks/learning_redundancy.py [--n 8] [--bits 16,16,16] [--steps-per-neuron 500]
        [--mode int] [--seeds 0,1,2] [--random 100000]

Arm: the PincherX 150 (tests/redundancy/px150.dh), its default cube; criterion: the shoulder's expected angle 0
(``posture`` with expected (nan, 0, nan, nan): the other joints free).  Tables:

  held, learned:      today's learning (``fixedpoint_som.learning.train``) of the three-joint table, the wrist held
                      at 0 (the arm file's hold);
  k = 4, learned:     the four joints (``with_table_joints((0, 1, 2, 3))``), learned without a criterion (the fine
                      move explores, ``k_joint_format``'s formats);
  converged, wrist w, gain: ``fixedpoint_som.redundancy.build_resolved`` (R.2) with the gain ``pinv`` (J^+) or
                      ``derivative`` (d q*/d x), stored at the same bits, its continuation seeded by the held posture
                      at the cube centre with the wrist at w (--wrist: the branch);
  changed (2.4), wrist w, gain: the four joints learned with the criterion's null-space term
                      (``fixedpoint_som.redundancy.learn_resolved``) from the same seed posture, the gain's null
                      part removed on every step (``null_gain`` ``pinv``, the default) or driven to the
                      criterion's derivative (``derivative``), each against the converged table of that gain, for
                      --fractions of today's steps; the branch column says which side of the wrist its neurons
                      ended on.

Printed per table: the shoulder's mean and max deviation from its expected angle over --random uniform points of the
cube (seed 11; the integer lookup's answer; the same points for every table; ``flagged``: the share of them the lookup
flags, an answer past a joint limit saturated there), e_max and e_mean over the error protocol
(``measure.evaluate``: corners, centres, --random points, the worst-case candidates), the learning steps, the branch,
and for a learned table the inset of its outer prototypes (the mean distance, in cells, by which the prototypes of
the lattice's outer layers lie inside their lattice centres along the face normal; 0 for a converged table) and,
for the changed (2.4), its mean and max deviation over the converged table's of the branch its seed names; then
how many runs kept their branch and the ratios the claim names.  Under each run of the ``pinv`` gain: the converged
table's entries built at that run's own prototypes (the criterion's posture resolved at each learned w_c, A_c = J^+,
the same bits) and the largest |Theta_c - q*(w_c)|: how much of the run's ratio is where its prototypes lie rather
than what (2.4') learned there.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.learning import LearnConfig, Schedule, k_joint_format, train  # noqa: E402
from fixedpoint_som.lookup import lookup  # noqa: E402
from fixedpoint_som.measure import evaluate  # noqa: E402
from fixedpoint_som.redundancy.learned import NB_W_SHARE, NB_W_START  # noqa: E402
from fixedpoint_som.redundancy import (build_resolved, criterion, default_seed, gain_matrices, learn_resolved,  # noqa: E402
                                      resolve_points)
from fixedpoint_som.robot import Workspace, load_arm  # noqa: E402
from fixedpoint_som.table import FloatTable, quantise_table  # noqa: E402

ARM_FILE = os.path.join(os.path.dirname(__file__), "..", "tests", "redundancy", "px150.dh")
EXPECTED = [np.nan, 0.0, np.nan, np.nan]
JOINT = 1


def deviation(tb, x) -> tuple[float, float, float]:
    """Mean and max |Theta_shoulder(x) - 0| (deg) of the table's answers at x, and the share of x the lookup flags
    (an answer past a joint limit saturates there: refused)."""
    q, status = lookup(tb, x)[:2]
    d = np.degrees(np.abs(q[:, JOINT] - EXPECTED[JOINT]))
    return float(d.mean()), float(d.max()), float(np.count_nonzero(status) / len(x))


def branch(theta) -> str:
    """The wrist's side of the neurons' postures: wrist-up (all > 0), wrist-down (all < 0) or mixed."""
    w = np.asarray(theta)[:, 3]
    return "wrist-up" if (w > 0).all() else ("wrist-down" if (w < 0).all() else "mixed")


def inset(w, ws, n) -> float:
    """The mean inset (cells) of the outer prototypes: for each axis, how far the neurons of the first and the last
    lattice layer lie inside their lattice centres (n^3 lattice, prototypes w (N, 3) m in lattice order)."""
    u = (np.asarray(w, dtype=np.float64) - ws.origin) / (ws.edge / n)          # in cells; lattice centres i + 1/2
    idx = np.indices((n, n, n)).reshape(3, -1).T
    out = []
    for a in range(3):
        out.append(u[idx[:, a] == 0, a] - 0.5)
        out.append((n - 0.5) - u[idx[:, a] == n - 1, a])
    return float(np.mean(np.concatenate(out)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--bits", default="16,16,16", help="r_w,r_theta,r_A")
    ap.add_argument("--steps-per-neuron", type=int, default=500)
    ap.add_argument("--mode", default="int", choices=("int", "float"))
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--random", type=int, default=100_000)
    ap.add_argument("--wrist", default="45,-45", help="the seed posture's wrist (deg): names the branch")
    ap.add_argument("--fractions", default="1", help="learning steps of the changed (2.4) as fractions of today's")
    ap.add_argument("--nbw-share", type=float, default=NB_W_SHARE,
                    help="the changed (2.4)'s (2.2) neighbourhood shrinks over this share of the steps (0.2: today's)")
    ap.add_argument("--nbw-start", type=float, default=NB_W_START,
                    help="the changed (2.4)'s (2.2) neighbourhood's starting sigma (lattice steps; 0.3: the winner alone)")
    ap.add_argument("--gamma-w-share", type=float, default=0.2,
                    help="the changed (2.4)'s (2.2) rate falls 0.1 -> 1e-4 over this share of the steps (0.2: today's)")
    a = ap.parse_args(argv)
    bits = tuple(int(v) for v in a.bits.split(","))
    seeds = [int(v) for v in a.seeds.split(",")]
    print(machine())
    arm = load_arm(ARM_FILE)
    ws3 = Workspace.for_arm(arm)
    arm4 = arm.with_table_joints((0, 1, 2, 3))
    ws4 = Workspace.for_arm(arm4)
    x = ws3.origin + ws3.edge * np.random.default_rng(11).random((a.random, 3))
    steps = a.steps_per_neuron * a.n ** 3
    print(f"arm {arm.name}, cube centre {ws3.centre} m edge {ws3.edge} m; n = {a.n}, r_w,r_theta,r_A = {a.bits}; "
          f"{steps} learning steps ({a.steps_per_neuron} per neuron), mode {a.mode}, seeds {a.seeds}; "
          f"shoulder expected at 0; protocol with {a.random} random points; the changed (2.4)'s (2.2) "
          f"neighbourhood from sigma {a.nbw_start:g} over {a.nbw_share:g} of the steps, its rate over {a.gamma_w_share:g}")
    print(f"{'table':40s} {'seed':>4s} {'dev mean deg':>12s} {'dev max deg':>11s} {'e_max mm':>9s} {'e_mean mm':>9s} "
          f"{'steps':>8s} {'branch':>10s} {'inset':>6s} {'/ named conv.':>14s} {'s':>6s} {'flagged':>8s}")
    rows = {}

    def report(name, seed, tb, nsteps, dt, br="", w=None, named=None):
        dm, dx, fl = deviation(tb, x)
        st = evaluate(tb, n_random=a.random)
        rows.setdefault(name, []).append((dm, dx, st["e_max_mm"], st["e_mean_mm"], nsteps, br))
        ins = f"{inset(w, ws3, a.n):6.3f}" if w is not None else f"{'-':>6s}"
        rat = f"{dm / named[0]:6.2f} {dx / named[1]:6.2f}x" if named is not None and named[0] > 1e-2 else f"{'-':>14s}"
        print(f"{name:40s} {seed:>4} {dm:12.3f} {dx:11.3f} {st['e_max_mm']:9.4f} {st['e_mean_mm']:9.4f} "
              f"{nsteps if nsteps else '-':>8} {br:>10s} {ins} {rat:>14s} {dt:6.1f} {100 * fl:7.2f}%", flush=True)
        return dm, dx

    fmt4 = k_joint_format(ws4, *bits)
    kept = []
    for seed in seeds:
        cfg = LearnConfig(shape=(a.n,) * 3, steps=steps, mode=a.mode, r_w=bits[0], r_theta=bits[1], r_A=bits[2],
                          seed=seed)
        t0 = time.perf_counter()
        lr = train(ws3, cfg)
        report("held, learned", seed, lr.table, steps, time.perf_counter() - t0, w=lr.w)
        t0 = time.perf_counter()
        lr = train(ws4, cfg, fmt=fmt4)
        report("k = 4, learned", seed, lr.table, steps, time.perf_counter() - t0, w=lr.w)
    prefer = criterion("posture", ws4.arm.table_chain, expected=EXPECTED)
    for wrist in (float(v) for v in a.wrist.split(",")):
        q0 = default_seed(ws4)
        q0[3] = np.radians(wrist)
        for gain, null_gain in (("pinv", "pinv"), ("derivative", "derivative")):
            t0 = time.perf_counter()
            rt = build_resolved(ws4, a.n, "posture", arguments={"expected": EXPECTED}, seed=q0, gain=gain)
            tag = f"wrist {wrist:+.0f}, {gain}"
            named = report(f"converged, {tag}", "-", quantise_table(rt.table, *bits), 0, time.perf_counter() - t0,
                           branch(rt.table.theta))
            want = branch(rt.table.theta)
            for frac in (float(v) for v in a.fractions.split(",")):
                for seed in seeds:
                    T = int(round(frac * steps))
                    cfg = LearnConfig(shape=(a.n,) * 3, steps=T, mode=a.mode, r_w=bits[0], r_theta=bits[1],
                                      r_A=bits[2], seed=seed, null_gain=null_gain,
                                      gamma_w=Schedule("exponential", 0.1, 1e-4,
                                                       steps=max(1, int(a.gamma_w_share * T))))
                    t0 = time.perf_counter()
                    lr = learn_resolved(ws4, cfg, "posture", arguments={"expected": EXPECTED}, seed=q0,
                                        nb_w_share=a.nbw_share, nb_w_start=a.nbw_start)
                    report(f"changed (2.4), {tag}" + (f", {frac:g} of the steps" if frac != 1 else ""), seed,
                           lr.table, T, time.perf_counter() - t0, branch(lr.theta), w=lr.w, named=named)
                    kept.append(branch(lr.theta) == want)
                    if gain == "pinv":
                        # the converged table's entries (R.2) at this run's own prototypes: the criterion's posture
                        # resolved at each learned w_c from the learned Theta_c, A_c = J^+ there, the same bits
                        r = resolve_points(ws4.arm.table_chain, lr.w, lr.theta, prefer)
                        at_w = FloatTable(ws4, (a.n,) * 3, lr.w, r.q, gain_matrices(ws4.arm.table_chain, lr.w, r.q,
                                                                                      prefer, "pinv", ws4.edge / a.n))
                        dm, dx, _ = deviation(quantise_table(at_w, *bits), x)
                        print(f"{'  converged at its prototypes':40s} {seed:>4} {dm:12.3f} {dx:11.3f} "
                              f"{'':9s} {'':9s} {'':>8s} {'':>10s} {'':>6s} {dm / named[0]:6.2f} {dx / named[1]:6.2f}x"
                              f"   (|Theta_c - q*(w_c)| max {np.degrees(np.abs(lr.theta - r.q)).max():.3f} deg)",
                              flush=True)
    print(f"the changed (2.4)'s runs that ended on the branch their seed names: {sum(kept)} of {len(kept)}")
    held = np.mean([r[:5] for r in rows["held, learned"]], axis=0)
    conv = {(r[5], name.split(", ")[2]): r for name, v in rows.items() if name.startswith("converged") for r in v}
    print("the changed (2.4)'s runs grouped by the branch they ended on, against the converged table of that branch "
          "and gain (means over the runs):")
    groups = {}
    for name, v in rows.items():
        if name.startswith("changed"):
            parts = name.split(", ")
            for r in v:
                groups.setdefault((parts[2], r[5], r[4]), []).append(r[:5])
    for (gain, br, T), v in sorted(groups.items()):
        r = np.mean(v, axis=0)
        c = conv.get((br, gain))
        if c is None:
            ratio = "no converged table on it"
        elif c[0] > 1e-2:
            ratio = f"dev mean {r[0] / c[0]:.2f}x, dev max {r[1] / c[1]:.2f}x, e_max {r[2] / c[2]:.2f}x"
        else:
            ratio = f"its dev mean {c[0]:.3f} deg, max {c[1]:.3f} deg, e_max {r[2] / c[2]:.2f}x"
        print(f"  {gain:10s} {br:10s} {T:>7} steps ({len(v)} runs): dev mean {r[0]:.3f} deg, max {r[1]:.3f} deg, "
              f"e_max {r[2]:.3f} mm; / converged: {ratio}; / held learned: dev mean {r[0] / held[0]:.3f}x, "
              f"dev max {r[1] / held[1]:.3f}x, e_max {r[2] / held[2]:.2f}x, steps {T / held[4]:.2f}x")


if __name__ == "__main__":
    main()
