"""The static search index of the exact winner search on the chip: a bucket grid with candidate lists.

For a table whose prototypes are not on a product lattice (a learned table) the
C lookup finds the nearest prototype (ties to the lowest index, as brute force)
by scanning only the candidate list of the bucket the clamped query falls in:

* the code cube [0, X]^3 is cut into buckets of 2^k x 2^k x 2^k codes
  (bucket of q: ``q_a >> k`` per axis, row-major);
* the candidate list of a bucket holds, in increasing index order, every
  neuron that can be the winner of some point of the bucket's box.  It is
  built at export time, exactly, in two steps: (1) with D* the smallest
  over all neurons of the largest squared distance from the box, a neuron whose
  smallest squared distance from the box exceeds D* is farther than that
  neuron everywhere; (2) of the rest, a neuron c is dropped if another c'
  is strictly nearer at every point of the box: |q - w_c|^2 - |q - w_c'|^2 is
  separable per axis and linear in each, so its maximum over the box is the
  sum of the per-axis maxima at the box's ends, computed in integers.
  Neither step drops the true winner of any point of the box, so scanning the
  list with a strict ``<`` in increasing index order returns brute force's
  winner (the lowest index among the nearest);
* per bucket the index also gives bounds used by the range plan: the largest
  |q_a - w_c,a| over the box and its candidates (the squared-distance type),
  and the winner's offset bound min(that, floor(sqrt(D*))), because the
  winner's squared distance is at most D* (the Voronoi cell of the winner
  restricted to the bucket lies within that ball).

The index arrays are ``static const`` in ``NAME.c``; their bytes are reported
next to the image bytes and counted in every budget (:attr:`SearchIndex.nbytes`).

The bucket edge is chosen from the table (:func:`choose_index`): the scan's cost grows with
the candidate list, so the worst-case time of a lookup is set by the *longest* list, not the
mean.  By default the index is the coarsest one, starting from at most max(8, N) buckets
(:func:`default_shift`) and halving the edge, whose longest list holds at most
:data:`MAX_CANDIDATES` neurons (and at most :data:`MAX_BUCKETS` buckets); ``shift=k`` fixes
the edge instead.  :attr:`SearchIndex.rule` records which.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

MAX_BUCKETS = 1 << 16
"""Most buckets the default index choice goes to (a finer ``shift`` given by hand may have up to 8x more)."""

MAX_CANDIDATES = 16
"""Longest candidate list the default index choice allows.  The scan costs a fixed part plus one
loop pass per further candidate (on the Cortex-M3 about 111 + 22 per candidate, native layout;
``firmware_model.wcet``), so 16 keeps the exact search's worst case within 3x the grid lookup's
on every registered target (``benchmarks/firmware_targets.py``)."""


@dataclass(frozen=True)
class SearchIndex:
    shift: int                 # k: bucket edge 2^k codes
    dims: tuple                # buckets per axis (B0, B1, B2)
    start: np.ndarray          # (B + 1,) offsets into ``cand``
    cand: np.ndarray           # candidate neuron indices, per bucket in increasing order
    max_extent: tuple          # per axis: max |q_a - w_c,a| over every bucket box and candidate
    max_offset: tuple          # per axis: bound on the winner's |q_a - w_c,a|
    max_dist: int              # max over buckets of the largest candidate squared distance
    rule: str = ""             # how the bucket edge was chosen (printed by export-c, written in NAME.c)

    @property
    def n_buckets(self) -> int:
        return int(self.dims[0] * self.dims[1] * self.dims[2])

    @property
    def start_ctype(self) -> str:
        return "uint16_t" if int(self.start[-1]) <= 0xFFFF else "uint32_t"

    @property
    def cand_ctype(self) -> str:
        return "uint16_t" if int(self.cand.max(initial=0)) <= 0xFFFF else "uint32_t"

    @property
    def nbytes(self) -> int:
        """Bytes of the two index arrays as ``NAME.c`` holds them."""
        sb = 2 if self.start_ctype == "uint16_t" else 4
        cb = 2 if self.cand_ctype == "uint16_t" else 4
        return sb * len(self.start) + cb * len(self.cand)

    @property
    def mean_candidates(self) -> float:
        return len(self.cand) / self.n_buckets

    @property
    def max_candidates(self) -> int:
        return int(np.diff(self.start).max())


def default_shift(N: int, r_w: int) -> int:
    """Bucket edge 2^k: the smallest k with at most max(8, N) buckets (and at most MAX_BUCKETS)."""
    X1 = 1 << r_w
    k = 0
    while (-(-X1 // (1 << k))) ** 3 > min(max(8, N), MAX_BUCKETS):
        k += 1
    return k


def _sq(v):
    return v * v


@njit(cache=True)
def _bucket_lists(w, lo, hi, out_start, out_cand, stats):
    """Candidate lists of every bucket box [lo, hi] (B, 3); see the module docstring.

    ``stats`` (B, 5): per bucket the largest per-axis |q_a - w_c,a| over the box and its
    candidates (3), the largest candidate squared distance, D*.  Returns the number of
    candidates written to ``out_cand`` (-1 if it is too small).  Neurons are visited in order
    of their x distance from the box (a sweep over w sorted by x): once that distance squared
    exceeds the current D*, no further neuron can lower D* or have its smallest distance <= D*.
    """
    N = w.shape[0]
    B = lo.shape[0]
    order = np.argsort(w[:, 0], kind="mergesort")
    xs = w[order, 0]
    dmin = np.empty(N, dtype=np.int64)
    seen = np.empty(N, dtype=np.int64)
    S = np.empty(N, dtype=np.int64)
    keep = np.empty(N, dtype=np.bool_)
    total = 0
    out_start[0] = 0
    for b in range(B):
        dstar = np.int64(-1)
        l0 = lo[b, 0]
        h0 = hi[b, 0]
        right = np.searchsorted(xs, l0)          # first neuron with x >= l0
        left = right - 1
        ns = 0
        while left >= 0 or right < N:
            # next neuron: the nearer in x of the two fronts
            if right >= N:
                take_right = False
            elif left < 0:
                take_right = True
            else:
                gr = max(np.int64(0), xs[right] - h0)
                gl = l0 - xs[left]
                take_right = gr <= gl
            if take_right:
                c = order[right]
                g = max(np.int64(0), xs[right] - h0)
                right += 1
            else:
                c = order[left]
                g = l0 - xs[left]
                left -= 1
            if dstar >= 0 and g * g > dstar:
                break                            # every further neuron is at least this far in x
            mn = np.int64(0)
            mx = np.int64(0)
            for a in range(3):
                x = w[c, a]
                lb = lo[b, a]
                hb = hi[b, a]
                if x < lb:
                    mn += (lb - x) * (lb - x)
                elif x > hb:
                    mn += (x - hb) * (x - hb)
                e = max(abs(x - lb), abs(x - hb))
                mx += e * e
            dmin[ns] = mn
            seen[ns] = c
            ns += 1
            if dstar < 0 or mx < dstar:
                dstar = mx
        s = 0
        for i in range(ns):
            if dmin[i] <= dstar:
                S[s] = seen[i]
                s += 1
        S[:s] = np.sort(S[:s])                   # increasing index: the tie rule of the scan
        for i in range(s):
            keep[i] = True
            ci = S[i]
            for j in range(s):
                if j == i:
                    continue
                cj = S[j]
                g = np.int64(0)                 # max over the box of |q - w_cj|^2 - |q - w_ci|^2
                for a in range(3):
                    l = lo[b, a]
                    h = hi[b, a]
                    gl = (l - w[cj, a]) * (l - w[cj, a]) - (l - w[ci, a]) * (l - w[ci, a])
                    gh = (h - w[cj, a]) * (h - w[cj, a]) - (h - w[ci, a]) * (h - w[ci, a])
                    g += max(gl, gh)
                if g < 0:                       # cj strictly nearer than ci everywhere in the box
                    keep[i] = False
                    break
        e0 = np.int64(0)
        e1 = np.int64(0)
        e2 = np.int64(0)
        md = np.int64(0)
        for i in range(s):
            if not keep[i]:
                continue
            c = S[i]
            if total >= out_cand.shape[0]:
                return -1
            out_cand[total] = c
            total += 1
            f0 = max(abs(w[c, 0] - lo[b, 0]), abs(w[c, 0] - hi[b, 0]))
            f1 = max(abs(w[c, 1] - lo[b, 1]), abs(w[c, 1] - hi[b, 1]))
            f2 = max(abs(w[c, 2] - lo[b, 2]), abs(w[c, 2] - hi[b, 2]))
            e0 = max(e0, f0)
            e1 = max(e1, f1)
            e2 = max(e2, f2)
            md = max(md, f0 * f0 + f1 * f1 + f2 * f2)
        out_start[b + 1] = total
        stats[b, 0] = e0
        stats[b, 1] = e1
        stats[b, 2] = e2
        stats[b, 3] = md
        stats[b, 4] = dstar
    return total


def _isqrt(v: int) -> int:
    import math
    return math.isqrt(int(v))


def n_buckets(r_w: int, shift: int) -> int:
    """Buckets of edge 2^shift codes over the code cube [0, 2^r_w - 1]^3."""
    return (-(-(1 << r_w) // (1 << shift))) ** 3


def choose_index(w, r_w: int, shift: int | None = None,
                 max_candidates: int = MAX_CANDIDATES) -> SearchIndex:
    """The bucket index of prototypes ``w`` at edge 2^``shift``, or (``shift=None``) chosen from the table.

    The choice: from :func:`default_shift` (at most max(8, N) buckets) the edge is halved
    until the longest candidate list holds at most ``max_candidates`` neurons; it stops at
    :data:`MAX_BUCKETS` buckets, keeping the finest index tried, whose rule then says the cap
    is not met.  The coarsest such index is the one with the fewest bytes.
    """
    if shift is not None:
        ix = build_index(w, r_w, shift)
        return _with_rule(ix, f"edge 2^{ix.shift} codes, given")
    if max_candidates < 1:
        raise ValueError(f"max_candidates must be >= 1, got {max_candidates}")
    w = np.ascontiguousarray(w, dtype=np.int64)
    k = default_shift(w.shape[0], r_w)
    ix = build_index(w, r_w, k)
    while ix.max_candidates > max_candidates and k > 0 and n_buckets(r_w, k - 1) <= MAX_BUCKETS:
        k -= 1
        ix = build_index(w, r_w, k)
    met = ix.max_candidates <= max_candidates
    return _with_rule(ix, f"edge 2^{ix.shift} codes: the coarsest from at most max(8, N) buckets with the longest "
                          f"list <= {max_candidates} candidates" + ("" if met else
                          f" (not met within {MAX_BUCKETS} buckets: longest {ix.max_candidates})"))


def _with_rule(ix: SearchIndex, rule: str) -> SearchIndex:
    from dataclasses import replace
    return replace(ix, rule=rule)


def build_index(w, r_w: int, shift: int | None = None) -> SearchIndex:
    """The exact bucket index of prototypes ``w`` (N, 3) position codes at edge 2^``shift``
    (default :func:`default_shift`; see the module docstring)."""
    w = np.ascontiguousarray(w, dtype=np.int64)
    N = w.shape[0]
    X = (1 << r_w) - 1
    if r_w > 29:
        raise ValueError("the search index is computed in int64: r_w <= 29")
    k = default_shift(N, r_w) if shift is None else int(shift)
    nb = -(-(X + 1) // (1 << k))
    dims = (nb, nb, nb)
    B = nb ** 3
    if B > MAX_BUCKETS * 8:
        raise ValueError(f"{B} buckets: choose a larger bucket shift")
    lo1 = np.arange(nb, dtype=np.int64) << k
    hi1 = np.minimum(lo1 + (1 << k) - 1, X)
    g = np.stack(np.meshgrid(np.arange(nb), np.arange(nb), np.arange(nb), indexing="ij"), -1).reshape(-1, 3)
    lo = np.ascontiguousarray(lo1[g])
    hi = np.ascontiguousarray(hi1[g])                   # (B, 3) box of each bucket
    start = np.empty(B + 1, dtype=np.int64)
    stats = np.empty((B, 5), dtype=np.int64)
    cap = 16 * B + N
    while True:
        cand = np.empty(cap, dtype=np.int64)
        total = _bucket_lists(w, lo, hi, start, cand, stats)
        if total >= 0:
            break
        cap *= 4
    rad = np.array([_isqrt(v) for v in stats[:, 4]], dtype=np.int64)
    offs = np.minimum(stats[:, :3], rad[:, None]).max(axis=0)
    return SearchIndex(k, dims, start, cand[:total].copy(), tuple(int(v) for v in stats[:, :3].max(axis=0)),
                       tuple(int(v) for v in offs), int(stats[:, 3].max()))


def winners(index: SearchIndex, w, q) -> np.ndarray:
    """Winners of clamped codes ``q`` (M, 3) by the index (vectorised check of :func:`build_index`)."""
    w = np.asarray(w, dtype=np.int64)
    q = np.asarray(q, dtype=np.int64)
    k = index.shift
    B1, B2 = index.dims[1], index.dims[2]
    b = ((q[:, 0] >> k) * B1 + (q[:, 1] >> k)) * B2 + (q[:, 2] >> k)
    out = np.empty(len(q), dtype=np.int64)
    for m in range(len(q)):
        c = index.cand[index.start[b[m]]:index.start[b[m] + 1]]
        d = _sq(w[c] - q[m]).sum(-1)
        out[m] = c[int(np.argmin(d))]                   # argmin: the first (lowest index) minimum
    return out
