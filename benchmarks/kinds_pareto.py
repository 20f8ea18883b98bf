"""Table kinds side by side: bytes at equal maximum error, and the cost of a lookup on a target.

    python benchmarks/kinds_pareto.py [--tolerances 1,0.2] [--kinds llm,trilinear,blend,curvature]
                                      [--target cortex-m3]

For each tolerance every kind is optimised by its own error model (``fpsom optimize --kinds``:
llm by (5.2)/(5.3), the vertex kinds by ``fixedpoint_som.optimum.kinds``), on the default cube
and the full protocol (10^5 random points, seed 0); a tolerance is met by the certified bound
e_bound (docs/certify.md; printed beside the measured e_max).  Bytes are the
bitpacked/32 flash image ((5.1) or its counterpart rounded up to a word); the instructions are
qemu counts of the generated C's lookup in the native layout (-Os, ``--target``, default Cortex-M3),
median of 100 in-range inputs -- deterministic.

Goals (issue 13): at 0.2 mm and at 1 mm the best non-llm kind needs >= 5x fewer image bytes than
the optimised llm table, and its lookup takes <= 250 instructions.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks._common import machine
from firmware_model import targets
from firmware_model.kinds import lookup_instructions
from fixedpoint_som.optimum.kinds import choose_kind
from fixedpoint_som.robot import Workspace
from fixedpoint_som.kinds import parse_kinds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tolerances", default="1,0.2", help="mm, comma separated")
    ap.add_argument("--kinds", default="llm,trilinear,blend,curvature")
    ap.add_argument("--random", type=int, default=100_000)
    ap.add_argument("--quick-model", action="store_true")
    ap.add_argument("--target", choices=targets.names(), default=targets.DEFAULT)
    a = ap.parse_args()
    t = targets.get(a.target)
    ws = Workspace()
    kinds = parse_kinds(a.kinds)
    print(machine())
    print(f"default cube: centre {tuple(ws.centre)} m, edge {ws.edge} m, {ws.config}; protocol "
          f"{a.random} random points, seed 0; bytes = bitpacked/32 image; instructions = {t.title}, native layout")
    models = {}
    ok = True
    for tol in (float(t) for t in a.tolerances.split(",")):
        t0 = time.perf_counter()
        # each kind's own best (its optimiser alone: choose_kind over several kinds stops a kind that cannot beat
        # the fewest certified bytes so far, and this table compares every kind's best)
        rows = [choose_kind(ws, [k], tolerance_mm=tol, n_random=a.random, quick_model=a.quick_model,
                            instructions=lambda tb: lookup_instructions(tb, target=t.name), models=models)["rows"][0]
                for k in kinds]
        res = {"rows": rows}
        print(f"\ntolerance {tol:g} mm ({time.perf_counter() - t0:.0f} s, load {os.getloadavg()[0]:.2f})")
        print(f"{'kind':>10} {'n':>4} {'r_w':>4} {'r_th':>5} {'r_A':>4} {'image bytes':>12} {'e_max mm':>9} "
              f"{'e_bound mm':>10} {'instr':>9} {'llm bytes / this':>17}  note")
        llm = next((r for r in res["rows"] if r["kind"] == "llm"), None)
        for r in res["rows"]:
            if r.get("e_max_mm") is None:
                print(f"{r['kind']:>10}  {r['note']}")
                continue
            ratio = llm["image_bytes"] / r["image_bytes"] if llm else float("nan")
            print(f"{r['kind']:>10} {r['n']:>4} {r['r_w']:>4} {r['r_theta']:>5} {r['r_A'] or '-'!s:>4} "
                  f"{r['image_bytes']:>12} {r['e_max_mm']:>9.4f} {r.get('e_bound_mm') or float('nan'):>10.4f} "
                  f"{r.get('target_instructions', 0):>9} "
                  f"{ratio:>17.1f}  {r['note']}")
        others = [r for r in res["rows"] if r["kind"] != "llm" and r.get("met")]
        if llm and others:
            fast = [r for r in others if r["target_instructions"] <= 250]
            best_fast = min(fast, key=lambda r: (r["image_bytes"], r["e_max_mm"])) if fast else None
            best = min(others, key=lambda r: (r["image_bytes"], r["e_max_mm"]))
            g1 = llm["image_bytes"] / best["image_bytes"]
            print(f"goal >= 5x fewer bytes: best non-llm kind {best['kind']} {g1:.1f}x "
                  f"({'holds' if g1 >= 5 else 'MISSED'}); its lookup {best['target_instructions']} instructions "
                  f"({'<= 250 holds' if best['target_instructions'] <= 250 else '> 250: MISSED'})")
            if best_fast is not None:
                g2 = llm["image_bytes"] / best_fast["image_bytes"]
                print(f"  best kind within 250 instructions: {best_fast['kind']} {g2:.1f}x fewer bytes, "
                      f"{best_fast['target_instructions']} instructions ({'both goals hold' if g2 >= 5 else 'MISSED'})")
                ok = ok and g2 >= 5
            else:
                ok = False
    print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
