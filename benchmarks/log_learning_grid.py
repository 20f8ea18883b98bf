"""Learning from a robot's log against learning with the robot in the loop, over lattice sizes and log lengths.

Usage:  PYTHONPATH=. python benchmarks/log_learning_grid.py [--arm puma560] [--n 6,8,10,20,40]
        [--per-neuron 50,500,5000] [--mode float|int|both] [--sigma 1e-4] [--max-rows 4e8]
        [--stream-above 4e7] [--no-rest] [--old]

For every lattice n (N = n^3 neurons) and log length (samples per neuron s, M = s N rows): a log of M
rows simulated on the arm's default cube (``simulate_log``: targets uniform in the cube, joint values
on its branch, the reached position with Gaussian noise sigma per axis, seed 1).
  log:   ``train_from_log`` with ``log_learning_steps(M, n)`` = max(M, 500 N) steps in shuffled epochs,
         then ``log_rest_steps(n)`` = 500 N with w at rest (no arm model; the rule of docs/learning.md;
         "log steps" counts both).  A log longer than --stream-above rows (n = 40
         with 5000 per neuron is 320 M rows, 15 GB as float64) is never held: it is simulated in
         chunks of 2 M rows (chunk i with seed 1000 (i + 1) + seed + 1) and learned by
         ``train_from_log_stream``, every row once in the log's order (the rows are independent, so
         that order is random; the schedules over the first M - 500 N rows, the last 500 N rows at
         rest), with ``log_format`` of the first chunk (order column "stream"; a
         joint value outside that format would be refused, not saturated);
  loop:  ``train`` (robot in the loop, two-step rule) with M steps: the same number of samples (each
         step one coarse and one fine move, noiseless);
  old:   (with --old) the former log rule: M steps, rows drawn with replacement.
Each table is measured on the protocol (cell corners and centres plus 20000 random points, seed
12345) through the arm's FK; ratio = log mean / loop mean.  Goal: ratio <= 1.2 everywhere.
A point whose log exceeds --max-rows is skipped and said so.  Run it with ``nice -n 10``: n = 40 with
5000 rows per neuron is 320 M log steps and 320 M robot-in-the-loop steps.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.learning import (Learner, admit_to_cube, config_from_options, log_format, log_rest_steps,  # noqa: E402
                                     log_learning_steps, simulate_log, train, train_from_log,
                                     train_from_log_stream)
from fixedpoint_som.measure import errors_fixed, summarise, test_points  # noqa: E402
from fixedpoint_som.robot import Workspace, builtin  # noqa: E402


def old_rule(ws, cfg, x, q):
    """The former log learner: cfg.steps rows drawn with replacement (seed [cfg.seed, 3]), chunks of 20000."""
    lr = Learner(ws, cfg, fmt=log_format(ws.origin, ws.edge, x, q, cfg.r_w, cfg.r_theta, cfg.r_A))
    rng = np.random.default_rng([int(cfg.seed), 3])
    done = 0
    while done < cfg.steps:
        k = min(20_000, cfg.steps - done)
        i = rng.integers(0, len(x), size=k)
        lr.run_log(x[i], q[i])
        done += k
    return lr.table()


STREAM_CHUNK = 2_000_000


def streamed(ws, n, mode, M, sigma, seed, rest=True):
    """The table learned from a log of M rows simulated and learned chunk by chunk (module docstring): the
    schedules over its first M - log_rest_steps rows, the last log_rest_steps rows with w at rest."""
    def chunk(i):
        return simulate_log(ws, min(STREAM_CHUNK, M - i * STREAM_CHUNK), sigma, seed=1000 * (i + 1) + seed + 1)
    r = log_rest_steps(n) if rest else 0
    if M < 2 * r:
        raise SystemExit(f"--stream-above: a log of {M} rows is too short to stream (at least 2 x {r})")
    cfg = config_from_options((n, n, n), M - r, mode=mode, seed=seed)
    x0, q0 = chunk(0)
    xu, keep, _ = admit_to_cube(x0, ws.origin, ws.edge)
    fmt = log_format(ws.origin, ws.edge, xu, q0[keep], cfg.r_w, cfg.r_theta, cfg.r_A)
    chunks = ((x0, q0) if i == 0 else chunk(i) for i in range(-(-M // STREAM_CHUNK)))
    return train_from_log_stream(ws, cfg, chunks, fmt).table


def ints(text):
    return [int(float(v)) for v in text.split(",")]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="puma560")
    ap.add_argument("--n", default="6,8,10,20,40")
    ap.add_argument("--per-neuron", default="50,500,5000")
    ap.add_argument("--mode", choices=["float", "int", "both"], default="float")
    ap.add_argument("--sigma", type=float, default=1e-4, help="position noise of the log (m, per axis)")
    ap.add_argument("--max-rows", type=float, default=4e8, help="skip grid points whose log is longer")
    ap.add_argument("--stream-above", type=float, default=4e7,
                    help="simulate and learn a log longer than this in chunks (train_from_log_stream)")
    ap.add_argument("--old", action="store_true", help="also the former rule (steps = rows, with replacement)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-rest", action="store_true", help="log learning without the rest phase (rest=0: the former rule)")
    a = ap.parse_args(argv)
    print(machine())
    arm = builtin(a.arm)
    ws = Workspace.for_arm(arm)
    print(f"arm {arm.name}, cube centre {ws.centre} m edge {ws.edge} m; log noise sigma {a.sigma * 1e3:g} mm; "
          f"protocol: corners, centres + 20000 random points (seed 12345)")
    modes = ("float", "int") if a.mode == "both" else (a.mode,)
    head = (f"{'mode':5s} {'n':>3s} {'s/neuron':>8s} {'rows':>9s} {'log steps':>9s} {'log mean':>9s} {'log max':>8s} "
            f"{'loop mean':>9s} {'loop max':>8s} {'ratio':>6s} {'order':>6s}" + (f" {'old mean':>9s} {'old ratio':>9s}" if a.old else "")
            + f" {'time s':>7s}")
    print(head)
    rows_out = []
    for n in ints(a.n):
        ts = test_points(ws, (n, n, n), 20000, 12345)
        for per in ints(a.per_neuron):
            M = per * n ** 3
            if M > a.max_rows:
                print(f"{'':5s} {n:3d} {per:8d} {M:9d}  skipped: log longer than --max-rows {a.max_rows:g}", flush=True)
                continue
            t0 = time.perf_counter()
            stream = M > a.stream_above
            x, q = (None, None) if stream else simulate_log(ws, M, a.sigma, seed=a.seed + 1)
            for mode in modes:
                t1 = time.perf_counter()
                if stream:
                    lg = streamed(ws, n, mode, M, a.sigma, a.seed, rest=not a.no_rest)
                else:
                    lg = train_from_log(ws, config_from_options((n, n, n), log_learning_steps(M, n), mode=mode, seed=a.seed),
                                        x, q, rest=0 if a.no_rest else None).table
                steps = lg.meta["steps_done"]
                rl = train(ws, config_from_options((n, n, n), M, mode=mode, seed=a.seed)).table
                s_log = summarise(*errors_fixed(lg, ts, search="exact"))
                s_loop = summarise(*errors_fixed(rl, ts, search="exact"))
                r = s_log["e_mean_mm"] / s_loop["e_mean_mm"]
                line = (f"{mode:5s} {n:3d} {per:8d} {M:9d} {steps:9d} {s_log['e_mean_mm']:9.4f} {s_log['e_max_mm']:8.3f} "
                        f"{s_loop['e_mean_mm']:9.4f} {s_loop['e_max_mm']:8.3f} {r:6.3f} {'stream' if stream else 'epochs':>6s}")
                if a.old and not stream:
                    old = summarise(*errors_fixed(old_rule(ws, config_from_options((n, n, n), M, mode=mode, seed=a.seed),
                                                           x, q), ts, search="exact"))
                    line += f" {old['e_mean_mm']:9.4f} {old['e_mean_mm'] / s_loop['e_mean_mm']:9.3f}"
                line += f" {time.perf_counter() - t1 + (t1 - t0 if mode == modes[0] else 0):7.1f}"
                print(line, flush=True)
                rows_out.append((mode, n, per, r))
            del x, q
    worst = max(rows_out, key=lambda t: t[3]) if rows_out else None
    if worst:
        met = all(r <= 1.2 for *_, r in rows_out)
        print(f"\nworst ratio {worst[3]:.3f} (mode {worst[0]}, n={worst[1]}, {worst[2]} samples/neuron); goal <= 1.2 "
              f"at every point run: {'met' if met else 'NOT met'}")
    print(machine())


if __name__ == "__main__":
    main()
