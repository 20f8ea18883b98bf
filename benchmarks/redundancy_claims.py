"""The paper's movement restrictions at the float level: a redundant arm's self-motion resolved by a criterion,
against holding the extra joint fixed (today's three-joint table with --hold).

Usage:  PYTHONPATH=. python benchmarks/redundancy_claims.py [--n 10] [--random 2000] [--expected 0]

Arm: the PincherX 150 (tests/redundancy/px150.dh: waist, shoulder, elbow, wrist pitch to the gripper point, four
joints for a 3-D point: one redundant), its default cube (centre (0.25, 0, 0.15) m, edge 0.1 m).  Targets: the
n^3 lattice centres, and --random uniform points of the cube (seed 5), each of those resolved from the solution
of its nearest lattice point (no continuation between them).
  held:       the wrist held at 0 (the arm file's hold), shoulder/elbow/waist from the workspace's inverse on its
              branch: what a three-joint table stores today;
  held, best: the wrist held at the one value of -90..90 deg (step 15) that is best for the claim at hand;
  resolved:   ``resolve_lattice`` (R.1) with the criterion, continuation from the centre's held posture with the
              wrist at -45 deg (the wrist-down branch).
Claims: expected angle (the shoulder's expected value --expected rad, weight 1, the other joints free): mean and
max |q2 - expected|; joint limits (criteria ``limits``, Liegeois' cost, and ``margin``, the smallest margin):
the smallest margin to any limit over all targets (deg) and Liegeois' cost; energy: the mean
potential energy with stated link masses (upper arm 0.10 kg, forearm 0.09 kg, wrist and gripper 0.12 kg at their
segments' middles -- assumed for this benchmark, not the manufacturer's figures).  Every target's task error and
convergence are counted: a target not solved is reported, never averaged in silently.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.redundancy import KChain, Masses, criterion, resolve_lattice, resolve_points  # noqa: E402
from fixedpoint_som.robot import Workspace, load_arm  # noqa: E402
from fixedpoint_som.table import lattice_centres  # noqa: E402

ARM_FILE = os.path.join(os.path.dirname(__file__), "..", "tests", "redundancy", "px150.dh")
MASSES = (0.0, 0.10, 0.09, 0.12)
HOLDS_DEG = tuple(range(-90, 91, 15))


def solve(chain, pts, shape, rnd, seed, crit, active=None):
    """Lattice by continuation, then the random points from their nearest neuron's solution: (q_lattice, q_random,
    unsolved count, time s)."""
    t0 = time.perf_counter()
    lat = resolve_lattice(chain, pts, shape, seed, crit, active=active)
    near = np.argmin(((rnd[:, None, :] - pts[None]) ** 2).sum(axis=2), axis=1)
    rr = resolve_points(chain, rnd, lat.q[near], crit, active=active)
    ok = np.concatenate([lat.solved, rr.solved])
    err = np.concatenate([lat.error, rr.error])
    return lat, rr, Unsolved(ok, err), time.perf_counter() - t0


class Unsolved:
    """The targets a resolution did not reach to the task tolerance: counted, their largest error stated, and left
    out of the statistics (``ok``)."""

    def __init__(self, ok, err):
        self.ok, self.err = ok, err

    def __eq__(self, other):          # "bad == 0": every target solved
        return int((~self.ok).sum()) == other

    def __bool__(self):
        return bool((~self.ok).any())

    def __str__(self):
        n = int((~self.ok).sum())
        if not n:
            return "every target solved to 1e-9 m"
        return (f"{n} targets not solved to 1e-9 m (largest task error {self.err[~self.ok].max():.2g} m; "
                f"left out of the statistics below)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--random", type=int, default=2000)
    ap.add_argument("--expected", type=float, default=0.0, help="the shoulder's expected value (rad)")
    a = ap.parse_args(argv)
    print(machine())
    arm = load_arm(ARM_FILE)
    ws = Workspace.for_arm(arm)
    chain = KChain(arm)
    shape = (a.n,) * 3
    pts = lattice_centres(ws, shape)
    rnd = ws.origin + ws.edge * np.random.default_rng(5).random((a.random, 3))
    allpts = np.concatenate([pts, rnd])
    print(f"arm {arm.name} ({chain.k} joints: {', '.join(chain.names)}), cube centre {ws.centre} m edge {ws.edge} m; "
          f"{len(pts)} lattice points + {len(rnd)} random points")
    held = chain.held_posture(ws.ik(allpts))
    seed = chain.held_posture(ws.ik(np.array([ws.centre])))[0]
    seed_down = seed.copy()
    seed_down[3] = np.radians(-45)
    lim = chain.limits
    full = np.ones(chain.k, bool)
    wrist_held = np.array([True, True, True, False])

    def held_at(deg):
        s = seed.copy()
        s[3] = np.radians(deg)
        lat, rr, bad, _ = solve(chain, pts, shape, rnd, s, "limits", active=wrist_held)
        return np.concatenate([lat.q, rr.q]), int((~bad.ok).sum())

    holds = {d: held_at(d) for d in HOLDS_DEG}

    def margin(q):
        return np.degrees(np.minimum(q - lim[:, 0], lim[:, 1] - q).min(axis=1))

    # -- expected angle
    e = a.expected
    crit = criterion("posture", chain, expected=[np.nan, e, np.nan, np.nan])
    lat, rr, bad, dt = solve(chain, pts, shape, rnd, seed_down, crit)
    q = np.concatenate([lat.q, rr.q])
    dev = np.abs(q[:, 1] - e)[bad.ok]
    dh = np.abs(held[:, 1] - e)[bad.ok]
    best = min(((d, np.abs(qh[:, 1] - e)[bad.ok]) for d, (qh, b) in holds.items() if b == 0), key=lambda t: t[1].mean())
    print(f"\nexpected angle: shoulder expected {e:g} rad ({np.degrees(e):g} deg); resolved in {dt:.1f} s, "
          f"{bad}; neighbour step {np.degrees(lat.neighbour_step):.1f} deg "
          f"(held: {np.degrees(np.abs(np.diff(held[:len(pts)].reshape(*shape, 4), axis=0)).max()):.1f} deg along i)")
    print(f"  {'':22s} {'mean dev deg':>12s} {'max dev deg':>12s}")
    print(f"  {'held (wrist 0)':22s} {np.degrees(dh.mean()):12.3f} {np.degrees(dh.max()):12.3f}")
    print(f"  {f'held, best (wrist {best[0]})':22s} {np.degrees(best[1].mean()):12.3f} {np.degrees(best[1].max()):12.3f}")
    print(f"  {'resolved':22s} {np.degrees(dev.mean()):12.3f} {np.degrees(dev.max()):12.3f}")
    print(f"  held / resolved: mean {dh.mean() / dev.mean():.1f}x, max {dh.max() / dev.max():.1f}x; "
          f"best held / resolved: mean {best[1].mean() / dev.mean():.1f}x, max {best[1].max() / dev.max():.1f}x "
          f"(goal >= 3x); targets where the expected value is reached to 0.01 deg: {(dev < np.radians(0.01)).mean():.1%}")
    q = q[bad.ok]
    at_lim = np.isclose(q, lim[:, 0], atol=1e-9) | np.isclose(q, lim[:, 1], atol=1e-9)
    print(f"  where it is not: {at_lim.any(axis=1)[dev >= np.radians(0.01)].mean():.1%} of those hold a joint at its "
          f"limit (the expected value lies outside the self-motion's reach within the limits)")

    # -- joint limits
    lc = criterion("limits", chain)
    best = max(((d, margin(qh)) for d, (qh, b) in holds.items() if b == 0), key=lambda t: t[1].min())
    every = np.ones(len(allpts), bool)
    rows = [("held (wrist 0)", held, every), (f"held, best (wrist {best[0]})", holds[best[0]][0], every)]
    for cname in ("limits", "margin"):
        lat, rr, bad, dt = solve(chain, pts, shape, rnd, seed_down, cname)
        rows.append((f"resolved, {cname}", np.concatenate([lat.q, rr.q]), bad.ok))
        print(f"\njoint limits, criterion {cname}: resolved in {dt:.1f} s, {bad}")
    print(f"  {'':22s} {'min margin deg':>14s} {'mean smallest margin deg':>24s} {'Liegeois cost':>13s}")
    for name, qq, ok in rows:
        qq = qq[ok]
        print(f"  {name:22s} {margin(qq).min():14.2f} {margin(qq).mean():24.2f} {lc.evaluate(chain, qq)[0].mean():13.5f}")

    # -- energy
    ec = criterion("energy", chain, masses=Masses.on_links(MASSES))
    lat, rr, bad, dt = solve(chain, pts, shape, rnd, seed_down, ec)
    q = np.concatenate([lat.q, rr.q])[bad.ok]
    best = min(((d, ec.evaluate(chain, qh[bad.ok])[0]) for d, (qh, b) in holds.items() if b == 0),
               key=lambda t: t[1].mean())
    print(f"\nenergy (masses {MASSES} kg on the link segments, g = 9.81): resolved in {dt:.1f} s, {bad}")
    print(f"  {'':22s} {'mean U mJ':>10s} {'max U mJ':>10s}")
    for name, u in (("held (wrist 0)", ec.evaluate(chain, held[bad.ok])[0]), (f"held, best (wrist {best[0]})", best[1]),
                    ("resolved", ec.evaluate(chain, q)[0])):
        print(f"  {name:22s} {u.mean() * 1e3:10.2f} {u.max() * 1e3:10.2f}")
    unreached = {d: b for d, (qh, b) in holds.items() if b}
    if unreached:
        print(f"\nheld tables left out of 'best' because some targets are not reachable with that wrist hold: "
              + ", ".join(f"{d} deg ({b} targets)" for d, b in unreached.items()))
    print(machine())


if __name__ == "__main__":
    main()
