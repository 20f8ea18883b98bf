"""Numba kernels of the table lookup (private: the public API is :mod:`fixedpoint_som.lookup`).

The integer lookup (one query), exactly as the firmware runs it
----------------------------------------------------------------
Inputs: position codes ``xq[0..2]`` (unsigned r_w-bit, or any int64 that is
first clamped to [0, 2**r_w - 1]; status bit 0 set when clamped).  Outputs: k joint codes
(k = the view's ``tmax.shape[0]``: the paper's 3, or a redundant arm's k > 3); every kernel
loops over the k joints, joint i reading entry i (Theta) and entries k + 3i .. k + 3i + 2 (A row i)
of the neuron's record (:func:`fixedpoint_som.table.table_records`).

1. Winner c (2.1).  ``grid`` (prototypes on a product lattice): per axis a,
   the nearest axis code W_a[k], ties to the lower index, by a bucket table
   (:func:`bucket_axis_winner`, the fast path; :func:`winner_grid`), or, when an
   axis would need more than MAX_BUCKETS buckets, by the walk
   :func:`nearest_on_axis` from the cell of x (any start gives the same result;
   the same text walks the float lattice of e^LA): on a product lattice this is
   exactly argmin_k |x - w_k| with ties to the lowest flat index.  ``brute``
   (:func:`brute_winner`): every prototype, squared Euclidean distance in int64
   (exact 128-bit sums for r_w > 30), ties to the lowest index.
2. d_j = xq_j - wq_cj                                  (int64, j = 0, 1, 2)
3. acc_i = sum_j Aq_cij * d_j                          (int64, i = 0 .. k-1)
4. delta_i = floor((acc_i + 2**(s_i - 1)) / 2**s_i)    if s_i > 0   (round half up)
           = acc_i                                     if s_i = 0
           = acc_i * 2**(-s_i)                         if s_i < 0
5. t_i = thq_ci + delta_i, saturated to [0, tmax_i]; status bit 1 if saturated.

Worst-case bounds of steps 2-5 are computed in :mod:`fixedpoint_som.table`
(``accumulator_bits``); a table whose bound exceeds int64 is refused there,
so none of these int64 operations can overflow.

Every driver takes the table as one argument, its kernel view ``v``
(:class:`fixedpoint_som.table.FixedView`, cached on the table;
:class:`fixedpoint_som.table.FloatView` for the float table).
"""
from __future__ import annotations

import math
import types as pytypes

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from fixedpoint_som.formats import position_code  # noqa: F401  (nearest code, ties up, saturated: one text)
from fixedpoint_som.robot import fk_scalar, fk_vec
from fixedpoint_som.lookup._prefetch import prefetch_row

def _nearer_hi(q, lo, hi):
    """True when q is strictly nearer hi than lo (lo < hi): 2q > lo + hi for integer codes, else by |.|."""


def _nearer_lo(q, lo, hi):
    """True when q is no farther from lo than from hi (lo < hi): 2q <= lo + hi for integer codes, else by |.|."""


@overload(_nearer_hi, inline="always")
def _nearer_hi_pick(q, lo, hi):
    if isinstance(q, types.Integer):
        return lambda q, lo, hi: q + q > np.int64(lo) + np.int64(hi)
    return lambda q, lo, hi: abs(q - hi) < abs(q - lo)


@overload(_nearer_lo, inline="always")
def _nearer_lo_pick(q, lo, hi):
    if isinstance(q, types.Integer):
        return lambda q, lo, hi: q + q <= np.int64(lo) + np.int64(hi)
    return lambda q, lo, hi: abs(q - lo) <= abs(q - hi)


@njit(cache=True, inline="always")
def nearest_on_axis(q, W, start):
    """(2.1) on one axis by a walk: the index of the value in strictly increasing ``W`` nearest to ``q``.

    Ties go to the lower index.  One text for integer codes (int64, exact) and
    float metres (numba compiles it per type).  Walks from any ``start`` (clamped
    to [0, n - 1]): up while q is strictly nearer W[k+1] than W[k], then down while
    q is no farther from W[k-1] than from W[k] (:func:`_nearer_hi`, :func:`_nearer_lo`:
    for integers |q - W[k+1]| < |q - W[k]| is exactly 2q > W[k] + W[k+1], compared so;
    numba picks the comparison from the type of q).  The start only decides how many
    steps are taken, never the result.
    """
    n = W.shape[0]
    k = start
    if k > n - 1:
        k = n - 1
    if k < 0:
        k = 0
    while k < n - 1 and _nearer_hi(q, W[k], W[k + 1]):
        k += 1
    while k > 0 and _nearer_lo(q, W[k - 1], W[k]):
        k -= 1
    return k


@njit(cache=True, inline="always")
def bucket_axis_winner(q, shift, base, thr):
    """(2.1) on one axis by table: the index of the axis code nearest to ``q`` (ties: lower).

    Bucket g = q >> shift holds at most one threshold T_k = floor((W_k + W_{k+1}) / 2) + 1,
    the first code nearer W_{k+1} than W_k; ``base[g]`` counts the thresholds <= g 2^shift
    and ``thr[g]`` is the bucket's threshold (2^62 if none), so the winner, the number of
    thresholds <= q, is base[g] + (q >= thr[g]): the walk's result with no branch.
    ``q`` must be a code in [0, 2^r_w - 1].
    """
    g = _U(q >> shift)
    return base[g] + (np.int64(1) if q >= thr[g] else np.int64(0))


@njit(cache=True, inline="always")
def winner_grid(x0, x1, x2, v):
    """(2.1) on a product lattice: the per-axis winners (i, j, k) of codes x; flat index (i n2 + j) n3 + k.

    By the bucket tables of the view ``v`` (:func:`bucket_axis_winner`), or, when
    the view has none (an axis needing more than MAX_BUCKETS), by the walk
    :func:`nearest_on_axis` from (x recip_a) >> 32, about x n_a / (2^r_w - 1), the
    cell of x on the exact lattice.  Both give the nearest axis code, ties low.
    """
    if v.buckets:
        return (bucket_axis_winner(x0, v.bshift[0], v.base0, v.thr0),
                bucket_axis_winner(x1, v.bshift[1], v.base1, v.thr1),
                bucket_axis_winner(x2, v.bshift[2], v.base2, v.thr2))
    return winner_walk(x0, x1, x2, v.W0, v.W1, v.W2, v.recip)


@njit(cache=True, inline="always")
def winner_walk(x0, x1, x2, W0, W1, W2, recip):
    """(2.1) on a product lattice by the walk: :func:`nearest_on_axis` per axis from (x recip_a) >> 32."""
    return (nearest_on_axis(x0, W0, (x0 * recip[0]) >> 32),
            nearest_on_axis(x1, W1, (x1 * recip[1]) >> 32),
            nearest_on_axis(x2, W2, (x2 * recip[2]) >> 32))


@njit(cache=True, inline="always")
def _sq_wide(d0, d1, d2):
    """Exact d0^2 + d1^2 + d2^2 for |d| < 2^32 as a (high, low) pair of uint64 words."""
    a = np.uint64(abs(d0))
    b = np.uint64(abs(d1))
    c = np.uint64(abs(d2))
    a2 = a * a
    lo = a2 + b * b
    hi = np.uint64(1) if lo < a2 else np.uint64(0)
    lo2 = lo + c * c
    if lo2 < lo:
        hi += np.uint64(1)
    return hi, lo2


@njit(cache=True, inline="always")
def brute_winner(x0, x1, x2, w, wide):
    """(2.1) by brute force: the nearest prototype by squared Euclidean distance, ties to the lowest index.

    Distances are int64 for r_w <= 30 (3 * 2^60 < 2^63); ``wide`` (r_w > 30)
    compares exact 128-bit sums held as two uint64 words.
    """
    best = 0
    if not wide:
        bd = np.int64(-1)
        for k in range(w.shape[0]):
            d0 = x0 - np.int64(w[k, 0])
            d1 = x1 - np.int64(w[k, 1])
            d2 = x2 - np.int64(w[k, 2])
            d = d0 * d0 + d1 * d1 + d2 * d2
            if bd < 0 or d < bd:
                bd = d
                best = k
        return best
    bhi, blo = _sq_wide(x0 - np.int64(w[0, 0]), x1 - np.int64(w[0, 1]), x2 - np.int64(w[0, 2]))
    for k in range(1, w.shape[0]):
        hi, lo = _sq_wide(x0 - np.int64(w[k, 0]), x1 - np.int64(w[k, 1]), x2 - np.int64(w[k, 2]))
        if hi < bhi or (hi == bhi and lo < blo):
            bhi = hi
            blo = lo
            best = k
    return best


@njit(cache=True, inline="always")
def clamp_code(v, hi):
    if v < 0:
        return np.int64(0), True
    if v > hi:
        return hi, True
    return v, False


@njit(cache=True, inline="always")
def linear_int(thc, a0, a1, a2, d0, d1, d2, s, tmax):
    """(4.1) in integers, steps 3-5 for one joint i: the output code, saturated to [0, tmax], and the flag.

    Units: ``thc`` joint code (joint LSB), ``a0..a2`` gain codes (joint LSB per
    position LSB times 2^s), ``d0..d2`` offsets x - w_c (position LSB), ``s``
    the row's fraction bits; the result is a joint code in [0, tmax].

    Step 4 in one branch-free expression: with s_r = max(s, 0) and s_l = max(-s, 0),
    delta = ((acc + (2^s_r >> 1)) >> s_r) << s_l, i.e. floor((acc + 2^(s-1)) / 2^s)
    for s > 0 (numba's >> of a signed int64 is an arithmetic shift, a floor
    division; the C export spells this out on magnitudes), acc for s = 0 and
    acc * 2^-s for s < 0.
    """
    sr, sl, half = shift_amounts(s)
    t = linear_int_unsaturated(thc, a0, a1, a2, d0, d1, d2, sr, sl, half)
    u = min(max(t, np.int64(0)), tmax)
    return u, u != t


@njit(cache=True, inline="always")
def shift_amounts(s):
    """Step 4's constants of a row with ``s`` fraction bits: s_r = max(s, 0), s_l = max(-s, 0), 2^s_r >> 1."""
    sr = max(s, 0)
    sl = max(-s, 0)
    return sr, sl, (np.int64(1) << sr) >> 1


@njit(cache=True, inline="always")
def linear_int_unsaturated(thc, a0, a1, a2, d0, d1, d2, sr, sl, half):
    """Steps 3-4 of :func:`linear_int` and its sum, before saturation (int64; constants of :func:`shift_amounts`).

    The one text of the integer (4.1); :func:`linear_int` saturates it, and
    :func:`lookup_grid` hoists the constants and tests saturation on its fast path.
    """
    acc = np.int64(a0) * d0 + np.int64(a1) * d1 + np.int64(a2) * d2
    return np.int64(thc) + (((acc + half) >> sr) << sl)


@njit(cache=True, inline="always")
def joint_code(rec, c, i, d0, d1, d2, s, tmax, k):
    """Steps 3-5 of joint i for neuron ``c`` of a k-joint table: :func:`linear_int` of record entries i (Theta_ci)
    and k + 3i .. k + 3i + 2 (A row i); returns (code, saturated)."""
    g = k + 3 * i
    return linear_int(rec[c, i], rec[c, g], rec[c, g + 1], rec[c, g + 2], d0, d1, d2, s[i], tmax[i])


@njit(cache=True, inline="always")
def output_codes(d0, d1, d2, rec, c, shifts, tmax, out, m, k):
    """Steps 3-5 for winner ``c`` and offsets d: the k output codes into ``out[m]``; returns the saturation flag.

    ``rec[c]`` is neuron c's record (theta_0..k-1, A_00, A_01, ..., A_(k-1)2, padding); ``k`` the table's joints
    (``tmax.shape[0]``; a compile-time constant in the kernels compiled per k, :func:`joint_kernel`).
    """
    sat = False
    for i in range(k):
        t, si = joint_code(rec, c, i, d0, d1, d2, shifts, tmax, k)
        out[m, i] = t
        sat = sat or si
    return sat


@njit(cache=True, inline="always")
def winner_and_offsets(x0, x1, x2, v, grid):
    """Steps 1-2: the winner c and d = x - w_c (int64); ``grid``: :func:`winner_grid`, else brute force."""
    if grid:
        i, j, k = winner_grid(x0, x1, x2, v)
        c = (i * v.W1.shape[0] + j) * v.W2.shape[0] + k
        return c, x0 - v.W0[i], x1 - v.W1[j], x2 - v.W2[k]
    w = v.w
    c = brute_winner(x0, x1, x2, w, v.wide)
    return c, x0 - np.int64(w[c, 0]), x1 - np.int64(w[c, 1]), x2 - np.int64(w[c, 2])


@njit(cache=True, inline="always")
def clamp_query(xq, m, hi):
    """Query m's codes clamped to [0, hi] (:func:`clamp_code`) and whether any was clamped."""
    x0, c0 = clamp_code(xq[m, 0], hi)
    x1, c1 = clamp_code(xq[m, 1], hi)
    x2, c2 = clamp_code(xq[m, 2], hi)
    return x0, x1, x2, (c0 or c1 or c2)


BLOCK = 256   # queries per block of lookup_grid (one prange task; its scratch, 8 kB, stays in L1)
DIST = 4      # software-pipeline distance of lookup_grid: query r + DIST's record is prefetched
# while query r is finished, so DIST record loads are in flight (tuned on the benchmark host:
# a record from L2/L3 arrives within the steps 1-2 of about 4 queries; see README "Speed")
_U = np.uint64  # lookup_grid indexes with uint64: numba then omits the negative-index
# wraparound it adds to every signed index.  Every index there is in range by construction
# (0 <= x <= 2^r_w - 1, so g < number of buckets; winners < n_a; c < N; rows < M).


@njit(cache=True, inline="always")
def store_answer(v, m, c, d0, d1, d2, clamped, out, status, k):
    """Steps 3-5 for winner c and offsets d into row m of ``out`` (k joints), with the status bits."""
    sat = output_codes(d0, d1, d2, v.rec, c, v.shifts, v.tmax, out, m, k)
    status[m] = (1 if clamped else 0) | (2 if sat else 0)


def lookup_raw(v, grid, xq, out, status):
    """Batch integer lookup of raw position codes ``xq`` (M, 3) int64: steps 1-5 per query.

    ``grid``: the product-lattice winner :func:`winner_grid`; else brute force.  The text of
    :func:`joint_kernel` ("lookup_raw", k): compiled per k with ``K_JOINTS`` = k.
    """
    hi = v.code_max
    if grid and not v.buckets:
        # the walk (no bucket tables): its own loop over hoisted fields of the view, so the
        # per-query code carries neither the bucket branch nor a reload of the view
        W0 = v.W0
        W1 = v.W1
        W2 = v.W2
        recip = v.recip
        rec = v.rec
        shifts = v.shifts
        tmax = v.tmax
        n1 = W1.shape[0]
        n2 = W2.shape[0]
        for m in prange(xq.shape[0]):
            x0, x1, x2, clamped = clamp_query(xq, m, hi)
            i, j, k = winner_walk(x0, x1, x2, W0, W1, W2, recip)
            sat = output_codes(x0 - W0[i], x1 - W1[j], x2 - W2[k], rec, (i * n1 + j) * n2 + k,
                               shifts, tmax, out, m, K_JOINTS)
            status[m] = (1 if clamped else 0) | (2 if sat else 0)
        return
    for m in prange(xq.shape[0]):
        x0, x1, x2, clamped = clamp_query(xq, m, hi)
        c, d0, d1, d2 = winner_and_offsets(x0, x1, x2, v, grid)
        store_answer(v, m, c, d0, d1, d2, clamped, out, status, K_JOINTS)


@njit(cache=True, parallel=True)
def lookup_given(v, xq, win, out, status):
    """Steps 2-5 with the winner given: neuron ``win[m]`` answers the code ``xq[m]`` (clamped first)."""
    w = v.w
    for m in prange(xq.shape[0]):
        x0, x1, x2, clamped = clamp_query(xq, m, v.code_max)
        c = win[m]
        store_answer(v, m, c, x0 - np.int64(w[c, 0]), x1 - np.int64(w[c, 1]), x2 - np.int64(w[c, 2]), clamped,
                     out, status, v.tmax.shape[0])


@njit(cache=True, parallel=True)
def winners_raw(v, grid, xq, out):
    """Step 1 alone: the winner (flat index) of each raw position code ``xq`` (M, 3), clamped first."""
    for m in prange(xq.shape[0]):
        x0, x1, x2, _ = clamp_query(xq, m, v.code_max)
        out[m] = winner_and_offsets(x0, x1, x2, v, grid)[0]


def lookup_grid(v, xq, out, status):
    """Batch integer lookup of raw position codes ``xq`` (M, 3) int64 on a product lattice.

    The same steps 1-5, bit for bit, as :func:`lookup_raw` with ``grid``: the
    winner from per-axis bucket tables (:func:`bucket_axis_winner`).  Queries are
    taken ``BLOCK`` at a time (one parallel task each) through a software pipeline
    of distance ``DIST``: iteration r does steps 1-2 of query r, prefetching its
    winner's record (one 64-byte line), and steps 3-5 of query r - DIST, whose
    record is by then in the cache; so DIST record loads overlap instead of
    waiting in turn.  Two fast paths take no branch the data can mispredict in
    practice: codes all in [0, 2^r_w - 1] (one unsigned compare of a0 | a1 | a2)
    skip the clamp, and outputs all in [0, tmax_i] (unsigned compares) skip the
    saturation; the slow paths compute the same values and flags in full.
    The view ``v`` must have bucket tables (``v.buckets``).  The text of :func:`joint_kernel`
    ("lookup_grid", k): compiled per k with ``K_JOINTS`` = k, so the loop over the joints has a constant
    trip count (unrolled) as the three-joint text's was.
    """
    W0 = v.W0
    W1 = v.W1
    W2 = v.W2
    bshift = v.bshift
    base0 = v.base0
    thr0 = v.thr0
    base1 = v.base1
    thr1 = v.thr1
    base2 = v.base2
    thr2 = v.thr2
    rec = v.rec
    shifts = v.shifts
    tmax = v.tmax
    hi = v.code_max
    n1 = W1.shape[0]
    n2 = W2.shape[0]
    sh0 = bshift[0]
    sh1 = bshift[1]
    sh2 = bshift[2]
    # step 4's constants of linear_int per joint, hoisted out of the loop
    K = K_JOINTS
    sr = np.empty(K, np.int64)
    sl = np.empty(K, np.int64)
    hf = np.empty(K, np.int64)
    for i in range(K):
        sr[i], sl[i], hf[i] = shift_amounts(shifts[i])
    M = xq.shape[0]
    for blk in prange((M + BLOCK - 1) // BLOCK):
        lo = blk * BLOCK
        L = min(lo + BLOCK, M) - lo
        sc = np.empty((BLOCK, 4), np.int64)   # winner c, d_0, d_1, d_2
        clamped = np.empty(BLOCK, np.uint8)
        for r in range(L + DIST):
            if r < L:   # steps 1-2 of query r, and a prefetch of its record
                ur = _U(r)
                m = _U(lo + r)
                a0 = xq[m, _U(0)]
                a1 = xq[m, _U(1)]
                a2 = xq[m, _U(2)]
                if _U(a0 | a1 | a2) <= _U(hi):   # all three codes in range (negatives are huge)
                    x0 = a0
                    x1 = a1
                    x2 = a2
                    clamped[ur] = 0
                else:
                    x0 = min(max(a0, np.int64(0)), hi)
                    x1 = min(max(a1, np.int64(0)), hi)
                    x2 = min(max(a2, np.int64(0)), hi)
                    clamped[ur] = (a0 != x0) | (a1 != x1) | (a2 != x2)
                i = bucket_axis_winner(x0, sh0, base0, thr0)
                j = bucket_axis_winner(x1, sh1, base1, thr1)
                k = bucket_axis_winner(x2, sh2, base2, thr2)
                c = (i * n1 + j) * n2 + k
                sc[ur, _U(0)] = c
                sc[ur, _U(1)] = x0 - np.int64(W0[_U(i)])
                sc[ur, _U(2)] = x1 - np.int64(W1[_U(j)])
                sc[ur, _U(3)] = x2 - np.int64(W2[_U(k)])
                prefetch_row(rec, c)
            if r >= DIST:   # steps 3-5 of query r - DIST
                ur = _U(r - DIST)
                m = _U(lo + r - DIST)
                c = _U(sc[ur, _U(0)])
                d0 = sc[ur, _U(1)]
                d1 = sc[ur, _U(2)]
                d2 = sc[ur, _U(3)]
                sat = np.uint8(0)
                for i in range(K):   # each joint: the unsaturated sum, saturated by min/max (no branch)
                    ui = _U(i)
                    g = _U(K + 3 * i)
                    t = linear_int_unsaturated(rec[c, ui], rec[c, g], rec[c, g + _U(1)], rec[c, g + _U(2)],
                                               d0, d1, d2, sr[ui], sl[ui], hf[ui])
                    u = min(max(t, np.int64(0)), tmax[ui])
                    out[m, ui] = u
                    sat |= np.uint8(u != t)
                status[m] = clamped[ur] | (sat << np.uint8(1))


K_JOINTS = 3   # the joint count of the texts compiled per k (for_joints): a compile-time constant in each copy

_FOR_JOINTS: dict = {}


def for_joints(text, k: int, parallel: bool = False, **constants):
    """The plain function ``text`` jitted for a table of ``k`` joints: its code with the global ``K_JOINTS`` = k (and
    any ``constants``: e.g. the per-k copy of a kernel it calls), which numba freezes as compile-time constants, so
    its loops over the joints have a constant trip count (unrolled, branches on k folded).  One text, any k, no
    k-specific code.  Each copy has its own qualified name (``lookup_grid_k4``: its own numba cache files).  Built
    once per (text, k)."""
    key = (text.__module__, text.__qualname__, int(k))
    fn = _FOR_JOINTS.get(key)
    if fn is None:
        ns = dict(text.__globals__)
        ns["K_JOINTS"] = int(k)
        ns.update(constants)
        f = pytypes.FunctionType(text.__code__, ns, f"{text.__name__}_k{int(k)}", text.__defaults__,
                                 text.__closure__)
        f.__qualname__ = f"{text.__qualname__}_k{int(k)}"
        f.__doc__ = text.__doc__
        fn = _FOR_JOINTS[key] = njit(cache=True, parallel=parallel)(f)
    return fn


_JOINT_TEXTS = {"lookup_raw": lookup_raw, "lookup_grid": lookup_grid}


def joint_kernel(name: str, k: int):
    """The kernel ``name`` (``lookup_raw`` or ``lookup_grid``, parallel) compiled for a table of ``k`` joints
    (:func:`for_joints`)."""
    return for_joints(_JOINT_TEXTS[name], k, parallel=True)


@njit(cache=True, parallel=True)
def encode_positions(v, x, out, clamped):
    """Position codes of metres ``x`` (M, 3) (:func:`position_code`) and a clamped flag per point."""
    hi = float(v.code_max)
    offs = v.pos_offset
    scale = v.pos_scale
    for m in prange(x.shape[0]):
        any_c = False
        for a in range(3):
            q, c = position_code(x[m, a], offs[a], scale, hi)
            out[m, a] = q
            any_c = any_c or c
        clamped[m] = any_c


@njit(cache=True, inline="always")
def linear_float(c, x0, x1, x2, w, th, A):
    """(4.1) in float64 for winner c: Theta_c + A_c (x - w_c), rad.

    x and w in m, Theta in rad, A in rad/m; each joint summed as
    ((Theta_ci + A_ci0 d_0) + A_ci1 d_1) + A_ci2 d_2.
    """
    d0 = x0 - w[c, 0]
    d1 = x1 - w[c, 1]
    d2 = x2 - w[c, 2]
    t0 = th[c, 0] + A[c, 0, 0] * d0 + A[c, 0, 1] * d1 + A[c, 0, 2] * d2
    t1 = th[c, 1] + A[c, 1, 0] * d0 + A[c, 1, 1] * d1 + A[c, 1, 2] * d2
    t2 = th[c, 2] + A[c, 2, 0] * d0 + A[c, 2, 1] * d1 + A[c, 2, 2] * d2
    return t0, t1, t2


@njit(cache=True, inline="always")
def linear_float_into(c, x0, x1, x2, w, th, A, out, m):
    """(4.1) in float64 for winner c into ``out[m, 0 .. k-1]``: Theta_c + A_c (x - w_c), rad (k = ``th.shape[1]``);
    each joint summed as :func:`linear_float` sums it, ((Theta_ci + A_ci0 d_0) + A_ci1 d_1) + A_ci2 d_2."""
    d0 = x0 - w[c, 0]
    d1 = x1 - w[c, 1]
    d2 = x2 - w[c, 2]
    for i in range(th.shape[1]):
        out[m, i] = th[c, i] + A[c, i, 0] * d0 + A[c, i, 1] * d1 + A[c, i, 2] * d2


@njit(cache=True, inline="always")
def row_errors(geom, x, m, t, true_th):
    """|FK(t[m]) - x[m]| (m) and max_i |t[m, i] - true_th[m, i]| (rad) for point m of k joint values ``t``
    (``geom`` the arm's ``table_kernel_view``: :func:`fixedpoint_som.robot.fk_vec`)."""
    px, py, pz = fk_vec(geom, t[m])
    cart = math.sqrt((px - x[m, 0]) ** 2 + (py - x[m, 1]) ** 2 + (pz - x[m, 2]) ** 2)
    je = abs(t[m, 0] - true_th[m, 0])
    for i in range(1, t.shape[1]):
        je = max(je, abs(t[m, i] - true_th[m, i]))
    return cart, je


@njit(cache=True, inline="always")
def point_errors(geom, x0, x1, x2, t0, t1, t2, e0, e1, e2):
    """|FK(t) - x| (m) and max_i |t_i - exact_i| (rad) for one point."""
    px, py, pz = fk_scalar(geom, t0, t1, t2)
    cart = math.sqrt((px - x0) ** 2 + (py - x1) ** 2 + (pz - x2) ** 2)
    return cart, max(abs(t0 - e0), max(abs(t1 - e1), abs(t2 - e2)))


@njit(cache=True, parallel=True)
def linear_float_batch(w, th, A, win, x, out):
    """(4.1) in float64 for given winners: out[m] = Theta_c + A_c (x_m - w_c) with c = win[m], rad (k joints)."""
    for m in prange(x.shape[0]):
        linear_float_into(win[m], x[m, 0], x[m, 1], x[m, 2], w, th, A, out, m)


@njit(cache=True, parallel=True)
def eval_fixed(v, grid, x, true_th, geom, cart_err, joint_err):
    """Fused lookup + forward kinematics: Cartesian error (m) and joint error (rad) per point (k joints)."""
    t = np.empty((x.shape[0], v.tmax.shape[0]))    # the decoded joint angles, rad
    hi = float(v.code_max)
    offs = v.pos_offset
    scale = v.pos_scale
    rec = v.rec
    shifts = v.shifts
    tmax = v.tmax
    th_off = v.th_offset
    th_scale = v.th_scale
    for m in prange(x.shape[0]):
        x0, _ = position_code(x[m, 0], offs[0], scale, hi)
        x1, _ = position_code(x[m, 1], offs[1], scale, hi)
        x2, _ = position_code(x[m, 2], offs[2], scale, hi)
        c, d0, d1, d2 = winner_and_offsets(x0, x1, x2, v, grid)
        for i in range(tmax.shape[0]):
            q, _ = joint_code(rec, c, i, d0, d1, d2, shifts, tmax, tmax.shape[0])
            t[m, i] = th_off[i] + th_scale[i] * q
        cart_err[m], joint_err[m] = row_errors(geom, x, m, t, true_th)


@njit(cache=True, inline="always")
def float_cell(x, origin, h, n):
    """The cell floor((x - origin) / h) of ``x`` m on an axis of n cells, clamped to [0, n - 1]."""
    t = np.floor((x - origin) / h)
    if t < 0.0:
        t = 0.0
    if t > n - 1:
        t = n - 1.0
    return int(t)


@njit(cache=True, parallel=True)
def eval_float(fv, x, true_th, geom, cart_err, joint_err):
    """Unquantised lookup (4.1) on a regular lattice: the linear-approximation error e^LA.

    Winner per axis: :func:`nearest_on_axis` over the cell centres origin + (k + 1/2) h
    of the view ``fv``, starting at the cell of x; ties to the lower index.
    """
    origin = fv.origin
    h = fv.h
    shape = fv.shape
    t = np.empty((x.shape[0], fv.theta.shape[1]))    # the lookup's joint angles, rad
    for m in prange(x.shape[0]):
        i = nearest_on_axis(x[m, 0], fv.c0, float_cell(x[m, 0], origin[0], h[0], shape[0]))
        j = nearest_on_axis(x[m, 1], fv.c1, float_cell(x[m, 1], origin[1], h[1], shape[1]))
        k = nearest_on_axis(x[m, 2], fv.c2, float_cell(x[m, 2], origin[2], h[2], shape[2]))
        c = (i * shape[1] + j) * shape[2] + k
        linear_float_into(c, x[m, 0], x[m, 1], x[m, 2], fv.w, fv.theta, fv.A, t, m)
        cart_err[m], joint_err[m] = row_errors(geom, x, m, t, true_th)
