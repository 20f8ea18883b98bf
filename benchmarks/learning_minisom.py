"""Side by side with MiniSom's train_random: 40x40 map, 3-D inputs, the same Gaussian schedule (issue 3, point 8).

Usage:  pip install minisom   (benchmark only; not a dependency of fixedpoint_som)
        PYTHONPATH=. python benchmarks/learning_minisom.py [--steps 100000] [--repeats 3]

Both learn from the same 100000 inputs uniform in the unit cube (seed 0), start from the same
weights (MiniSom's random_weights_init, seed 0), and use MiniSom's default schedule
('asymptotic_decay' for both): lr(t) = 0.5 / (1 + t / (T/2)), sigma(t) = 4 / (1 + t / (T/2)),
h = exp(-|y_c - y_k|^2 / (2 sigma^2)).  Ours is the same harmonic schedule with tau = T/2 and the
Gaussian truncated at 3 sigma (plus the exact bucket winner search).  Each draws its own random
order of the samples (MiniSom's RandomState, our Generator).  Quantisation error: mean distance
of 20000 held-out inputs (seed 1) to their winners, MiniSom's own quantization_error for its map,
the same formula (learning.map_quality) for ours.  Steps/s: median over --repeats full trainings.
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from fixedpoint_som.learning import Lattice, Neighbourhood, Schedule  # noqa: E402
from fixedpoint_som.learning import kohonen, map_quality  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cutoff", type=float, default=3.0)
    a = ap.parse_args()
    from minisom import MiniSom
    print(f"load average {os.getloadavg()}")
    T = a.steps
    data = np.random.default_rng(0).random((100_000, 3))
    test = np.random.default_rng(1).random((20_000, 3))
    lat = Lattice((40, 40, 1))
    t_ms, t_us = [], []
    for rep in range(a.repeats):
        som = MiniSom(40, 40, 3, sigma=4.0, learning_rate=0.5, neighborhood_function="gaussian", random_seed=0)
        som.random_weights_init(data)
        w0 = som.get_weights().reshape(-1, 3).copy()
        t = time.perf_counter()
        som.train_random(data, T)
        t_ms.append(time.perf_counter() - t)
        qe_ms = som.quantization_error(test)
        rng = np.random.default_rng([rep, 3])
        nb = Neighbourhood("gaussian", Schedule("harmonic", 4.0, tau=T / 2), a.cutoff)
        if rep == 0:   # compile outside the timing
            kohonen(lambda m: data[rng.integers(0, len(data), m)], lat, 1000, Schedule("harmonic", 0.5, tau=T / 2),
                    nb, w0, [0, 0, 0], [1, 1, 1])
        t = time.perf_counter()
        w = kohonen(lambda m: data[rng.integers(0, len(data), m)], lat, T, Schedule("harmonic", 0.5, tau=T / 2),
                    nb, w0, [0, 0, 0], [1, 1, 1])
        t_us.append(time.perf_counter() - t)
        qe_us = map_quality(w, lat, test)["quantisation_error"]
        print(f"run {rep}: MiniSom {T / t_ms[-1]:.0f} steps/s QE {qe_ms:.5f} | fixedpoint_som {T / t_us[-1]:.0f} "
              f"steps/s QE {qe_us:.5f}", flush=True)
    ms, us = T / np.median(t_ms), T / np.median(t_us)
    print(f"median steps/s: MiniSom {ms:.0f}, fixedpoint_som {us:.0f}; ratio {us / ms:.1f}x (goal >= 20x); "
          f"QE last run: MiniSom {qe_ms:.5f}, ours {qe_us:.5f} ({'equal or lower' if qe_us <= qe_ms else 'HIGHER'})")


if __name__ == "__main__":
    main()
