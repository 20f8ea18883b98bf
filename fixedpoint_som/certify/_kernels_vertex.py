"""Numba kernels of the vertex kinds' certificate (private: the public API is :mod:`fixedpoint_som.certify`).

The derivation is docs/certify.md, section 9 ("Vertex kinds"); labels (V.n) refer to it.
A box is an integer position-code box lo..hi (inclusive, per axis) inside one cell of the
vertex grid; ``v`` is the table's ``kernel_view`` (cells per axis, X = 2^r_w - 1, fraction bits
F, joint codes, gradient / edge-difference codes and shifts, mode 0 trilinear / 1 blend / 2
curvature), ``arm`` the robot's ``kernel_view`` (:class:`fixedpoint_som.robot.ArmView`), the arm's
FK and Jacobian through :func:`fixedpoint_som.robot.fk_scalar` / :func:`~fixedpoint_som.robot.jac_scalar`.

Per joint j the kernel's exact value before its one rounding is a polynomial of the real cell
fractions tau_a = (q_a n_a - i_a X) / X evaluated at the rounded fractions f_a / 2^F (V.1)::

    y_j(tau) = sum_v Theta_vj w_v(tau) + [mode > 0] 2^-s_j / 2 sum_a tau_a (1 - tau_a) B_ja(tau_b, tau_c)

with w_v the trilinear weights and B_ja the bilinear interpolation, over the other two axes, of
the 4 correction codes along a (blend: G_code(v_a = 0) - G_code(v_a = 1); curvature: the stored
edge difference D_code).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fixedpoint_som.formats import position_code
from fixedpoint_som.lookup import vertex_codes
from fixedpoint_som.robot import fk_scalar, jac_scalar

from ._kernels import (FP_ABS, FP_REL, box_result, code_box_extent, corner_max, half_quadratic, jacobian_change,
                       joint_space_bound, residual_max)

ENUM_MAX = 64     # a box holding at most this many cell-fraction triples is evaluated exactly (V.7)


@njit(cache=True, inline="always")
def vidx(v, base, a, b, c):
    """Flat index of the cell corner (a, b, c) in {0,1}^3 from the cell's lowest vertex ``base``."""
    s1 = v.shape[2] + 1
    s0 = (v.shape[1] + 1) * s1
    return base + a * s0 + b * s1 + c


@njit(cache=True, inline="always")
def corner(a, p, q, ax):
    """The corner whose coordinate on axis ``ax`` is ``a`` and on the other two axes (ascending) p, q."""
    if ax == 0:
        return a, p, q
    if ax == 1:
        return p, a, q
    return p, q, a


@njit(cache=True, inline="always")
def edge_theta(v, base, j, ax, p, q):
    """Theta_j(upper end) - Theta_j(lower end) (codes) of the cell edge along ``ax`` at (p, q)."""
    a0, b0, c0 = corner(0, p, q, ax)
    a1, b1, c1 = corner(1, p, q, ax)
    return float(v.theta[vidx(v, base, a1, b1, c1), j] - v.theta[vidx(v, base, a0, b0, c0), j])


@njit(cache=True, inline="always")
def corr_code(v, base, j, ax, p, q):
    """The correction code along ``ax`` at (p, q): blend G(v_a=0) - G(v_a=1), curvature D(v_a=0) (V.1)."""
    a0, b0, c0 = corner(0, p, q, ax)
    lo = vidx(v, base, a0, b0, c0)
    if v.mode == 1:
        a1, b1, c1 = corner(1, p, q, ax)
        return float(v.G[lo, j, ax] - v.G[vidx(v, base, a1, b1, c1), j, ax])
    return float(v.G[lo, j, ax])


@njit(cache=True, inline="always")
def others(ax):
    """The two other axes, ascending."""
    if ax == 0:
        return 1, 2
    if ax == 1:
        return 0, 2
    return 0, 1


@njit(cache=True, inline="always")
def bil(e00, e01, e10, e11, u, w):
    """Bilinear interpolation of e_pq at (u, w): p along u, q along w."""
    return (e00 * (1.0 - w) + e01 * w) * (1.0 - u) + (e10 * (1.0 - w) + e11 * w) * u


@njit(cache=True, inline="always")
def y_value(v, base, j, t):
    """y_j(tau) of (V.1) in joint codes (real), at the real fractions t (3,)."""
    y = 0.0
    for c in range(8):
        b0, b1, b2 = (c >> 2) & 1, (c >> 1) & 1, c & 1
        w = (t[0] if b0 else 1.0 - t[0]) * (t[1] if b1 else 1.0 - t[1]) * (t[2] if b2 else 1.0 - t[2])
        y += w * float(v.theta[vidx(v, base, b0, b1, b2), j])
    if v.mode != 0:
        k = 0.5 * 2.0 ** (-float(v.gshift[j]))
        for ax in range(3):
            o1, o2 = others(ax)
            B = bil(corr_code(v, base, j, ax, 0, 0), corr_code(v, base, j, ax, 0, 1),
                    corr_code(v, base, j, ax, 1, 0), corr_code(v, base, j, ax, 1, 1), t[o1], t[o2])
            y += k * t[ax] * (1.0 - t[ax]) * B
    return y


@njit(cache=True, inline="always")
def max_abs_bil(e00, e01, e10, e11, ulo, uhi, wlo, whi):
    """max |bilinear| over the rectangle [ulo, uhi] x [wlo, whi]: at one of its corners (exact)."""
    m = 0.0
    for cu in range(2):
        u = uhi if cu else ulo
        for cw in range(2):
            w = whi if cw else wlo
            m = max(m, abs(bil(e00, e01, e10, e11, u, w)))
    return m


@njit(cache=True, inline="always")
def max_tt(lo, hi):
    """max of tau (1 - tau) over [lo, hi] (subset of [0, 1])."""
    if lo <= 0.5 <= hi:
        return 0.25
    return max(lo * (1.0 - lo), hi * (1.0 - hi))


@njit(cache=True)
def y_derivs(v, base, j, tlo, thi, d1, d2):
    """Upper bounds, over the box tlo..thi of fractions, of |dy_j/dtau_a| (into d1) and |d^2 y_j/dtau_a^2| (d2).

    (V.2): dP/dtau_a is bilinear in the other two fractions (its maximum at the box's corners);
    the correction's derivative is bounded term by term, and d^2 y/dtau_a^2 = -2^-s B_ja (P and the
    other axes' terms are linear in tau_a).
    """
    k = 0.5 * 2.0 ** (-float(v.gshift[j])) if v.mode != 0 else 0.0
    for ax in range(3):
        o1, o2 = others(ax)
        d1[ax] = max_abs_bil(edge_theta(v, base, j, ax, 0, 0), edge_theta(v, base, j, ax, 0, 1),
                             edge_theta(v, base, j, ax, 1, 0), edge_theta(v, base, j, ax, 1, 1),
                             tlo[o1], thi[o1], tlo[o2], thi[o2])
        d2[ax] = 0.0
    if v.mode == 0:
        return
    for ax in range(3):
        o1, o2 = others(ax)
        Bm = max_abs_bil(corr_code(v, base, j, ax, 0, 0), corr_code(v, base, j, ax, 0, 1),
                         corr_code(v, base, j, ax, 1, 0), corr_code(v, base, j, ax, 1, 1),
                         tlo[o1], thi[o1], tlo[o2], thi[o2])
        d2[ax] = 2.0 * k * Bm
        # d/dtau_ax of tau_ax (1 - tau_ax) B_ax: |1 - 2 tau_ax| |B_ax|
        d1[ax] += k * max(abs(1.0 - 2.0 * tlo[ax]), abs(1.0 - 2.0 * thi[ax])) * Bm
        # d/dtau_o of tau_ax (1 - tau_ax) B_ax(tau_o1, tau_o2), o one of the other axes: linear in the third
        for side in range(2):
            o = o1 if side == 0 else o2
            third = o2 if side == 0 else o1
            dmax = 0.0
            for ct in range(2):
                tt = thi[third] if ct else tlo[third]
                # B is bilinear in (tau_o1, tau_o2) with corner codes e_pq (p along o1, q along o2)
                if side == 0:    # derivative along o1 at tau_o2 = tt
                    dd = ((corr_code(v, base, j, ax, 1, 0) - corr_code(v, base, j, ax, 0, 0)) * (1.0 - tt)
                          + (corr_code(v, base, j, ax, 1, 1) - corr_code(v, base, j, ax, 0, 1)) * tt)
                else:            # derivative along o2 at tau_o1 = tt
                    dd = ((corr_code(v, base, j, ax, 0, 1) - corr_code(v, base, j, ax, 0, 0)) * (1.0 - tt)
                          + (corr_code(v, base, j, ax, 1, 1) - corr_code(v, base, j, ax, 1, 0)) * tt)
                dmax = max(dmax, abs(dd))
            d1[o] += k * max_tt(tlo[ax], thi[ax]) * dmax


@njit(cache=True, inline="always")
def cell_of(v, q, a):
    """Cell index of code q on axis a (the kernel's cell_fraction): min(q n div X, n - 1)."""
    return min((q * v.shape[a]) // v.X, v.shape[a] - 1)


@njit(cache=True, inline="always")
def interpolation_error(J, H, G, C, dev, half):
    """(V.4) the tensor-product interpolation error of phi = FK(theta_L) - x over a box of half widths ``half``
    (3,): 1/2 sum_k half_k^2 (sum_ij G_ik G_jk H_ij + sum_i |J_i| C_ik), with G, C the slopes and curvatures of
    theta_L over the box (per unit of ``half``) and |J_i| <= |J_i(m)| + sum_j H_ij dev_j over it (m)."""
    jn = np.empty(3)
    for i in range(3):
        c = math.sqrt(J[0, i] ** 2 + J[1, i] ** 2 + J[2, i] ** 2)
        for j in range(3):
            c += H[i, j] * dev[j]
        jn[i] = c
    e_int = 0.0
    for k in range(3):
        dd = 0.0
        for i in range(3):
            dd += jn[i] * C[i, k]
            for j in range(3):
                dd += G[i, k] * G[j, k] * H[i, j]
        e_int += 0.5 * half[k] * half[k] * dd
    return e_int


@njit(cache=True, inline="always")
def fraction_side_bound(v, arm, ic, plo, phi_, const, m, mp, rh, Gp, Cp, cvp, J, H, c0):
    """(V.6) a box's bound with the cell fraction's rounding on the position side: (bound, irreducible) in m.

    The kernel's output is a function of the rounded fractions phi alone, phi in the box plo..phi_ (3,) (monotone
    in q), and x(q) = xi(tau(q)) with xi(tau)_a = o_a + E (i_a + tau_a) / n_a affine, so
    e = FK(theta_L(phi) + r) - xi(phi) + (xi(phi) - xi(tau)) - u with |xi(phi) - xi(tau)|_a <= eps_a =
    E / n_a 2^-(F+1): the fraction's rounding is a position term, exact per axis beside the sensor's s/2, and the
    residual r of a smooth joint is the output rounding alone (1/2 scale).  The smooth part
    psi(phi) = FK(theta_L(phi)) - xi(phi) is evaluated at the 8 corners of the phi box (``cvp``: y there, codes)
    and interpolated multilinearly (1/2 sum_k D_k^2 sup|d^2 psi/dphi_k^2|, ``Gp`` / ``Cp`` the slopes and
    curvatures of theta_L in phi), r acts through J(m) and its change over the box, as (V.4)/(V.5).  Joints with
    ``const`` keep their (V.3) model (m, ``rh``).  ``c0`` = FK(m) - x(q0): the irreducible part's point."""
    scale = v.pos_scale
    X = float(v.X)
    eps = 0.0
    for a in range(3):
        eps = max(eps, scale * X / float(v.shape[a]) * 2.0 ** (-(float(v.F) + 1.0)))
    hs = 0.5 * scale + eps
    rh2 = np.empty(3)
    dev = np.zeros(3)
    D = np.empty(3)
    for a in range(3):
        D[a] = 0.5 * (phi_[a] - plo[a])
    for i in range(3):
        if const[i]:
            rh2[i] = rh[i]
        else:
            rh2[i] = 0.5 * v.th_scale[i]
            e = abs(mp[i] - m[i])
            for k in range(3):
                e += Gp[i, k] * D[k]
            dev[i] = e
    Gs = np.zeros((3, 3))      # a constant joint's output does not move with phi
    Cs = np.zeros((3, 3))
    for i in range(3):
        if not const[i]:
            for k in range(3):
                Gs[i, k] = Gp[i, k]
                Cs[i, k] = Cp[i, k]
    e_int = interpolation_error(J, H, Gs, Cs, dev, D)
    th8 = np.empty((8, 3))
    for vq in range(8):
        for i in range(3):
            th8[vq, i] = m[i] if const[i] else v.th_offset[i] + v.th_scale[i] * cvp[vq, i]
    qlo = np.empty(3)
    qhi = np.empty(3)
    for a in range(3):
        qlo[a] = (float(ic[a]) + plo[a]) * X / float(v.shape[a])
        qhi[a] = (float(ic[a]) + phi_[a]) * X / float(v.shape[a])
    best, _ = corner_max(arm, th8, qlo, qhi, v.pos_offset, scale, J, rh2, hs)
    rem0 = half_quadratic(rh2, rh2, H)
    bound = math.sqrt(best) + e_int + jacobian_change(rh2, H, dev) + rem0
    irr = math.sqrt(residual_max(c0[0], c0[1], c0[2], J, rh2, 0.5 * scale)) + rem0   # (V.7) removes eps
    return bound, irr


@njit(cache=True, inline="always")
def fraction_code(v, q, a, i):
    """The kernel's fraction code f of position code q on axis a in cell i (lookup's cell_fraction)."""
    r = q * v.shape[a] - i * v.X
    return (r * (np.int64(2) << v.F) + v.X) // (2 * v.X)


@njit(cache=True)
def enumerated_error(v, arm, ic, lo, hi, worst, limit):
    """(V.7) the exact largest error (m) over every sensor position of the box lo..hi (one cell ``ic``), or -1 when
    it holds more than ``limit`` fraction triples; ``worst`` (3,) receives a code of the worst triple.

    The kernel's answer depends on the cell and the fraction codes (f_0, f_1, f_2) alone, so per axis the codes of
    the box fall into runs of one fraction code, and every position that rounds to a code of a run triple gets one
    answer theta (the integer kernel, ``lookup.vertex_codes``); its largest error over them is the farthest corner
    of their sensor box (C.1), the union of the runs' rounding intervals cut to the cube."""
    count = 1
    for a in range(3):
        count *= min(hi[a] - lo[a] + 1, fraction_code(v, hi[a], a, ic[a]) - fraction_code(v, lo[a], a, ic[a]) + 1)
    if count > limit:
        return -1.0
    rs = np.empty((3, limit), np.int64)
    re = np.empty((3, limit), np.int64)
    nr = np.zeros(3, np.int64)
    for a in range(3):
        k = 0
        rs[a, 0] = lo[a]
        f = fraction_code(v, lo[a], a, ic[a])
        for q in range(lo[a] + 1, hi[a] + 1):
            g = fraction_code(v, q, a, ic[a])
            if g != f:
                re[a, k] = q - 1
                k += 1
                rs[a, k] = q
                f = g
        re[a, k] = hi[a]
        nr[a] = k + 1
    scale = v.pos_scale
    top = float(v.X)
    best = 0.0
    th = np.empty(3)
    for r0 in range(nr[0]):
        for r1 in range(nr[1]):
            for r2 in range(nr[2]):
                t0, t1, t2, _sat = vertex_codes(v, rs[0, r0], rs[1, r1], rs[2, r2])
                th[0] = v.th_offset[0] + v.th_scale[0] * t0
                th[1] = v.th_offset[1] + v.th_scale[1] * t1
                th[2] = v.th_offset[2] + v.th_scale[2] * t2
                px, py, pz = fk_scalar(arm, th[0], th[1], th[2])
                s2 = 0.0
                for a in range(3):
                    rr = r0 if a == 0 else (r1 if a == 1 else r2)
                    p = px if a == 0 else (py if a == 1 else pz)
                    xl, _h = code_box_extent(rs[a, rr], a, v.pos_offset, scale, top)
                    _l, xh = code_box_extent(re[a, rr], a, v.pos_offset, scale, top)
                    d = max(abs(p - xl), abs(p - xh))
                    s2 += d * d
                if s2 > best:
                    best = s2
                    worst[0] = rs[0, r0]
                    worst[1] = rs[1, r1]
                    worst[2] = rs[2, r2]
    return math.sqrt(best)


@njit(cache=True)
def vertex_box_bound(v, arm, lo, hi, H, out):
    """The certificate of one box inside one cell: out = [bound, irreducible, joint bound, vertex code x3].

    docs/certify.md section 9: per joint the output is either one code (exact), an interval
    (saturation possible), or the smooth theta_L = off + scale y(tau(q)) plus a residual of at most
    scale (1/2 + h_frac) (V.3); the smooth error phi(q) = FK(theta_L(q)) - x(q) is evaluated at
    the box's 8 corners and interpolated multilinearly (V.4), the residual acts through J (V.5).
    """
    X = float(v.X)
    F = float(v.F)
    ic = np.empty(3, np.int64)
    tlo = np.empty(3)
    thi = np.empty(3)
    q0 = np.empty(3)
    dl = np.empty(3)
    dq = np.empty(3)          # d tau / d q per axis
    for a in range(3):
        ic[a] = cell_of(v, lo[a], a)
        n = float(v.shape[a])
        tlo[a] = (lo[a] * n - ic[a] * X) / X
        thi[a] = (hi[a] * n - ic[a] * X) / X
        q0[a] = 0.5 * (lo[a] + hi[a])
        dl[a] = 0.5 * (hi[a] - lo[a])
        dq[a] = n / X
    s1 = v.shape[2] + 1
    s0 = (v.shape[1] + 1) * s1
    base = ic[0] * s0 + ic[1] * s1 + ic[2]
    d1 = np.empty(3)
    d2 = np.empty(3)
    G = np.zeros((3, 3))       # sup |d theta_i / d q_k| over the box (rad per code)
    C2 = np.zeros((3, 3))      # sup |d^2 theta_i / d q_k^2|
    m = np.empty(3)
    rh = np.zeros(3)           # |residual| bound (rad)
    const = np.zeros(3, np.bool_)
    cv = np.empty((8, 3))      # corner values of y (codes)
    cvp = np.empty((8, 3))     # ... at the corners of the box of rounded fractions (V.6)
    Gp = np.zeros((3, 3))      # sup |d theta_i / d phi_k| over that box (rad per unit fraction)
    Cp = np.zeros((3, 3))      # sup |d^2 theta_i / d phi_k^2|
    mp = np.empty(3)           # theta_L at its centre
    tc = np.empty(3)
    # the kernel's rounded fractions phi = f / 2^F of the box's ends (monotone in q): the box of the
    # fractions the kernel really uses, and the hull of both boxes (V.3)
    plo = np.empty(3)
    phi_ = np.empty(3)
    hlo = np.empty(3)
    hhi = np.empty(3)
    Fi = v.F
    for a in range(3):
        n = v.shape[a]
        plo[a] = float((((lo[a] * n - ic[a] * v.X) * (np.int64(2) << Fi)) + v.X) // (2 * v.X)) / 2.0 ** F
        phi_[a] = float((((hi[a] * n - ic[a] * v.X) * (np.int64(2) << Fi)) + v.X) // (2 * v.X)) / 2.0 ** F
        hlo[a] = min(plo[a], tlo[a])
        hhi[a] = max(phi_[a], thi[a])
    for i in range(3):
        # |y(phi) - y(tau)| <= 2^-(F+1) sum_a sup_hull |dy/dtau_a| (V.3)
        y_derivs(v, base, i, hlo, hhi, d1, d2)
        hfrac = 2.0 ** (-(F + 1.0)) * (d1[0] + d1[1] + d1[2])
        # the range of the kernel's unrounded value y(phi) over the box: corners of the phi box, +- (V.4)'s term
        y_derivs(v, base, i, plo, phi_, d1, d2)
        ylo = np.inf
        yhi = -np.inf
        e2 = 0.0
        for c in range(8):
            for a in range(3):
                tc[a] = phi_[a] if (c >> a) & 1 else plo[a]
            yy = y_value(v, base, i, tc)
            cvp[c, i] = yy
            ylo = min(ylo, yy)
            yhi = max(yhi, yy)
        for k in range(3):
            Gp[i, k] = v.th_scale[i] * d1[k]
            Cp[i, k] = v.th_scale[i] * d2[k]
            tc[k] = 0.5 * (plo[k] + phi_[k])
        mp[i] = v.th_offset[i] + v.th_scale[i] * y_value(v, base, i, tc)
        for a in range(3):
            hw = 0.5 * (phi_[a] - plo[a])
            e2 += 0.5 * hw * hw * d2[a]
        ylo -= e2
        yhi += e2
        # the smooth model's values at the box's corners (real fractions) and its slopes over the box
        y_derivs(v, base, i, tlo, thi, d1, d2)
        for c in range(8):
            for a in range(3):
                tc[a] = thi[a] if (c >> a) & 1 else tlo[a]
            cv[c, i] = y_value(v, base, i, tc)
        tmax = float(v.tmax[i])
        # the output codes of ylo and yhi: the nearest (ties up) code saturated to [0, tmax] -- the one
        # rounding text of every code (formats.position_code), exact also just below a half
        tl = float(position_code(ylo, 0.0, 1.0, tmax)[0])
        th = float(position_code(yhi, 0.0, 1.0, tmax)[0])
        sc = v.th_scale[i]
        if tl == th:                                    # one output code over the whole box: exact
            m[i] = v.th_offset[i] + sc * tl
            const[i] = True
        elif ylo < -0.5 or yhi >= tmax + 0.5:           # saturation possible: the output interval
            m[i] = v.th_offset[i] + sc * 0.5 * (tl + th)
            rh[i] = sc * 0.5 * (th - tl)
            const[i] = True
        else:
            for a in range(3):
                tc[a] = (q0[a] * float(v.shape[a]) - ic[a] * X) / X
            m[i] = v.th_offset[i] + sc * y_value(v, base, i, tc)
            rh[i] = sc * (0.5 + hfrac)
            for k in range(3):
                G[i, k] = sc * d1[k] * dq[k]
                C2[i, k] = sc * d2[k] * dq[k] * dq[k]
    J = np.empty((3, 3))
    jac_scalar(arm, m[0], m[1], m[2], J)
    px, py, pz = fk_scalar(arm, m[0], m[1], m[2])
    scale = v.pos_scale
    gi = np.empty(3)
    for i in range(3):
        e = 0.0
        for k in range(3):
            e += G[i, k] * dl[k]
        gi[i] = e
    # (V.4) |phi - I| <= 1/2 sum_k dl_k^2 sup|d^2 phi / dq_k^2|,
    # |d^2 phi/dq_k^2| <= sum_ij G_ik G_jk H_ij + sum_i |J_i| C2_ik, |J_i| <= |J_i(m)| + sum_j H_ij gi_j
    e_int = interpolation_error(J, H, G, C2, gi, dl)
    e_jac = jacobian_change(rh, H, gi)
    rem0 = half_quadratic(rh, rh, H)
    hs = 0.5 * scale
    th8 = np.empty((8, 3))
    for vq in range(8):
        for i in range(3):
            th8[vq, i] = m[i] if const[i] else v.th_offset[i] + v.th_scale[i] * cv[vq, i]
    best, bv = corner_max(arm, th8, lo, hi, v.pos_offset, scale, J, rh, hs)
    taylor = math.sqrt(best) + e_int + e_jac + rem0
    # the irreducible part: the same at q0 alone (what no split removes)
    c0 = np.empty(3)
    c0[0] = px - (v.pos_offset[0] + scale * q0[0])
    c0[1] = py - (v.pos_offset[1] + scale * q0[1])
    c0[2] = pz - (v.pos_offset[2] + scale * q0[2])
    irr = math.sqrt(residual_max(c0[0], c0[1], c0[2], J, rh, hs)) + rem0
    if not (const[0] and const[1] and const[2]):
        b2, i2 = fraction_side_bound(v, arm, ic, plo, phi_, const, m, mp, rh, Gp, Cp, cvp, J, H, c0)
        if b2 < taylor:
            taylor = b2
        irr = min(irr, i2)
    bound = taylor * (1.0 + FP_REL) + FP_ABS
    # joint-space bound, docs/certify.md (C.7) with eta_i = gi_i + rh_i
    eta = np.empty(3)
    x0 = np.empty(3)
    rr = 0.0
    for a in range(3):
        eta[a] = gi[a] + rh[a]
        x0[a] = v.pos_offset[a] + scale * q0[a]
        rr += (scale * dl[a] + hs) ** 2
    jb = joint_space_bound(J, H, math.sqrt(eta[0] ** 2 + eta[1] ** 2 + eta[2] ** 2), bound)
    box_result(out, bound, irr, jb, bv, lo, hi, J, H, arm, m, eta, math.sqrt(rr), rh, x0, hs)
    worst = np.empty(3, np.int64)
    exact = enumerated_error(v, arm, ic, lo, hi, worst, ENUM_MAX)
    if exact >= 0.0:              # (V.7): exact, nothing left for a split to remove
        eb = exact * (1.0 + FP_REL) + FP_ABS
        if eb < out[0]:
            out[0] = eb
            for a in range(3):
                out[3 + a] = worst[a]
        out[1] = out[0]


@njit(cache=True, parallel=True)
def vertex_probe_boxes(v, arm, lo, hi, limit, err, code):
    """(V.7) of every box m (lo[m]..hi[m], inside one cell) of at most ``limit`` fraction triples: its exact largest
    error into err[m] (m; -1 when it holds more) and a code of it attaining that into code[m] (a real code's error:
    the search's lower bound)."""
    for m in prange(lo.shape[0]):
        ic = np.empty(3, np.int64)
        for a in range(3):
            ic[a] = cell_of(v, lo[m, a], a)
        err[m] = enumerated_error(v, arm, ic, lo[m], hi[m], code[m], limit)


@njit(cache=True, parallel=True)
def vertex_bound_boxes(v, arm, lo, hi, H, out):
    """:func:`vertex_box_bound` of every box m (lo[m]..hi[m]) into out[m] (6 or 7 values)."""
    for m in prange(lo.shape[0]):
        vertex_box_bound(v, arm, lo[m], hi[m], H, out[m])


@njit(cache=True, parallel=True)
def vertex_y_values(v, xq, out):
    """y_j(tau(q)) of (V.1) at the *real* fractions of codes xq (M, 3) (a test hook: the kernel rounds f)."""
    X = float(v.X)
    for m in prange(xq.shape[0]):
        t = np.empty(3)
        ic = np.empty(3, np.int64)
        for a in range(3):
            ic[a] = cell_of(v, xq[m, a], a)
            t[a] = (xq[m, a] * float(v.shape[a]) - ic[a] * X) / X
        s1 = v.shape[2] + 1
        s0 = (v.shape[1] + 1) * s1
        base = ic[0] * s0 + ic[1] * s1 + ic[2]
        for j in range(3):
            out[m, j] = y_value(v, base, j, t)
