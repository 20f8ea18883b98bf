"""Numba kernels of the motor-map learner (private; see :mod:`fixedpoint_som.learning`).

One step t of the robot-in-the-loop learner (both arithmetic modes)
--------------------------------------------------------------------
 1. x is drawn (metres, by the caller); integer mode reads it through the
    r_w-bit position sensor: xq = nearest code, clamped to [0, 2^r_w - 1].
 2. winner c of (2.1): exact bucket search (:mod:`._winner_kernels`).
 3. (2.2) for every k of the input window: w_k += gamma h_ck (x - w_k).
 4. command Theta0 = Theta_c + A_c (x - w_c) (4.1) -- integer mode with the
    core lookup arithmetic (round half up, saturate) -- and the robot moves:
    x_F = FK(Theta0).  Integer mode reads x_F through the sensor extended to
    [-2^r_w, 2^(r_w+1) - 1] (it sees one cube beyond each face).
 5. estimates, dx = x - x_F:
    Theta*_c = Theta_c + A_c dx                                          (4.2)
    rule 0 ("paper", (4.2) as written):
       (A*_c)_ij = [A_c dx]_i / dx_j  for the columns j with
       |dx_j| >= max(guard_abs, guard_rel * max_l |dx_l|); other columns keep
       A*_ij = (A_c)_ij (the guard against a tiny divisor).
    rule 1 ("two-step", Ritter, Martinetz and Schulten): a fine move
       Theta1 = Theta0 + A_c dx lands at x_1 = FK(Theta1); with
       dv = x_1 - x_F and dTheta = Theta1 - Theta0 the Widrow-Hoff estimate
       A*_c = A_c + (dTheta - A_c dv) dv^T / |dv|^2       if max|dv_j| >= guard_abs,
       A*_c = A_c otherwise.
 6. (2.4) for every k of the output window:
    Theta_k += gamma' h'_ck (Theta*_c - Theta_k),  A_k += gamma' h'_ck (A*_c - A_k).

Integer mode arithmetic
-----------------------
w, Theta, A are int64 codes of the table's formats throughout.  The factor
gamma h (float64 from the schedule) becomes the integer G = floor(gamma h 2^24
+ 1/2); every update is u += R(G (target - u) / 2^24) with R the chosen
rounding of :func:`_fxp_kernels.shift_round` (so an update whose exact value
is below half an LSB is zero under NEAREST: the stall).  A_c dx is the lookup's
acc_i = sum_j A_ij dx_j shifted by s_i with round-half-up.  The divisions of
rule 0 and rule 1 are :func:`div_round` (floor quotient by sign-explicit
integer ops, then the chosen rounding of the remainder).  Stochastic rounding
draws its bits from ``splitmix64``: event e of step t under seed s uses
splitmix64(splitmix64(splitmix64(s) + t) + e) with e = 32 k + slot for
neuron k (slots 0-2 w, 3-5 Theta, 6-14 A) and e = 32 N + 3 i + j for the
divisions: the same seed gives the same table whatever the thread count
(the learner itself is sequential).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from fixedpoint_som.formats._kernels import FLOOR, NEAREST, STOCHASTIC, shift_round, splitmix64
from fixedpoint_som.robot._kernels import fk_scalar
from fixedpoint_som.lookup import linear_int, position_code
from fixedpoint_som.lookup._search_kernels import (bucket_float, bucket_insert, bucket_int, bucket_remove, winner_float,
                              winner_int)

RATE_BITS = 24
RATE_ONE = 1 << RATE_BITS
RULE_PAPER = 0
RULE_TWOSTEP = 1


@njit(cache=True)
def sched_value(p, t):
    """Schedule value at step t; p = [kind, start, end, tau, steps] (see :mod:`..lattice`)."""
    kind = int(p[0])
    if kind == 0:
        return p[1] / (1.0 + t / p[3])
    if kind == 1:
        if t >= p[4]:
            return p[2]
        return p[1] * (p[2] / p[1]) ** (t / p[4])
    return p[1]


@njit(cache=True)
def gauss_table(sigma, K, e):
    """e[d] = exp(-d^2 / (2 sigma^2)) for d = 0..K (h = e[|di|] e[|dj|] e[|dk|])."""
    for d in range(K + 1):
        e[d] = math.exp(-(d * d) / (2.0 * sigma * sigma))


@njit(cache=True)
def half_width(nbkind, cutoff, sigma, cap):
    """Window half-width: floor(R) for the step neighbourhood, floor(cutoff sigma) for the Gaussian."""
    v = sigma if nbkind == 1 else cutoff * sigma
    if v >= cap:
        return cap
    return int(math.floor(v))


@njit(cache=True, inline="always")
def h_value(nbkind, lim2, e, di, dj, dk):
    """h of lattice offset (di, dj, dk) inside the window (0 beyond the Gaussian's cut-off lim2)."""
    if nbkind == 1:
        return 1.0
    if di * di + dj * dj + dk * dk > lim2:
        return 0.0
    return e[abs(di)] * e[abs(dj)] * e[abs(dk)]


@njit(cache=True, inline="always")
def rate_code(gamma, h):
    """G = floor(gamma h 2^RATE_BITS + 1/2)."""
    return np.int64(math.floor(gamma * h * RATE_ONE + 0.5))


@njit(cache=True, inline="always")
def event_bits(key, e):
    return splitmix64(key + np.uint64(e))


@njit(cache=True, inline="always")
def rbits(mode, key, e, mask):
    """The random word of event e for STOCHASTIC (masked to the rate's 24 bits); 0 otherwise."""
    if mode != STOCHASTIC:
        return np.int64(0)
    return np.int64(splitmix64(key + np.uint64(e)) & mask)


@njit(cache=True, inline="always")
def div_round(num, den, mode, rbits):
    """round(num / den) for den > 0 by ``mode`` (FLOOR, NEAREST ties up, STOCHASTIC; others: NEAREST)."""
    if num >= 0:
        q = num // den
    else:
        q = -((-num + den - 1) // den)
    r = num - q * den            # 0 <= r < den
    if mode == FLOOR:
        return q
    if mode == STOCHASTIC:
        return q + 1 if np.int64(rbits >> np.uint64(1)) % den < r else q
    return q + 1 if 2 * r >= den else q


@njit(cache=True, inline="always")
def sat(v, lo, hi):
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@njit(cache=True, inline="always")
def sensor_code(x, offset, scale, lo, hi):
    """Nearest (ties up) position code of x metres, clamped to [lo, hi] (the extended sensor)."""
    t = math.floor((x - offset) / scale + 0.5)
    if t < lo:
        return np.int64(lo)
    if t > hi:
        return np.int64(hi)
    return np.int64(t)


@njit(cache=True, inline="always")
def command_codes(x0, x1, x2, c, w, th, A, shifts, tmax):
    """Theta0 = Theta_c + A_c (x - w_c) with the core lookup's integer arithmetic (``linear_int``)."""
    d0 = x0 - w[c, 0]
    d1 = x1 - w[c, 1]
    d2 = x2 - w[c, 2]
    t0, _ = linear_int(th[c, 0], A[c, 0, 0], A[c, 0, 1], A[c, 0, 2], d0, d1, d2, shifts[0], tmax[0])
    t1, _ = linear_int(th[c, 1], A[c, 1, 0], A[c, 1, 1], A[c, 1, 2], d0, d1, d2, shifts[1], tmax[1])
    t2, _ = linear_int(th[c, 2], A[c, 2, 0], A[c, 2, 1], A[c, 2, 2], d0, d1, d2, shifts[2], tmax[2])
    return t0, t1, t2


@njit(cache=True)
def learn_int(samples, t0, seedkey, w, th, A, head, nxt, prv, bof, shift, B0, B1, B2, shape, sched,
              nb_in, nb_out, offs, scale, rw, shifts, tmax, amin, amax, th_off, th_scale, geom, rule,
              mode, guard_abs, guard_rel, etab):
    """Integer-mode learning over the samples (M, 3) m as steps t0 .. t0 + M - 1 (module docstring)."""
    n0, n1, n2 = shape[0], shape[1], shape[2]
    N = n0 * n1 * n2
    hi = float((np.int64(1) << rw) - 1)
    slo = -(np.int64(1) << rw)
    shi = (np.int64(2) << rw) - 1
    mask = np.uint64(RATE_ONE - 1)
    cap = max(n0, max(n1, n2))
    tst = np.empty(3, np.int64)
    ast = np.empty((3, 3), np.int64)
    dx = np.empty(3, np.int64)
    acc = np.empty(3, np.int64)
    for m in range(samples.shape[0]):
        t = t0 + m
        key = splitmix64(seedkey + np.uint64(t))
        x0, _ = position_code(samples[m, 0], offs[0], scale, hi)
        x1, _ = position_code(samples[m, 1], offs[1], scale, hi)
        x2, _ = position_code(samples[m, 2], offs[2], scale, hi)
        c = winner_int(x0, x1, x2, w, head, nxt, shift, B0, B1, B2)
        ci = c // (n1 * n2)
        cj = (c // n2) % n1
        ck = c % n2
        # (2.2)
        gam = sched_value(sched[0], float(t))
        sig = sched_value(sched[1], float(t))
        K = half_width(int(nb_in[0]), nb_in[1], sig, cap)
        if int(nb_in[0]) == 0:
            gauss_table(sig, K, etab)
        lim2 = (nb_in[1] * sig) ** 2
        for i in range(max(ci - K, 0), min(ci + K, n0 - 1) + 1):
            for j in range(max(cj - K, 0), min(cj + K, n1 - 1) + 1):
                for k in range(max(ck - K, 0), min(ck + K, n2 - 1) + 1):
                    h = h_value(int(nb_in[0]), lim2, etab, i - ci, j - cj, k - ck)
                    if h <= 0.0:
                        continue
                    G = rate_code(gam, h)
                    if G == 0:
                        continue
                    q = (i * n1 + j) * n2 + k
                    e = np.uint64(32 * q)
                    v0 = w[q, 0] + shift_round(G * (x0 - w[q, 0]), RATE_BITS, mode,
                                               rbits(mode, key, e, mask))
                    v1 = w[q, 1] + shift_round(G * (x1 - w[q, 1]), RATE_BITS, mode,
                                               rbits(mode, key, e + np.uint64(1), mask))
                    v2 = w[q, 2] + shift_round(G * (x2 - w[q, 2]), RATE_BITS, mode,
                                               rbits(mode, key, e + np.uint64(2), mask))
                    w[q, 0] = v0
                    w[q, 1] = v1
                    w[q, 2] = v2
                    b = bucket_int(v0, v1, v2, shift, B0, B1, B2)
                    if b != bof[q]:
                        bucket_remove(q, head, nxt, prv, bof)
                        bucket_insert(q, b, head, nxt, prv, bof)
        # command (4.1) and the robot's move
        p0, p1, p2 = command_codes(x0, x1, x2, c, w, th, A, shifts, tmax)
        fx, fy, fz = fk_scalar(geom, th_off[0] + th_scale[0] * p0, th_off[1] + th_scale[1] * p1,
                               th_off[2] + th_scale[2] * p2)
        f0 = sensor_code(fx, offs[0], scale, slo, shi)
        f1 = sensor_code(fy, offs[1], scale, slo, shi)
        f2 = sensor_code(fz, offs[2], scale, slo, shi)
        dx[0] = x0 - f0
        dx[1] = x1 - f1
        dx[2] = x2 - f2
        for a in range(3):
            acc[a] = A[c, a, 0] * dx[0] + A[c, a, 1] * dx[1] + A[c, a, 2] * dx[2]
            tst[a] = sat(th[c, a] + shift_round(acc[a], shifts[a], NEAREST, 0), 0, tmax[a])
        if rule == RULE_PAPER:
            dmax = max(abs(dx[0]), max(abs(dx[1]), abs(dx[2])))
            thr = max(guard_abs, np.int64(math.ceil(guard_rel * dmax)))
            for a in range(3):
                for b in range(3):
                    d = dx[b]
                    if d != 0 and abs(d) >= thr:
                        num = acc[a] if d > 0 else -acc[a]
                        ast[a, b] = sat(div_round(num, abs(d), mode, event_bits(key, np.uint64(32 * N + 3 * a + b))),
                                        amin, amax)
                    else:
                        ast[a, b] = A[c, a, b]
        else:
            s0 = sat(p0 + shift_round(acc[0], shifts[0], NEAREST, 0), 0, tmax[0])
            s1 = sat(p1 + shift_round(acc[1], shifts[1], NEAREST, 0), 0, tmax[1])
            s2 = sat(p2 + shift_round(acc[2], shifts[2], NEAREST, 0), 0, tmax[2])
            gx, gy, gz = fk_scalar(geom, th_off[0] + th_scale[0] * s0, th_off[1] + th_scale[1] * s1,
                                   th_off[2] + th_scale[2] * s2)
            v0 = sensor_code(gx, offs[0], scale, slo, shi) - f0
            v1 = sensor_code(gy, offs[1], scale, slo, shi) - f1
            v2 = sensor_code(gz, offs[2], scale, slo, shi) - f2
            nv = v0 * v0 + v1 * v1 + v2 * v2
            vmax = max(abs(v0), max(abs(v1), abs(v2)))
            dth0 = s0 - p0
            dth1 = s1 - p1
            dth2 = s2 - p2
            for a in range(3):
                if nv > 0 and vmax >= guard_abs:
                    dta = dth0 if a == 0 else (dth1 if a == 1 else dth2)
                    err = (dta << shifts[a]) - (A[c, a, 0] * v0 + A[c, a, 1] * v1 + A[c, a, 2] * v2)
                    ast[a, 0] = sat(A[c, a, 0] + div_round(err * v0, nv, mode,
                                                           event_bits(key, np.uint64(32 * N + 3 * a))), amin, amax)
                    ast[a, 1] = sat(A[c, a, 1] + div_round(err * v1, nv, mode,
                                                           event_bits(key, np.uint64(32 * N + 3 * a + 1))), amin, amax)
                    ast[a, 2] = sat(A[c, a, 2] + div_round(err * v2, nv, mode,
                                                           event_bits(key, np.uint64(32 * N + 3 * a + 2))), amin, amax)
                else:
                    ast[a, 0] = A[c, a, 0]
                    ast[a, 1] = A[c, a, 1]
                    ast[a, 2] = A[c, a, 2]
        # (2.4)
        gam = sched_value(sched[2], float(t))
        sig = sched_value(sched[3], float(t))
        K = half_width(int(nb_out[0]), nb_out[1], sig, cap)
        if int(nb_out[0]) == 0:
            gauss_table(sig, K, etab)
        lim2 = (nb_out[1] * sig) ** 2
        for i in range(max(ci - K, 0), min(ci + K, n0 - 1) + 1):
            for j in range(max(cj - K, 0), min(cj + K, n1 - 1) + 1):
                for k in range(max(ck - K, 0), min(ck + K, n2 - 1) + 1):
                    h = h_value(int(nb_out[0]), lim2, etab, i - ci, j - cj, k - ck)
                    if h <= 0.0:
                        continue
                    G = rate_code(gam, h)
                    if G == 0:
                        continue
                    q = (i * n1 + j) * n2 + k
                    e = np.uint64(32 * q)
                    for a in range(3):
                        th[q, a] += shift_round(G * (tst[a] - th[q, a]), RATE_BITS, mode,
                                                rbits(mode, key, e + np.uint64(3 + a), mask))
                    for a in range(3):
                        for b in range(3):
                            A[q, a, b] += shift_round(G * (ast[a, b] - A[q, a, b]), RATE_BITS, mode,
                                                      rbits(mode, key, e + np.uint64(6 + 3 * a + b), mask))


@njit(cache=True)
def learn_float(samples, t0, w, th, A, head, nxt, prv, bof, o, S, B0, B1, B2, shape, sched, nb_in, nb_out,
                geom, rule, guard_abs, guard_rel, etab):
    """Float64 reference of :func:`learn_int`: the same algorithm without rounding (metres, radians)."""
    n0, n1, n2 = shape[0], shape[1], shape[2]
    invS = 1.0 / S
    cap = max(n0, max(n1, n2))
    tst = np.empty(3)
    ast = np.empty((3, 3))
    dx = np.empty(3)
    acc = np.empty(3)
    for m in range(samples.shape[0]):
        t = float(t0 + m)
        x0 = samples[m, 0]
        x1 = samples[m, 1]
        x2 = samples[m, 2]
        c = winner_float(x0, x1, x2, w, head, nxt, o, S, B0, B1, B2)
        ci = c // (n1 * n2)
        cj = (c // n2) % n1
        ck = c % n2
        gam = sched_value(sched[0], t)
        sig = sched_value(sched[1], t)
        K = half_width(int(nb_in[0]), nb_in[1], sig, cap)
        if int(nb_in[0]) == 0:
            gauss_table(sig, K, etab)
        lim2 = (nb_in[1] * sig) ** 2
        for i in range(max(ci - K, 0), min(ci + K, n0 - 1) + 1):
            for j in range(max(cj - K, 0), min(cj + K, n1 - 1) + 1):
                for k in range(max(ck - K, 0), min(ck + K, n2 - 1) + 1):
                    h = h_value(int(nb_in[0]), lim2, etab, i - ci, j - cj, k - ck)
                    if h <= 0.0:
                        continue
                    g = gam * h
                    q = (i * n1 + j) * n2 + k
                    w[q, 0] += g * (x0 - w[q, 0])
                    w[q, 1] += g * (x1 - w[q, 1])
                    w[q, 2] += g * (x2 - w[q, 2])
                    b = bucket_float(w[q, 0], w[q, 1], w[q, 2], o, invS, B0, B1, B2)
                    if b != bof[q]:
                        bucket_remove(q, head, nxt, prv, bof)
                        bucket_insert(q, b, head, nxt, prv, bof)
        d0 = x0 - w[c, 0]
        d1 = x1 - w[c, 1]
        d2 = x2 - w[c, 2]
        p0 = th[c, 0] + A[c, 0, 0] * d0 + A[c, 0, 1] * d1 + A[c, 0, 2] * d2
        p1 = th[c, 1] + A[c, 1, 0] * d0 + A[c, 1, 1] * d1 + A[c, 1, 2] * d2
        p2 = th[c, 2] + A[c, 2, 0] * d0 + A[c, 2, 1] * d1 + A[c, 2, 2] * d2
        fx, fy, fz = fk_scalar(geom, p0, p1, p2)
        dx[0] = x0 - fx
        dx[1] = x1 - fy
        dx[2] = x2 - fz
        for a in range(3):
            acc[a] = A[c, a, 0] * dx[0] + A[c, a, 1] * dx[1] + A[c, a, 2] * dx[2]
            tst[a] = th[c, a] + acc[a]
        if rule == RULE_PAPER:
            dmax = max(abs(dx[0]), max(abs(dx[1]), abs(dx[2])))
            thr = max(guard_abs, guard_rel * dmax)
            for a in range(3):
                for b in range(3):
                    if dx[b] != 0.0 and abs(dx[b]) >= thr:
                        ast[a, b] = acc[a] / dx[b]
                    else:
                        ast[a, b] = A[c, a, b]
        else:
            s0 = p0 + acc[0]
            s1 = p1 + acc[1]
            s2 = p2 + acc[2]
            gx, gy, gz = fk_scalar(geom, s0, s1, s2)
            v0 = gx - fx
            v1 = gy - fy
            v2 = gz - fz
            nv = v0 * v0 + v1 * v1 + v2 * v2
            vmax = max(abs(v0), max(abs(v1), abs(v2)))
            for a in range(3):
                if nv > 0.0 and vmax >= guard_abs:
                    err = acc[a] - (A[c, a, 0] * v0 + A[c, a, 1] * v1 + A[c, a, 2] * v2)
                    ast[a, 0] = A[c, a, 0] + err * v0 / nv
                    ast[a, 1] = A[c, a, 1] + err * v1 / nv
                    ast[a, 2] = A[c, a, 2] + err * v2 / nv
                else:
                    ast[a, 0] = A[c, a, 0]
                    ast[a, 1] = A[c, a, 1]
                    ast[a, 2] = A[c, a, 2]
        gam = sched_value(sched[2], t)
        sig = sched_value(sched[3], t)
        K = half_width(int(nb_out[0]), nb_out[1], sig, cap)
        if int(nb_out[0]) == 0:
            gauss_table(sig, K, etab)
        lim2 = (nb_out[1] * sig) ** 2
        for i in range(max(ci - K, 0), min(ci + K, n0 - 1) + 1):
            for j in range(max(cj - K, 0), min(cj + K, n1 - 1) + 1):
                for k in range(max(ck - K, 0), min(ck + K, n2 - 1) + 1):
                    h = h_value(int(nb_out[0]), lim2, etab, i - ci, j - cj, k - ck)
                    if h <= 0.0:
                        continue
                    g = gam * h
                    q = (i * n1 + j) * n2 + k
                    for a in range(3):
                        th[q, a] += g * (tst[a] - th[q, a])
                    for a in range(3):
                        for b in range(3):
                            A[q, a, b] += g * (ast[a, b] - A[q, a, b])


@njit(cache=True)
def kohonen_float(samples, t0, w, head, nxt, prv, bof, o, S, B0, B1, B2, shape, sched, nb_in, etab):
    """Plain Kohonen learning (2.1), (2.2) of prototypes w (N, 3) (unused input axes are 0)."""
    n0, n1, n2 = shape[0], shape[1], shape[2]
    invS = 1.0 / S
    cap = max(n0, max(n1, n2))
    for m in range(samples.shape[0]):
        t = float(t0 + m)
        x0 = samples[m, 0]
        x1 = samples[m, 1]
        x2 = samples[m, 2]
        c = winner_float(x0, x1, x2, w, head, nxt, o, S, B0, B1, B2)
        ci = c // (n1 * n2)
        cj = (c // n2) % n1
        ck = c % n2
        gam = sched_value(sched[0], t)
        sig = sched_value(sched[1], t)
        K = half_width(int(nb_in[0]), nb_in[1], sig, cap)
        if int(nb_in[0]) == 0:
            gauss_table(sig, K, etab)
        lim2 = (nb_in[1] * sig) ** 2
        for i in range(max(ci - K, 0), min(ci + K, n0 - 1) + 1):
            for j in range(max(cj - K, 0), min(cj + K, n1 - 1) + 1):
                for k in range(max(ck - K, 0), min(ck + K, n2 - 1) + 1):
                    h = h_value(int(nb_in[0]), lim2, etab, i - ci, j - cj, k - ck)
                    if h <= 0.0:
                        continue
                    g = gam * h
                    q = (i * n1 + j) * n2 + k
                    w[q, 0] += g * (x0 - w[q, 0])
                    w[q, 1] += g * (x1 - w[q, 1])
                    w[q, 2] += g * (x2 - w[q, 2])
                    b = bucket_float(w[q, 0], w[q, 1], w[q, 2], o, invS, B0, B1, B2)
                    if b != bof[q]:
                        bucket_remove(q, head, nxt, prv, bof)
                        bucket_insert(q, b, head, nxt, prv, bof)
