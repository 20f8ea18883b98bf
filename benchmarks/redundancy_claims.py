"""The paper's movement restrictions measured on redundant arms: each claim of a table whose postures a criterion
chose, against the three-joint table that holds the extra joint (fixedpoint_som.redundancy.claims).

Usage:  PYTHONPATH=. python benchmarks/redundancy_claims.py [--n 8] [--targets 100000] [--seed 5] [--arm px150|panda4|panda6]
        [--bits 16,16,16] [--learned [--mode int|float] [--learn-seeds 0] [--start seed|optimum] [--explore RAD]
        [--null-gain pinv|derivative|none] [--null-cap RAD]]

Arms: the PincherX 150 (built-in px150: waist, shoulder, elbow, wrist angle to the gripper point; the held table
holds the wrist at 0), masses from tests/redundancy/px150.urdf; the Franka Panda's first four joints to its wrist
centre (fixedpoint_som/robot/arms/panda4.dh; the held table holds joint 3 at 0), the toolbox's link masses; its first
six joints to the Franka Hand's tool centre point (panda6.dh, a three-dimensional self-motion; the held table holds
joints 3, 5 and 6 at 0, 0 and 2 rad; not in the default list of arms).
Tables: n^3 neurons at the cell centres; the held one converged (section 4), the resolved ones from
``resolve_lattice`` (continuation), A_c = J^+; both answered by (4.1) at --targets uniform random targets of the
cube (seed --seed): in float64, then stored at --bits (the same n and bits for both) and answered by the integer
lookup.  Every figure below is over those targets.

--learned: beside each claim's converged table (stored at --bits only), the table learned with the robot in the loop
and the same criterion by the changed (2.4) (``fixedpoint_som.redundancy.claims.measure_learned``: learn_resolved
from the criterion's posture at the cube centre (--start seed: the converged continuation's seed posture), today's
500 learning steps per neuron, --mode, each of
--learn-seeds), answered by the integer lookup at the same targets; printed with the same figures, its ratio to the
converged table's (the way meaningful for the claim) and PASS / FAIL against 1.2x.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.redundancy.claims import LEARN_STARTS, RATIO_GOAL, measure, measure_learned, panda4_case, panda6_case, px150_case  # noqa: E402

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


def verdict(c) -> str:
    """PASS / FAIL: the ratio against 1.2x, then whether every answer is inside the joint limits (``why``)."""
    return (f"ratio {'PASS' if c['ratio_holds'] else 'FAIL'}, " + ("PASS" if c["holds"] else f"FAIL ({'; '.join(c['why'])})"))


def report_learned(r) -> str:
    """The learned counterpart of each claim (:func:`measure_learned`) beside the converged table's figures."""
    cv = r["converged"]
    lines = [f"  learned by the changed (2.4), {r['mode']} mode, learning seed {r['learn_seed']}: {r['steps']} learning "
             f"steps = {r['steps_ratio']:.2f}x today's learning of the held table ({r['held_steps']}: 500 per neuron), "
             f"and {r['rest_moves']} robot moves before the first step (the start posture's Jacobian; start: "
             f"{'the seed posture' if r['start'] == 'seed' else 'the criterion posture at the cube centre'}); learner options "
             f"{r['config'] or 'its defaults'}; goal: within {RATIO_GOAL}x of the converged table"]

    def common(f):
        """The learned table's errors, joint limits, lookup flags and Theta_c against the criterion's own posture."""
        return (f"e_max {f.get('e_max_mm', float('nan')):.3f} mm, outside limits {f['outside_limits']}, flagged by the "
                f"lookup {f['flagged']} ({100 * f['flagged'] / r['targets']:.2f} %: saturated at a limit); Theta_c off the criterion's posture at its own prototype max "
                f"{f['offset_max_deg']:.2f} deg, mean {f['offset_mean_deg']:.2f} deg; A_c's null part (J^+'s: 0) median "
                f"{f['gain_null_median']:.3f}, max {f['gain_null_max']:.3f} rad/m, |J A_c - I| median "
                f"{f['gain_inverse_median']:.3f}, max {f['gain_inverse_max']:.3f}")
    if "expected" in r:
        c, f, k = r["expected"], r["expected"]["learned"], cv["expected"]
        lines.append(f"    expected angle: mean / max deviation learned {f['mean_deg']:.2f} / {f['max_deg']:.2f} deg, "
                     f"converged {k['mean_deg']:.2f} / {k['max_deg']:.2f} deg: learned / converged "
                     f"{c['ratios']['mean']:.2f}x / {c['ratios']['max']:.2f}x {verdict(c)}; {common(f)}")
    if "limits" in r:
        c, f, k = r["limits"], r["limits"]["learned"], cv["limits"]
        lines.append(f"    joint limits: smallest margin learned {f['min_margin_deg']:.2f} deg, converged "
                     f"{k['min_margin_deg']:.2f} deg (held {k['held_min_margin_deg']:.2f}): converged / learned "
                     f"{c['ratios']['margin']:.2f}x (a margin is better when larger) {verdict(c)}; mean smallest margin "
                     f"{f['mean_margin_deg']:.2f} deg (converged {k['mean_margin_deg']:.2f}); limiting {f['limiting']}; "
                     f"{common(f)}")
    if "energy" in r:
        c, f, k = r["energy"], r["energy"]["learned"], cv["energy"]
        lines.append(f"    energy: mean potential energy learned {f['mean_J']:.3f} J, converged {k['mean_J']:.3f} J, "
                     f"held {k['held_mean_J']:.3f} J: the reduction from the held table's, (held - learned) / (held - "
                     f"converged) = {c['ratios']['reduction']:.3f} (the energy's zero is arbitrary; goal >= "
                     f"{1 / RATIO_GOAL:.3f}) {verdict(c)}; {common(f)}")
    for name, title in (("obstacle", "obstacle"), ("post", "obstacle in the cube")):
        if name not in r:
            continue
        c, f, k = r[name], r[name]["learned"], cv[name]
        lines.append(f"    {title}: learned {f['blocked_neurons']} of {f['neurons']} neurons blocked, "
                     f"{f['refused_by_status']} of {r['targets']} targets refused by the lookup's STATUS_BLOCKED "
                     f"({100 * f['refused_fraction']:.2f} %; converged {100 * k['refused_fraction']:.2f} %): learned / "
                     f"converged {c['ratios']['refused']:.2f}x; answered targets whose links meet it "
                     f"{f['answered_meets']} (smallest clearance {f['answered_min_clearance_mm']:.1f} mm; refused ones "
                     f"that would have met it {f['refused_would_meet']}) {verdict(c)}; {common(f)}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--targets", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--arm", choices=("px150", "panda4", "panda6"), action="append")
    ap.add_argument("--bits", default="16,16,16", help="r_w,r_theta,r_A of the stored tables ('float': float64 only)")
    ap.add_argument("--learned", action="store_true",
                    help="also each claim's table learned by the changed (2.4), beside the converged one (stored only)")
    ap.add_argument("--mode", default="int", choices=("int", "float"), help="the learner's arithmetic (--learned)")
    ap.add_argument("--learn-seeds", default="0", help="learning seeds (--learned)")
    ap.add_argument("--start", default="optimum", choices=LEARN_STARTS,
                    help="where the learned neurons start (--learned): the case's seed posture, or the criterion's "
                         "posture at the cube centre")
    ap.add_argument("--null-gain", default=None, choices=("pinv", "derivative", "none"),
                    help="what the learning does to the gain's null part (--learned; default the learner's own, pinv)")
    ap.add_argument("--explore", type=float, default=None,
                    help="the learner's fine-move exploration (rad; --learned; default the learner's own)")
    ap.add_argument("--null-cap", type=float, default=None,
                    help="the largest criterion step per self-motion direction (rad; --learned; default the "
                         "learner's own)")
    a = ap.parse_args(argv)
    print(machine())
    cases = {"px150": lambda: px150_case(URDF), "panda4": panda4_case, "panda6": panda6_case}
    bits = None if a.bits == "float" else tuple(int(v) for v in a.bits.split(","))
    if a.learned and bits is None:
        ap.error("--learned needs stored bits (a learned table is stored in fixed point)")
    for name in a.arm or ["px150", "panda4"]:
        for b in ((None,) if bits is None else ((bits,) if a.learned else (None, bits))):
            t0 = time.perf_counter()
            try:
                r = measure(cases[name](), n=a.n, M=a.targets, seed=a.seed, bits=b)
            except ValueError as exc:
                print(f"\narm {name}, stored at {'/'.join(map(str, b))} bits: not measured: {exc}")
                continue
            print(report(r) + f"\n  ({time.perf_counter() - t0:.1f} s)", flush=True)
            for ls in (int(v) for v in a.learn_seeds.split(",")) if a.learned else ():
                t0 = time.perf_counter()
                lr = measure_learned(cases[name](), n=a.n, M=a.targets, seed=a.seed, bits=b, mode=a.mode,
                                     learn_seed=ls, converged=r, start=a.start,
                                     **({} if a.explore is None else {"explore": a.explore}),
                                     **({} if a.null_cap is None else {"null_cap": a.null_cap}),
                                     **({} if a.null_gain is None else {"null_gain": a.null_gain}))
                print(report_learned(lr) + f"\n  ({time.perf_counter() - t0:.1f} s)", flush=True)
    print(machine())


if __name__ == "__main__":
    main()
