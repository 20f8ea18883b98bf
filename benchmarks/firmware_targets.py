"""Instructions per lookup on every registered target: median, mean and the certified worst case.

    python benchmarks/firmware_targets.py [--n 10] [--targets all] [--shifts 13] [--count 150]
                                          [--work DIR]

For each target of ``firmware_model.targets`` (Cortex-M0, M3, M4F, rv32imc; qemu, counted
from the execution trace, deterministic): the converged table's grid lookup and the learned
table's exact search through its static bucket index at the default export settings (the
index chosen from the table, ``firmware_model.search_index.choose_index``) and at each
further ``--shifts`` bucket edge (``fpsom train -n N --seed 0``, 16/16/16 bits, native
layout, trained once into ``--work``).
Per row: median and mean over ``--count`` random in-range inputs, the largest count on
adversarial inputs, the worst case over every input code (``firmware_model.wcet.certify``),
the index bytes and the learned worst / converged grid worst on the same target.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks._common import learned_table  # noqa: E402
from firmware_model import targets, wcet  # noqa: E402
from firmware_model.codegen import Export  # noqa: E402
from firmware_model.toolchain import ToolError  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--targets", default="all")
    ap.add_argument("--shifts", default="13", help="further bucket edges 2^k of the learned table's index")
    ap.add_argument("--count", type=int, default=150)
    ap.add_argument("--work", default=os.path.join(tempfile.gettempdir(), "fpsom_firmware"))
    a = ap.parse_args()
    names = targets.names() if a.targets == "all" else tuple(a.targets.split(","))
    print(f"load average {os.getloadavg()[0]:.2f} (instruction counts do not depend on it)")
    os.makedirs(a.work, exist_ok=True)
    conv = build_table(Workspace(), a.n, 16, 16, 16)
    learned = learned_table(a.n, a.work)
    exports = [("converged", "grid", Export(conv, "c", layout="native", search="grid", golden=8))]
    default = Export(learned, "l", layout="native", search="exact", golden=8)
    exports.append(("learned dflt", "exact", default))
    print(f"learned table's default index: {default.index_bytes} bytes, {default.index.rule}")
    for k in (int(v) for v in a.shifts.split(",") if v.strip() and int(v) != default.index.shift):
        exports.append((f"learned k={k}", "exact", Export(learned, "l", layout="native", search="exact",
                                                          golden=8, index_shift=k)))
    print(f"n={a.n}, 16/16/16 bits, native layout; -Os; {a.count} random in-range inputs per row")
    print(f"{'target':>11} {'table':>13} {'search':>6} {'median':>7} {'mean':>7} {'adv. max':>8} {'worst':>6} "
          f"{'max cand.':>9} {'index B':>8} {'worst / grid worst':>18}")
    goal = None
    for name in names:
        t = targets.get(name)
        grid_worst = None
        for label, search, ex in exports:
            try:
                r = wcet.certify(ex, t, count=a.count)
            except ToolError as exc:          # e.g. the image does not fit the board's flash
                print(f"{t.name:>11} {label:>13} {search:>6}  not built: {str(exc).splitlines()[-2][-90:]}")
                continue
            if search == "grid":
                grid_worst = r.wcet
            ratio = f"{r.wcet / grid_worst:.2f}" if r.wcet and grid_worst else "-"
            if ex is default and t.name == targets.DEFAULT:
                goal = (r, grid_worst)
            print(f"{t.name:>11} {label:>13} {search:>6} {r.median:>7g} {r.mean:>7.1f} {r.adversarial_max:>8} "
                  f"{r.wcet if r.wcet is not None else 'n/c':>6} {r.max_candidates or '-':>9} {r.index_bytes:>8} "
                  f"{ratio:>18}", flush=True)
    if goal is not None:
        r, g = goal
        ok = r.wcet is not None and g is not None and r.wcet <= 3 * g
        print(f"goal (learned worst <= 3x converged grid worst on {targets.DEFAULT}, default export): learned worst "
              f"{r.wcet}, median {r.median:g}, grid worst {g}, ratio "
              f"{r.wcet / g if r.wcet and g else float('nan'):.2f}, index {r.index_bytes} bytes: "
              f"{'holds' if ok else 'MISSED'}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
