"""Plain Kohonen maps (2.1, 2.2) and their quality (section 3): quantisation and topographic error,
winner entropy, the magnification exponent."""
from __future__ import annotations

import math

import numpy as np

from . import _kernels as LK
from .lattice import Lattice, Neighbourhood, Schedule
from fixedpoint_som.lookup import float_index, two_nearest_float
from fixedpoint_som.robot import Workspace


# -- plain Kohonen maps and map quality (section 3) ---------------------------------------------

def kohonen(samples_fn, lattice: Lattice, steps: int, gamma: Schedule, nb: Neighbourhood, w0: np.ndarray,
            box_origin, box_extent, chunk: int = 50_000) -> np.ndarray:
    """Plain Kohonen learning (2.1, 2.2) of an n1 x n2 x n3 lattice on D <= 3 dimensional inputs.

    ``samples_fn(m)`` returns (m, D) inputs inside the box; ``w0`` (N, D) the
    initial prototypes.  Returns the prototypes (N, D).
    """
    w0 = np.asarray(w0, dtype=np.float64)
    D = w0.shape[1]
    if D < 1 or D > 3 or w0.shape[0] != lattice.N:
        raise ValueError("w0 must be (N, D) with D in 1..3 and N the lattice size")
    w = np.zeros((lattice.N, 3))
    w[:, :D] = w0
    o = np.zeros(3)
    ext = np.zeros(3)
    o[:D] = np.asarray(box_origin, dtype=np.float64)[:D]
    ext[:D] = np.asarray(box_extent, dtype=np.float64)[:D]
    idx = float_index(w, o, ext)
    sched = np.ascontiguousarray(np.stack([gamma.params(), nb.width.params()]))
    v = LK.KohonenView(idx.coords, idx, np.array(lattice.shape, dtype=np.int64), sched, nb.params(),
                       np.empty(max(lattice.shape) + 3), np.empty(lattice.N, dtype=np.int64), np.empty(lattice.N),
                       np.int64(0), np.uint64(0))
    t = 0
    while t < steps:
        k = min(chunk, steps - t)
        x = np.zeros((k, 3))
        x[:, :D] = samples_fn(k)
        LK.kernels(v).kohonen_steps(x, np.int64(t), v)
        t += k
    w = idx.coords
    return w[:, :D].copy()


def information_out(P) -> float:
    """(3.1) <I_out> = -sum_i P(w_i) ln P(w_i) (nats): the output information of the winner frequencies P (N,),
    largest (ln N) at P(w_i) = 1/N.  Zero frequencies contribute nothing."""
    P = np.asarray(P, dtype=np.float64)
    nz = P[P > 0]
    return float(-(nz * np.log(nz)).sum())


def information_out_given_in(P_w_given_x, P_x=None) -> float:
    """(3.2) <I_out/inp> = -sum_x P(x) sum_i P(w_i/x) ln P(w_i/x) (nats), rows P(w/x) (M, N), weights P(x) (M,)
    (default uniform).  Zero for a map that assigns every input to one class, as the winner-take-all
    lookup does (one winner per x, ties to the lowest index): its minimum."""
    Q = np.asarray(P_w_given_x, dtype=np.float64)
    if Q.ndim != 2:
        raise ValueError(f"P(w/x) must be (M, N) rows, got shape {Q.shape}")
    px = np.full(len(Q), 1.0 / max(len(Q), 1)) if P_x is None else np.asarray(P_x, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(Q > 0, Q * np.log(np.where(Q > 0, Q, 1.0)), 0.0)
    return float(-(px * t.sum(axis=1)).sum())


def map_quality(w: np.ndarray, lattice: Lattice, x: np.ndarray, rule: int = 26) -> dict:
    """Quantisation error, topographic error and winner entropy of prototypes ``w`` on inputs ``x``.

    * quantisation error  QE = mean_x |x - w_c(x)|  (same unit as x)
    * topographic error   TE = fraction of x whose nearest and second-nearest
      prototypes are not lattice neighbours under the 6/18/26-neighbour rule
      (:func:`fixedpoint_som.lattice.neighbour_offsets`; on 1-D/2-D lattices
      the rule restricted to the existing axes)
    * winner entropy      H = -sum_i P_i ln P_i with P_i the winner frequencies
      on x (:func:`information_out`, (3.1)), against its maximum ln N (P_i = 1/N, section 3).
    """
    w = np.ascontiguousarray(w, dtype=np.float64)
    x = np.ascontiguousarray(x, dtype=np.float64)
    b1 = np.empty(len(x), dtype=np.int64)
    b2 = np.empty(len(x), dtype=np.int64)
    two_nearest_float(x, w, b1, b2)
    qe = float(np.mean(np.linalg.norm(x - w[b1], axis=1)))
    y = lattice.coords()
    d = np.abs(y[b1] - y[b2])
    cheb = d.max(axis=1)
    l1 = d.sum(axis=1)
    lim = {6: 1, 18: 2, 26: 3}[rule]
    adj = (cheb == 1) & (l1 <= lim)
    te = float(np.mean(~adj))
    H = information_out(np.bincount(b1, minlength=lattice.N) / len(x))
    return {"quantisation_error": qe, "topographic_error": te, "neighbour_rule": rule,
            "entropy": H, "entropy_max": math.log(lattice.N), "entropy_ratio": H / math.log(lattice.N)}


def magnification_1d(n: int = 100, steps: int = 500_000, density: str = "ramp", slope: float = 3.0,
                     seeds=(0, 1, 2, 3, 4), trim: float = 0.1, radius: float = 1.0, gamma0: float = 0.5,
                     tau: float | None = None) -> dict:
    """Magnification exponent alpha of M(x) ~ p(x)^alpha for a 1-D chain on [0, 1].

    Method: a chain of n units, step neighbourhood (Kohonen) whose radius
    shrinks exponentially from n/4 to ``radius`` over the first third of the
    steps and then stays there; learning rate gamma0 / (1 + t / tau) (2.3),
    tau = steps / 50 by default.  Units start on a random sorted set.
    Density ``ramp``: p(x) = (1 + slope x) / (1 + slope / 2).  For each seed,
    interior units (dropping a fraction ``trim`` at each end) give
    M_i = 2 / (w_{i+1} - w_{i-1}) and p_i = p(w_i); alpha is the OLS slope of
    ln M_i on ln p_i.  Reported: the mean over seeds and its standard error
    (std / sqrt(seeds)), next to Ritter and Schulten's 2/3 for radius 1.
    """
    if density != "ramp":
        raise ValueError("1-D magnification supports density 'ramp' (p(x) = 1 + slope x on [0, 1])")
    if not (slope > 0):
        raise ValueError("slope must be positive (a uniform density has no magnification exponent)")
    if n < 10:
        raise ValueError("the chain needs at least 10 units")
    if not (0.0 <= trim < 0.5) or int(n - 2 * math.floor(trim * n)) < 5:
        raise ValueError(f"trim must be in [0, 0.5) and leave at least 5 interior units, got {trim!r} "
                         f"of {n} units")
    if not seeds:
        raise ValueError("give at least one seed")
    lat = Lattice((n, 1, 1))
    tau = tau or steps / 50.0
    alphas = []
    for s in seeds:
        rng = np.random.default_rng([int(s), 7])

        def draw(m):
            # inverse CDF of p(x) ~ 1 + slope x on [0, 1]
            u = rng.random(m)
            return ((-1 + np.sqrt(1 + slope * (2 + slope) * u)) / slope)[:, None]

        w0 = np.sort(rng.random(n))[:, None]
        nb = Neighbourhood("step", Schedule("exponential", max(n / 4, radius), radius, steps=max(1, steps // 3)))
        w = kohonen(draw, lat, steps, Schedule("harmonic", gamma0, tau=tau), nb, w0, [0.0], [1.0])[:, 0]
        if w[0] > w[-1]:
            w = w[::-1]
        k = int(round(trim * n))
        i = np.arange(max(k, 1), n - max(k, 1))
        M = 2.0 / (w[i + 1] - w[i - 1])
        p = (1 + slope * w[i]) / (1 + slope / 2)
        if np.any(~np.isfinite(M)) or np.any(M <= 0):
            raise ValueError(f"seed {s}: the chain did not order (try more steps)")
        X = np.log(p)
        Y = np.log(M)
        alphas.append(float(np.polyfit(X, Y, 1)[0]))
    a = np.array(alphas)
    return {"alpha": float(a.mean()), "alpha_se": float(a.std(ddof=1) / math.sqrt(len(a))) if len(a) > 1 else float("nan"),
            "per_seed": alphas, "n": n, "steps": steps, "seeds": list(seeds), "trim": trim, "radius": radius,
            "theory": 2.0 / 3.0}


def magnification_3d(w: np.ndarray, ws: Workspace, density, bins: int = 4) -> dict:
    """Exponent alpha of M(x) ~ p(x)^alpha for a 3-D map from prototype counts in bins^3 cubes.

    M_b = (prototypes in cube b) / volume; p_b = mean of p over a 6^3 grid in
    the cube; alpha = OLS slope of ln M_b on ln p_b over bins with >= 1
    prototype, with its standard error from the residuals.
    """
    o, E = ws.origin, ws.edge
    h = E / bins
    cell = np.clip(np.floor((w - o) / h).astype(int), 0, bins - 1)
    counts = np.zeros((bins,) * 3)
    np.add.at(counts, (cell[:, 0], cell[:, 1], cell[:, 2]), 1)
    g = (np.arange(6) + 0.5) / 6
    X, Y = [], []
    for i in range(bins):
        for j in range(bins):
            for k in range(bins):
                if counts[i, j, k] < 1:
                    continue
                pts = np.stack(np.meshgrid(*[o[a] + (idx + g) * h for a, idx in enumerate((i, j, k))],
                                           indexing="ij"), -1).reshape(-1, 3)
                X.append(math.log(float(np.mean(density.pdf(pts)))))
                Y.append(math.log(counts[i, j, k] / h ** 3))
    X, Y = np.array(X), np.array(Y)
    if len(X) < 3 or np.ptp(X) == 0:
        raise ValueError("the density does not vary over the cube: no magnification exponent")
    A_ = np.stack([np.ones_like(X), X], 1)
    coef, *_ = np.linalg.lstsq(A_, Y, rcond=None)
    res = Y - A_ @ coef
    s2 = float(res @ res) / max(len(X) - 2, 1)
    se = math.sqrt(s2 * np.linalg.inv(A_.T @ A_)[1, 1])
    return {"alpha": float(coef[1]), "alpha_se": se, "bins_used": int(len(X)), "bins": bins}


# -- the magnification exponent over seeds, as one call ----------------------------------------

class NoMagnificationExponent(ValueError):
    """A density under which the magnification exponent is undefined (``density``: its name)."""

    def __init__(self, density: str):
        super().__init__(f"a {density} density has no magnification exponent")
        self.density = density


class TooFewUnits(ValueError):
    """A lattice with fewer than ``minimum`` units per axis (``n``: the number given)."""

    def __init__(self, n, minimum: int):
        super().__init__(f"the map needs at least {minimum} units per axis, got {n}")
        self.n, self.minimum = n, minimum


def magnification(dim: int, seeds, n=None, steps: int | None = None, slope: float = 3.0,
                  trim: float = 0.1, radius: float = 1.0, ws: Workspace | None = None, density=None,
                  bins: int = 4) -> dict:
    """Exponent alpha of M(x) ~ p(x)^alpha, its standard error over ``seeds``, one result row.

    ``dim`` 1: :func:`magnification_1d` (a chain of ``n`` units, default 100, on the ramp
    density 1 + ``slope`` x; ``steps`` default 2000 per unit).  ``dim`` 3: for each seed a
    plain Kohonen map (2.1, 2.2) on the lattice ``n`` (n for n x n x n units, default 10, or a
    shape (n1, n2, n3) as everywhere: ``table.parse_shape``) learned on ``density`` over
    the cube of ``ws`` -- learning rate 0.5 -> 0.005 and Gaussian width max(n_a)/4 -> 0.5, both
    exponential over the run (default 2000 steps per unit), grid start -- measured by
    :func:`magnification_3d` in ``bins``^3 cubes; alpha is the mean over the seeds and its
    standard error std / sqrt(seeds) (one seed: the regression's standard error).

    Returns the row ``dim, n, steps, seeds, density[, bins], alpha, alpha_se, theory``
    (``n`` the units of the chain, or the 3-D lattice as n or n1xn2xn3; theory: Ritter and
    Schulten's 2/3 for the 1-D chain, empty in 3-D).
    """
    from fixedpoint_som.learning.densities import Uniform
    from fixedpoint_som.table import lattice_centres
    seeds = tuple(int(s) for s in seeds)
    if int(dim) == 1:
        n = 100 if n is None else n
        if not isinstance(n, (int, np.integer)):
            raise ValueError(f"the 1-D chain takes a number of units n, got {n!r}")
        n = int(n)
        r = magnification_1d(n=n, steps=steps or 2000 * n, slope=slope, seeds=seeds, trim=trim, radius=radius)
        return {"dim": 1, "n": n, "steps": r["steps"], "seeds": len(seeds), "density": f"1+{slope:g}x",
                "alpha": r["alpha"], "alpha_se": r["alpha_se"], "theory": r["theory"]}
    if int(dim) != 3:
        raise ValueError(f"magnification is measured in 1 or 3 dimensions, got {dim!r}")
    ws = ws or Workspace()
    if density is None or isinstance(density, Uniform):
        raise NoMagnificationExponent("uniform")
    from fixedpoint_som.table import parse_shape
    n = 10 if n is None else n
    if isinstance(n, (int, np.integer)) and n < 2:
        raise TooFewUnits(n, 2)
    if not isinstance(n, str) and not isinstance(n, (int, np.integer)) and min(n) < 2:
        raise TooFewUnits(min(n), 2)
    shape = parse_shape(n)
    from fixedpoint_som.resources import BYTES_PER_LEARNED_NEURON, require_lattice
    require_lattice(math.prod(shape), f"the {'x'.join(map(str, shape))} map", per_neuron=BYTES_PER_LEARNED_NEURON)
    lat = Lattice(shape)
    T = steps or 2000 * lat.N
    alphas = []
    for s in seeds:
        rng = np.random.default_rng([s, 9])
        nb = Neighbourhood("gaussian", Schedule("exponential", max(max(shape) / 4, 1.0), 0.5, steps=T))
        w = kohonen(lambda m: density.sample(rng, m), lat, T, Schedule("exponential", 0.5, 0.005, steps=T),
                    nb, lattice_centres(ws, lat.shape), ws.origin, [ws.edge] * 3)
        alphas.append(magnification_3d(w, ws, density, bins))
    a = np.array([v["alpha"] for v in alphas])
    se = float(a.std(ddof=1) / math.sqrt(len(a))) if len(a) > 1 else alphas[0]["alpha_se"]
    label = shape[0] if len(set(shape)) == 1 else "x".join(map(str, shape))
    return {"dim": 3, "n": label, "steps": T, "seeds": len(seeds), "density": density.name, "bins": bins,
            "alpha": float(a.mean()), "alpha_se": se, "theory": ""}
