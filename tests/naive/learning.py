"""Slow, obvious pure-Python references of the learning kernels (for bit-exact tests).

Integer arithmetic is Python's unbounded int (``//`` is floor division here on
purpose: it *is* the mathematical definition the kernels implement with
sign-explicit operations).  Only the transcendental float functions (the
schedule's power, exp of the Gaussian table, the robot's forward kinematics)
are taken from the jitted helpers, so that a last-ulp difference between libm
builds cannot masquerade as an integer-arithmetic bug.
"""
from __future__ import annotations

import math

import numpy as np

from numba import njit

from fixedpoint_som.robot import fk_scalar, fk_vec
from fixedpoint_som.learning._kernels import gauss_table, sched_value


@njit(cache=True)
def _fk_k(v, q):
    return fk_vec(v, q)


def fk(geom, q):
    """The arm's point (m) of k joint values: ``fk_scalar`` (k = 3, the arm's view) or ``fk_vec`` (a table view)."""
    if len(q) == 3:
        return fk_scalar(geom, *q)
    return _fk_k(geom, np.array(q, dtype=np.float64))


def minors_null(A):
    """n with n^T A = 0 for a 4 x 3 A (lists): n_i = (-1)^i det(A without row i), by the 3 x 3 rule of Sarrus."""
    def det(r):
        a, b, c = r
        return (a[0] * b[1] * c[2] + a[1] * b[2] * c[0] + a[2] * b[0] * c[1]
                - a[2] * b[1] * c[0] - a[0] * b[2] * c[1] - a[1] * b[0] * c[2])
    return [(-1) ** i * det([A[r] for r in range(4) if r != i]) for i in range(4)]


def null_scale(m, shifts, bits):
    """m_a 2^(s_a - min s) brought to at most ``bits`` bits by one shift T (round to nearest, ties up)."""
    e = [s - min(shifts) for s in shifts]
    top = max([abs(v).bit_length() + ea for v, ea in zip(m, e) if v != 0], default=0)
    T = max(top - bits, 0)
    return [shift_round(v, T - ea, "nearest") if T - ea >= 0 else v * (1 << (ea - T)) for v, ea in zip(m, e)]

def to_bits(v, b):
    """v brought to at most b bits by one shift (round to nearest, ties up)."""
    top = max(abs(x).bit_length() for x in v)
    return [shift_round(x, top - b, "nearest") for x in v] if top > b else list(v)


def null_event(i, K, a, first):
    """The event of joint a's quotient along direction i (first direction: first + a)."""
    return first + a if i == 0 else 20 * K + 4 * K * (i - 1) + a


def gram_schmidt(E, wts, scale):
    """E made mutually orthogonal in diag(wts): e_i = (e_l . e_l) e_i - (e_l . e_i) e_l, each result ``scale``d."""
    E = [list(e) for e in E]
    for i in range(1, len(E)):
        for l in range(i):
            ll = sum(w * x * x for w, x in zip(wts, E[l]))
            li = sum(w * x * y for w, x, y in zip(wts, E[l], E[i]))
            if ll <= 0:
                continue
            E[i] = scale([ll * x - li * y for x, y in zip(E[i], E[l])])
    return E


def null_directions(J, scale_in, scale, ones):
    """The self-motion's directions of a 3 x K J (lists or arrays): K = 4, [scale_in(minors_null)];
    else the pivots (the first three columns of the largest |minor| in lexicographic order), the null vector of
    the pivots + each other column j, each scale_in'd then scale'd, then Gram-Schmidt. [] when every minor is 0."""
    K = len(J[0])
    cols = [[J[b][a] for b in range(3)] for a in range(K)]
    if K == 4:
        return [scale_in(minors_null(cols))]
    import itertools
    combos = list(itertools.combinations(range(K), 3))
    dets = [abs(minors_null([cols[i] for i in c] + [[0, 0, 0]])[3]) for c in combos]
    best = max(dets)
    if best <= 0:
        return []
    piv = combos[dets.index(best)]
    E = []
    for j in range(K):
        if j in piv:
            continue
        S = sorted(list(piv) + [j])
        v = [0] * K
        for a, x in zip(S, minors_null([cols[a] for a in S])):
            v[a] = x
        E.append(scale(scale_in(v)))
    return gram_schmidt(E, ones, scale)


M64 = (1 << 64) - 1
RB = 24


def splitmix64(x: int) -> int:
    z = (x + 0x9E3779B97F4A7C15) & M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return z ^ (z >> 31)


def shift_round(v: int, s: int, mode: str, rbits: int = 0) -> int:
    if s == 0:
        return v
    q = v // (1 << s)
    r = v - q * (1 << s)
    if mode == "floor":
        return q
    if mode == "nearest":
        return q + 1 if 2 * r >= (1 << s) else q
    return q + 1 if rbits < r else q


def div_round(num: int, den: int, mode: str, rbits: int) -> int:
    q = num // den
    r = num - q * den
    if mode == "floor":
        return q
    if mode == "stochastic":
        return q + 1 if (rbits >> 1) % den < r else q
    return q + 1 if 2 * r >= den else q


def clamp(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


def nearest(t):
    """t rounded to the nearest integer, ties up, exactly (t - floor(t) is exact for |t| < 2^52)."""
    f = math.floor(t)
    return int(f + 1) if t - f >= 0.5 else int(f)


def position_code(x, off, scale, hi):
    return clamp(nearest((x - off) / scale), 0, hi)


def sensor(x, off, scale, lo, hi):
    return clamp(nearest((x - off) / scale), lo, hi)


def window(shape, c, nbkind, cutoff, sig):
    """[(k, h)] over the whole lattice, h > 0 -- the obvious scan."""
    n0, n1, n2 = shape
    ci, cj, ck = c // (n1 * n2), (c // n2) % n1, c % n2
    cap = max(shape)
    v = sig if nbkind == 1 else cutoff * sig
    K = cap if v >= cap else int(math.floor(v))
    e = np.empty(K + 1)
    if nbkind == 0:
        gauss_table(sig, K, e)
    out = []
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                di, dj, dk = i - ci, j - cj, k - ck
                if max(abs(di), abs(dj), abs(dk)) > K:
                    continue
                if nbkind == 1:
                    h = 1.0
                else:
                    if di * di + dj * dj + dk * dk > (cutoff * sig) ** 2:
                        continue
                    h = float(e[abs(di)]) * float(e[abs(dj)]) * float(e[abs(dk)])
                if h > 0:
                    out.append(((i * n1 + j) * n2 + k, h))
    return out


def learn_int(samples, seed, w, th, A, shape, sched, nb_in, nb_out, offs, scale, rw, shifts, tmax, amin, amax,
              th_off, th_scale, geom, rule, mode, guard_abs, guard_rel, t0=0, corr=0, guard_max=None, log_l2=None,
              explore=0, null=None):
    """Reference of ``learning._kernels.motor_steps`` on an integer view, on Python lists (modified in place).

    k = len(th[0]) joints.  ``corr``: (2.4) towards each neuron's value plus the winner's correction;
    ``guard_max``: the two-step's longest chord (LSBs); ``log_l2``: not None = ``log_steps``, samples are
    rows x, y, z, q1 .. qk and log_l2 is L^2 (LSB^2) of the log rule; ``explore``: the fine move's noise
    amplitude (codes); ``null``: the changed (2.4), a dict with U (N lists of k codes), limits (k pairs of
    codes), bits, and the forward Jacobian J (N x 3 x k codes, modified in place), its column shifts jshift,
    bound jmax and rate code G.
    """
    N = len(w)
    K = len(th[0])
    hi = (1 << rw) - 1
    slo, shi = -(1 << rw), (2 << rw) - 1
    seedkey = splitmix64(seed & M64)

    def bits(key, e):
        return splitmix64((key + e) & M64)

    def move(x, tgt, G, rb):
        return x + shift_round(G * (tgt - x), RB, mode, rb & ((1 << RB) - 1))

    def command(x, c):
        d = [x[a] - w[c][a] for a in range(3)]
        out = []
        for a in range(K):
            acc = sum(A[c][a][b] * d[b] for b in range(3))
            out.append(clamp(th[c][a] + shift_round(acc, shifts[a], "nearest"), 0, tmax[a]))
        return out

    def robot(codes):
        p = fk(geom, [th_off[a] + th_scale[a] * codes[a] for a in range(K)])
        return [sensor(p[a], offs[a], scale, slo, shi) for a in range(3)]

    def forward(c, key, s, p, v):
        """The winner's forward Jacobian, Widrow-Hoff on the fine move (dTheta = s - p, dv = v)."""
        J, sh, jmax, G = null["J"][c], null["jshift"], null["jmax"], null["G"]
        dth = [s[a] - p[a] for a in range(K)]
        d2 = sum(u * u for u in dth)
        if d2 == 0:
            return
        fm = max(sh)
        for b in range(3):
            err = v[b] * (1 << fm) - sum(J[b][a] * dth[a] * (1 << (fm - sh[a])) for a in range(K))
            for a in range(K):
                q = div_round(err * dth[a], d2 * (1 << (fm - sh[a])), mode, bits(key, 32 * N + 6 * K + 3 * a + b))
                tgt = clamp(J[b][a] + clamp(q, -2 * jmax, 2 * jmax), -jmax, jmax)
                J[b][a] = move(J[b][a], tgt, G, bits(key, 32 * N + 9 * K + 3 * a + b))

    def null_step(c, key, tst, ast):
        """The changed (2.4): tst + m (m . U_c) / (m . m), m the null vector of the forward Jacobian, unless a
        joint would go further beyond its limit; then each column j of ast + (m (m . UA_c[:, j]) / (m . m)) 2^ashift."""
        if null is None:
            return tst, ast
        J = null["J"][c]
        ob = min(null["bits"], 19)
        E = null_directions(J, lambda v: null_scale(v, null["jshift"], null["bits"]), lambda v: to_bits(v, ob),
                            [1] * K)
        U = null["U"][c]
        step, moved = [0] * K, False
        for i, e in enumerate(E):
            dot = sum(e[a] * U[a] for a in range(K))
            nn = sum(v * v for v in e)
            if nn > 0:
                moved = True
                step = [step[a] + div_round(e[a] * dot, nn, mode, bits(key, 32 * N + null_event(i, K, a, 5 * K)))
                        for a in range(K)]
        if not moved:
            return tst, ast
        lim = null["limits"]
        made = not any((step[a] > 0 and tst[a] + step[a] > lim[a][1]) or (step[a] < 0 and tst[a] + step[a] < lim[a][0])
                       for a in range(K))
        if made:
            tst = [clamp(tst[a] + step[a], 0, tmax[a]) for a in range(K)]
        if null.get("project") is not None:
            # pinv: A*'s null part removed in the rad metric (weights W0, W1), each direction to at most gbits bits
            W0, W1, gb = null["project"]
            G = [to_bits(e, gb) for e in E]
            if len(G) > 1:
                G = gram_schmidt(G, W1, lambda v: to_bits(v, gb))
            ast = [row[:] for row in ast]
            sh = null["ashift"]
            for i, mg in enumerate(G):
                den = sum(W1[a] * mg[a] * mg[a] for a in range(K))
                if den <= 0:
                    continue
                for j in range(3):
                    num = sum(W0[b] * mg[b] * ast[b][j] for b in range(K))
                    for a in range(K):
                        e = null_event(i, K, 3 * a + j + (0 if i == 0 else K), 12 * K)
                        d = div_round(mg[a] * num, den, mode, bits(key, 32 * N + e))
                        ast[a][j] = clamp(ast[a][j] - d * (1 << sh[a]), amin, amax)
            return tst, ast
        if not made:
            return tst, ast
        if null.get("UA") is not None:
            UA, sh = null["UA"][c], null["ashift"]
            ast = [row[:] for row in ast]
            for i, m in enumerate(E):
                nn = sum(v * v for v in m)
                if nn <= 0:
                    continue
                for j in range(3):
                    dj = sum(m[a] * UA[a][j] for a in range(K))
                    for a in range(K):
                        e = null_event(i, K, 3 * a + j + (0 if i == 0 else K), 12 * K)
                        d = div_round(m[a] * dj, nn, mode, bits(key, 32 * N + e))
                        ast[a][j] = clamp(ast[a][j] + d * (1 << sh[a]), amin, amax)
        return tst, ast

    def output(c, t, key, tst, ast):
        if corr:
            tst = [tst[a] - th[c][a] for a in range(K)]
            ast = [[ast[a][b] - A[c][a][b] for b in range(3)] for a in range(K)]
        gam, sig = sched_value(sched[2], float(t)), sched_value(sched[3], float(t))
        for q, h in window(shape, c, int(nb_out[0]), nb_out[1], sig):
            G = nearest(gam * h * (1 << RB))
            if G == 0:
                continue
            if corr:
                th[q] = [move(th[q][a], clamp(th[q][a] + tst[a], 0, tmax[a]), G, bits(key, 32 * q + 3 + a))
                         for a in range(K)]
                A[q] = [[move(A[q][a][b], clamp(A[q][a][b] + ast[a][b], amin, amax), G,
                              bits(key, 32 * q + 3 + K + 3 * a + b)) for b in range(3)] for a in range(K)]
                continue
            th[q] = [move(th[q][a], tst[a], G, bits(key, 32 * q + 3 + a)) for a in range(K)]
            A[q] = [[move(A[q][a][b], ast[a][b], G, bits(key, 32 * q + 3 + K + 3 * a + b)) for b in range(3)]
                    for a in range(K)]

    for m, xs in enumerate(samples):
        t = t0 + m
        key = splitmix64((seedkey + t) & M64)
        x = [position_code(xs[a], offs[a], scale, hi) for a in range(3)]
        if log_l2 is not None:
            qc = [sensor(xs[3 + a], th_off[a], th_scale[a], 0, tmax[a]) for a in range(K)]
        c = min(range(N), key=lambda k: (sum((x[a] - w[k][a]) ** 2 for a in range(3)), k))
        gam, sig = sched_value(sched[0], float(t)), sched_value(sched[1], float(t))
        for q, h in window(shape, c, int(nb_in[0]), nb_in[1], sig):
            G = nearest(gam * h * (1 << RB))
            if G == 0:
                continue
            w[q] = [move(w[q][a], x[a], G, bits(key, 32 * q + a)) for a in range(3)]
        if log_l2 is not None:
            dv = [x[a] - w[c][a] for a in range(3)]
            rho = log_l2 + sum(u * u for u in dv)
            pred = command(x, c)
            tst, ast = [], [row[:] for row in A[c]]
            for a in range(K):
                e = qc[a] - pred[a]
                tst.append(clamp(th[c][a] + div_round(e * log_l2, rho, mode, bits(key, 32 * N + 3 * K + a)), 0,
                                 tmax[a]))
                for b in range(3):
                    ast[a][b] = clamp(A[c][a][b] + div_round((e << shifts[a]) * dv[b], rho, mode,
                                                             bits(key, 32 * N + 3 * a + b)), amin, amax)
            output(c, t, key, *null_step(c, key, tst, ast))
            continue
        p = command(x, c)
        f = robot(p)
        dx = [x[a] - f[a] for a in range(3)]
        acc = [sum(A[c][a][b] * dx[b] for b in range(3)) for a in range(K)]
        tst = [clamp(th[c][a] + shift_round(acc[a], shifts[a], "nearest"), 0, tmax[a]) for a in range(K)]
        ast = [row[:] for row in A[c]]
        if rule == 0:
            thr = max(guard_abs, int(math.ceil(guard_rel * max(abs(v) for v in dx))))
            for a in range(K):
                for b in range(3):
                    if dx[b] != 0 and abs(dx[b]) >= thr:
                        num = acc[a] if dx[b] > 0 else -acc[a]
                        ast[a][b] = clamp(div_round(num, abs(dx[b]), mode, bits(key, 32 * N + 3 * a + b)),
                                          amin, amax)
        else:
            s = [clamp(p[a] + shift_round(acc[a], shifts[a], "nearest"), 0, tmax[a]) for a in range(K)]
            if explore:
                s = [clamp(s[a] + bits(key, 32 * N + 4 * K + a) % (2 * explore + 1) - explore, 0, tmax[a])
                     for a in range(K)]
            g = robot(s)
            v = [g[a] - f[a] for a in range(3)]
            nv = sum(u * u for u in v)
            if nv > 0 and max(abs(u) for u in v) >= guard_abs and (guard_max is None or max(abs(u) for u in v) <= guard_max):
                if null is not None:
                    forward(c, key, s, p, v)
                for a in range(K):
                    err = (s[a] - p[a]) * (1 << shifts[a]) - sum(A[c][a][b] * v[b] for b in range(3))
                    for b in range(3):
                        ast[a][b] = clamp(A[c][a][b] + div_round(err * v[b], nv, mode, bits(key, 32 * N + 3 * a + b)),
                                          amin, amax)
        output(c, t, key, *null_step(c, key, tst, ast))
    return w, th, A


def learn_float(samples, w, th, A, shape, sched, nb_in, nb_out, geom, rule, guard_abs, guard_rel, t0=0,
                explore=0.0, seed=0, null=None, bounds=None):
    """Reference of ``learning._kernels.motor_steps`` on a float view, with numpy float64 (modified in place).

    ``explore``: the fine move's noise amplitude (rad; its words splitmix64-keyed by ``seed``); ``null``: the
    changed (2.4), a dict with U (N, k) rad, limits (k, 2) rad, the forward Jacobian J (N, 3, k) (modified in
    place) and its rate G; ``bounds``: (lo, hi) (k,) rad that the command, the fine move and Theta* keep to.
    """
    lo, hi = bounds if bounds is not None else (-np.inf, np.inf)
    N, K = th.shape
    seedkey = splitmix64(seed & M64)
    for m, x in enumerate(samples):
        key = splitmix64((seedkey + t0 + m) & M64)
        t = float(t0 + m)
        d2 = ((w - x) ** 2).sum(1)
        c = int(np.argmin(d2))
        gam, sig = sched_value(sched[0], t), sched_value(sched[1], t)
        for q, h in window(shape, c, int(nb_in[0]), nb_in[1], sig):
            w[q] += gam * h * (x - w[q])
        d = x - w[c]
        p = np.array([th[c, a] + A[c, a, 0] * d[0] + A[c, a, 1] * d[1] + A[c, a, 2] * d[2] for a in range(K)])
        p = np.minimum(np.maximum(p, lo), hi)
        xf = np.array(fk(geom, list(p)))
        dx = x - xf
        acc = A[c] @ dx
        tst = np.minimum(np.maximum(th[c] + acc, lo), hi)
        ast = A[c].copy()
        if rule == 0:
            thr = max(guard_abs, guard_rel * np.abs(dx).max())
            for a in range(3):
                for b in range(3):
                    if dx[b] != 0 and abs(dx[b]) >= thr:
                        ast[a, b] = acc[a] / dx[b]
        else:
            s = np.minimum(np.maximum(p + acc, lo), hi)
            if explore:
                u = np.array([float(splitmix64((key + 32 * N + 4 * K + a) & M64) >> 11) * 2.0 ** -53 for a in range(K)])
                s = np.minimum(np.maximum(s + explore * (2 * u - 1), lo), hi)
            x1 = np.array(fk(geom, list(s)))
            v = x1 - xf
            if (v @ v) > 0 and np.abs(v).max() >= guard_abs:
                ast = A[c] + np.outer((s - p if explore else acc) - A[c] @ v, v) / (v @ v)
                if null is not None:
                    J, dth = null["J"][c], s - p
                    d2 = dth @ dth
                    if d2 > 0:
                        for b in range(3):
                            err = v[b] - J[b] @ dth
                            J[b] += null["G"] * (J[b] + err * dth / d2 - J[b])
        E = []
        if null is not None:
            unit = lambda v: list(np.array(v) / np.abs(v).max()) if np.abs(v).max() > 0 else list(v)  # noqa: E731
            E = [np.array(e) for e in null_directions(null["J"][c], lambda v: v, unit, [1.0] * K)]
        E = [e for e in E if (e @ e) > 0]
        if E:
            step = sum(e * (e @ null["U"][c]) / (e @ e) for e in E)
            new = tst + step
            lim = null["limits"]
            made = not ((step > 0) & (new > lim[:, 1]) | (step < 0) & (new < lim[:, 0])).any()
            if made:
                tst = np.minimum(np.maximum(new, lo), hi)
            if null.get("project"):            # pinv: A*'s null part removed (rad metric)
                G = [np.array(e) for e in gram_schmidt(E, [1.0] * K, unit)] if len(E) > 1 else E
                for e in G:
                    ast = ast - np.outer(e, e @ ast) / (e @ e)
            elif made:
                if null.get("UA") is not None:
                    ast = ast.copy()
                    for j in range(3):
                        for e in E:
                            ast[:, j] += e * (e @ null["UA"][c][:, j]) / (e @ e)
        gam, sig = sched_value(sched[2], t), sched_value(sched[3], t)
        for q, h in window(shape, c, int(nb_out[0]), nb_out[1], sig):
            th[q] += gam * h * (tst - th[q])
            A[q] += gam * h * (ast - A[q])
    return w, th, A
