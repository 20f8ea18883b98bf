"""Learning speed: steps/s for 20^3 and 40^3 lattices, and a 40^3 map trained to the scaled target (issue 3, point 8).

Usage:  PYTHONPATH=. python benchmarks/learning_speed.py [--skip-train] [--train-mode float|int]

steps/s: 20000 steps at four points of the default 500-steps-per-neuron schedule (fraction
0, 0.25, 0.5, 0.9 of T: the windows shrink with sigma), after a warm-up, and the average over a
whole 20^3 run.  Training target: a 40^3 map, uniform density, 500 steps per neuron (32 M steps),
learned mean error <= 1.5x the converged 40^3 table's mean e^LA under the core protocol (all cell
corners and centres + 10^5 random points, seed 0), in <= 10 minutes wall clock.  The learner is
sequential (one core); the machine's load average is printed because it is shared.
"""
import argparse
import os
import sys
import time


sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from fixedpoint_som.learning import LearnConfig, Learner, float_errors, train  # noqa: E402
from fixedpoint_som.measure import evaluate, summarise, test_points  # noqa: E402
from fixedpoint_som.table import build_converged  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402

WS = Workspace()


def phase_rates():
    for n in (20, 40):
        for mode in ("float", "int"):
            T = 500 * n ** 3
            lr = Learner(WS, LearnConfig(shape=(n, n, n), steps=T, mode=mode))
            lr.run(2000)
            out = []
            for frac in (0.0, 0.25, 0.5, 0.9):
                lr.t = int(frac * T)
                t = time.perf_counter()
                lr.run(20000)
                out.append(f"t={frac:.2f}T: {20000 / (time.perf_counter() - t):,.0f}")
            print(f"{n}^3 {mode:5s} steps/s  " + "  ".join(out), flush=True)


def full_20(mode):
    T = 500 * 20 ** 3
    t = time.perf_counter()
    train(WS, LearnConfig(shape=(20, 20, 20), steps=T, mode=mode))
    dt = time.perf_counter() - t
    print(f"20^3 {mode:5s} whole run of {T:,} steps: {dt:.1f} s = {T / dt:,.0f} steps/s", flush=True)


def train_40(mode):
    n = 40
    T = 500 * n ** 3
    ts = test_points(WS, (n, n, n))
    conv = evaluate(build_converged(WS, n), ts)["e_la_mean_mm"]
    t = time.perf_counter()
    r = train(WS, LearnConfig(shape=(n, n, n), steps=T, mode=mode), chunk=200_000)
    dt = time.perf_counter() - t
    stored = evaluate(r.table, ts)
    line = (f"40^3 {mode} mode, {T:,} steps: {dt:.0f} s wall ({T / dt:,.0f} steps/s); converged e_la_mean "
            f"{conv:.5f} mm; learned stored 16/16/16 e_mean {stored['e_mean_mm']:.5f} mm "
            f"(ratio {stored['e_mean_mm'] / conv:.3f})")
    if mode == "float":
        fl = summarise(*float_errors(WS, r.w, r.theta, r.A, ts))["e_mean_mm"]
        line += f"; unquantised {fl:.5f} mm (ratio {fl / conv:.3f})"
    print(line, flush=True)
    print(f"target: ratio <= 1.5 and <= 600 s: "
          f"{'MET' if stored['e_mean_mm'] / conv <= 1.5 and dt <= 600 else 'NOT MET'}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-train", action="store_true")
    ap.add_argument("--train-mode", default="float", choices=["float", "int"])
    a = ap.parse_args()
    print(f"load average at start {os.getloadavg()}", flush=True)
    phase_rates()
    for mode in ("float", "int"):
        full_20(mode)
    if not a.skip_train:
        train_40(a.train_mode)
    print(f"load average at end {os.getloadavg()}")


if __name__ == "__main__":
    main()
