"""Exact accelerated winner search (2.1) over off-grid prototypes (private numba kernels).

Bucket grid
-----------
Space is cut into B0 x B1 x B2 axis-aligned buckets of edge S starting at o:
a point p belongs to bucket b_a = clamp(floor((p_a - o_a) / S), 0, B_a - 1).
For integer position codes o = 0 and S = 2**shift, so b_a = code >> shift.
Bucket members are kept in doubly linked lists (``head``, ``nxt``, ``prv``,
``bof`` = bucket of each neuron), so a learning step can move a neuron to
another bucket in O(1).

Ring-by-ring search (exact)
---------------------------
Starting at the query's bucket q, visit the buckets at Chebyshev bucket
distance r = 0, 1, 2, ... (the shell of the (2r+1)^3 box, clipped to the grid),
keeping the nearest prototype by squared Euclidean distance with ties to the
lowest flat index.  After ring r every unvisited prototype lies outside the box
on some axis a, hence farther than

    gap = min over axes/sides that still have buckets beyond the box of
          (x_a - lower edge of the box)            [int codes: + 1]
          (upper edge of the box - x_a)

(clamping only moves prototypes into the extreme buckets, whose extent is
one-sided, so the bound stays valid).  Integer searches also skip a bucket
whose code box is strictly farther (squared) than the best so far (prototype
and query codes always lie inside the code range, so the boxes are exact).
The search stops when gap^2 > best d^2:
then no unvisited prototype can be nearer *or tie*, so the winner is exactly
the brute-force winner, ties to the lowest index.  Lookups of a fixed table use a static
CSR layout (:func:`build_csr`: members of a bucket contiguous) with the same
search.  Integer coordinates are
compared in int64 (as the core's brute force); float coordinates in float64
with the bound shrunk by a relative 1e-12 so rounding cannot end a search early.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fixedpoint_som.lookup._kernels import clamp_code, linear_float, output_codes, point_errors, position_code


# -- bucket maintenance ------------------------------------------------------------------

@njit(cache=True, inline="always")
def bucket_int(x0, x1, x2, shift, B0, B1, B2):
    b0 = x0 >> shift
    b1 = x1 >> shift
    b2 = x2 >> shift
    b0 = 0 if b0 < 0 else (B0 - 1 if b0 > B0 - 1 else b0)
    b1 = 0 if b1 < 0 else (B1 - 1 if b1 > B1 - 1 else b1)
    b2 = 0 if b2 < 0 else (B2 - 1 if b2 > B2 - 1 else b2)
    return (b0 * B1 + b1) * B2 + b2


@njit(cache=True, inline="always")
def _bidx(v, o, invS, B):
    b = int(math.floor((v - o) * invS))
    if b < 0:
        return 0
    if b > B - 1:
        return B - 1
    return b


@njit(cache=True, inline="always")
def bucket_float(x0, x1, x2, o, invS, B0, B1, B2):
    return (_bidx(x0, o[0], invS, B0) * B1 + _bidx(x1, o[1], invS, B1)) * B2 + _bidx(x2, o[2], invS, B2)


@njit(cache=True, inline="always")
def bucket_insert(k, b, head, nxt, prv, bof):
    h = head[b]
    nxt[k] = h
    prv[k] = -1
    if h >= 0:
        prv[h] = k
    head[b] = k
    bof[k] = b


@njit(cache=True, inline="always")
def bucket_remove(k, head, nxt, prv, bof):
    b = bof[k]
    p = prv[k]
    n = nxt[k]
    if p >= 0:
        nxt[p] = n
    else:
        head[b] = n
    if n >= 0:
        prv[n] = p


@njit(cache=True)
def build_int(w, shift, B0, B1, B2, head, nxt, prv, bof):
    """Fill the linked lists for integer prototypes ``w`` (N, 3)."""
    head[:] = -1
    for k in range(w.shape[0] - 1, -1, -1):
        b = bucket_int(np.int64(w[k, 0]), np.int64(w[k, 1]), np.int64(w[k, 2]), shift, B0, B1, B2)
        bucket_insert(k, b, head, nxt, prv, bof)


@njit(cache=True)
def build_float(w, o, invS, B0, B1, B2, head, nxt, prv, bof):
    """Fill the linked lists for float prototypes ``w`` (N, 3)."""
    head[:] = -1
    for k in range(w.shape[0] - 1, -1, -1):
        b = bucket_float(w[k, 0], w[k, 1], w[k, 2], o, invS, B0, B1, B2)
        bucket_insert(k, b, head, nxt, prv, bof)


# -- the search -------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _clampb(b, B):
    if b < 0:
        return 0
    if b > B - 1:
        return B - 1
    return b


@njit(cache=True, inline="always")
def _box_gap2(x, b, S):
    """Squared distance along one axis from int code x to the codes [b S, (b + 1) S - 1] of bucket b."""
    lo = b * S
    hi = lo + S - 1
    if x < lo:
        g = lo - x
    elif x > hi:
        g = x - hi
    else:
        return np.int64(0)
    return g * g


@njit(cache=True)
def winner_int(x0, x1, x2, w, head, nxt, shift, B0, B1, B2):
    """Exact nearest prototype (int64 squared distance, ties to the lowest index)."""
    q0 = _clampb(x0 >> shift, B0)
    q1 = _clampb(x1 >> shift, B1)
    q2 = _clampb(x2 >> shift, B2)
    S = np.int64(1) << shift
    best = -1
    bd = np.int64(0)
    r = 0
    while True:
        lo0 = max(q0 - r, 0)
        hi0 = min(q0 + r, B0 - 1)
        lo1 = max(q1 - r, 0)
        hi1 = min(q1 + r, B1 - 1)
        lo2 = max(q2 - r, 0)
        hi2 = min(q2 + r, B2 - 1)
        for b0 in range(lo0, hi0 + 1):
            e0 = abs(b0 - q0) == r
            for b1 in range(lo1, hi1 + 1):
                e1 = e0 or abs(b1 - q1) == r
                for b2 in range(lo2, hi2 + 1):
                    if not (e1 or abs(b2 - q2) == r):
                        continue
                    if best >= 0 and _box_gap2(x0, b0, S) + _box_gap2(x1, b1, S) + _box_gap2(x2, b2, S) > bd:
                        continue        # every member is strictly farther than the best so far
                    k = head[(b0 * B1 + b1) * B2 + b2]
                    while k >= 0:
                        d0 = x0 - np.int64(w[k, 0])
                        d1 = x1 - np.int64(w[k, 1])
                        d2 = x2 - np.int64(w[k, 2])
                        d = d0 * d0 + d1 * d1 + d2 * d2
                        if best < 0 or d < bd or (d == bd and k < best):
                            bd = d
                            best = k
                        k = nxt[k]
        gap = np.int64(-1)
        if q0 - r > 0:
            g = x0 - (q0 - r) * S + 1
            gap = g if (gap < 0 or g < gap) else gap
        if q0 + r < B0 - 1:
            g = (q0 + r + 1) * S - x0
            gap = g if (gap < 0 or g < gap) else gap
        if q1 - r > 0:
            g = x1 - (q1 - r) * S + 1
            gap = g if (gap < 0 or g < gap) else gap
        if q1 + r < B1 - 1:
            g = (q1 + r + 1) * S - x1
            gap = g if (gap < 0 or g < gap) else gap
        if q2 - r > 0:
            g = x2 - (q2 - r) * S + 1
            gap = g if (gap < 0 or g < gap) else gap
        if q2 + r < B2 - 1:
            g = (q2 + r + 1) * S - x2
            gap = g if (gap < 0 or g < gap) else gap
        if gap < 0:
            return best          # every bucket visited
        if gap < 1:
            gap = np.int64(1)
        if best >= 0 and gap * gap > bd:
            return best
        r += 1


@njit(cache=True)
def build_csr(w, shift, B0, B1, B2, start, order, ws):
    """Static layout for lookups: prototypes sorted by bucket (stable, so by index within a bucket).

    ``start`` (B0 B1 B2 + 1) bucket offsets, ``order`` the original indices, ``ws`` (N, 3) int64
    their codes in that order: a bucket's members are contiguous in memory.
    """
    nb = B0 * B1 * B2
    N = w.shape[0]
    bk = np.empty(N, np.int64)
    start[:] = 0
    for k in range(N):
        b = bucket_int(np.int64(w[k, 0]), np.int64(w[k, 1]), np.int64(w[k, 2]), shift, B0, B1, B2)
        bk[k] = b
        start[b + 1] += 1
    for b in range(nb):
        start[b + 1] += start[b]
    fill = start[:nb].copy()
    for k in range(N):
        p = fill[bk[k]]
        order[p] = k
        ws[p, 0] = w[k, 0]
        ws[p, 1] = w[k, 1]
        ws[p, 2] = w[k, 2]
        fill[bk[k]] = p + 1


@njit(cache=True)
def winner_csr(x0, x1, x2, ws, order, start, shift, B0, B1, B2):
    """:func:`winner_int` on the static CSR layout of :func:`build_csr` (same winner)."""
    q0 = _clampb(x0 >> shift, B0)
    q1 = _clampb(x1 >> shift, B1)
    q2 = _clampb(x2 >> shift, B2)
    S = np.int64(1) << shift
    best = -1
    bd = np.int64(0)
    r = 0
    while True:
        lo0 = max(q0 - r, 0)
        hi0 = min(q0 + r, B0 - 1)
        lo1 = max(q1 - r, 0)
        hi1 = min(q1 + r, B1 - 1)
        lo2 = max(q2 - r, 0)
        hi2 = min(q2 + r, B2 - 1)
        for b0 in range(lo0, hi0 + 1):
            e0 = abs(b0 - q0) == r
            for b1 in range(lo1, hi1 + 1):
                e1 = e0 or abs(b1 - q1) == r
                base = (b0 * B1 + b1) * B2
                for b2 in range(lo2, hi2 + 1):
                    if not (e1 or abs(b2 - q2) == r):
                        continue
                    if best >= 0 and _box_gap2(x0, b0, S) + _box_gap2(x1, b1, S) + _box_gap2(x2, b2, S) > bd:
                        continue        # every member is strictly farther than the best so far
                    for p in range(start[base + b2], start[base + b2 + 1]):
                        d0 = x0 - ws[p, 0]
                        d1 = x1 - ws[p, 1]
                        d2 = x2 - ws[p, 2]
                        d = d0 * d0 + d1 * d1 + d2 * d2
                        if best < 0 or d < bd or (d == bd and order[p] < best):
                            bd = d
                            best = order[p]
        gap = np.int64(-1)
        if q0 - r > 0:
            g = x0 - (q0 - r) * S + 1
            gap = g if (gap < 0 or g < gap) else gap
        if q0 + r < B0 - 1:
            g = (q0 + r + 1) * S - x0
            gap = g if (gap < 0 or g < gap) else gap
        if q1 - r > 0:
            g = x1 - (q1 - r) * S + 1
            gap = g if (gap < 0 or g < gap) else gap
        if q1 + r < B1 - 1:
            g = (q1 + r + 1) * S - x1
            gap = g if (gap < 0 or g < gap) else gap
        if q2 - r > 0:
            g = x2 - (q2 - r) * S + 1
            gap = g if (gap < 0 or g < gap) else gap
        if q2 + r < B2 - 1:
            g = (q2 + r + 1) * S - x2
            gap = g if (gap < 0 or g < gap) else gap
        if gap < 0:
            return best
        if best >= 0 and gap * gap > bd:
            return best
        r += 1


@njit(cache=True)
def winner_float(x0, x1, x2, w, head, nxt, o, S, B0, B1, B2):
    """Exact nearest float prototype (float64 squared distance, ties to the lowest index)."""
    invS = 1.0 / S
    q0 = _bidx(x0, o[0], invS, B0)
    q1 = _bidx(x1, o[1], invS, B1)
    q2 = _bidx(x2, o[2], invS, B2)
    best = -1
    bd = 0.0
    r = 0
    while True:
        lo0 = max(q0 - r, 0)
        hi0 = min(q0 + r, B0 - 1)
        lo1 = max(q1 - r, 0)
        hi1 = min(q1 + r, B1 - 1)
        lo2 = max(q2 - r, 0)
        hi2 = min(q2 + r, B2 - 1)
        for b0 in range(lo0, hi0 + 1):
            e0 = abs(b0 - q0) == r
            for b1 in range(lo1, hi1 + 1):
                e1 = e0 or abs(b1 - q1) == r
                for b2 in range(lo2, hi2 + 1):
                    if not (e1 or abs(b2 - q2) == r):
                        continue
                    k = head[(b0 * B1 + b1) * B2 + b2]
                    while k >= 0:
                        d0 = x0 - w[k, 0]
                        d1 = x1 - w[k, 1]
                        d2 = x2 - w[k, 2]
                        d = d0 * d0 + d1 * d1 + d2 * d2
                        if best < 0 or d < bd or (d == bd and k < best):
                            bd = d
                            best = k
                        k = nxt[k]
        gap = math.inf
        if q0 - r > 0:
            gap = min(gap, x0 - (o[0] + (q0 - r) * S))
        if q0 + r < B0 - 1:
            gap = min(gap, o[0] + (q0 + r + 1) * S - x0)
        if q1 - r > 0:
            gap = min(gap, x1 - (o[1] + (q1 - r) * S))
        if q1 + r < B1 - 1:
            gap = min(gap, o[1] + (q1 + r + 1) * S - x1)
        if q2 - r > 0:
            gap = min(gap, x2 - (o[2] + (q2 - r) * S))
        if q2 + r < B2 - 1:
            gap = min(gap, o[2] + (q2 + r + 1) * S - x2)
        if gap == math.inf:
            return best
        gap = max(gap, 0.0) * (1.0 - 1e-12)
        if best >= 0 and gap * gap > bd:
            return best
        r += 1


@njit(cache=True, inline="always")
def brute_float(x0, x1, x2, w):
    best = 0
    bd = -1.0
    for k in range(w.shape[0]):
        d0 = x0 - w[k, 0]
        d1 = x1 - w[k, 1]
        d2 = x2 - w[k, 2]
        d = d0 * d0 + d1 * d1 + d2 * d2
        if bd < 0 or d < bd:
            bd = d
            best = k
    return best


# -- batch kernels (each query independent: thread-count invariant) -------------------------------

@njit(cache=True, parallel=True)
def winners_int(xq, w, head, nxt, shift, B0, B1, B2, out):
    for m in prange(xq.shape[0]):
        out[m] = winner_int(xq[m, 0], xq[m, 1], xq[m, 2], w, head, nxt, shift, B0, B1, B2)


@njit(cache=True, parallel=True)
def winners_csr(xq, ws, order, start, shift, B0, B1, B2, out):
    for m in prange(xq.shape[0]):
        out[m] = winner_csr(xq[m, 0], xq[m, 1], xq[m, 2], ws, order, start, shift, B0, B1, B2)


@njit(cache=True, parallel=True)
def winners_float(x, w, head, nxt, o, S, B0, B1, B2, out):
    for m in prange(x.shape[0]):
        out[m] = winner_float(x[m, 0], x[m, 1], x[m, 2], w, head, nxt, o, S, B0, B1, B2)


@njit(cache=True, parallel=True)
def lookup_raw_exact(xq, w, ws, order, start, shift, B0, B1, B2, rec, shifts, tmax, rw, out, status):
    """The core's integer lookup (see :mod:`._lookup_kernels`) with the exact bucket winner."""
    hi = (np.int64(1) << rw) - 1
    for m in prange(xq.shape[0]):
        x0, c0 = clamp_code(xq[m, 0], hi)
        x1, c1 = clamp_code(xq[m, 1], hi)
        x2, c2 = clamp_code(xq[m, 2], hi)
        c = winner_csr(x0, x1, x2, ws, order, start, shift, B0, B1, B2)
        t0, t1, t2, sat = output_codes(x0 - np.int64(w[c, 0]), x1 - np.int64(w[c, 1]), x2 - np.int64(w[c, 2]),
                                       rec, c, shifts, tmax)
        out[m, 0] = t0
        out[m, 1] = t1
        out[m, 2] = t2
        status[m] = (1 if (c0 or c1 or c2) else 0) | (2 if sat else 0)


@njit(cache=True, parallel=True)
def eval_fixed_exact(x, true_th, geom, offs, scale, rw, w, ws, order, start, shift, B0, B1, B2, rec, shifts,
                     tmax, th_off, th_scale, cart_err, joint_err):
    """The core's ``eval_fixed`` with the exact bucket winner."""
    hi = float((np.int64(1) << rw) - 1)
    for m in prange(x.shape[0]):
        x0, _ = position_code(x[m, 0], offs[0], scale, hi)
        x1, _ = position_code(x[m, 1], offs[1], scale, hi)
        x2, _ = position_code(x[m, 2], offs[2], scale, hi)
        c = winner_csr(x0, x1, x2, ws, order, start, shift, B0, B1, B2)
        q0, q1, q2, _ = output_codes(x0 - np.int64(w[c, 0]), x1 - np.int64(w[c, 1]), x2 - np.int64(w[c, 2]),
                                     rec, c, shifts, tmax)
        t0 = th_off[0] + th_scale[0] * q0
        t1 = th_off[1] + th_scale[1] * q1
        t2 = th_off[2] + th_scale[2] * q2
        cart_err[m], joint_err[m] = point_errors(geom, x[m, 0], x[m, 1], x[m, 2], t0, t1, t2,
                                                 true_th[m, 0], true_th[m, 1], true_th[m, 2])


@njit(cache=True, parallel=True)
def eval_float_exact(x, true_th, geom, w, head, nxt, o, S, B0, B1, B2, th, A, cart_err, joint_err):
    """Unquantised lookup (4.1) of off-grid float prototypes: Cartesian (m) and joint (rad) errors."""
    for m in prange(x.shape[0]):
        c = winner_float(x[m, 0], x[m, 1], x[m, 2], w, head, nxt, o, S, B0, B1, B2)
        t0, t1, t2 = linear_float(c, x[m, 0], x[m, 1], x[m, 2], w, th, A)
        cart_err[m], joint_err[m] = point_errors(geom, x[m, 0], x[m, 1], x[m, 2], t0, t1, t2,
                                                 true_th[m, 0], true_th[m, 1], true_th[m, 2])


@njit(cache=True, parallel=True)
def two_nearest_float(x, w, out1, out2):
    """Brute-force best and second-best prototype (ties to the lowest index) -- topographic error."""
    for m in prange(x.shape[0]):
        b1 = -1
        b2 = -1
        d1 = 0.0
        d2 = 0.0
        for k in range(w.shape[0]):
            d = 0.0
            for a in range(w.shape[1]):
                t = x[m, a] - w[k, a]
                d += t * t
            if b1 < 0 or d < d1:
                b2 = b1
                d2 = d1
                b1 = k
                d1 = d
            elif b2 < 0 or d < d2:
                b2 = k
                d2 = d
        out1[m] = b1
        out2[m] = b2
