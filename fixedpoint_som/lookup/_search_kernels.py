"""Exact accelerated winner search (2.1) over off-grid prototypes (private numba kernels).

One search text for both arithmetics and both layouts
------------------------------------------------------
Every function here takes ``ix``, a :class:`fixedpoint_som.lookup.BucketIndex`
kernel view (a NamedTuple; numba compiles each function once per field
types): ``coords`` (N, 3) are int64 position codes or float64 metres, and the
fields ``origin``/``S``/``step``/``shrink``/``slack`` have the same type, so
the one text below is the integer search for codes and the float search for
metres (the type-dependent constants are values, not branches):

=========  ===================================  ==================================
field      integer codes (int64)                float metres (float64)
=========  ===================================  ==================================
origin o   (0, 0, 0)                            lower corner of the box
S          2**shift                             bucket edge
down       shift (int64)                        1 / S
step       1 (one code)                         0
shrink     1                                    1 - 1e-12
slack      0                                    2**-40 (max|o_a| + max_a B_a S)
=========  ===================================  ==================================

Bucket grid
-----------
Space is cut into B0 x B1 x B2 axis-aligned buckets of edge S starting at o:
a point p belongs to bucket b_a = clamp(floor((p_a - o_a) / S), 0, B_a - 1)
(:func:`bucket_of`; for codes (p_a - o_a) >> shift, the same floor by an integer
shift, for metres floor((p_a - o_a) down) with down = 1 / S).  Bucket b's members form a
doubly linked list of *positions* p (``head[b]`` the first or -1, ``nxt``,
``prv``, ``bof[p]`` = bucket of p); ``order[p]`` is the original index of the
prototype at position p.  (The kernels bind the view's arrays to locals once
per call: numba counts a reference at every extraction of an array from a
tuple, which in an inner loop costs more than the search itself.)  Two layouts,
told apart at compile time by the type of the field ``end``:

* learning (:func:`fixedpoint_som.lookup.int_index` / ``float_index``, ``end``
  None): ``coords`` *is* the live prototype array and ``order`` = arange(N), so a
  learning step moves prototype p to another bucket in O(1) (:func:`bucket_move`);
* lookup of a fixed table (``csr_index``, ``end`` an int64 array): ``coords`` is
  a copy sorted by bucket (stable: by index inside a bucket), so bucket b's
  members are the contiguous run ``head[b] <= p < end[b]`` (``nxt``/``prv``/``bof``
  unused, empty; ``csr_index`` makes ``end`` the view ``start[1:]`` of the
  array whose ``start[:-1]`` is ``head``, so a bucket's bounds share a cache line).

The search walks a bucket's members with one loop for both, ``p = head[b]``
while ``p != _run_end(end, b)``, ``p = _run_next(nxt, end, p)``: the end is -1
and the step ``nxt[p]`` for the lists, the run's end and p + 1 for the runs
(numba picks the helper's body from the type of ``end``, so the lookup's
loop is a plain counted loop over contiguous memory).
:func:`bucket_link` (re)builds the learning layout's lists from ``coords``;
:func:`bucket_sort` builds the lookup layout from the prototypes.

Ring-by-ring search (exact)
---------------------------
Starting at the query's bucket q, visit the buckets at Chebyshev bucket
distance r = 0, 1, 2, ... (the shell of the (2r+1)^3 box, clipped to the grid),
keeping the nearest prototype by squared Euclidean distance with ties to the
lowest original index.  After ring r every unvisited prototype lies outside the
box on some axis a, hence farther than

    gap = min over axes/sides that still have buckets beyond the box of
          (x_a - lower edge of the box) + step
          (upper edge of the box - x_a)

(codes below the lower edge are at least one code step below it; clamping
only moves prototypes into the extreme buckets, whose extent is one-sided, so
the bound stays valid).  A row of buckets (b0, b1 fixed, all b2) is skipped
when the squared distance from x to its slab along axes 0 and 1 (open
outwards at the grid's extreme buckets, members at most ``upper edge -
step``) already exceeds the best so far (one test per row: a test per bucket
costs more than the ~1-2 members it would skip).  The search stops when
bound^2 > best d^2 with bound = max(gap - slack, 0) shrink: then no unvisited
prototype can be nearer *or tie*, so the winner is exactly the brute-force
winner, ties to the lowest index.  Integer codes are compared in int64 (as the
core's brute force; exact, step 1, no shrink).  Float coordinates are compared
in float64: ``slack`` covers the absolute rounding of the bucket edges
o + b S and of the bucket assignment (a few ulps of the box's coordinates), and
``shrink`` the relative rounding (< 4 ulps) of the computed squared distances,
so rounding cannot end a search early nor prune a bucket holding the winner.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from fixedpoint_som.lookup._kernels import (clamp_code, joint_code, linear_float_into, output_codes, position_code,
                                            row_errors)


# -- bucket maintenance (one text for both layouts and arithmetics) ---------------------------------

def _floor_down(d, down):
    """floor(d / S): ``d >> down`` for integer codes (down = shift), floor(d down) for metres (down = 1 / S)."""


@overload(_floor_down, inline="always")
def _floor_down_pick(d, down):
    if isinstance(d, types.Integer):
        return lambda d, down: d >> down
    return lambda d, down: int(math.floor(d * down))


@njit(cache=True, inline="always")
def _axis_bucket(v, o, down, B):
    b = _floor_down(v - o, down)
    if b < 0:
        return 0
    if b > B - 1:
        return B - 1
    return b


@njit(cache=True, inline="always")
def _flat_bucket(v0, v1, v2, o, down, B0, B1, B2):
    return ((_axis_bucket(v0, o[0], down, B0) * B1 + _axis_bucket(v1, o[1], down, B1)) * B2
            + _axis_bucket(v2, o[2], down, B2))


@njit(cache=True)
def bucket_of(ix, v0, v1, v2):
    """Flat bucket (b0 B1 + b1) B2 + b2 of the point v (codes or metres, as ``ix.coords``)."""
    return _flat_bucket(v0, v1, v2, ix.origin, ix.down, ix.B0, ix.B1, ix.B2)


@njit(cache=True, inline="always")
def _insert(head, nxt, prv, bof, p, b):
    """Put position p at the head of bucket b's list."""
    h = head[b]
    nxt[p] = h
    prv[p] = -1
    if h >= 0:
        prv[h] = p
    head[b] = p
    bof[p] = b


@njit(cache=True, inline="always")
def _remove(head, nxt, prv, bof, p):
    """Unlink position p from its bucket's list."""
    q = prv[p]
    n = nxt[p]
    if q >= 0:
        nxt[q] = n
    else:
        head[bof[p]] = n
    if n >= 0:
        prv[n] = q


@njit(cache=True)
def bucket_link(ix):
    """(Re)build every list from ``ix.coords``: each bucket's positions in increasing order."""
    c, head, nxt, prv, bof, o = ix.coords, ix.head, ix.nxt, ix.prv, ix.bof, ix.origin
    head[:] = -1
    for p in range(c.shape[0] - 1, -1, -1):
        _insert(head, nxt, prv, bof, p, _flat_bucket(c[p, 0], c[p, 1], c[p, 2], o, ix.down, ix.B0, ix.B1, ix.B2))


@njit(cache=True)
def bucket_sort(w, ix):
    """Fill the lookup layout of ``ix`` (``ix.end`` an array) from prototypes w (N, 3), codes or metres as
    ``ix.coords``: ``coords`` = w sorted by bucket (stable, a counting sort), ``order`` its original indices,
    and bucket b's members the run ``head[b]`` <= p < ``end[b]``.
    """
    c, order, head, end, o = ix.coords, ix.order, ix.head, ix.end, ix.origin
    N = w.shape[0]
    nb = head.shape[0]
    bk = np.empty(N, np.int64)                      # bucket of prototype k
    fill = np.zeros(nb + 1, np.int64)
    for k in range(N):
        b = _flat_bucket(w[k, 0], w[k, 1], w[k, 2], o, ix.down, ix.B0, ix.B1, ix.B2)
        bk[k] = b
        fill[b + 1] += 1
    for b in range(nb):
        fill[b + 1] += fill[b]
        head[b] = fill[b]                           # (csr_index's end is head shifted by one: same values)
        end[b] = fill[b + 1]
    for k in range(N):
        b = bk[k]
        p = fill[b]
        fill[b] = p + 1
        order[p] = k
        c[p, 0] = w[k, 0]
        c[p, 1] = w[k, 1]
        c[p, 2] = w[k, 2]


@njit(cache=True, inline="always")
def bucket_move(ix, ps, n):
    """After ``ix.coords[p]`` changed for the positions p in ps[:n]: move each to its new bucket (O(1) each).

    For the learning layout (the lookup layout's runs would no longer be contiguous).
    """
    c, head, nxt, prv, bof, o = ix.coords, ix.head, ix.nxt, ix.prv, ix.bof, ix.origin
    for i in range(n):
        p = ps[i]
        b = _flat_bucket(c[p, 0], c[p, 1], c[p, 2], o, ix.down, ix.B0, ix.B1, ix.B2)
        if b != bof[p]:
            _remove(head, nxt, prv, bof, p)
            _insert(head, nxt, prv, bof, p, b)


_U = np.uint64  # the member loop indexes with uint64 (p >= 0 there): numba then omits its negative-index
# wraparound (as lookup._kernels.lookup_grid does)


# -- the search -------------------------------------------------------------------------------

def _run_end(end, b):
    """Position after bucket b's last member: -1 (learning layout, ``end`` None) or ``end[b]`` (lookup layout)."""


def _run_next(nxt, end, p):
    """Position after member p: ``nxt[p]`` (learning layout, ``end`` None) or p + 1 (lookup layout)."""


@overload(_run_end, inline="always")
def _run_end_pick(end, b):
    if isinstance(end, types.NoneType):
        return lambda end, b: -1
    return lambda end, b: end[b]


@overload(_run_next, inline="always")
def _run_next_pick(nxt, end, p):
    if isinstance(end, types.NoneType):
        return lambda nxt, end, p: nxt[_U(p)]
    return lambda nxt, end, p: p + 1


@njit(cache=True, inline="always")
def _bound(g, slack, shrink):
    """Lower bound max(g - slack, 0) shrink of a distance whose computed value is g (module docstring)."""
    g = g - slack
    if g < 0:
        g = g - g
    return g * shrink


# -- the distance: squared Euclidean (metric None: the lookup's and the learner's), or a chip's ------
# (metric an integer: 0 squared l2, 1 l1, 2 linf; firmware_model.chip).  An axis gap g bounds the
# distance below by g^2 (l2) or g (l1, linf); two axes' bounds add (l2, l1) or take the larger (linf).

def _metric_gap(metric, g):
    """Lower bound of the distance of a member at least ``g`` away along one axis."""


def _metric_dist(metric, d0, d1, d2):
    """The distance of offsets (d0, d1, d2)."""


def _metric_row(metric, a, b):
    """Lower bound from two axes' bounds ``a`` and ``b``."""


@overload(_metric_gap, inline="always")
def _metric_gap_pick(metric, g):
    if isinstance(metric, types.NoneType):
        return lambda metric, g: g * g
    def gap(metric, g):       # if/return, not a conditional expression: numba's inliner keeps its variables in scope
        if metric == 0:
            return g * g
        return g
    return gap


@overload(_metric_dist, inline="always")
def _metric_dist_pick(metric, d0, d1, d2):
    if isinstance(metric, types.NoneType):
        return lambda metric, d0, d1, d2: d0 * d0 + d1 * d1 + d2 * d2

    def dist(metric, d0, d1, d2):
        if metric == 0:
            return d0 * d0 + d1 * d1 + d2 * d2
        a0, a1, a2 = abs(d0), abs(d1), abs(d2)
        if metric == 1:
            return a0 + a1 + a2
        return max(a0, max(a1, a2))
    return dist


@overload(_metric_row, inline="always")
def _metric_row_pick(metric, a, b):
    if isinstance(metric, types.NoneType):
        return lambda metric, a, b: a + b
    def row(metric, a, b):
        if metric == 2:
            return max(a, b)
        return a + b
    return row


@njit(cache=True, inline="always")
def _box_gap2(x, b, o, B, S, step, slack, shrink, metric):
    """Lower bound on the distance along one axis from x to the members of bucket b (squared for l2)."""
    lo = o + b * S
    if b > 0 and x < lo:
        return _metric_gap(metric, _bound(lo - x, slack, shrink))
    hi = lo + S - step
    if b < B - 1 and x > hi:
        return _metric_gap(metric, _bound(x - hi, slack, shrink))
    return x - x


@njit(cache=True, inline="always")
def _axis_gap(x, q, r, o, B, S, step, gap, have):
    """Fold the ring-r distance bounds of one axis (lower side + step, upper side) into (gap, have)."""
    if q - r > 0:
        g = x - (o + (q - r) * S) + step
        if not have or g < gap:
            gap = g
            have = True
    if q + r < B - 1:
        g = o + (q + r + 1) * S - x
        if not have or g < gap:
            gap = g
            have = True
    return gap, have


@njit(cache=True)
def winner_exact(x0, x1, x2, ix):
    """(2.1) exact nearest prototype of x among ``ix.coords`` (squared Euclidean, ties to the lowest index).

    x and the coordinates are int64 codes or float64 metres (the type of ``ix.coords``); returns
    the original index ``ix.order[p]`` (module docstring: the ring search and its exact bound).
    """
    return _ring_search(x0, x1, x2, ix, None)


@njit(cache=True)
def winner_metric(x0, x1, x2, ix, metric):
    """:func:`winner_exact` with the distance passed in: ``metric`` 0 squared l2, 1 l1, 2 linf (integer
    codes; a neuron chip's winner-take-all, ``firmware_model.chip``).  Ties to the lowest index."""
    return _ring_search(x0, x1, x2, ix, metric)


@njit(cache=True, inline="always")
def _ring_search(x0, x1, x2, ix, metric):
    """The ring search of :func:`winner_exact` under ``metric`` (None: squared Euclidean)."""
    o = ix.origin
    c = ix.coords            # arrays bound once: each ix.<array> in a loop would count a reference
    head = ix.head
    nxt = ix.nxt
    end = ix.end
    order = ix.order
    B0, B1, B2 = ix.B0, ix.B1, ix.B2
    S, step, slack, shrink = ix.S, ix.step, ix.slack, ix.shrink
    o0, o1, o2 = o[0], o[1], o[2]
    q0 = _axis_bucket(x0, o0, ix.down, B0)
    q1 = _axis_bucket(x1, o1, ix.down, B1)
    q2 = _axis_bucket(x2, o2, ix.down, B2)
    best = -1
    bd = x0 - x0
    bd = bd * bd
    r = 0
    while True:
        for b0 in range(max(q0 - r, 0), min(q0 + r, B0 - 1) + 1):
            e0 = abs(b0 - q0) == r
            g0 = _box_gap2(x0, b0, o0, B0, S, step, slack, shrink, metric)
            for b1 in range(max(q1 - r, 0), min(q1 + r, B1 - 1) + 1):
                e1 = e0 or abs(b1 - q1) == r
                g01 = _metric_row(metric, g0, _box_gap2(x1, b1, o1, B1, S, step, slack, shrink, metric))
                if best >= 0 and g01 > bd:
                    continue            # every member of the row is strictly farther than the best so far
                base = (b0 * B1 + b1) * B2
                for b2 in range(max(q2 - r, 0), min(q2 + r, B2 - 1) + 1):
                    if not (e1 or abs(b2 - q2) == r):
                        continue
                    b = _U(base + b2)
                    p = head[b]
                    e = _run_end(end, b)
                    while p != e:
                        u = _U(p)
                        d0 = x0 - c[u, _U(0)]
                        d1 = x1 - c[u, _U(1)]
                        d2 = x2 - c[u, _U(2)]
                        d = _metric_dist(metric, d0, d1, d2)
                        if best < 0 or d < bd or (d == bd and order[u] < best):
                            bd = d
                            best = order[u]
                        p = _run_next(nxt, end, p)
        gap, have = _axis_gap(x0, q0, r, o0, B0, S, step, x0 - x0, False)
        gap, have = _axis_gap(x1, q1, r, o1, B1, S, step, gap, have)
        gap, have = _axis_gap(x2, q2, r, o2, B2, S, step, gap, have)
        if not have:
            return best          # every bucket visited
        if best >= 0 and _metric_gap(metric, _bound(gap, slack, shrink)) > bd:
            return best
        r += 1


# -- batch kernels (each query independent: thread-count invariant) -------------------------------

@njit(cache=True, parallel=True)
def winners_exact(xq, ix, out):
    """Winners (2.1) of the queries ``xq`` (M, 3), of the type of ``ix.coords``."""
    for m in prange(xq.shape[0]):
        out[m] = winner_exact(xq[m, 0], xq[m, 1], xq[m, 2], ix)


@njit(cache=True, parallel=True)
def lookup_raw_exact(xq, w, ix, rec, shifts, tmax, rw, out, status):
    """The core's integer lookup (see :mod:`._kernels`) with the exact bucket winner."""
    hi = (np.int64(1) << rw) - 1
    for m in prange(xq.shape[0]):
        x0, c0 = clamp_code(xq[m, 0], hi)
        x1, c1 = clamp_code(xq[m, 1], hi)
        x2, c2 = clamp_code(xq[m, 2], hi)
        c = winner_exact(x0, x1, x2, ix)
        sat = output_codes(x0 - np.int64(w[c, 0]), x1 - np.int64(w[c, 1]), x2 - np.int64(w[c, 2]),
                           rec, c, shifts, tmax, out, m, tmax.shape[0])
        status[m] = (1 if (c0 or c1 or c2) else 0) | (2 if sat else 0)


@njit(cache=True, parallel=True)
def eval_fixed_exact(x, true_th, geom, offs, scale, rw, w, ix, rec, shifts, tmax, th_off, th_scale,
                     cart_err, joint_err):
    """The core's ``eval_fixed`` with the exact bucket winner (k joints)."""
    hi = float((np.int64(1) << rw) - 1)
    t = np.empty((x.shape[0], tmax.shape[0]))    # the decoded joint angles, rad
    for m in prange(x.shape[0]):
        x0, _ = position_code(x[m, 0], offs[0], scale, hi)
        x1, _ = position_code(x[m, 1], offs[1], scale, hi)
        x2, _ = position_code(x[m, 2], offs[2], scale, hi)
        c = winner_exact(x0, x1, x2, ix)
        d0, d1, d2 = x0 - np.int64(w[c, 0]), x1 - np.int64(w[c, 1]), x2 - np.int64(w[c, 2])
        for i in range(tmax.shape[0]):
            q, _ = joint_code(rec, c, i, d0, d1, d2, shifts, tmax, tmax.shape[0])
            t[m, i] = th_off[i] + th_scale[i] * q
        cart_err[m], joint_err[m] = row_errors(geom, x, m, t, true_th)


@njit(cache=True, parallel=True)
def eval_float_exact(x, true_th, geom, w, ix, th, A, cart_err, joint_err):
    """Unquantised lookup (4.1) of off-grid float prototypes ``w`` indexed by ``ix``: Cartesian (m) and joint (rad) errors."""
    t = np.empty((x.shape[0], th.shape[1]))    # the lookup's joint angles, rad
    for m in prange(x.shape[0]):
        c = winner_exact(x[m, 0], x[m, 1], x[m, 2], ix)
        linear_float_into(c, x[m, 0], x[m, 1], x[m, 2], w, th, A, t, m)
        cart_err[m], joint_err[m] = row_errors(geom, x, m, t, true_th)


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
