"""Pose lookups per second per core, and the pose errors, on the PUMA 560's default cube (30 deg cone).

Usage: python benchmarks/pose_speed.py [--n 16] [--bits 16,16,14] [--rR 16] [--queries 1000000]
                                       [--poses 100000] [--cone 30] [--repeats 3]

One numba thread (one core).  Times the whole integer pose lookup of raw codes
(``fixedpoint_som.pose.pose_lookup_codes``: wrist centre, the position table's lookup, R03 and
the wrist's sines, cosines and arctangents) over ``--queries`` poses of the pose set, as wall time and as the process's
CPU time (the shared host's other jobs lengthen the wall time, not the CPU time), medians of
``--repeats`` runs after a warm-up, the position table's lookup alone, and the effective clock of a
core (``benchmarks/cpu_clock.c``, in wall time) to read the wall rate as cycles per pose.  Then ``evaluate_pose`` over
``--poses`` poses: the tool-point error (mm) and the orientation error (deg), with the
worst-case candidates, and the count of flagged poses per status bit.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from _common import machine  # noqa: E402
from fixedpoint_som.pose import (encode_pose, evaluate_pose, pose_lookup_codes, pose_set, pose_table,  # noqa: E402
                                 table_joint_codes)
from fixedpoint_som.robot import Workspace  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402


def timed(fn, repeats):
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--bits", default="16,16,14", help="r_w,r_theta,r_A of the position table")
    ap.add_argument("--rR", type=int, default=16, help="bits per quaternion component")
    ap.add_argument("--queries", type=int, default=1_000_000)
    ap.add_argument("--poses", type=int, default=100_000)
    ap.add_argument("--cone", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--bound", action="store_true",
                    help="also certify the position table and print the pose's certified bound (slow)")
    a = ap.parse_args(argv)
    numba.set_num_threads(1)
    rw, rth, rA = (int(v) for v in a.bits.split(","))
    print(f"machine: {machine()}")
    t0 = time.perf_counter()
    tb = build_table(Workspace(), a.n, rw, rth, rA)
    pt = pose_table(tb, r_R=a.rR)
    print(f"table: PUMA 560, default cube, llm n = {a.n}, r_w/r_theta/r_A = {rw}/{rth}/{rA}; pose formats: "
          f"r_R = {a.rR}, joints 4-6 at {pt.fmt.joints[0].bits} bits, singular band {pt.fmt.singular_deg:g} deg "
          f"(built in {time.perf_counter() - t0:.1f} s)")
    ps = pose_set(pt, a.queries, 1, a.cone)
    pc, qc, _ = encode_pose(pt, ps.p, ps.quat)
    M = len(pc)
    wall, cpu = timed(lambda: pose_lookup_codes(pt, pc, qc), a.repeats)
    print(f"pose lookup (raw codes, 1 thread, {M} poses): {M / wall / 1e6:.3f} M/s wall ({wall / M * 1e9:.0f} ns), "
          f"{M / cpu / 1e6:.3f} M/s of CPU time ({cpu / M * 1e9:.0f} ns per pose)")
    _, cen_cpu = timed(lambda: table_joint_codes(tb, pc), a.repeats)   # the PUMA's t = 0: centre = tool point
    print(f"  of which the position table's lookup alone: {cen_cpu / M * 1e9:.0f} ns per pose (CPU)")
    ghz = None
    try:
        from lookup_speed import effective_ghz
        with tempfile.TemporaryDirectory() as tmp:
            ghz = effective_ghz(tmp)
    except Exception as exc:   # no gcc, or not x86
        print(f"  (no effective clock: {type(exc).__name__})")
    if ghz:
        print(f"  effective clock {ghz:.2f} GHz (benchmarks/cpu_clock.c, wall time): {wall / M * ghz * 1e9:.0f} "
              f"cycles per pose of wall time")
    t0 = time.perf_counter()
    r = evaluate_pose(pt, a.poses, seed=0, cone_deg=a.cone)
    print(f"errors over {a.poses} poses (cube x {a.cone:g} deg cone about {tuple(round(v, 4) for v in r['approach'])}, "
          f"seed 0; {time.perf_counter() - t0:.1f} s):")
    print(f"  flagged: clamped {r['clamped']}, saturated {r['saturated']}, singular {r['singular']}, "
          f"limit {r['limit']}, orientation {r['orientation']}; answered {r['ok']}")
    print(f"  tool point: max {r['e_tool_max_mm']:.4f} mm, mean {r['e_tool_mean_mm']:.4f} mm, "
          f"p99 {r['e_tool_p99_mm']:.4f} mm; with {r.get('candidates', 0)} worst-case candidates "
          f"{r['e_tool_worst_mm']:.4f} mm")
    print(f"  orientation: max {r['e_orient_max_deg']:.5f} deg, mean {r['e_orient_mean_deg']:.5f} deg, "
          f"p99 {r['e_orient_p99_deg']:.5f} deg; with the candidates {r['e_orient_worst_deg']:.5f} deg")
    if a.bound:
        from fixedpoint_som.certify import certify
        from fixedpoint_som.pose import pose_bound
        t0 = time.perf_counter()
        cert = certify(tb)
        b = pose_bound(pt, cert.bound)
        print(f"certified over every unflagged pose ({time.perf_counter() - t0:.0f} s; position table's certified "
              f"bound {cert.bound * 1e3:.4f} mm): tool point {b['tool_mm']:.4f} mm, orientation "
              f"{b['orient_deg']:.5f} deg")
        print("  terms: " + ", ".join(f"{k} {v:.3g}" for k, v in b["terms"].items()))
    goal = 1e6
    print(f"goal >= {goal / 1e6:g} M pose lookups/s per core: {'met' if M / cpu >= goal else 'NOT met'} "
          f"by CPU time, {'met' if M / wall >= goal else 'not met'} by wall time")


if __name__ == "__main__":
    main()
