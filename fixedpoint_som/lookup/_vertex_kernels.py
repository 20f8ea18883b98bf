"""Integer and float kernels of the vertex kinds' lookup (the arithmetic of :mod:`fixedpoint_som.table.kinds.vertex`'s
docstring, written once); each takes the table's :class:`fixedpoint_som.table.kinds.VertexView`."""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._kernels import (
    clamp_code as clamp,   # a raw code clamped into [0, hi], and whether it was
    point_errors,   # |FK(t) - x| and the joint error of one point, as the llm protocol measures them
    position_code,  # nearest code, ties up, saturated (as encode_positions)
)


@njit(cache=True, inline="always")
def cell_fraction(q, n, X, F):
    """Cell i in [0, n-1] and fraction f in [0, 2^F] of a position code q in [0, X] on an axis of n cells.

    u = q n; i = min(u div X, n - 1); r = u - i X; f = (r 2^(F+1) + X) div 2X (round half up of 2^F r / X).
    """
    u = q * n
    i = u // X
    i = min(i, n - 1)
    r = u - i * X
    return i, (r * (np.int64(2) << F) + X) // (2 * X)


@njit(cache=True, inline="always")
def trilinear_sum(th, base, s0, s1, j, f0, f1, f2, g0, g1, g2):
    """c = sum_v Theta_v w_v of joint j over the cell whose lowest vertex is ``base`` (units 2^-3F), exact."""
    a00 = th[base, j] * g0 + th[base + s0, j] * f0
    a01 = th[base + 1, j] * g0 + th[base + s0 + 1, j] * f0
    a10 = th[base + s1, j] * g0 + th[base + s0 + s1, j] * f0
    a11 = th[base + s1 + 1, j] * g0 + th[base + s0 + s1 + 1, j] * f0
    b0 = a00 * g1 + a10 * f1
    b1 = a01 * g1 + a11 * f1
    return b0 * g2 + b1 * f2


@njit(cache=True, inline="always")
def blend_terms(G, base, s0, s1, j, f0, f1, f2, g0, g1, g2):
    """E_0, E_1, E_2 of joint j: per axis the bilinear combination of the gradient differences (units 2^-2F), exact."""
    # axis 0: pairs (0, j, k) - (1, j, k), bilinear over axes 1, 2
    d00 = G[base, j, 0] - G[base + s0, j, 0]
    d01 = G[base + 1, j, 0] - G[base + s0 + 1, j, 0]
    d10 = G[base + s1, j, 0] - G[base + s0 + s1, j, 0]
    d11 = G[base + s1 + 1, j, 0] - G[base + s0 + s1 + 1, j, 0]
    e0 = (d00 * g1 + d10 * f1) * g2 + (d01 * g1 + d11 * f1) * f2
    # axis 1: pairs (i, 0, k) - (i, 1, k), bilinear over axes 0, 2
    d00 = G[base, j, 1] - G[base + s1, j, 1]
    d01 = G[base + 1, j, 1] - G[base + s1 + 1, j, 1]
    d10 = G[base + s0, j, 1] - G[base + s0 + s1, j, 1]
    d11 = G[base + s0 + 1, j, 1] - G[base + s0 + s1 + 1, j, 1]
    e1 = (d00 * g0 + d10 * f0) * g2 + (d01 * g0 + d11 * f0) * f2
    # axis 2: pairs (i, j, 0) - (i, j, 1), bilinear over axes 0, 1
    d00 = G[base, j, 2] - G[base + 1, j, 2]
    d01 = G[base + s1, j, 2] - G[base + s1 + 1, j, 2]
    d10 = G[base + s0, j, 2] - G[base + s0 + 1, j, 2]
    d11 = G[base + s0 + s1, j, 2] - G[base + s0 + s1 + 1, j, 2]
    e2 = (d00 * g0 + d10 * f0) * g1 + (d01 * g0 + d11 * f0) * f1
    return e0, e1, e2


@njit(cache=True, inline="always")
def curvature_terms(D, base, s0, s1, j, f0, f1, f2, g0, g1, g2):
    """E_0, E_1, E_2 of joint j from the stored edge differences D, exact."""
    e0 = (D[base, j, 0] * g1 + D[base + s1, j, 0] * f1) * g2 + (D[base + 1, j, 0] * g1
                                                               + D[base + s1 + 1, j, 0] * f1) * f2
    e1 = (D[base, j, 1] * g0 + D[base + s0, j, 1] * f0) * g2 + (D[base + 1, j, 1] * g0
                                                               + D[base + s0 + 1, j, 1] * f0) * f2
    e2 = (D[base, j, 2] * g0 + D[base + s0, j, 2] * f0) * g1 + (D[base + s1, j, 2] * g0
                                                               + D[base + s0 + s1, j, 2] * f0) * f1
    return e0, e1, e2


@njit(cache=True, inline="always")
def cell_of(v, q0, q1, q2):
    """The cell's lowest vertex, the strides and the fractions of clamped position codes q."""
    n0, n1, n2 = v.shape[0], v.shape[1], v.shape[2]
    X, F = v.X, v.F
    i0, f0 = cell_fraction(q0, n0, X, F)
    i1, f1 = cell_fraction(q1, n1, X, F)
    i2, f2 = cell_fraction(q2, n2, X, F)
    one = np.int64(1) << F
    s1 = n2 + 1
    s0 = (n1 + 1) * s1
    return i0 * s0 + i1 * s1 + i2, s0, s1, f0, f1, f2, one - f0, one - f1, one - f2


@njit(cache=True, inline="always")
def joint_unsaturated(v, base, s0, s1, j, f0, f1, f2, g0, g1, g2):
    """Joint code j of the cell before the saturation (trilinear: always in range; blend, curvature: may leave it)."""
    F = v.F
    c = trilinear_sum(v.theta, base, s0, s1, j, f0, f1, f2, g0, g1, g2)
    if v.mode == 0:
        return (c + (np.int64(1) << (3 * F - 1))) >> (3 * F)
    s = v.gshift[j]
    sr = max(s, 0)
    sl = max(-s, 0)
    K = 4 * F + 1 + sr
    if v.mode == 1:
        e0, e1, e2 = blend_terms(v.G, base, s0, s1, j, f0, f1, f2, g0, g1, g2)
    else:
        e0, e1, e2 = curvature_terms(v.G, base, s0, s1, j, f0, f1, f2, g0, g1, g2)
    corr = (f0 * g0) * e0 + (f1 * g1) * e1 + (f2 * g2) * e2     # f_a g_a E_a summed (units 2^-4F gradient codes)
    tot = (c << (F + 1 + sr)) + (corr << sl)
    return (tot + (np.int64(1) << (K - 1))) >> K


@njit(cache=True, inline="always")
def vertex_codes(v, q0, q1, q2):
    """The three joint codes of clamped position codes q and the saturation flag (kind of ``v``)."""
    base, s0, s1, f0, f1, f2, g0, g1, g2 = cell_of(v, q0, q1, q2)
    out0 = np.int64(0)
    out1 = np.int64(0)
    out2 = np.int64(0)
    sat = False
    for j in range(3):
        t = joint_unsaturated(v, base, s0, s1, j, f0, f1, f2, g0, g1, g2)
        if t < 0:
            t = np.int64(0)
            sat = True
        elif t > v.tmax[j]:
            t = v.tmax[j]
            sat = True
        if j == 0:
            out0 = t
        elif j == 1:
            out1 = t
        else:
            out2 = t
    return out0, out1, out2, sat


@njit(cache=True, inline="always")
def clamped_cell(v, x0, x1, x2):
    """:func:`cell_of` of the raw codes clamped into the cube (the clamp flags dropped)."""
    q0, _ = clamp(x0, v.X)
    q1, _ = clamp(x1, v.X)
    q2, _ = clamp(x2, v.X)
    return cell_of(v, q0, q1, q2)


@njit(cache=True, parallel=True)
def correction_terms_raw(v, xq, out):
    """E_a of every joint row of raw codes xq (M,3) int64 (out (M,3,3): [m, j, a]; zeros for trilinear)."""
    for m in prange(xq.shape[0]):
        base, s0, s1, f0, f1, f2, g0, g1, g2 = clamped_cell(v, xq[m, 0], xq[m, 1], xq[m, 2])
        for j in range(3):
            e0 = e1 = e2 = np.int64(0)
            if v.mode == 1:
                e0, e1, e2 = blend_terms(v.G, base, s0, s1, j, f0, f1, f2, g0, g1, g2)
            elif v.mode == 2:
                e0, e1, e2 = curvature_terms(v.G, base, s0, s1, j, f0, f1, f2, g0, g1, g2)
            out[m, j, 0] = e0
            out[m, j, 1] = e1
            out[m, j, 2] = e2


@njit(cache=True, parallel=True)
def unsaturated_raw(v, xq, out):
    """Joint codes of raw codes xq (M,3) int64 before the saturation (out (M,3)): below 0 or above tmax saturates."""
    for m in prange(xq.shape[0]):
        base, s0, s1, f0, f1, f2, g0, g1, g2 = clamped_cell(v, xq[m, 0], xq[m, 1], xq[m, 2])
        for j in range(3):
            out[m, j] = joint_unsaturated(v, base, s0, s1, j, f0, f1, f2, g0, g1, g2)


@njit(cache=True, parallel=True)
def lookup_raw(v, xq, out, status):
    """Integer lookup of raw codes xq (M,3) int64: joint codes and status (bit 0 clamped, bit 1 saturated)."""
    for m in prange(xq.shape[0]):
        q0, c0 = clamp(xq[m, 0], v.X)
        q1, c1 = clamp(xq[m, 1], v.X)
        q2, c2 = clamp(xq[m, 2], v.X)
        t0, t1, t2, sat = vertex_codes(v, q0, q1, q2)
        out[m, 0] = t0
        out[m, 1] = t1
        out[m, 2] = t2
        status[m] = (1 if (c0 or c1 or c2) else 0) | (2 if sat else 0)


@njit(cache=True, parallel=True)
def eval_fixed(v, x, true_th, geom, cart_err, joint_err):
    """Fused integer lookup + FK: Cartesian (m) and joint (rad) error per point."""
    hi = float(v.X)
    for m in prange(x.shape[0]):
        q0, _ = position_code(x[m, 0], v.pos_offset[0], v.pos_scale, hi)
        q1, _ = position_code(x[m, 1], v.pos_offset[1], v.pos_scale, hi)
        q2, _ = position_code(x[m, 2], v.pos_offset[2], v.pos_scale, hi)
        a, b, c, _ = vertex_codes(v, q0, q1, q2)
        t0 = v.th_offset[0] + v.th_scale[0] * a
        t1 = v.th_offset[1] + v.th_scale[1] * b
        t2 = v.th_offset[2] + v.th_scale[2] * c
        cart_err[m], joint_err[m] = point_errors(geom, x[m, 0], x[m, 1], x[m, 2], t0, t1, t2,
                                                 true_th[m, 0], true_th[m, 1], true_th[m, 2])


@njit(cache=True, inline="always")
def float_vertex(theta, G, mode, shape, origin, h, x0, x1, x2):
    """The unquantised vertex interpolation at x (m), rad: trilinear (mode 0); plus the blend of the vertex
    models' linear terms, halved (mode 1, G the gradients, rad/m); or the same from the edge differences
    (mode 2, G holds D in rad): 1/2 sum_a t_a (1 - t_a) bilinear_{b,c}(D_a)."""
    n1, n2 = shape[1], shape[2]
    t = np.empty(3)
    idx = np.empty(3, np.int64)
    xs = (x0, x1, x2)
    for a in range(3):
        u = (xs[a] - origin[a]) / h[a]
        i = int(math.floor(u))
        i = min(max(i, 0), shape[a] - 1)
        idx[a] = i
        t[a] = min(max(u - i, 0.0), 1.0)
    s1 = n2 + 1
    s0 = (n1 + 1) * s1
    base = idx[0] * s0 + idx[1] * s1 + idx[2]
    res = np.zeros(3)
    for c in range(8):
        b0, b1, b2 = (c >> 2) & 1, (c >> 1) & 1, c & 1
        w = ((t[0] if b0 else 1 - t[0]) * (t[1] if b1 else 1 - t[1]) * (t[2] if b2 else 1 - t[2]))
        vv = base + b0 * s0 + b1 * s1 + b2
        for j in range(3):
            val = theta[vv, j]
            if mode == 1:
                val += 0.5 * (G[vv, j, 0] * (t[0] - b0) * h[0] + G[vv, j, 1] * (t[1] - b1) * h[1]
                              + G[vv, j, 2] * (t[2] - b2) * h[2])
            res[j] += w * val
    if mode == 2:
        for c in range(4):
            p, q = (c >> 1) & 1, c & 1
            for j in range(3):
                # axis 0: the edge from (0, p, q); weights along axes 1, 2
                res[j] += 0.5 * t[0] * (1 - t[0]) * (t[1] if p else 1 - t[1]) * (t[2] if q else 1 - t[2]) \
                    * G[base + p * s1 + q, j, 0]
                res[j] += 0.5 * t[1] * (1 - t[1]) * (t[0] if p else 1 - t[0]) * (t[2] if q else 1 - t[2]) \
                    * G[base + p * s0 + q, j, 1]
                res[j] += 0.5 * t[2] * (1 - t[2]) * (t[0] if p else 1 - t[0]) * (t[1] if q else 1 - t[1]) \
                    * G[base + p * s0 + q * s1, j, 2]
    return res[0], res[1], res[2]


@njit(cache=True, parallel=True)
def eval_float(theta, G, mode, shape, origin, h, x, true_th, geom, cart_err, joint_err):
    """The unquantised kind's errors (its e^LA counterpart) per point."""
    for m in prange(x.shape[0]):
        t0, t1, t2 = float_vertex(theta, G, mode, shape, origin, h, x[m, 0], x[m, 1], x[m, 2])
        cart_err[m], joint_err[m] = point_errors(geom, x[m, 0], x[m, 1], x[m, 2], t0, t1, t2,
                                                 true_th[m, 0], true_th[m, 1], true_th[m, 2])


@njit(cache=True, parallel=True)
def lookup_float(theta, G, mode, shape, origin, h, x, out):
    for m in prange(x.shape[0]):
        out[m, 0], out[m, 1], out[m, 2] = float_vertex(theta, G, mode, shape, origin, h, x[m, 0], x[m, 1], x[m, 2])
