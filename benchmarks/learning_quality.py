"""Quality measurements of the learner for README_learning.md (issue 3, points 3, 4, 6, 7).

Usage:  PYTHONPATH=. python benchmarks/learning_quality.py [--section targets|stall|rules|quality|magnification|hotspot|all]

Every number printed here is measured in this run; the protocol test set is
the core's (``measure.test_points``: all cell corners and centres plus 10^5
uniform random points, seed 0) unless a section says otherwise.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from fixedpoint_som.learning import make_density  # noqa: E402
from fixedpoint_som.formats import quantise  # noqa: E402
from fixedpoint_som.learning import Lattice, Neighbourhood, Schedule  # noqa: E402
from fixedpoint_som.learning import (LearnConfig, Learner, float_errors, magnification_1d, map_quality,  # noqa: E402
                                     train)
from fixedpoint_som.measure import errors_fixed, evaluate, summarise, test_points  # noqa: E402
from fixedpoint_som.table import build_converged, build_table, lattice_centres  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402

WS = Workspace()
N10 = (10, 10, 10)
T10 = 500 * 1000


def row(*cols):
    print("  ".join(str(c) for c in cols), flush=True)


def targets(seeds=(0, 1, 2)):
    print("## targets: n=10, uniform, 500 steps/neuron, default schedules, rule two-step")
    ts = test_points(WS, N10)
    conv = evaluate(build_converged(WS, 10), ts)["e_la_mean_mm"]
    conv16 = evaluate(build_table(WS, 10, 16, 16, 16), ts)["e_mean_mm"]
    row("converged float table e_la_mean_mm", f"{conv:.4f}", " converged 16/16/16 table e_mean_mm", f"{conv16:.4f}")
    res = {}
    for mode, rnd in (("float", "-"), ("int", "stochastic"), ("int", "nearest"), ("int", "floor")):
        vals, fl = [], []
        for s in seeds:
            t = time.perf_counter()
            r = train(WS, LearnConfig(shape=N10, steps=T10, mode=mode, rounding=rnd if mode == "int" else "nearest",
                                      seed=s))
            e = evaluate(r.table, ts)["e_mean_mm"]
            vals.append(e)
            if mode == "float":
                fl.append(summarise(*float_errors(WS, r.w, r.theta, r.A, ts))["e_mean_mm"])
            row(f"  {mode:5s} {rnd:10s} seed {s}: stored 16/16/16 e_mean_mm {e:.4f}"
                + (f"  unquantised e_mean_mm {fl[-1]:.4f}" if mode == "float" else "")
                + f"  ({time.perf_counter() - t:.1f} s)")
        res[(mode, rnd)] = np.array(vals)
        m = np.mean(vals)
        row(f"{mode:5s} {rnd:10s} mean over seeds {m:.4f} +- {np.std(vals, ddof=1):.4f} (sd)  "
            f"ratio to converged float {m / conv:.3f}")
        if mode == "float":
            row(f"      unquantised float learned: {np.mean(fl):.4f} mm, ratio {np.mean(fl) / conv:.3f}")
    f = res[("float", "-")].mean()
    for k in (("int", "stochastic"), ("int", "nearest"), ("int", "floor")):
        row(f"int {k[1]} vs float: {100 * (res[k].mean() / f - 1):+.2f} %")


def stall_stats(lr: Learner, m: int = 4000, seed: int = 99):
    """Exact sizes (in LSB) of the final-step winner updates gamma h (target - u), h = 1.

    w: gamma_w(T) |x_q - w_c|; Theta: gamma_o(T) |Theta*_c - Theta_c| with Theta* from the
    robot's move (4.2).  Returns medians and the fraction below half an LSB (where NEAREST
    rounds the update to zero).
    """
    cfg, f = lr.cfg, lr.fmt
    T = float(cfg.steps)
    gw = float(cfg.gamma_w.value(T)[0])
    go = float(cfg.gamma_o.value(T)[0])
    rng = np.random.default_rng(seed)
    x = WS.origin + WS.edge * rng.random((m, 3))
    tb = lr.table()
    xq = np.stack([quantise(x[:, a], f.positions[a]) for a in range(3)], 1).astype(np.int64)
    from fixedpoint_som.lookup import winners_codes
    c = winners_codes(tb.w, f.r_w, xq)
    w = tb.w.astype(np.int64)[c]
    uw = gw * np.abs(xq - w)
    from fixedpoint_som.lookup import decode_joints, lookup_codes
    codes, _ = lookup_codes(tb, xq, "exact")
    xf = WS.arm.fk(decode_joints(tb, codes))
    xfq = np.stack([np.floor((xf[:, a] - f.positions[a].offset) / f.positions[a].scale + 0.5) for a in range(3)], 1)
    dx = xq - xfq
    A = tb.A.astype(np.float64)[c]
    d_th = np.einsum("mij,mj->mi", A, dx) / (2.0 ** np.array(f.gain_shift))
    uth = go * np.abs(d_th)
    return {"w_median_lsb": float(np.median(uw)), "w_below_half": float(np.mean(uw < 0.5)),
            "theta_median_lsb": float(np.median(uth)), "theta_below_half": float(np.mean(uth < 0.5))}


def stall(seed=0):
    print("## stall: integer mode, n=10, 500 steps/neuron, r_w = r_theta = r_A = r; final-step update sizes")
    ts = test_points(WS, N10, 20000, 0)
    row("r", "rounding", "e_mean_mm", "e_max_mm", "w_upd_median_LSB", "w_upd<0.5LSB", "th_upd_median_LSB",
        "th_upd<0.5LSB")
    for r in (10, 12, 14, 16):
        for rnd in ("nearest", "stochastic", "floor"):
            cfg = LearnConfig(shape=N10, steps=T10, mode="int", rounding=rnd, r_w=r, r_theta=r, r_A=r, seed=seed)
            lr = Learner(WS, cfg)
            for _ in range(25):
                lr.run(T10 // 25)
            st = summarise(*errors_fixed(lr.table(), ts, "exact"))
            ss = stall_stats(lr)
            row(r, rnd, f"{st['e_mean_mm']:.4f}", f"{st['e_max_mm']:.3f}", f"{ss['w_median_lsb']:.2f}",
                f"{ss['w_below_half']:.2f}", f"{ss['theta_median_lsb']:.2f}", f"{ss['theta_below_half']:.2f}")
        cf = LearnConfig(shape=N10, steps=T10, mode="float", r_w=r, r_theta=r, r_A=r, seed=seed)
        st = evaluate(train(WS, cf).table, ts)
        row(r, "float->stored", f"{st['e_mean_mm']:.4f}", f"{st['e_max_mm']:.3f}", "", "", "", "")
        st = evaluate(build_table(WS, 10, r, r, r), ts)
        row(r, "converged", f"{st['e_mean_mm']:.4f}", f"{st['e_max_mm']:.3f}", "", "", "", "")


def rules(seed=0):
    print("## rules: (4.2) as written vs two-step, same seed 0 and default schedules, n=10, curve on the "
          "protocol set with 20000 random points")
    ts = test_points(WS, N10, 20000, 0)
    curves = {}
    for rule in ("paper", "two-step"):
        for mode in ("float", "int"):
            r = train(WS, LearnConfig(shape=N10, steps=T10, rule=rule, mode=mode, seed=seed), curve_every=50_000,
                      curve_set=ts)
            curves[(rule, mode)] = r.curve
    row("steps", *[f"{k[0]}/{k[1]}_mean_mm" for k in curves])
    for i in range(len(curves[("paper", "float")])):
        row(curves[("paper", "float")][i]["steps"], *[f"{c[i]['e_mean_mm']:.3f}" for c in curves.values()])


def quality(seed=0):
    print("## map quality of w: n=10 learned (float, two-step, seed 0) vs the regular lattice of cell centres; "
          "inputs 200000 uniform points seed 5")
    lat = Lattice(N10)
    x = WS.origin + WS.edge * np.random.default_rng(5).random((200_000, 3))
    r = train(WS, LearnConfig(shape=N10, steps=T10, mode="float", seed=seed))
    r2 = train(WS, LearnConfig(shape=N10, steps=T10, mode="float", seed=seed, init_w="random",
                               nb_w=Neighbourhood("gaussian", Schedule("exponential", 5.0, 0.3, steps=T10 // 2)),
                               gamma_w=Schedule("exponential", 0.5, 0.002, steps=T10 // 2)))
    for name, w in (("learned (grid start)", r.w), ("learned (random start, sigma 5->0.3)", r2.w),
                    ("regular lattice", lattice_centres(WS, N10))):
        for rule in (6, 18, 26):
            q = map_quality(w, lat, x, rule)
            row(f"{name:38s} rule {rule:2d}: QE {1000 * q['quantisation_error']:.3f} mm  TE {q['topographic_error']:.4f}"
                f"  H {q['entropy']:.4f} / ln N {q['entropy_max']:.4f} ({q['entropy_ratio']:.4f})")
    ts = test_points(WS, N10, 20000, 0)
    row("random-start table e_mean_mm (int 16 stored)", f"{evaluate(r2.table, ts)['e_mean_mm']:.4f}")


def magnification():
    print("## 1-D magnification exponent: chain of 100 units on [0,1], p(x) ~ 1 + 3x, step neighbourhood "
          "shrinking to radius 1 (winner +- 1), seeds 0-4, interior units")
    for steps, trim in ((200_000, 0.1), (1_000_000, 0.1), (1_000_000, 0.2)):
        r = magnification_1d(n=100, steps=steps, seeds=(0, 1, 2, 3, 4), radius=1.0, trim=trim)
        row(f"steps {steps:>9,} trim {trim:.1f}: alpha = {r['alpha']:.3f} +- {r['alpha_se']:.3f} (SE over seeds)"
            "  per seed " + ", ".join(f"{a:.3f}" for a in r["per_seed"]))
    print("   theory: 2/3 (Ritter-Schulten, Kohonen chain with nearest-neighbour interaction)")


def hotspot(seed=0):
    c = tuple(np.array(WS.centre) + np.array([0.08, 0.08, -0.08]))
    cs = ", ".join(f"{v:.3f}" for v in c)
    print(f"## hot spot: Gaussian at ({cs}) m, sigma 0.03 m, weight 0.5, n=10, "
          "int 16 stochastic, 500 steps/neuron; (2.2) sigma 5 -> 0.3 and gamma 0.5 -> 1e-4 over T/2")
    dens = make_density(WS, "hotspot", centre=c, sigma=0.03, weight=0.5)
    kw = dict(nb_w=Neighbourhood("gaussian", Schedule("exponential", 5.0, 0.3, steps=T10 // 2)),
              gamma_w=Schedule("exponential", 0.5, 1e-4, steps=T10 // 2))
    rng = np.random.default_rng(11)
    g = rng.normal(c, 0.03, (60_000, 3))
    g = g[WS.contains(g)][:20_000]
    from fixedpoint_som.measure import TestSet
    hot = TestSet(g, WS.ik(g), 0, 0, len(g), 11)
    uni = test_points(WS, N10, 20000, 0)
    mix = dens.sample(np.random.default_rng(12), 20000)
    mixed = TestSet(mix, WS.ik(mix), 0, 0, len(mix), 12)
    for name, d in (("hot-spot density", dens), ("uniform density", None)):
        r = train(WS, LearnConfig(shape=N10, steps=T10, mode="int", seed=seed, **kw), d)
        eh = summarise(*errors_fixed(r.table, hot, "exact"))
        eu = summarise(*errors_fixed(r.table, uni, "exact"))
        em = summarise(*errors_fixed(r.table, mixed, "exact"))
        near = int(np.sum(np.linalg.norm(r.w - np.array(c), axis=1) < 0.03))
        row(f"{name:17s} map: near hot spot mean {eh['e_mean_mm']:.4f} max {eh['e_max_mm']:.3f} mm | "
            f"under p(x) mean {em['e_mean_mm']:.4f} | uniform set mean {eu['e_mean_mm']:.4f} max "
            f"{eu['e_max_mm']:.3f} mm | prototypes within 1 sigma: {near}")


def stallcurve(seed=0):
    print("## stall curve: r_w = r_theta = r_A = 12, n=10, error against steps (protocol set, 20000 random points)")
    ts = test_points(WS, N10, 20000, 0)
    curves = {}
    for rnd in ("nearest", "stochastic"):
        curves[rnd] = train(WS, LearnConfig(shape=N10, steps=T10, mode="int", rounding=rnd, r_w=12, r_theta=12,
                                            r_A=12, seed=seed), curve_every=50_000, curve_set=ts).curve
    lr = Learner(WS, LearnConfig(shape=N10, steps=T10, mode="float", r_w=12, r_theta=12, r_A=12, seed=seed))
    fl = []
    for k in range(11):
        fl.append(evaluate(lr.table(), ts)["e_mean_mm"])
        lr.run(50_000 if k < 10 else 0)
    row("steps", "gamma_o(t)", "nearest_mean_mm", "stochastic_mean_mm", "float_stored_at_12_mean_mm")
    g = LearnConfig(shape=N10, steps=T10).gamma_o
    for i, c in enumerate(curves["nearest"]):
        row(c["steps"], f"{float(g.value(c['steps'])[0]):.4f}", f"{c['e_mean_mm']:.4f}",
            f"{curves['stochastic'][i]['e_mean_mm']:.4f}", f"{fl[i]:.4f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--section", default="all")
    a = ap.parse_args()
    print(f"# load average at start: {os.getloadavg()}")
    secs = {"targets": targets, "stall": stall, "stallcurve": stallcurve, "rules": rules, "quality": quality,
            "magnification": magnification, "hotspot": hotspot}
    for name, fn in secs.items():
        if a.section in ("all", name):
            t = time.perf_counter()
            fn()
            print(f"# section {name}: {time.perf_counter() - t:.0f} s", flush=True)


if __name__ == "__main__":
    main()
