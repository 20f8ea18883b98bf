"""The pose goals on the PUMA 560's default cube (orientations within 30 deg of the natural approach), printed.

Usage: python benchmarks/pose_goals.py [--table trilinear:16:16,16,8] [--layout native] [--rR 16] [--wrist-bits 16] [--branch -]
                                       [--poses 100000] [--calls 300] [--queries 1000000]

1. The table: build the position table (kind:n:r_w,r_theta,r_A), certify it (the kind's certificate) and
   bound every unflagged pose (``fixedpoint_som.pose.pose_bound``): certified tool-point error (mm) and
   orientation error (deg); the sampled errors over ``--poses`` poses with worst-case candidates beside.
2. Flash: the export with the pose (``firmware_model.codegen.Export(..., pose=pt)``), cross-compiled for the
   Cortex-M3 with NAME_NO_FLOAT: .text + .rodata + .data of NAME.c (the table image, the pose constants and
   the sin/cos and arctangent tables, and every integer entry's code).
3. Cortex-M3 instructions (qemu trace, firmware_model.targets) of NAME_pose_lookup on ``--calls`` poses of
   the set (and poses where the chosen branch leaves a limit and the other one is taken), beside a
   closed-form six-joint IK in soft-float double on the same poses in the same run; the certified worst case over
   every input (``firmware_model.wcet.certify_pose``), and the same certificate on every other registered target.
4. Host: pose lookups per second per core (one numba thread), CPU time and wall time.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from _common import machine  # noqa: E402
from fixedpoint_som.kinds import build_kind_table, kind_of  # noqa: E402
from fixedpoint_som.pose import (STATUS_LIMIT, encode_pose, evaluate_pose, flange_pose, pose_bound,  # noqa: E402
                                 pose_lookup, pose_lookup_codes, pose_set, pose_table, rotation_angle)
from fixedpoint_som.robot import Workspace  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402

GOAL_TOOL_MM, GOAL_ORIENT_DEG, GOAL_FLASH, GOAL_M3, GOAL_RATIO, GOAL_RATE = 0.5, 0.05, 64 * 1024, 1000, 20.0, 1e6


def load() -> str:
    return open("/proc/loadavg").read().split()[0] if os.path.exists("/proc/loadavg") else "?"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", default="trilinear:16:16,16,8", help="kind:n:r_w,r_theta,r_A of the position table")
    ap.add_argument("--layout", default="native", help="the C image layout (native: no unpacking)")
    ap.add_argument("--rR", type=int, default=16)
    ap.add_argument("--wrist-bits", type=int, default=16)
    ap.add_argument("--branch", default="-", help="wrist branch (+ or -); - is the one a downward cone takes")
    ap.add_argument("--cone", type=float, default=30.0)
    ap.add_argument("--poses", type=int, default=100_000)
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument("--queries", type=int, default=1_000_000)
    a = ap.parse_args(argv)
    numba.set_num_threads(1)
    print(f"machine: {machine()}; load {load()}")
    kind, n, bits = a.table.split(":")
    rw, rth, rA = (int(v) for v in bits.split(","))
    ws = Workspace()
    t0 = time.perf_counter()
    tb = build_table(ws, int(n), rw, rth, rA) if kind == "llm" else build_kind_table(ws, kind, int(n), rw, rth, rA)
    pt = pose_table(tb, r_R=a.rR, wrist_bits=a.wrist_bits, branch=a.branch)
    cert = kind_of(tb).certify(tb, gap=0.03)
    b = pose_bound(pt, cert.bound)
    print(f"table: PUMA 560, default cube, {kind} n = {n} ({a.layout} layout in C), r_w/r_theta/r_A = {rw}/{rth}/{rA}; r_R = {a.rR}, joints "
          f"4-6 at {a.wrist_bits} bits, branch {a.branch} (fallback on), singular band {pt.fmt.singular_deg:g} deg "
          f"(built and certified in {time.perf_counter() - t0:.0f} s)")
    print(f"certified over every unflagged pose (any orientation): tool point {b['tool_mm']:.4f} mm (position "
          f"table {cert.bound * 1e3:.4f} mm), orientation {b['orient_deg']:.5f} deg")
    t0 = time.perf_counter()
    r = evaluate_pose(pt, a.poses, seed=0, cone_deg=a.cone)
    print(f"sampled: {a.poses} poses, {a.cone:g} deg cone about {tuple(round(v, 4) for v in r['approach'])} "
          f"({time.perf_counter() - t0:.0f} s): answered {r['ok']}, singular {r['singular']}, limit {r['limit']}, "
          f"clamped {r['clamped']}; tool point max {r['e_tool_max_mm']:.4f} mm (with {r.get('candidates', 0)} "
          f"candidates {r['e_tool_worst_mm']:.4f}), orientation max {r['e_orient_max_deg']:.5f} deg (with the "
          f"candidates {r['e_orient_worst_deg']:.5f})")
    # -- the C: flash and Cortex-M3 instructions
    from firmware_model import targets, wcet
    from firmware_model.codegen import Export
    from firmware_model.pose_export import pose_instruction_counts
    ex = Export(tb, "arm6", golden=64, pose=pt, layout=a.layout)
    m3 = targets.get("cortex-m3")
    flash = counts = None
    with tempfile.TemporaryDirectory() as tmp:
        ex.write(tmp)
        why = m3.available()
        if why:
            print(f"no Cortex-M3 toolchain ({why}): no flash or instruction count")
        else:
            rep = m3.object(tmp, "arm6", ("-DARM6_NO_FLOAT",))
            def size(o):
                return o.text + o.rodata + sum(v for k, v in o.sections.items() if k.startswith(".data"))
            flash = size(rep)
            full = m3.object(tmp, "arm6")
            print(f"flash (Cortex-M3 object of arm6.c, -Os, ARM6_NO_FLOAT): {flash} bytes = .text {rep.text} + .rodata "
                  f"{rep.rodata} (table image {ex.image_bytes} bytes, {a.layout}; pose functions "
                  f"{rep.function_text('arm6_pose') + rep.function_text('pose_')} bytes); with the float entries "
                  f"{size(full)} bytes before the soft-float library")
            ps = pose_set(pt, 4 * a.calls, 7, a.cone)
            _, st = pose_lookup(pt, ps.p, ps.quat)
            ok = np.flatnonzero(st == 0)[:a.calls]
            pt_nf = pose_table(tb, r_R=a.rR, wrist_bits=a.wrist_bits, branch=a.branch, fallback=False)
            _, st_nf = pose_lookup(pt_nf, ps.p, ps.quat)
            other = np.flatnonzero((st == 0) & ((st_nf & STATUS_LIMIT) != 0))[:20]   # the other branch taken
            idx = np.concatenate([ok, other])
            t0 = time.perf_counter()
            counts = pose_instruction_counts(ex, tmp, ps.p[idx], ps.quat[idx], os.path.join(tmp, "m3"))
            fx, db = counts["fixed"], counts["double"]
            ph, Rh = flange_pose(pt, counts["double_joints"])
            print(f"Cortex-M3 instructions per call ({len(ok)} answered poses + {len(other)} whose branch leaves a "
                  f"limit (the other branch); qemu, {time.perf_counter() - t0:.0f} s):")
            print(f"  arm6_pose_lookup: median {int(np.median(fx[:len(ok)]))}, max {int(fx.max())} (max on the "
                  f"branch-fallback poses {int(fx[len(ok):].max()) if len(other) else 'n/a'})")
            print("  the median call by function: " + ", ".join(f"{k} {v}" for k, v in counts["median_by_function"].items()))
            print(f"  closed-form six-joint IK, soft-float double (libm): median {int(np.median(db[:len(ok)]))}, "
                  f"max {int(db.max())}; its answers reach the poses to {np.abs(ph - ps.p[idx]).max() * 1e3:.2e} mm, "
                  f"{np.degrees(rotation_angle(Rh, ps.R[idx]).max()):.2e} deg")
            print(f"  ratio: {np.median(db[:len(ok)]) / np.median(fx[:len(ok)]):.1f}x fewer by the medians, "
                  f"{db.max() / fx.max():.1f}x by the maxima")
            t0 = time.perf_counter()
            pw = wcet.certify_pose(ex, "cortex-m3", count=a.calls)
            worst_txt = (f"{pw.wcet} (the lookup's {pw.lookup_wcet} + the pose path's {pw.rest_worst})" if pw.wcet
                         is not None else f"not certified ({', '.join(pw.unexercised) or 'model not exact'})")
            print(f"  certified worst case over every input (firmware_model.wcet.certify_pose, {pw.calls} calls incl. "
                  f"edge and fallback poses, model exact on every call: {pw.exact_fit}; "
                  f"{time.perf_counter() - t0:.0f} s): {worst_txt}; measured max {pw.max_measured}; "
                  f"{wcet.pose_header_macro('arm6', 'cortex-m3')}")
            others = []
            for tg in targets.names():           # the same certificate on every other registered target
                t = targets.get(tg)
                if tg == "cortex-m3" or t.available():
                    continue
                po = wcet.certify_pose(ex, tg, count=a.calls)
                others.append(f"{tg} {po.wcet if po.wcet is not None else 'not certified'} (median {po.median:g}, "
                              f"measured max {po.max_measured}, exact {po.exact_fit})")
            print("  certified worst case on the other targets: " + ("; ".join(others) or "none available"))
    # -- host speed
    qs = pose_set(pt, a.queries, 1, a.cone)
    pc, qc, _ = encode_pose(pt, qs.p, qs.quat)
    pose_lookup_codes(pt, pc[:1000], qc[:1000])
    wall, cpu = [], []
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        pose_lookup_codes(pt, pc, qc)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    w, c = statistics.median(wall), statistics.median(cpu)
    rate = len(pc) / c
    print(f"host: {len(pc) / w / 1e6:.3f} M pose lookups/s wall, {rate / 1e6:.3f} M/s of CPU time (1 thread, "
          f"{len(pc)} poses, median of 3); load {load()}")
    print("goals:")
    print(f"  certified tool point {b['tool_mm']:.4f} <= {GOAL_TOOL_MM} mm: {'met' if b['tool_mm'] <= GOAL_TOOL_MM else 'NOT met'}")
    print(f"  certified orientation {b['orient_deg']:.5f} <= {GOAL_ORIENT_DEG} deg: "
          f"{'met' if b['orient_deg'] <= GOAL_ORIENT_DEG else 'NOT met'}")
    if flash is not None:
        print(f"  flash {flash} <= {GOAL_FLASH} bytes: {'met' if flash <= GOAL_FLASH else 'NOT met'}")
    if counts is not None:
        worst = int(counts["fixed"].max())
        ratio = float(np.median(counts["double"][:len(ok)]) / np.median(counts["fixed"][:len(ok)]))
        print(f"  Cortex-M3 instructions {worst} (measured max) <= {GOAL_M3}: {'met' if worst <= GOAL_M3 else 'NOT met'}")
        if pw.wcet is not None:
            print(f"  Cortex-M3 certified worst case {pw.wcet} <= {GOAL_M3}: {'met' if pw.wcet <= GOAL_M3 else 'NOT met'}")
        print(f"  >= {GOAL_RATIO:g}x fewer than soft-float double: {ratio:.1f}x by the medians: "
              f"{'met' if ratio >= GOAL_RATIO else 'NOT met'}")
    print(f"  host >= 1 M pose lookups/s per core: {rate / 1e6:.3f} M/s of CPU time: {'met' if rate >= GOAL_RATE else 'NOT met'}")
    try:
        print("uptime:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    except OSError:
        pass


if __name__ == "__main__":
    main()
