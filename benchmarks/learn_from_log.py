"""Learning from a robot's log against learning with the robot in the loop (issue 16, point 4).

Usage:  PYTHONPATH=. python benchmarks/learn_from_log.py [--arm nonortho75] [--n 10] [--per-neuron 500]
        [--sigma 1e-4] [--mode float|int|both]

The log: M = per-neuron x N rows, targets uniform in the arm's default cube, joint values on its
branch (``Workspace.ik``), the reached position measured with Gaussian noise sigma (m, per axis),
written as CSV in the arm file's units and read back through the log reader (``read_log``).
Log learning: ``train_from_log`` with the command line's run length ``log_learning_steps(M, n)`` =
max(M, 500 N) steps in shuffled epochs over the rows and the rest (``log_rest_steps``), no arm model.  Robot in the loop: ``train`` on
the same cube, M steps (each a coarse and a fine move: 2M measured moves, noiseless), i.e. as many
samples as the log has rows.  --steps-equal-rows runs the log for M steps instead (one step per row:
undertrained for a log shorter than 500 rows per neuron, kept to show why).
Both are evaluated on the protocol (cell corners and centres plus 20000 random points, seed 12345)
through the arm's FK.  Goal: log mean error <= 1.2x robot-in-the-loop mean error.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.fileio import atomic_write  # noqa: E402
from fixedpoint_som.learning import (config_from_options, log_learning_steps, log_text, read_log,  # noqa: E402
                                     simulate_log, train, train_from_log)
from fixedpoint_som.measure import errors_fixed, summarise, test_points  # noqa: E402
from fixedpoint_som.robot import Workspace, builtin  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="nonortho75")
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--per-neuron", type=int, default=500)
    ap.add_argument("--sigma", type=float, default=1e-4, help="position noise of the log (m, per axis)")
    ap.add_argument("--mode", choices=["float", "int", "both"], default="both")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps-equal-rows", action="store_true",
                    help="log learning with one step per row (M steps) instead of log_learning_steps")
    a = ap.parse_args(argv)
    print(machine())
    arm = builtin(a.arm)
    ws = Workspace.for_arm(arm)
    n = a.n
    M = a.per_neuron * n ** 3
    t0 = time.perf_counter()
    x, q = simulate_log(ws, M, a.sigma, seed=a.seed + 1)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "log.csv")
        atomic_write(path, log_text(x, q, arm))
        xr, qr = read_log(path, arm)
    print(f"arm {arm.name}, cube centre {ws.centre} m edge {ws.edge} m ({ws.branch}); n={n} (N={n ** 3}); "
          f"log of {M} rows, noise sigma {a.sigma * 1e3:g} mm, written and read back in {time.perf_counter() - t0:.1f} s")
    ts = test_points(ws, (n, n, n), 20000, 12345)
    ratios = []
    for mode in (("float", "int") if a.mode == "both" else (a.mode,)):
        cfg = config_from_options((n, n, n), M, mode=mode, seed=a.seed)
        log_steps = M if a.steps_equal_rows else log_learning_steps(M, (n, n, n))
        t1 = time.perf_counter()
        lg = train_from_log(ws, config_from_options((n, n, n), log_steps, mode=mode, seed=a.seed), xr, qr)
        t_log = time.perf_counter() - t1
        t1 = time.perf_counter()
        rl = train(ws, cfg)
        t_loop = time.perf_counter() - t1
        s_log = summarise(*errors_fixed(lg.table, ts, search="exact"))
        s_loop = summarise(*errors_fixed(rl.table, ts, search="exact"))
        r = s_log["e_mean_mm"] / s_loop["e_mean_mm"]
        ratios.append((mode, r, s_log["e_max_mm"] / s_loop["e_max_mm"]))
        print(f"{mode:5s} log:             mean {s_log['e_mean_mm']:.4f} mm  max {s_log['e_max_mm']:.4f} mm  "
              f"({log_steps} steps and {lg.table.meta['log']['rest_steps']} at rest over {M} rows, {t_log:.1f} s)")
        print(f"{mode:5s} robot in loop:   mean {s_loop['e_mean_mm']:.4f} mm  max {s_loop['e_max_mm']:.4f} mm  "
              f"({M} steps = {2 * M} moves, {t_loop:.1f} s)")
    print("\nsummary (goal: log mean error <= 1.2x robot-in-the-loop's, same number of samples)")
    for mode, r, rx in ratios:
        print(f"  {mode:5s} mean ratio {r:.3f}  max ratio {rx:.3f}  {'met' if r <= 1.2 else 'NOT met'}")
    print(machine())


if __name__ == "__main__":
    main()
