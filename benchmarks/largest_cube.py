"""Time of ``fpsom workspace --largest`` (``robot.largest_cube``) for every built-in arm.

Usage:  PYTHONPATH=. python benchmarks/largest_cube.py [--arms puma560,stanford,irb140,kr5,leg3,nonortho75]

Prints per arm the largest cube found (centre, edge), the wall and CPU time of the search and the
number of candidate-centre estimates (``ray_edge``) and grid checks (``cube_passes``) it made, with the
load before and after.  Goal: under ~60 s per built-in on the 2-core machine.  One warm-up search on
leg3 first compiles the kernels.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from benchmarks._common import machine  # noqa: E402
import fixedpoint_som.robot.workspace as W  # noqa: E402
from fixedpoint_som.robot import builtin, largest_cube  # noqa: E402


def counted(name):
    fn = getattr(W, name)
    calls = [0]

    def wrap(*a, **k):
        calls[0] += 1
        return fn(*a, **k)
    setattr(W, name, wrap)
    return calls


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", default="puma560,stanford,irb140,kr5,leg3,nonortho75")
    a = ap.parse_args(argv)
    print(machine())
    largest_cube(None, builtin("leg3"))          # compile
    rays, grids = counted("ray_edge"), counted("cube_passes")
    print(f"{'arm':12s} {'edge m':>8s}  {'centre m':28s} {'wall s':>7s} {'cpu s':>7s} {'rays':>6s} {'grids':>6s}")
    for name in a.arms.split(","):
        rays[0] = grids[0] = 0
        t0, c0 = time.perf_counter(), time.process_time()
        c, e = largest_cube(None, builtin(name), cached=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        ctext = "(" + ", ".join(f"{v:.3f}" for v in c) + ")" if c is not None else "-"
        print(f"{name:12s} {e:8.3f}  {ctext:28s} {wall:7.1f} {cpu:7.1f} {rays[0]:6d} {grids[0]:6d}", flush=True)
    print(machine())


if __name__ == "__main__":
    main()
