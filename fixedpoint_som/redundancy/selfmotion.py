"""Resolving a redundant arm's self-motion by a criterion, target by target, with continuation.

For a chain of k > 3 joints placing a 3-D point x, the postures reaching x form the self-motion
manifold {q : FK(q) = x} of dimension k - 3.  :func:`resolve_point` minimises a criterion c(q)
(:mod:`fixedpoint_som.redundancy.criteria`) on it by null-space projected gradient descent with a
Newton correction of the task (Liegeois 1977; Siciliano & Khatib, Handbook of Robotics, 11.3):

    q <- q + J^+ (x - FK(q)) - alpha (I - J^+ J) grad c(q)                                  (R.1)

J the position Jacobian (3 x k), J^+ = J^T (J J^T + lambda^2 I)^-1 its damped pseudo-inverse,
alpha a step length adapted per target (grown by 1.5 while c decreases, halved when it rises, the
step of the null-space term capped at ``max_step`` rad), each joint kept inside its limits.  It
stops when the task error is below ``tol`` m and the projected gradient's norm below ``gtol``
times the gradient's, or after ``iterations``.

:func:`resolve_lattice` does this for every point of a lattice with **continuation**: the start
point (default the lattice point nearest the seed's point) is solved from the seed posture, then
the lattice is swept in rings of growing Chebyshev distance from it, each point started from the
solution of a solved neighbour one ring further in, so neighbouring neurons choose neighbouring
solutions on one branch (a local minimum of c along the self-motion is followed, not jumped
over).  The result states per point the task error and whether it converged (never silently:
:class:`Resolution`), and the largest joint step between lattice neighbours.

This works on float solutions (N, k): the posture table that a k-joint fixed table will quantise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .criteria import criterion as make_criterion


@dataclass
class Resolution:
    """Solutions of :func:`resolve_lattice` / :func:`resolve_points`.

    ``q`` (N, k) postures (rad / m), ``error`` (N,) task error |FK(q) - x| (m), ``converged`` (N,)
    bool (task error <= tol and the projected gradient small), ``value`` (N,) the criterion,
    ``iterations`` (N,) used, ``neighbour_step`` the largest |q_a - q_b|_inf between lattice neighbours
    (rad; NaN for scattered points).
    """

    q: np.ndarray
    error: np.ndarray
    converged: np.ndarray
    value: np.ndarray
    iterations: np.ndarray
    neighbour_step: float = math.nan

    @property
    def solved(self) -> np.ndarray:
        """Reached to the task tolerance (the criterion may still have been descending)."""
        return self.error <= self.tol

    tol: float = 1e-9


def damped_pinv(J, damping: float):
    """J^+ = J^T (J J^T + lambda^2 I)^-1 (N, k, 3) of Jacobians J (N, 3, k)."""
    JJt = J @ np.transpose(J, (0, 2, 1)) + (damping ** 2) * np.eye(3)
    return np.transpose(np.linalg.solve(JJt, J), (0, 2, 1))


def resolve_point(chain, x, q0, crit, tol: float = 1e-9, gtol: float = 1e-6, iterations: int = 400,
                  max_step: float = 0.05, damping: float = 1e-4, alpha0: float = 1.0, active=None,
                  escape_step: float = 0.02, max_escapes: int = 3):
    """Minimise the criterion ``crit`` on the self-motion of each target x (N, 3) m from q0 (N, k), by (R.1).

    Returns (q (N, k), error (N,), converged (N,), value (N,), iterations (N,)).  ``active``: optional (k,)
    bool, the joints allowed to move (the others stay at q0: a held joint).  At a stationary point it tries
    ``escape_step`` rad both ways along each null-space direction (at most ``max_escapes`` times) and goes on
    from a lower value: a maximum or saddle of c along the self-motion is left, a minimum kept."""
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    q = np.array(np.atleast_2d(q0), dtype=np.float64)
    N, k = q.shape
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    act = np.ones(k, bool) if active is None else np.asarray(active, bool)
    q = np.clip(q, lo, hi)
    alpha = np.full(N, float(alpha0))
    its = np.zeros(N, dtype=np.int64)
    done = np.zeros(N, bool)
    conv = np.zeros(N, bool)
    escapes = np.zeros(N, dtype=np.int64)

    def task(qq, xx):
        p, o, z, _ = chain.kinematics(qq)
        J = chain.point_jacobian(p, k - 1, o, z) * act[None, None, :]
        return p, J

    def newton(qq, xx, steps=8):
        """Damped Newton on the task; a joint at a limit that the step would push beyond it is held."""
        for _ in range(steps):
            p, J = task(qq, xx)
            dq = np.einsum("nka,na->nk", damped_pinv(J, damping), xx - p)
            stuck = ((qq <= lo) & (dq < 0)) | ((qq >= hi) & (dq > 0))
            if stuck.any():
                dq = np.einsum("nka,na->nk", damped_pinv(J * ~stuck[:, None, :], damping), xx - p)
            n = np.abs(dq).max(axis=1, keepdims=True)
            qq = np.clip(qq + dq * np.minimum(1.0, 0.3 / np.maximum(n, 1e-300)), lo, hi)
            if np.linalg.norm(xx - chain.fk(qq), axis=1).max() <= tol:
                break
        return qq

    q = newton(q, x, 30)
    val, grad = crit.evaluate(chain, q)
    for it in range(iterations):
        idx = np.flatnonzero(~done)
        if len(idx) == 0:
            break
        qi, xi = q[idx], x[idx]
        p, J = task(qi, xi)
        # a joint at a limit that the descent would push beyond it is held for this step (active set)
        gi = grad[idx]
        free = act[None, :] & ~(((qi <= lo + 1e-12) & (gi > 0)) | ((qi >= hi - 1e-12) & (gi < 0)))
        J = J * free[:, None, :]
        Jp = damped_pinv(J, damping)
        P = np.eye(k)[None] - Jp @ J                                  # null-space projector
        g = gi * free
        pg = np.einsum("nkl,nl->nk", P, g)
        gn, pn = np.linalg.norm(g, axis=1), np.linalg.norm(pg, axis=1)
        err = np.linalg.norm(xi - p, axis=1)
        # stationary, or stalled (no descent left at machine precision: a saddle the descent cannot leave alone)
        ok = (err <= tol) & ((pn <= gtol * np.maximum(gn, 1e-12) + 1e-14) | (alpha[idx] < 1e-12))
        if ok.any() and escape_step > 0:
            # a stationary point along the self-motion may be a maximum or a saddle (a held table's posture often
            # is one: the straight wrist is where the shoulder is extreme): try a step both ways along each
            # null-space direction and go on from a lower value (second-order check)
            o_idx = np.flatnonzero(ok & (escapes[idx] < max_escapes))
            if len(o_idx):
                F = free[o_idx].astype(np.float64)
                Pf = F[:, :, None] * P[o_idx] * F[:, None, :]
                Pf = 0.5 * (Pf + np.transpose(Pf, (0, 2, 1)))
                w, V = np.linalg.eigh(Pf)
                bestq = q[idx[o_idx]].copy()
                bestv = val[idx[o_idx]].copy()
                for col in range(k):
                    use = w[:, col] > 0.5
                    if not use.any():
                        continue
                    for sgn in (1.0, -1.0):
                        qt = newton(np.clip(q[idx[o_idx]] + sgn * escape_step * V[:, :, col], lo, hi), xi[o_idx], 8)
                        vt, _ = crit.evaluate(chain, qt)
                        et = np.linalg.norm(xi[o_idx] - chain.fk(qt), axis=1)
                        lower = use & (et <= tol) & (vt < bestv - 1e-9 * (1.0 + np.abs(bestv)))
                        bestq[lower], bestv[lower] = qt[lower], vt[lower]
                moved = bestv < val[idx[o_idx]]
                m_idx = idx[o_idx[moved]]
                escapes[idx[o_idx]] += 1
                if len(m_idx):
                    q[m_idx] = bestq[moved]
                    val[m_idx], grad[m_idx] = crit.evaluate(chain, q[m_idx])
                    alpha[m_idx] = alpha0
                    ok[o_idx[moved]] = False
        conv[idx[ok]] = True
        done[idx[ok]] = True
        idx, qi, xi, pg, ai, err = idx[~ok], qi[~ok], xi[~ok], pg[~ok], alpha[idx[~ok]], err[~ok]
        if len(idx) == 0:
            break
        its[idx] += 1
        step = ai[:, None] * pg
        sn = np.abs(step).max(axis=1, keepdims=True)
        step *= np.minimum(1.0, max_step / np.maximum(sn, 1e-300))
        qn = newton(np.clip(qi - step, lo, hi), xi, 4)
        vn, gnew = crit.evaluate(chain, qn)
        en = np.linalg.norm(xi - chain.fk(qn), axis=1)
        better = (vn <= val[idx] + 1e-15 * np.abs(val[idx])) & (en <= np.maximum(tol, err))
        q[idx[better]], val[idx[better]], grad[idx[better]] = qn[better], vn[better], gnew[better]
        alpha[idx] = np.where(better, ai * 1.5, ai * 0.5)
        # no descent left at machine precision: on the task, the next round's second-order check decides (a saddle
        # is left, a minimum kept); off it, given up
        stalled = (alpha[idx] < 1e-12) & (np.linalg.norm(x[idx] - chain.fk(q[idx]), axis=1) > tol)
        done[idx[stalled]] = True
    err = np.linalg.norm(x - chain.fk(q), axis=1)
    return q, err, conv & (err <= tol), val, its


def lattice_rings(shape, start):
    """The lattice (n0, n1, n2) in rings of Chebyshev distance from ``start`` (i, j, k): a list of
    (indices (M,), parent indices (M,)), each point's parent its neighbour one ring nearer the start."""
    n0, n1, n2 = shape
    I, J, K = np.meshgrid(np.arange(n0), np.arange(n1), np.arange(n2), indexing="ij")
    ijk = np.stack([I.ravel(), J.ravel(), K.ravel()], axis=1)
    s = np.asarray(start)
    ring = np.abs(ijk - s).max(axis=1)
    par = ijk - np.sign(ijk - s)                       # one step towards the start on every axis not yet there
    par_idx = (par[:, 0] * n1 + par[:, 1]) * n2 + par[:, 2]
    return [(np.flatnonzero(ring == r), par_idx[ring == r]) for r in range(int(ring.max()) + 1)]


def resolve_lattice(chain, points, shape, seed, crit, start=None, active=None, **options) -> Resolution:
    """The criterion's posture at every lattice point (points (N, 3) m in lattice order, N = prod(shape)),
    with continuation from the seed posture ``seed`` (k,) (module docstring).

    ``crit``: a criterion (:func:`fixedpoint_som.redundancy.criterion`: a name of ``CRITERIA`` with no
    arguments, a criterion object, or a callable); ``start``: the lattice cell (i, j, k) solved first
    (default: the one nearest FK(seed)); ``options``: :func:`resolve_point`'s tolerances.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    shape = tuple(int(v) for v in shape)
    if pts.shape != (math.prod(shape), 3):
        raise ValueError(f"points must be ({math.prod(shape)}, 3) for the lattice {shape}, got {pts.shape}")
    crit = make_criterion(crit, chain)
    seed = np.asarray(seed, dtype=np.float64).reshape(chain.k)
    if start is None:
        c = int(np.argmin(np.linalg.norm(pts - chain.fk(seed[None])[0], axis=1)))
        start = (c // (shape[1] * shape[2]), (c // shape[2]) % shape[1], c % shape[2])
    N = len(pts)
    q = np.full((N, chain.k), np.nan)
    err = np.full(N, np.inf)
    conv = np.zeros(N, bool)
    val = np.full(N, np.nan)
    its = np.zeros(N, dtype=np.int64)
    for r, (idx, par) in enumerate(lattice_rings(shape, start)):
        q0 = seed[None].repeat(len(idx), 0) if r == 0 else q[par]
        q[idx], err[idx], conv[idx], val[idx], its[idx] = resolve_point(chain, pts[idx], q0, crit, active=active,
                                                                         **options)
    return Resolution(q, err, conv, val, its, neighbour_jump(q, shape), options.get("tol", 1e-9))


def neighbour_jump(q, shape) -> float:
    """The largest |q_a - q_b|_inf (rad) between lattice neighbours (one step along one axis)."""
    g = np.asarray(q).reshape(*shape, -1)
    steps = [np.abs(np.diff(g, axis=a)).max() for a in range(3) if g.shape[a] > 1]
    return float(max(steps)) if steps else 0.0


def resolve_points(chain, points, seeds, crit, active=None, **options) -> Resolution:
    """The criterion's posture at scattered targets (M, 3) m, each started from its own seed (M, k) -- e.g. the
    lattice solution of the point's nearest neuron (no continuation between them)."""
    crit = make_criterion(crit, chain)
    q, err, conv, val, its = resolve_point(chain, points, seeds, crit, active=active, **options)
    return Resolution(q, err, conv, val, its, math.nan, options.get("tol", 1e-9))
