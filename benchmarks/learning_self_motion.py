"""The changed (2.4) along a self-motion of more than one dimension: the Panda's first k joints (k = 5, 6) to the
Franka Hand's tool centre point, learned with a criterion against the same learning without it.

Usage:  PYTHONPATH=. python benchmarks/learning_self_motion.py [--n 6] [--k 5,6] [--modes int,float] [--seeds 0]
        [--random 20000]

Arm: fixedpoint_som/robot/arms/panda6.dh (for k = 5 joint 6 held at its hold value, 2 rad), the held arm answering
joints 1, 2 and 4; cube centre (0.45, 0, 0.45) m, edge 0.3 m; criterion: joint 3's expected angle 0 (``posture``, the
other joints free).  Tables (n^3 neurons, 16/16/16 bits, today's 500 learning steps per neuron, learning seed --seeds):
``learn_resolved`` (the changed (2.4) along the k - 3 learned directions, every neuron started at the criterion's
posture at the cube centre) and ``train`` of the same k joints from the same start without a criterion.  Printed per
table, over --random uniform points of the cube (seed 11; the integer lookup's answers): joint 3's mean and max
deviation from 0, the mean and max position error, and the learning's wall time; then the ratios criterion / none.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from benchmarks._common import machine  # noqa: E402
from fixedpoint_som.learning import LearnConfig, k_joint_format, train  # noqa: E402
from fixedpoint_som.lookup import lookup  # noqa: E402
from fixedpoint_som.redundancy import learn_resolved  # noqa: E402
from fixedpoint_som.redundancy.claims import PANDA6_FILE  # noqa: E402
from fixedpoint_som.robot import Workspace, load_arm  # noqa: E402


def case(k):
    arm = load_arm(PANDA6_FILE).with_table_joints(tuple(range(k)), held=(0, 1, 3))
    return Workspace.for_arm(arm, centre=(0.45, 0.0, 0.45), edge=0.3), arm


def figures(tb, arm, x):
    q = lookup(tb, x)[0]
    d = np.degrees(np.abs(q[:, 2]))
    e = np.linalg.norm(arm.table_chain.fk(q) - x, axis=1) * 1e3
    return {"mean_deg": d.mean(), "max_deg": d.max(), "e_mean_mm": e.mean(), "e_max_mm": e.max()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=6)
    ap.add_argument("--k", default="5,6")
    ap.add_argument("--modes", default="int,float")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--random", type=int, default=20_000)
    a = ap.parse_args(argv)
    print(machine())
    n = a.n
    for k in (int(v) for v in a.k.split(",")):
        ws, arm = case(k)
        x = ws.origin + ws.edge * np.random.default_rng(11).random((a.random, 3))
        expected = {"expected": [math.nan, math.nan, 0.0] + [math.nan] * (k - 3)}
        for mode in a.modes.split(","):
            for seed in (int(v) for v in a.seeds.split(",")):
                cfg = LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode=mode, seed=seed)
                t0 = time.perf_counter()
                learned = learn_resolved(ws, cfg, "posture", arguments=expected).table
                t1 = time.perf_counter()
                rest = learned.meta["learning"]["rest_pose"]
                plain = train(ws, LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode=mode, seed=seed, rest_pose=rest),
                              fmt=k_joint_format(ws, 16, 16, 16)).table
                t2 = time.perf_counter()
                fc, fp = figures(learned, arm, x), figures(plain, arm, x)
                for name, f, s in (("criterion", fc, t1 - t0), ("none", fp, t2 - t1)):
                    print(f"k = {k} ({k - 3}-dimensional self-motion), n = {n}, {mode}, seed {seed}, {name:9s}: joint 3 "
                          f"mean / max deviation {f['mean_deg']:.2f} / {f['max_deg']:.2f} deg, e_mean / e_max "
                          f"{f['e_mean_mm']:.3f} / {f['e_max_mm']:.3f} mm, {500 * n ** 3} steps in {s:.1f} s")
                print(f"    criterion / none: deviation mean {fc['mean_deg'] / fp['mean_deg']:.2f}x, max "
                      f"{fc['max_deg'] / fp['max_deg']:.2f}x; e_mean {fc['e_mean_mm'] / fp['e_mean_mm']:.2f}x, e_max "
                      f"{fc['e_max_mm'] / fp['e_max_mm']:.2f}x", flush=True)
    print(machine())


if __name__ == "__main__":
    main()
