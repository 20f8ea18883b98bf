"""Instructions per lookup of every table kind on one target, side by side: median and certified worst case.

    python benchmarks/vertex_instructions.py [--n 4] [--llm-n 10] [--target cortex-m3] [--layout native]
                                             [--kinds llm,trilinear,blend,curvature]

Each kind's table is built as ``fpsom build --kind K -n N`` does at the default bits (16/16/16; the llm
table on its own ``--llm-n`` lattice), exported as ``fpsom export-c --layout L`` does, and its
``NAME_lookup`` counted in qemu by :func:`firmware_model.wcet.certify` (the ``--wcet`` of export-c):
median over 150 random in-range inputs and the worst case over every input code (``-`` where it is
not certified, with the reason).  Deterministic instruction counts, so the figures do not depend on the
host's load.

Goal (the higher-order kinds on the chip they are for): blend and curvature <= 250 instructions on
the Cortex-M3 at n = 4, native layout.
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks._common import machine
from firmware_model import targets
from firmware_model.codegen import Export
from firmware_model.wcet import certify
from fixedpoint_som.kinds import parse_kinds
from fixedpoint_som.robot import Workspace


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=4, help="cells per axis of the vertex kinds")
    ap.add_argument("--llm-n", type=int, default=10, help="neurons per axis of the llm table")
    ap.add_argument("--kinds", default="llm,trilinear,blend,curvature")
    ap.add_argument("--target", choices=targets.names(), default=targets.DEFAULT)
    ap.add_argument("--layout", default="native")
    ap.add_argument("--goal", type=int, default=250, help="instructions (worst case) the corrected kinds aim at")
    a = ap.parse_args()
    t = targets.get(a.target)
    ws = Workspace()
    print(machine())
    print(f"{t.title}, layout {a.layout}, default bits 16/16/16, vertex kinds n = {a.n}, llm n = {a.llm_n}")
    print(f"{'kind':>10} {'n':>4} {'image B':>8} {'median':>7} {'worst':>6}  note")
    for kind in parse_kinds(a.kinds):
        n = a.llm_n if kind.has_search else a.n         # a winner-search table on its own lattice
        tb = kind.build(ws, (n, n, n), 16, 16, 16)
        ex = Export(tb, kind.name, layout=a.layout)
        r = certify(ex, t.name)
        worst = "-" if r.wcet is None else str(r.wcet)
        note = "" if r.wcet is not None else "worst not certified: " + "; ".join(r.unexercised)
        if not kind.has_search and tb.A.size and r.wcet is not None:     # a corrected vertex kind
            note = f"goal <= {a.goal}: {'met' if r.wcet <= a.goal else 'not met'}"
        print(f"{kind.name:>10} {n:>4} {ex.image_bytes:>8} {r.median:>7.0f} {worst:>6}  {note}")


if __name__ == "__main__":
    main()
