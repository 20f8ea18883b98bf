"""The paper's movement restrictions measured on redundant arms: each claim of a table whose postures a criterion
chose, against the three-joint table that holds the extra joint (fixedpoint_som.redundancy.claims).

Usage:  PYTHONPATH=. python benchmarks/redundancy_claims.py [--n 8] [--targets 100000] [--seed 5] [--arm px150|panda4]

Arms: the PincherX 150 (built-in px150: waist, shoulder, elbow, wrist angle to the gripper point; the held table
holds the wrist at 0), masses from tests/redundancy/px150.urdf; the Franka Panda's first four joints to its wrist
centre (fixedpoint_som/robot/arms/panda4.dh; the held table holds joint 3 at 0), the toolbox's link masses.
Tables: n^3 neurons at the cell centres; the held one converged (section 4), the resolved ones from
``resolve_lattice`` (continuation), A_c = J^+; both answered by (4.1) at --targets uniform random targets of the
cube (seed --seed): in float64, then stored at --bits (the same n and bits for both) and answered by the integer
lookup.  Every figure below is over those targets.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.redundancy.claims import measure, panda4_case, px150_case  # noqa: E402

URDF = os.path.join(os.path.dirname(__file__), "..", "tests", "redundancy", "px150.urdf")


def report(r) -> str:
    """The claims of one :func:`measure` result as text."""
    h = r["held_table"]
    r = {k: v for k, v in r.items() if not k.startswith("_")}
    level = "float64" if r["bits"] is None else f"stored at r_w/r_theta/r_A = {'/'.join(map(str, r['bits']))} bits"
    lines = [f"\narm {r['arm']} ({level}): cube centre {tuple(r['centre'])} m edge {r['edge']} m, n = {r['n']} "
             f"({r['n'] ** 3} neurons), {r['targets']} random targets (seed {r['seed']}); held table: {r['held']}; "
             f"held e_max {h['e_max_mm']:.3f} mm, e_mean {h['e_mean_mm']:.3f} mm, answers outside the joint limits "
             f"{h['outside_limits']}, flagged by the lookup {h['flagged']}"]
    if "expected" in r:
        e = r["expected"]
        d1 = e["derivative_gain"]
        lines += [f"  expected angle ({e['joint']} expected {e['expected_rad']:g} rad): mean / max deviation held "
                  f"{e['held_mean_deg']:.2f} / {e['held_max_deg']:.2f} deg, resolved {e['mean_deg']:.2f} / "
                  f"{e['max_deg']:.2f} deg: {e['held_mean_deg'] / e['mean_deg']:.1f}x / "
                  f"{e['held_max_deg'] / e['max_deg']:.1f}x smaller (goal >= 3x); e_max {e['e_max_mm']:.3f} mm = "
                  f"{e['e_max_mm'] / h['e_max_mm']:.2f}x the held table's (goal <= 1.1x); outside limits "
                  f"{e['outside_limits']}; unsolved neurons {e['unsolved_neurons']}",
                  f"    with the derivative gain (A_c = d q*/d x): {d1['mean_deg']:.2f} / {d1['max_deg']:.2f} deg "
                  f"at e_max {d1['e_max_mm']:.3f} mm ({d1['e_max_mm'] / h['e_max_mm']:.2f}x); outside limits "
                  f"{d1['outside_limits']}"]
    if "limits" in r:
        m = r["limits"]
        lines.append(f"  joint limits (criterion margin): smallest margin over the targets held "
                     f"{m['held_min_margin_deg']:.2f} deg, resolved {m['min_margin_deg']:.2f} deg; mean smallest margin "
                     f"{m['held_mean_margin_deg']:.2f} -> {m['mean_margin_deg']:.2f} deg; the limiting joint (targets) "
                     f"held {m['held_limiting']}, resolved {m['limiting']}; e_max {m['e_max_mm']:.3f} mm "
                     f"({m['e_max_mm'] / h['e_max_mm']:.2f}x); outside limits {m['outside_limits']}")
    if "energy" in r:
        u = r["energy"]
        lines.append(f"  energy ({u['masses_kg']:.3f} kg: {u['note']}): mean potential energy held "
                     f"{u['held_mean_J']:.3f} J, resolved {u['mean_J']:.3f} J ({100 * (1 - u['mean_J'] / u['held_mean_J']):.1f} % "
                     f"less); max {u['held_max_J']:.3f} -> {u['max_J']:.3f} J; e_max {u['e_max_mm']:.3f} mm "
                     f"({u['e_max_mm'] / h['e_max_mm']:.2f}x); outside limits {u['outside_limits']}")
    if "obstacle" in r:
        o = r["obstacle"]
        lines.append(f"  obstacle (box centre {tuple(o['box_centre'])} m, half extents {tuple(o['box_half'])} m; links as "
                     f"capsules of radius {o['radii_m'][0]} m): the held table's links meet it at {o['held_meets']} of "
                     f"{r['targets']} targets (deepest {-o['held_min_clearance_mm']:.1f} mm); resolved (clearance): "
                     f"{o['blocked_neurons']} of {o['neurons']} neurons blocked, {o['refused']} targets refused "
                     f"({100 * o['refused_fraction']:.2f} % of the cube), answered targets whose links meet it: "
                     f"{o['answered_meets']} (smallest clearance {o['answered_min_clearance_mm']:.1f} mm); e_max "
                     f"{o.get('e_max_mm', float('nan')):.3f} mm; outside limits {o['outside_limits']}")
    if "post" in r:
        o = r["post"]
        lines.append(f"  obstacle in the cube (box centre {tuple(o['box_centre'])} m, half extents {tuple(o['box_half'])} m): "
                     f"the held table's links meet it at {o['held_meets']} targets; resolved (clearance): "
                     f"{o['blocked_neurons']} of {o['neurons']} neurons blocked, {o['refused']} targets refused "
                     f"({100 * o['refused_fraction']:.2f} % of the cube), answered targets whose links meet it: "
                     f"{o['answered_meets']} (smallest clearance {o['answered_min_clearance_mm']:.1f} mm); of "
                     f"{o['refused_checked']} refused targets searched (the held joint over its range, the other joints "
                     f"by Newton from both tables' postures) {o['refused_free_found']} have a posture clear of it: the "
                     f"fraction of the cube that cannot be reached without meeting it is about "
                     f"{100 * o['unreachable_fraction_estimate']:.1f} % (an upper estimate: the search may miss a clear "
                     f"posture); e_max {o.get('e_max_mm', float('nan')):.3f} mm; "
                     f"outside limits {o['outside_limits']}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--targets", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--arm", choices=("px150", "panda4"), action="append")
    ap.add_argument("--bits", default="16,16,16", help="r_w,r_theta,r_A of the stored tables ('float': float64 only)")
    a = ap.parse_args(argv)
    print(machine())
    cases = {"px150": lambda: px150_case(URDF), "panda4": panda4_case}
    bits = None if a.bits == "float" else tuple(int(v) for v in a.bits.split(","))
    for name in a.arm or list(cases):
        for b in ((None,) if bits is None else (None, bits)):
            t0 = time.perf_counter()
            try:
                r = measure(cases[name](), n=a.n, M=a.targets, seed=a.seed, bits=b)
            except ValueError as exc:
                print(f"\narm {name}, stored at {'/'.join(map(str, b))} bits: not measured: {exc}")
                continue
            print(report(r) + f"\n  ({time.perf_counter() - t0:.1f} s)")
    print(machine())


if __name__ == "__main__":
    main()
