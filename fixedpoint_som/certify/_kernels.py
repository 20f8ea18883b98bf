"""Numba kernels of the certificate (private: the public API is :mod:`fixedpoint_som.certify`).

The derivation of every bound here is docs/certify.md; equation labels (C.n) refer to it.
Boxes are integer position-code boxes lo..hi (inclusive, per axis) answered by one neuron c.
The integer lookup's own building block :func:`fixedpoint_som.lookup.linear_int` gives the
rounded, saturated output of (4.1) at the extreme accumulators of a box.  The arm is its
kernel view ``arm`` (:class:`fixedpoint_som.robot.ArmView`, ``ArmModel.table_kernel_view``): every
FK and Jacobian here is the robot stage's own :func:`fixedpoint_som.robot.fk_vec` /
:func:`fixedpoint_som.robot.jac_vec` (the PUMA's closed form, or any chain).

A table answers k joints (k = the view's ``tmax.shape[0]``: the paper's 3, or a redundant arm's k > 3):
joint i's record entries are i (Theta_ci) and k + 3i .. k + 3i + 2 (A row i); the joint-space vectors
(the centre output m, the rounding residual rh, the deviation eta) have k entries, the slope G is
k x 3, the Jacobian J 3 x k and the second-derivative bound H k x k, and every loop over joints runs to
k -- in the order of the three-joint text, so k = 3 gives the same bits.  The residual box has 2^k
sign vertices.  The joint-space bound (C.7) needs a square Jacobian: a k > 3 table gets none (inf).
"""
from __future__ import annotations

import math
import types as pytypes

import numpy as np
from numba import njit, prange

from fixedpoint_som.lookup import K_JOINTS, for_joints, joint_code, linear_int, position_code, winner_exact, winner_grid  # noqa: F401
from fixedpoint_som.robot import fk_vec, jac_vec

FP_REL = 1e-9      # floating-point margin of every bound: relative ...
FP_ABS = 1e-12     # ... and absolute (m); docs/certify.md section 5


@njit(cache=True, inline="always")
def _store_code(codes, errs, m, q0, q1, q2, e):
    """Row m of a search's result: the code (q0, q1, q2) found and its error e."""
    codes[m, 0] = q0
    codes[m, 1] = q1
    codes[m, 2] = q2
    errs[m] = e


@njit(cache=True, inline="always")
def code_box_extent(q, a, offset, scale, top):
    """The real interval [lo, hi] (m) of the sensor positions that round to code ``q`` on axis ``a`` (C.1).

    Round to nearest: [offset + (q - 1/2) s, offset + (q + 1/2) s], cut to the cube [offset, offset + top s].
    """
    lo = offset[a] + (q - 0.5) * scale
    hi = offset[a] + (q + 0.5) * scale
    return max(lo, offset[a]), min(hi, offset[a] + top * scale)


@njit(cache=True, inline="always")
def farthest_error(px, py, pz, q0, q1, q2, offset, scale, top):
    """max over sensor positions x rounding to code q of |p - x| (m): the farthest corner of the box (C.1)."""
    s = 0.0
    for a in range(3):
        q = q0 if a == 0 else (q1 if a == 1 else q2)
        p = px if a == 0 else (py if a == 1 else pz)
        lo, hi = code_box_extent(q, a, offset, scale, top)
        m = max(abs(p - lo), abs(p - hi))
        s += m * m
    return math.sqrt(s)


@njit(cache=True, parallel=True)
def code_errors(xq, t, th_off, th_scale, offset, scale, top, arm, out):
    """Exact error of each code: ``out[m]`` = max over x rounding to xq[m] of |FK(theta(t[m])) - x| (m).

    ``t`` are the lookup's output joint codes (M, k) of the codes ``xq`` (M, 3).
    """
    th = np.empty((xq.shape[0], th_off.shape[0]))
    for m in prange(xq.shape[0]):
        for i in range(th_off.shape[0]):
            th[m, i] = th_off[i] + th_scale[i] * t[m, i]
        px, py, pz = fk_vec(arm, th[m])
        out[m] = farthest_error(px, py, pz, xq[m, 0], xq[m, 1], xq[m, 2], offset, scale, top)


@njit(cache=True, inline="always")
def row_range(rec, c, i, lo, hi, w0, w1, w2, shift, tmax, k):
    """Joint i's accumulator range over the box and its rounded, saturated outputs there.

    acc = sum_j A_ij (x_j - w_j) is linear in x, so its extremes are at the box's corners
    (per term, the smaller/larger of the two ends).  Returns (acc_lo, acc_hi, t_lo, t_hi,
    saturates): the output codes at the extremes through the lookup's :func:`linear_int`
    (monotone in acc), and whether any acc of the range saturates.  ``k``: the table's joints (the record's
    gain row i starts at entry k + 3i).
    """
    amin = np.int64(0)
    amax = np.int64(0)
    for j in range(3):
        g = np.int64(rec[c, k + 3 * i + j])
        wj = w0 if j == 0 else (w1 if j == 1 else w2)
        e0 = g * (np.int64(lo[j]) - wj)
        e1 = g * (np.int64(hi[j]) - wj)
        amin += min(e0, e1)
        amax += max(e0, e1)
    thc = np.int64(rec[c, i])
    tlo, s0 = linear_int(thc, amin, np.int64(0), np.int64(0), np.int64(1), np.int64(0), np.int64(0), shift, tmax)
    thi, s1 = linear_int(thc, amax, np.int64(0), np.int64(0), np.int64(1), np.int64(0), np.int64(0), shift, tmax)
    return amin, amax, tlo, thi, (s0 or s1)


@njit(cache=True, inline="always")
def residual_max(p0, p1, p2, J, rh, hs):
    """max over the 8 sign vertices s of the rounding box of |(p + J diag(rh) s)_a| + hs, squared and summed
    over the axes a (m^2): the error at one point of the smooth part p (m) with the residual through J and
    the sensor box's half width hs (C.5); 2^k sign vertices for k joints (rh (k,), J 3 x k).  The one text of
    every box bound's vertex loop."""
    best = 0.0
    k = rh.shape[0]
    for vr in range(1 << k):
        s2 = 0.0
        for a in range(3):
            y = p0 if a == 0 else (p1 if a == 1 else p2)
            for j in range(k):
                sr = 1.0 if (vr >> j) & 1 else -1.0
                y += J[a, j] * sr * rh[j]
            y = abs(y) + hs
            s2 += y * y
        best = max(best, s2)
    return best


@njit(cache=True, inline="always")
def corner_max(arm, th8, lo, hi, offset, scale, J, rh, hs):
    """(C.5b) / (V.4): the smooth error phi = FK(theta) - x at the 8 corners of the code box lo..hi, theta
    at corner vq given by th8[vq] (8, k), each with :func:`residual_max`; returns (max m^2, its corner vq)."""
    best = 0.0
    bv = 0
    for vq in range(8):
        fx, fy, fz = fk_vec(arm, th8[vq])
        ph0 = fx - (offset[0] + scale * (hi[0] if vq & 1 else lo[0]))
        ph1 = fy - (offset[1] + scale * (hi[1] if (vq >> 1) & 1 else lo[1]))
        ph2 = fz - (offset[2] + scale * (hi[2] if (vq >> 2) & 1 else lo[2]))
        s2 = residual_max(ph0, ph1, ph2, J, rh, hs)
        if s2 > best:
            best = s2
            bv = vq
    return best, bv


@njit(cache=True, inline="always")
def half_quadratic(u, w, H):
    """1/2 sum_ij u_i w_j H_ij: the second-order (Taylor) term of FK over joint deviations u, w (C.4)."""
    r = 0.0
    for i in range(u.shape[0]):
        for j in range(w.shape[0]):
            r += 0.5 * u[i] * w[j] * H[i, j]
    return r


@njit(cache=True, inline="always")
def jacobian_change(rh, H, gi):
    """sum_ij rh_j H_ij gi_i: the Jacobian's change over the box (deviation gi) acting on the residual rh."""
    r = 0.0
    for i in range(gi.shape[0]):
        for j in range(rh.shape[0]):
            r += rh[j] * H[i, j] * gi[i]
    return r


@njit(cache=True, inline="always")
def sym3_max_eig(B):
    """An upper bound of the largest eigenvalue of the symmetric 3 x 3 matrix B (the trigonometric closed form,
    plus a margin of 1e-9 of B's Frobenius norm for its rounding)."""
    p1 = B[0, 1] ** 2 + B[0, 2] ** 2 + B[1, 2] ** 2
    fro = math.sqrt(B[0, 0] ** 2 + B[1, 1] ** 2 + B[2, 2] ** 2 + 2.0 * p1)
    q = (B[0, 0] + B[1, 1] + B[2, 2]) / 3.0
    p2 = (B[0, 0] - q) ** 2 + (B[1, 1] - q) ** 2 + (B[2, 2] - q) ** 2 + 2.0 * p1
    if p2 <= 0.0:
        return q + 1e-9 * fro
    p = math.sqrt(p2 / 6.0)
    c00 = (B[0, 0] - q) / p; c11 = (B[1, 1] - q) / p; c22 = (B[2, 2] - q) / p
    c01 = B[0, 1] / p; c02 = B[0, 2] / p; c12 = B[1, 2] / p
    r = 0.5 * (c00 * (c11 * c22 - c12 * c12) - c01 * (c01 * c22 - c12 * c02) + c02 * (c01 * c12 - c11 * c02))
    r = min(1.0, max(-1.0, r))
    return q + 2.0 * p * math.cos(math.acos(r) / 3.0) + 1e-9 * fro


@njit(cache=True, inline="always")
def inverse3(J, A) -> bool:
    """A = J^-1 = adj J / det J of the 3 x 3 ``J``; False (A undefined) when det J = 0."""
    det = (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]) - J[0, 1] * (J[1, 0] * J[2, 2] - J[1, 2] * J[2, 0])
           + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))
    if det == 0.0:
        return False
    for i in range(3):
        for j in range(3):
            i1 = (i + 1) % 3; i2 = (i + 2) % 3; j1 = (j + 1) % 3; j2 = (j + 2) % 3
            A[j, i] = (J[i1, j1] * J[i2, j2] - J[i1, j2] * J[i2, j1]) / det
    return True


@njit(cache=True, inline="always")
def inverse_norm(A) -> float:
    """An upper bound of the spectral norm |A|_2 of the 3 x 3 ``A``: sqrt(lambda_max(A^T A)), with a margin."""
    B = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            B[i, j] = A[0, i] * A[0, j] + A[1, i] * A[1, j] + A[2, i] * A[2, j]
    return math.sqrt(sym3_max_eig(B)) * (1.0 + 1e-9)


@njit(cache=True)
def newton_solution(arm, m, x0, t):
    """Newton's method from the joint values m (rad) towards FK(t) = x0 (m), into t (3,): the residual
    |FK(t) - x0| (m) it reaches, inf if it does not reach 10^-9 m or J turns singular (the start of (C.7b))."""
    for i in range(3):
        t[i] = m[i]
    J = np.empty((3, 3))
    A = np.empty((3, 3))
    res = np.inf
    for _ in range(30):
        px, py, pz = fk_vec(arm, t)
        r0 = x0[0] - px
        r1 = x0[1] - py
        r2 = x0[2] - pz
        res = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        if res < 1e-14:
            break
        jac_vec(arm, t, J)
        if not inverse3(J, A):
            return np.inf
        for i in range(3):
            t[i] += A[i, 0] * r0 + A[i, 1] * r1 + A[i, 2] * r2
    return res if res < 1e-9 else np.inf


@njit(cache=True)
def inverse_norm_at(arm, t):
    """|J(t)^-1|_2 (1/m, rad/m) at the joint values t, inf where J is singular."""
    J = np.empty((3, 3))
    A = np.empty((3, 3))
    jac_vec(arm, t, J)
    if not inverse3(J, A):
        return np.inf
    return inverse_norm(A)


@njit(cache=True, inline="always")
def joint_direct_bound(K, lam, t, res, m, eta, r):
    """(C.7b) the joint-space bound of a box by the inverse kinematics at its centre: max_i |theta_i - theta*_i| <=
    max_i (|m_i - t_i| + eta_i) + rho (rad).

    The table's outputs over the box lie in m +- eta (per joint, rad); t (3,) is the solution of FK(t) = x0 (the
    box's centre position, m) that Newton's method reaches from m to the residual ``res`` = |FK(t) - x0|
    (:func:`newton_solution`); every target x of the box lies within r (m) of x0, so within R = r + res of
    FK(t), and by Kantorovich's theorem (K >= |J(t)^-1|_2 (:func:`inverse_norm_at`), lam >= lambda_max(H) the
    Lipschitz constant of J, h = K^2 lam R <= 1/2) the solution theta*(x) near t lies within
    rho = 2 K R / (1 + sqrt(1 - 2 h)) of t (unique within (1 + sqrt(1 - 2h)) / (K lam)).  Unlike (C.7) the
    radius is the box's, not the Cartesian error's: the bound stays finite for a table of large error and tends
    to the error at the box centre as the boxes shrink.  inf when Newton did not converge (res or K inf), J is
    singular or h > 1/2.  docs/certify.md section 6."""
    if not (res < np.inf and K < np.inf):
        return np.inf
    R = (r + res) * (1.0 + 1e-9) + 1e-15
    h = K * K * lam * R
    if h > 0.5:
        return np.inf
    rho = 2.0 * K * R / (1.0 + math.sqrt(1.0 - 2.0 * h))
    e = 0.0
    for i in range(3):
        e = max(e, abs(m[i] - t[i]) + eta[i])
    return (e + rho) * (1.0 + 1e-6) + 1e-12


@njit(cache=True, inline="always")
def joint_space_bound(J, H, etan, bound):
    """(C.7): the joint-space bound on max_i |theta_i - theta*_i|: D >= |theta - theta*|_2 is the small root of
    K_b lam D^2 / 2 - D + K_b e = 0, and each joint's error is at most (its row of J^-1) x (e + lam D^2 / 2),

    with e = ``bound``, lam >= lambda_max(H) (the Lipschitz constant of J: |J(a) - J(b)|_F <= lam |a - b|_2),
    K = |J(m)^-1|_2 (the inverse's spectral norm), eta = ``etan`` (the norm of the joint deviation from m) and
    K_b = K / (1 - K lam eta) >= |J^-1|_2 at every output of the box; inf if none (docs/certify.md section 6),
    and inf for a 3 x k Jacobian with k > 3 (a redundant arm's table: the self-motion has no unique inverse to
    bound the joints against)."""
    if J.shape[1] != 3:
        return np.inf
    A = np.empty((3, 3))
    jb = np.inf
    if inverse3(J, A):
        K = inverse_norm(A)
        lam = sym3_max_eig(H) * (1.0 + 1e-9)
        aa = K * lam * etan
        if aa < 1.0:
            Kb = K / (1.0 - aa)
            disc = 1.0 - 2.0 * Kb * Kb * lam * bound
            if disc > 0.0:
                D = 2.0 * Kb * bound / (1.0 + math.sqrt(disc))
                # per joint: d_i = row_i(J(theta^)^-1) y, |y| <= e + lam D^2 / 2, and
                # |J(theta^)^-1 - J(m)^-1|_2 <= Kb K lam eta: max_i |d_i| <= (max_i |row_i(J(m)^-1)| + Kb K lam eta) |y|
                R = 0.0
                for i in range(3):
                    R = max(R, math.sqrt(A[i, 0] ** 2 + A[i, 1] ** 2 + A[i, 2] ** 2))
                Dinf = (R * (1.0 + 1e-9) + Kb * K * lam * etan) * (bound + 0.5 * lam * D * D)
                jb = min(D, Dinf) * (1.0 + 1e-6) + 1e-12
    return jb


@njit(cache=True, inline="always")
def box_result(out, bound, irr, jb, bv, lo, hi, J, H, arm, m, eta, rr, rh, x0, hs):
    """A box's certificate row: [bound, irreducible, joint bound, the code of its worst vertex bv (3)], and with a
    7th column the joint bound at the box's centre output alone (what no split of the box removes).

    ``jb`` is the box's (C.7) bound (outputs within ``eta`` of m); the row's joint bound is the smaller of it and
    (C.7b) over the box (targets within ``rr`` of x0), the 7th column the smaller of (C.7) at eta = 0 and (C.7b)
    with the outputs' rounding ``rh`` and the sensor box of half width ``hs`` about ``x0``: one Newton solution
    from m serves both (C.7b)s."""
    out[0] = bound
    out[1] = irr
    for a in range(3):
        out[3 + a] = hi[a] if (bv >> a) & 1 else lo[a]
    if m.shape[0] != 3:          # a redundant arm's table: (C.7b) has no unique inverse to bound against
        out[2] = jb
        if out.shape[0] > 6:
            out[6] = joint_space_bound(J, H, 0.0, bound)
        return
    t = np.empty(3)
    res = newton_solution(arm, m, x0, t)
    K = inverse_norm_at(arm, t) if res < np.inf else np.inf
    lam = sym3_max_eig(H) * (1.0 + 1e-9)
    out[2] = min(jb, joint_direct_bound(K, lam, t, res, m, eta, rr))
    if out.shape[0] > 6:
        out[6] = min(joint_space_bound(J, H, 0.0, bound),
                     joint_direct_bound(K, lam, t, res, m, rh, math.sqrt(3.0) * hs))


def box_bound(lo, hi, c, wc, rec, shifts, tmax, th_off, th_scale, offset, scale, top, arm, H, out):
    """The certificate of one box answered by neuron c: out = [bound, irreducible, joint bound, vertex code x3].

    docs/certify.md section 4: theta(q) = m + G (q - q0) + rho with rho in a box (rounding,
    saturation), FK(m + eta) = FK(m) + J eta + r with |r| <= 1/2 sum_ij |eta_i| |eta_j| H_ij (C.4), and
    the error e = FK(theta) - x maximised over the vertices of the (q, rho) boxes with the
    sensor box exact per axis (C.5).  ``irreducible`` is the bound at q = q0 alone (what no
    split can remove); ``vertex code`` the corner code of the worst vertex (a search start).
    """
    w0 = np.int64(wc[0]); w1 = np.int64(wc[1]); w2 = np.int64(wc[2])
    K = K_JOINTS                             # the table's joints (a constant of the copy, bound_kernel)
    q0 = np.empty(3)
    dl = np.empty(3)
    for a in range(3):
        q0[a] = 0.5 * (lo[a] + hi[a])
        dl[a] = 0.5 * (hi[a] - lo[a])
    m = np.empty(K)
    G = np.zeros((K, 3))
    rh = np.zeros(K)
    for i in range(K):
        _amin, _amax, tlo, thi, sat = row_range(rec, c, i, lo, hi, w0, w1, w2, shifts[i], tmax[i], K)
        if tlo == thi:                       # one output code over the whole box: exact
            m[i] = th_off[i] + th_scale[i] * tlo
        elif sat:                            # saturation possible: the output interval, uncorrelated
            m[i] = th_off[i] + th_scale[i] * (0.5 * (tlo + thi))
            rh[i] = th_scale[i] * 0.5 * (thi - tlo)
        else:                                # (4.1) unrounded, affine in q, and its rounding residual
            s = shifts[i]
            f = 2.0 ** (-s)
            acc0 = 0.0
            for j in range(3):
                g = float(rec[c, K + 3 * i + j])
                wj = float(w0 if j == 0 else (w1 if j == 1 else w2))
                acc0 += g * (q0[j] - wj)
                G[i, j] = th_scale[i] * g * f
            m[i] = th_off[i] + th_scale[i] * (float(rec[c, i]) + acc0 * f)
            if s > 0:
                rh[i] = 0.5 * th_scale[i]
    J = np.empty((3, K))
    px, py, pz = fk_vec(arm, m)
    jac_vec(arm, m, J)
    c0 = np.empty(3)
    c0[0] = px - (offset[0] + scale * q0[0])
    c0[1] = py - (offset[1] + scale * q0[1])
    c0[2] = pz - (offset[2] + scale * q0[2])
    # M1 = J G - s I: the error's slope in q;  JR = J diag(rh): the rounding box's generators
    M1 = np.empty((3, 3))
    for a in range(3):
        for j in range(3):
            v = 0.0
            for i in range(K):
                v += J[a, i] * G[i, j]
            M1[a, j] = v - (scale if a == j else 0.0)
    eta = np.empty(K)
    for i in range(K):
        e = rh[i]
        for j in range(3):
            e += abs(G[i, j]) * dl[j]
        eta[i] = e
    rem = half_quadratic(eta, eta, H)
    rem0 = half_quadratic(rh, rh, H)
    hs = 0.5 * scale                         # the sensor box's half width (C.1)
    best = 0.0
    bv = 0
    nj = max(3, K)
    for vq in range(8):                      # the affine model at the code box's vertices (C.5)
        for vr in range(1 << K):             # ... and the rounding box's (2^K)
            s2 = 0.0
            for a in range(3):
                y = c0[a]
                for j in range(nj):          # position axis j and joint j in turn (the three-joint order)
                    if j < 3:
                        sq = 1.0 if (vq >> j) & 1 else -1.0
                        y += M1[a, j] * sq * dl[j]
                    if j < K:
                        sr = 1.0 if (vr >> j) & 1 else -1.0
                        y += J[a, j] * sr * rh[j]
                y = abs(y) + hs
                s2 += y * y
            if s2 > best:
                best = s2
                bv = vq
    best0 = residual_max(c0[0], c0[1], c0[2], J, rh, hs)
    taylor = math.sqrt(best) + rem
    # (C.5b) the smooth part exactly at the 8 box corners, multilinear interpolation between them:
    # |phi - I| <= 1/2 sum_k dl_k^2 |d^2 phi / dq_k^2|, the Jacobian's change over the box acting on the
    # rounding residual, and the residual's own second-order term
    gi = np.empty(K)
    for i in range(K):
        e = 0.0
        for j in range(3):
            e += abs(G[i, j]) * dl[j]
        gi[i] = e
    e_int = 0.0
    for k in range(3):
        dd = 0.0
        for i in range(K):
            for j in range(K):
                dd += abs(G[i, k]) * abs(G[j, k]) * H[i, j]
        e_int += 0.5 * dl[k] * dl[k] * dd
    e_jac = jacobian_change(rh, H, gi)
    th8 = np.empty((8, K))
    for vq in range(8):
        for i in range(K):
            v = m[i]
            for j in range(3):
                v += G[i, j] * ((hi[j] if (vq >> j) & 1 else lo[j]) - q0[j])
            th8[vq, i] = v
    best1, bv1 = corner_max(arm, th8, lo, hi, offset, scale, J, rh, hs)
    vertex = math.sqrt(best1) + e_int + e_jac + rem0
    if vertex < taylor:
        taylor = vertex
        bv = bv1
    bound = taylor * (1.0 + FP_REL) + FP_ABS
    irr = math.sqrt(best0) + rem0
    en = 0.0
    for i in range(K):
        en += eta[i] ** 2
    x0 = np.empty(3)
    rr = 0.0
    for a in range(3):
        x0[a] = offset[a] + scale * q0[a]
        rr += (scale * dl[a] + hs) ** 2
    jb = joint_space_bound(J, H, math.sqrt(en), bound)
    box_result(out, bound, irr, jb, bv, lo, hi, J, H, arm, m, eta, math.sqrt(rr), rh, x0, hs)


def bound_boxes(lo, hi, cell, w, rec, shifts, tmax, th_off, th_scale, offset, scale, top, arm, H, out):
    """:func:`box_bound` of every box m (lo[m], hi[m], answered by neuron cell[m]) into out[m] (6 or 7 values)."""
    for m in prange(lo.shape[0]):
        box_bound(lo[m], hi[m], cell[m], w[cell[m]], rec, shifts, tmax, th_off, th_scale, offset, scale, top,
                  arm, H, out[m])


def bound_kernel(k: int):
    """:func:`bound_boxes` (parallel) and its :func:`box_bound` jitted for a table of ``k`` joints: one text, ``K_JOINTS``
    = k a compile-time constant (:func:`fixedpoint_som.lookup.for_joints`), so the loops over the joints and the 2^k
    rounding vertices have constant trip counts."""
    return for_joints(bound_boxes, k, parallel=True, box_bound=for_joints(box_bound, k))


@njit(cache=True, parallel=True)
def split_boxes(lo, hi, cell, tile, sel, cand_start, cand, w, out_lo, out_hi, out_cell, out_tile, count):
    """Split each selected box (``sel``) in halves along every axis wider than one code.

    A child is kept only while its neuron can still win somewhere in it (C.6): no candidate
    j of the box's tile (``cand[cand_start[t]:cand_start[t+1]]``; none for a grid table, where
    the box is already the exact winner region) is nearer than c at every point of the child.
    Children go to slots 8 k .. 8 k + 7 of the outputs; ``count[k]`` = how many were kept.
    """
    for k in prange(sel.shape[0]):
        b = sel[k]
        c = cell[b]
        n = 0
        for v in range(8):
            clo = np.empty(3, np.int64)
            chi = np.empty(3, np.int64)
            ok = True
            for a in range(3):
                l = lo[b, a]
                h = hi[b, a]
                if h == l:
                    if (v >> a) & 1:
                        ok = False
                    clo[a] = l
                    chi[a] = h
                else:
                    mid = (l + h) // 2
                    if (v >> a) & 1:
                        clo[a] = mid + 1
                        chi[a] = h
                    else:
                        clo[a] = l
                        chi[a] = mid
            if not ok:
                continue
            t = tile[b]
            if t >= 0 and dominated(c, clo, chi, cand[cand_start[t]:cand_start[t + 1]], w):
                continue
            slot = 8 * k + n
            for a in range(3):
                out_lo[slot, a] = clo[a]
                out_hi[slot, a] = chi[a]
            out_cell[slot] = c
            out_tile[slot] = t
            n += 1
        count[k] = n


@njit(cache=True, inline="always")
def box_dist2(p, lo, hi, far):
    """Squared distance (int64) from prototype code p to the nearest (``far``: farthest) point of the box."""
    s = np.int64(0)
    for a in range(3):
        x = np.int64(p[a])
        if far:
            d = max(abs(x - lo[a]), abs(x - hi[a]))
        else:
            d = np.int64(0)
            if x < lo[a]:
                d = lo[a] - x
            elif x > hi[a]:
                d = x - hi[a]
        s += d * d
    return s


@njit(cache=True, inline="always")
def dominated(c, lo, hi, cands, w):
    """True when some candidate j beats c at every code of the box: dmax(j)^2 < dmin(c)^2, or = with j < c."""
    dc = box_dist2(w[c], lo, hi, False)
    for j in cands:
        if j == c:
            continue
        dj = box_dist2(w[j], lo, hi, True)
        if dj < dc or (dj == dc and j < c):
            return True
    return False


@njit(cache=True, parallel=True)
def tile_candidates(tlo, thi, w, order, xs, counts, cand, fill):
    """Candidate winners of each tile (C.6): every prototype k with dmin(k)^2 <= min_j dmax(j)^2.

    ``order`` sorts the prototypes by their x code ``xs`` (ascending); the scan stops once the x gap
    alone exceeds the bound.  With ``fill`` False only ``counts`` is computed; with True the
    candidates (ascending index) are written to ``cand`` from the prefix sums of ``counts``.
    """
    N = w.shape[0]
    starts = np.zeros(tlo.shape[0] + 1, np.int64)
    if fill:
        for t in range(tlo.shape[0]):
            starts[t + 1] = starts[t] + counts[t]
    for t in prange(tlo.shape[0]):
        lo = tlo[t]
        hi = thi[t]
        cx = (lo[0] + hi[0]) // 2
        # the prototype nearest in x to the tile's centre, then outwards: U = min dmax^2
        p = np.searchsorted(xs, cx)
        U = np.int64(1) << 62
        left = p - 1
        right = p
        while left >= 0 or right < N:
            if right < N:
                gx = max(np.int64(0), xs[right] - hi[0])
                if gx * gx > U:
                    right = N
                else:
                    U = min(U, box_dist2(w[order[right]], lo, hi, True))
                    right += 1
            if left >= 0:
                gx = max(np.int64(0), lo[0] - xs[left])
                if gx * gx > U:
                    left = -1
                else:
                    U = min(U, box_dist2(w[order[left]], lo, hi, True))
                    left -= 1
        n = 0
        pos = starts[t]
        rad = np.int64(math.sqrt(float(U))) + 2
        r = np.searchsorted(xs, lo[0] - rad)
        while r < N and xs[r] <= hi[0] + rad:
            x = xs[r]
            gx = np.int64(0)
            if x < lo[0]:
                gx = lo[0] - x
            elif x > hi[0]:
                gx = x - hi[0]
            if gx * gx <= U:
                k = order[r]
                if box_dist2(w[k], lo, hi, False) <= U:
                    if fill:
                        cand[pos + n] = k
                    n += 1
            r += 1
        if fill:
            cand[pos:pos + n].sort()
        else:
            counts[t] = n


@njit(cache=True, inline="always")
def grid_code_error(v, q0, q1, q2, arm, th):
    """:func:`code_errors` of one code of a grid table (the lookup's winner_grid and linear_int), serial."""
    i, j, k = winner_grid(q0, q1, q2, v)
    return neuron_code_error(v, (i * v.W1.shape[0] + j) * v.W2.shape[0] + k, q0, q1, q2, arm, th)


@njit(cache=True, inline="always")
def neuron_code_error(v, c, q0, q1, q2, arm, th):
    """:func:`code_errors` of code q answered by neuron ``c`` (the lookup's linear_int), serial; ``th`` (k,) float64
    scratch for the decoded joint angles (allocated once by the caller, not per code)."""
    w = v.w
    d0 = q0 - np.int64(w[c, 0])
    d1 = q1 - np.int64(w[c, 1])
    d2 = q2 - np.int64(w[c, 2])
    for i in range(v.tmax.shape[0]):
        t, _ = joint_code(v.rec, c, i, d0, d1, d2, v.shifts, v.tmax, v.tmax.shape[0])
        th[i] = v.th_offset[i] + v.th_scale[i] * t
    px, py, pz = fk_vec(arm, th)
    return farthest_error(px, py, pz, q0, q1, q2, v.pos_offset, v.pos_scale, float(v.code_max))


@njit(cache=True, inline="always")
def exact_code_error(v, ix, q0, q1, q2, arm, th):
    """:func:`code_errors` of one code of any table through the lookup's exact winner search ``ix``, serial."""
    return neuron_code_error(v, winner_exact(q0, q1, q2, ix), q0, q1, q2, arm, th)


def _ascend(v, ix, cur, err, off, h0, steps, arm):
    """The one climb text: from each code of ``cur`` (M, 3), in place, ascend the exact code error.

    Step h = h0, h0 / 2, ..., 1: move to the worst of the codes cur + h off[k] (clipped to the code
    range; the first k on ties) while it is strictly worse than the current one, at most ``steps``
    moves per h; then halve h.  The hill climb (:func:`fixedpoint_som.certify.hill_climb`) is h0 = 1
    with off the (2r + 1)^3 cube; the pattern search (:func:`fixedpoint_som.certify.pattern_climb`)
    the 26 directions {-1, 0, 1}^3 without 0.  ``code_error(v, ix, q0, q1, q2, arm, th)`` is bound per
    compiled copy (:data:`ASCEND_GRID`: the grid walk, ``ix`` unused; :data:`ASCEND_EXACT`: the
    exact search over ``ix``).  Serial (deterministic; one call is a few ms).
    """
    top = v.code_max
    th = np.empty(v.tmax.shape[0])
    for m in range(cur.shape[0]):
        c0 = cur[m, 0]
        c1 = cur[m, 1]
        c2 = cur[m, 2]
        e = code_error(v, ix, c0, c1, c2, arm, th)  # noqa: F821  (bound per copy)
        h = h0
        while h >= 1:
            for _ in range(steps):          # a climb ends: the error rises strictly, codes are finite
                best = -1.0
                b0 = c0
                b1 = c1
                b2 = c2
                for k in range(off.shape[0]):
                    x0 = min(max(c0 + h * off[k, 0], 0), top)
                    x1 = min(max(c1 + h * off[k, 1], 0), top)
                    x2 = min(max(c2 + h * off[k, 2], 0), top)
                    f = code_error(v, ix, x0, x1, x2, arm, th)  # noqa: F821
                    if f > best:
                        best = f
                        b0 = x0
                        b1 = x1
                        b2 = x2
                if best > e:
                    e = best
                    c0 = b0
                    c1 = b1
                    c2 = b2
                else:
                    break
            h //= 2
        _store_code(cur, err, m, c0, c1, c2, e)


@njit(cache=True, inline="always")
def _grid_error(v, ix, q0, q1, q2, arm, th):
    return grid_code_error(v, q0, q1, q2, arm, th)


def _ascend_copy(code_error):
    ns = dict(globals())
    ns["code_error"] = code_error
    f = pytypes.FunctionType(_ascend.__code__, ns, "_ascend", _ascend.__defaults__, _ascend.__closure__)
    f.__doc__ = _ascend.__doc__
    return njit(cache=True)(f)


ASCEND_GRID = _ascend_copy(_grid_error)      # a grid table: the lookup's grid walk (any r_w)
ASCEND_EXACT = _ascend_copy(exact_code_error)  # any table: the lookup's exact search over a BucketIndex


def climb_offsets(radius: int) -> np.ndarray:
    """The (2 radius + 1)^3 offsets of the hill climb, d0 slowest and d2 fastest (int64 (K, 3))."""
    r = np.arange(-radius, radius + 1, dtype=np.int64)
    return np.ascontiguousarray(np.stack(np.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3))


PATTERN = np.ascontiguousarray(np.delete(climb_offsets(1), 13, axis=0))   # the 26 directions (no 0)


@njit(cache=True, inline="always")
def axis_box(W, i, top):
    """The codes lo..hi that axis code W[i] wins (ties to the lower index): (C.6)."""
    lo = np.int64(0) if i == 0 else (W[i - 1] + W[i]) // 2 + 1
    hi = top if i == W.shape[0] - 1 else (W[i] + W[i + 1]) // 2
    return lo, hi


@njit(cache=True)
def grid_candidates(v, pts, arm, best_code, best_err):
    """Issue 10 point 5 on a grid table, serial: per point, the worst of its code and its cell's extreme codes.

    For point m: its position code (the lookup's :func:`position_code`), its winner cell's box
    (C.6), the box's 8 corners and per joint the 2 corners of extreme accumulator (where the
    output saturates first); the worst of these 1 + 8 + 2k codes into ``best_code[m]``, its error into
    ``best_err[m]``.
    """
    top = v.code_max
    hi_f = float(top)
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    th = np.empty(v.tmax.shape[0])
    for m in range(pts.shape[0]):
        q0, _ = position_code(pts[m, 0], v.pos_offset[0], v.pos_scale, hi_f)
        q1, _ = position_code(pts[m, 1], v.pos_offset[1], v.pos_scale, hi_f)
        q2, _ = position_code(pts[m, 2], v.pos_offset[2], v.pos_scale, hi_f)
        i, j, k = winner_grid(q0, q1, q2, v)
        c = (i * v.W1.shape[0] + j) * v.W2.shape[0] + k
        lo[0], hi[0] = axis_box(v.W0, i, top)
        lo[1], hi[1] = axis_box(v.W1, j, top)
        lo[2], hi[2] = axis_box(v.W2, k, top)
        be = grid_code_error(v, q0, q1, q2, arm, th)
        b0 = q0
        b1 = q1
        b2 = q2
        K = v.tmax.shape[0]
        for t in range(8 + 2 * K):
            x = np.empty(3, np.int64)
            for a in range(3):
                if t < 8:
                    up = (t >> a) & 1
                else:
                    g = v.rec[c, K + 3 * ((t - 8) // 2) + a]
                    up = (g > 0) == ((t - 8) % 2 == 0)
                x[a] = hi[a] if up else lo[a]
            e = grid_code_error(v, x[0], x[1], x[2], arm, th)
            if e > be:
                be = e
                b0 = x[0]
                b1 = x[1]
                b2 = x[2]
        _store_code(best_code, best_err, m, b0, b1, b2, be)


@njit(cache=True, inline="always")
def corner_potential(v, c, q0, q1, q2, arm):
    """The error code q could reach in neuron c's answer if its rounding residuals were aligned (m).

    (4.1) unrounded at q (theta_lin = theta_c + A_c (q - w_c) 2^-s, cut to [0, tmax]) plus, per joint
    with s > 0, the rounding residual at +-1/2 LSB: the largest farthest-corner error (C.1) over the
    8 sign patterns, the residuals' effect on the position to first order (J at theta_lin; the
    second-order term is ~H (LSB/2)^2, far below the ranking's resolution).  No real code need
    reach it; it ranks where codes of aligned residuals are worth looking for (issue 10 point 5;
    the same sum as the irreducible part of (C.5)).
    """
    w = v.w
    rec = v.rec
    K = v.tmax.shape[0]
    tl = np.empty(K)
    rh = np.empty(K)
    for i in range(K):
        acc = 0.0
        for j in range(3):
            qj = q0 if j == 0 else (q1 if j == 1 else q2)
            acc += float(rec[c, K + 3 * i + j]) * float(qj - np.int64(w[c, j]))
        s = v.shifts[i]
        tl[i] = min(max(float(rec[c, i]) + acc * 2.0 ** (-s), 0.0), float(v.tmax[i]))
        rh[i] = 0.5 if s > 0 else 0.0
    t = np.empty(K)
    for i in range(K):
        t[i] = v.th_offset[i] + v.th_scale[i] * tl[i]
        rh[i] *= v.th_scale[i]
    px, py, pz = fk_vec(arm, t)
    J = np.empty((3, K))
    jac_vec(arm, t, J)      # the residuals' effect, to first order (a ranking only)
    best = 0.0
    for sg in range(1 << K):
        d0 = 0.0
        d1 = 0.0
        d2 = 0.0
        for i in range(K):
            r = rh[i] if (sg >> i) & 1 else -rh[i]
            d0 += J[0, i] * r
            d1 += J[1, i] * r
            d2 += J[2, i] * r
        best = max(best, farthest_error(px + d0, py + d1, pz + d2, q0, q1, q2, v.pos_offset, v.pos_scale,
                                        float(v.code_max)))
    return best


@njit(cache=True, inline="always")
def cell_box(v, c, lo, hi):
    """The exact winner box lo..hi (C.6) of grid cell ``c`` into ``lo``/``hi`` (3,) int64."""
    top = v.code_max
    n1 = v.W1.shape[0]
    n2 = v.W2.shape[0]
    lo[0], hi[0] = axis_box(v.W0, c // (n1 * n2), top)
    lo[1], hi[1] = axis_box(v.W1, (c // n2) % n1, top)
    lo[2], hi[2] = axis_box(v.W2, c % n2, top)


@njit(cache=True)
def grid_corner_potentials(v, cells, arm, pot):
    """:func:`corner_potential` of the 8 winner-box corners of each grid cell ``cells[m]`` into pot (M, 8).

    Corner t takes hi on axis a where bit a of t is set, else lo.  Serial.
    """
    for m in range(cells.shape[0]):
        lo = np.empty(3, np.int64)
        hi = np.empty(3, np.int64)
        c = cells[m]
        cell_box(v, c, lo, hi)
        for t in range(8):
            x0 = hi[0] if t & 1 else lo[0]
            x1 = hi[1] if (t >> 1) & 1 else lo[1]
            x2 = hi[2] if (t >> 2) & 1 else lo[2]
            pot[m, t] = corner_potential(v, c, x0, x1, x2, arm)


@njit(cache=True)
def grid_corner_boxes(v, cells, corners, size, arm, best_code, best_err):
    """Every code of the size^3 sub-box at corner ``corners[m]`` of grid cell ``cells[m]``'s winner box.

    Codes corner -+ (0 .. size - 1) per axis (inward, inside the box); the worst (first in the
    order t0, t1, t2, t2 fastest, on ties) into best_code[m], its exact error (C.1) into best_err[m].
    Serial.
    """
    th = np.empty(v.tmax.shape[0])
    for m in range(cells.shape[0]):
        lo = np.empty(3, np.int64)
        hi = np.empty(3, np.int64)
        c = cells[m]
        cell_box(v, c, lo, hi)
        t = corners[m]
        n0 = min(size, hi[0] - lo[0] + 1)
        n1 = min(size, hi[1] - lo[1] + 1)
        n2 = min(size, hi[2] - lo[2] + 1)
        be = -1.0
        b0 = lo[0]
        b1 = lo[1]
        b2 = lo[2]
        for t0 in range(n0):
            x0 = hi[0] - t0 if t & 1 else lo[0] + t0
            for t1 in range(n1):
                x1 = hi[1] - t1 if (t >> 1) & 1 else lo[1] + t1
                for t2 in range(n2):
                    x2 = hi[2] - t2 if (t >> 2) & 1 else lo[2] + t2
                    e = neuron_code_error(v, c, x0, x1, x2, arm, th)
                    if e > be:
                        be = e
                        b0 = x0
                        b1 = x1
                        b2 = x2
        _store_code(best_code, best_err, m, b0, b1, b2, be)


@njit(cache=True, inline="always")
def point_code(v, pts, m):
    """Point m's (metres) position code (the lookup's :func:`position_code`, saturated)."""
    hi_f = float(v.code_max)
    q0, _ = position_code(pts[m, 0], v.pos_offset[0], v.pos_scale, hi_f)
    q1, _ = position_code(pts[m, 1], v.pos_offset[1], v.pos_scale, hi_f)
    q2, _ = position_code(pts[m, 2], v.pos_offset[2], v.pos_scale, hi_f)
    return q0, q1, q2


@njit(cache=True)
def grid_point_codes(v, pts, arm, codes, win, err):
    """Serial, per point m (metres) of a grid table: its position code into codes[m], its winner cell
    (:func:`winner_grid`) into win[m], the code's exact error (C.1) into err[m].  (For a few hundred
    points a parallel launch costs more than the work.)"""
    n1 = v.W1.shape[0]
    n2 = v.W2.shape[0]
    th = np.empty(v.tmax.shape[0])
    for m in range(pts.shape[0]):
        q0, q1, q2 = point_code(v, pts, m)
        i, j, k = winner_grid(q0, q1, q2, v)
        c = (i * n1 + j) * n2 + k
        codes[m, 0] = q0
        codes[m, 1] = q1
        codes[m, 2] = q2
        win[m] = c
        err[m] = neuron_code_error(v, c, q0, q1, q2, arm, th)


@njit(cache=True)
def exact_point_codes(v, ix, pts, arm, codes, win, err):
    """:func:`grid_point_codes` for any table, the winner by the lookup's exact search ``ix``, serial."""
    th = np.empty(v.tmax.shape[0])
    for m in range(pts.shape[0]):
        q0, q1, q2 = point_code(v, pts, m)
        c = winner_exact(q0, q1, q2, ix)
        codes[m, 0] = q0
        codes[m, 1] = q1
        codes[m, 2] = q2
        win[m] = c
        err[m] = neuron_code_error(v, c, q0, q1, q2, arm, th)


@njit(cache=True, parallel=True)
def grid_exhaustive(v, arm, out):
    """Every position code of a grid table: out[c] = max (C.1) error over the codes cell c wins (m).

    Parallel over the x cells: the codes of x cell i (:func:`axis_box`) are won only by cells
    (i, j, k), so each thread writes its own rows of ``out``.
    """
    top = v.code_max
    n1 = v.W1.shape[0]
    n2 = v.W2.shape[0]
    for i in prange(v.W0.shape[0]):
        th = np.empty(v.tmax.shape[0])
        lo, hi = axis_box(v.W0, i, top)
        for q0 in range(lo, hi + 1):
            for q1 in range(top + 1):
                for q2 in range(top + 1):
                    a, b, k = winner_grid(q0, q1, q2, v)
                    c = (a * n1 + b) * n2 + k
                    e = grid_code_error(v, q0, q1, q2, arm, th)
                    out[c] = max(out[c], e)
