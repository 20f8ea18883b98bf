"""Numba twin of :mod:`firmware_model.controller`'s reference (private: no validation here).

The same statements as the reference and the generated C, on int64 scalars:
unsigned 32-bit words are held in int64 (never negative), uint64 values of
64-bit rows in np.uint64.  ``P`` is the parameter vector built by
:func:`firmware_model.controller.kernel_params` (indices below).
"""
from __future__ import annotations

import numpy as np
from numba import njit

# indices into the parameter vector P
LAYOUT, WBITS, N0, N1, N2, RW, XMAX, BPN, GRID = 0, 1, 2, 3, 4, 5, 6, 7, 8
R_KIND = 9          # 9, 10, 11: widths of w, theta, A
PER_KIND = 12       # 12, 13, 14: fields per word (words layout)
PREFIX = 15         # 15..29: bit offset of field k in a neuron (bitpacked)
ROW = 30            # 30 + 5 i + (0 shift, 1 bits, 2 half_bias, 3 bias_q, 4 unused)
TMAX = 45
NNEUR = 46
NPARAM = 47

BITPACKED, WORDS, NATIVE = 0, 1, 2


@njit(cache=True, inline="always")
def get_bits(img, bit, r, W):
    """r-bit field starting at bit ``bit`` of the bit stream of W-bit words ``img``."""
    idx = bit // W
    off = bit % W
    v = img[idx] >> off
    got = W - off
    while got < r:
        idx += 1
        v |= (img[idx] << got) & 0xFFFFFFFF
        got += W
    return v & ((np.int64(1) << r) - 1)


@njit(cache=True, inline="always")
def get_field(P, img, kind, j, c, k):
    """Field j of array ``kind`` (0 w, 1 theta, 2 A) = field k of neuron c, as a bit pattern."""
    lay = P[LAYOUT]
    r = P[R_KIND + kind]
    if lay == BITPACKED:
        return get_bits(img, c * P[BPN] + P[PREFIX + k], r, P[WBITS])
    if lay == WORDS:
        per = P[PER_KIND + kind]
        return (img[j // per] >> ((j % per) * r)) & ((np.int64(1) << r) - 1)
    return img[j]


@njit(cache=True, inline="always")
def read_w(P, iw, c, a):
    return get_field(P, iw, 0, 3 * c + a, c, a)


@njit(cache=True, inline="always")
def read_theta(P, it, c, i):
    return get_field(P, it, 1, 3 * c + i, c, 3 + i)


@njit(cache=True, inline="always")
def read_A(P, ia, c, i, j):
    v = get_field(P, ia, 2, 9 * c + 3 * i + j, c, 6 + 3 * i + j)
    if P[LAYOUT] == NATIVE:
        return v
    s = np.int64(1) << (P[R_KIND + 2] - 1)
    return (v ^ s) - s


@njit(cache=True, inline="always")
def axis_code(P, iw, a, k):
    if a == 0:
        return read_w(P, iw, k * P[N1] * P[N2], 0)
    if a == 1:
        return read_w(P, iw, k * P[N2], 1)
    return read_w(P, iw, k, 2)


@njit(cache=True)
def axis_winner(P, iw, a, q):
    n = P[N0 + a]
    k = (q * n) >> P[RW]
    q2 = 2 * q
    wk = axis_code(P, iw, a, k)
    while k > 0:
        wn = axis_code(P, iw, a, k - 1)
        if not q2 <= wn + wk:
            break
        k -= 1
        wk = wn
    while k < n - 1:
        wn = axis_code(P, iw, a, k + 1)
        if not q2 > wn + wk:
            break
        k += 1
        wk = wn
    return k, wk


@njit(cache=True)
def exact_winner(P, iw, q0, q1, q2):
    best = 0
    bd = np.uint64(0)
    for c in range(P[NNEUR]):
        e0 = q0 - read_w(P, iw, c, 0)
        e1 = q1 - read_w(P, iw, c, 1)
        e2 = q2 - read_w(P, iw, c, 2)
        dist = np.uint64(e0 * e0) + np.uint64(e1 * e1) + np.uint64(e2 * e2)
        if c == 0 or dist < bd:
            bd = dist
            best = c
    return best


@njit(cache=True)
def joint(P, it, ia, c, i, d0, d1, d2):
    """Joint code of row i and its saturation flag."""
    acc = read_A(P, ia, c, i, 0) * d0 + read_A(P, ia, c, i, 1) * d1 + read_A(P, ia, c, i, 2) * d2
    s = P[ROW + 5 * i]
    if s > 0:
        u = np.uint64(acc) + np.uint64(P[ROW + 5 * i + 2])
        delta = np.int64(u >> np.uint64(s)) - P[ROW + 5 * i + 3]
    elif s == 0:
        delta = acc
    else:
        delta = acc * (np.int64(1) << (-s))
    t = read_theta(P, it, c, i) + delta
    if t < 0 or t > P[TMAX]:                 # C: (uintN_t)t > TMAX
        return (np.int64(0) if t < 0 else P[TMAX]), 2
    return t, 0


@njit(cache=True)
def lookup_batch(P, iw, it, ia, x, out, status):
    """Controller lookup of raw int32 inputs ``x`` (M, 3) int64; codes to ``out``, status per row."""
    xmax = P[XMAX]
    for m in range(x.shape[0]):
        st = 0
        q = np.zeros(3, dtype=np.int64)
        for a in range(3):
            q[a] = x[m, a] & 0xFFFFFFFF      # C: (uint32_t)x_raw[a]
        if (q[0] | q[1] | q[2]) > xmax:      # X = 2^r_w - 1
            st = 1
            for a in range(3):
                v = x[m, a]
                q[a] = 0 if v < 0 else (xmax if v > xmax else v)
        if P[GRID] == 1:
            i, w0 = axis_winner(P, iw, 0, q[0])
            j, w1 = axis_winner(P, iw, 1, q[1])
            k, w2 = axis_winner(P, iw, 2, q[2])
            c = (i * P[N1] + j) * P[N2] + k
        else:
            c = exact_winner(P, iw, q[0], q[1], q[2])
            w0 = read_w(P, iw, c, 0)
            w1 = read_w(P, iw, c, 1)
            w2 = read_w(P, iw, c, 2)
        d0 = q[0] - w0
        d1 = q[1] - w1
        d2 = q[2] - w2
        for i in range(3):
            t, f = joint(P, it, ia, c, i, d0, d1, d2)
            out[m, i] = t
            st |= f
        status[m] = st
