"""e^LA = C n^b: measured over n and fitted (4.3, 4.4)."""
from __future__ import annotations

import math

import numpy as np

from .protocol import DEFAULT_RANDOM, DEFAULT_SEED, evaluate, test_points
from fixedpoint_som.robot import Workspace
from fixedpoint_som.table import build_converged, parse_shape


# -- e^LA = C n^b (4.3, 4.4) ----------------------------------------------------------------

def fit_power_law(n, e) -> dict:
    """Least-squares fit of lg e = a + b lg n (4.3); C = 10^a (4.4).

    Returns a, b, C and their standard errors (from the residual variance,
    ordinary least squares) and R^2.  ``e`` in any unit; C carries it.
    """
    x = np.log10(np.asarray(n, dtype=np.float64))
    y = np.log10(np.asarray(e, dtype=np.float64))
    if len(x) < 3:
        raise ValueError("a fit needs at least three values of n")
    X = np.stack([np.ones_like(x), x], axis=1)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    dof = len(x) - 2
    s2 = float(resid @ resid) / dof if dof > 0 else 0.0
    cov = s2 * np.linalg.inv(X.T @ X)
    a, b = float(coef[0]), float(coef[1])
    se_a, se_b = float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1]))
    ss_tot = float(((y - y.mean()) ** 2).sum())
    return {"a": a, "a_se": se_a, "b": b, "b_se": se_b, "C": 10 ** a,
            "C_se": 10 ** a * math.log(10) * se_a,
            "r2": 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 1.0}


def measure_la(ws: Workspace, ns, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED,
               progress=None, kind=None) -> list[dict]:
    """e^LA statistics of the converged float table for each n in ``ns`` (``kind``: a
    :class:`fixedpoint_som.kinds.TableKind` of the paper's table whose ``build_float`` makes it, e.g. a redundant
    arm's k-joint table of one criterion; default the converged table of ``ws``)."""
    from fixedpoint_som.resources import require_lattice
    ns = list(ns)
    if ns:                           # the largest n decides: refused before the first is measured
        N, n = max((math.prod(parse_shape(n)), n) for n in ns)
        require_lattice(N, f"e^LA at n={n}", points=2 * N + int(n_random))
    rows = []
    for n in ns:
        ft = build_converged(ws, n) if kind is None else kind.build_float(ws, n)
        st = evaluate(ft, test_points(ws, ft.shape, n_random, seed))
        rows.append({"n": int(n), "N": ft.N, **st})
        if progress:
            progress(1)
    return rows


TAYLOR_EXPONENT = -2.0
"""The exponent b of e^LA = C n^b that the first-order Taylor remainder predicts (section 4)."""


def fit_la(ws: Workspace, ns, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED,
           progress=None) -> tuple[list[dict], list[dict]]:
    """e^LA measured for each n in ``ns`` (:func:`measure_la`) and fitted by (4.3, 4.4).

    Returns (measurement rows, fit rows): one fit row per statistic (``e_la_max``,
    ``e_la_mean``) with a, b, C (mm) and their standard errors, R^2 and the Taylor
    prediction b = -2.
    """
    rows = measure_la(ws, ns, n_random, seed, progress=progress)
    fits = []
    for stat in ("max", "mean"):
        fr = fit_power_law([r["n"] for r in rows], [r[f"e_la_{stat}_mm"] for r in rows])
        fits.append({"statistic": f"e_la_{stat}", "a": fr["a"], "a_se": fr["a_se"], "b": fr["b"],
                     "b_se": fr["b_se"], "C_mm": fr["C"], "C_se_mm": fr["C_se"], "r2": fr["r2"],
                     "taylor_b": TAYLOR_EXPONENT})
    return rows, fits
