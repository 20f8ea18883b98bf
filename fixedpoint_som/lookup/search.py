"""Exact accelerated winner search (2.1) for off-grid prototypes: the bucket index.

The algorithm and its exactness argument are in :mod:`fixedpoint_som._winner_kernels`:
a uniform grid of buckets over the position codes, searched ring by ring until
the distance bound to every unvisited bucket exceeds the best distance found,
so the winner equals brute force's (ties to the lowest index).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.lookup import _search_kernels as WK
@dataclass
class BucketIndex:
    """Linked-list bucket grid over prototypes (int codes or float metres)."""

    head: np.ndarray
    nxt: np.ndarray
    prv: np.ndarray
    bof: np.ndarray
    B: tuple                 # buckets per axis
    shift: int = 0           # integer mode: bucket edge 2**shift codes
    origin: np.ndarray | None = None   # float mode: lower corner (m)
    S: float = 0.0           # float mode: bucket edge (m)


def buckets_per_axis(N: int, extents) -> tuple:
    """About one prototype per bucket: B_a ~ N^(1/d) on the d axes of non-zero extent."""
    ext = [float(e) for e in extents]
    d = sum(1 for e in ext if e > 0)
    b = max(1, int(math.ceil(N ** (1.0 / max(d, 1)))))
    return tuple(b if e > 0 else 1 for e in ext)


def int_index(w: np.ndarray, r_w: int, per_bucket: float = 2.0) -> BucketIndex:
    """Bucket index for integer prototypes ``w`` (N, 3) of r_w-bit codes.

    Bucket edge 2**shift codes with shift chosen so that a uniform spread puts
    about ``per_bucket`` prototypes in a bucket.
    """
    w = np.ascontiguousarray(w)
    N = int(w.shape[0])
    target = max(1.0, (N / per_bucket) ** (1.0 / 3.0))
    shift = min(r_w, max(0, int(round(math.log2((1 << r_w) / target)))))
    Bn = ((1 << r_w) + (1 << shift) - 1) >> shift
    head = np.empty(Bn ** 3, dtype=np.int64)
    nxt = np.empty(N, dtype=np.int64)
    prv = np.empty(N, dtype=np.int64)
    bof = np.empty(N, dtype=np.int64)
    WK.build_int(w, np.int64(shift), np.int64(Bn), np.int64(Bn), np.int64(Bn), head, nxt, prv, bof)
    return BucketIndex(head, nxt, prv, bof, (Bn, Bn, Bn), shift=shift)


def float_index(w: np.ndarray, origin, extent) -> BucketIndex:
    """Bucket index for float prototypes ``w`` (N, 3) in the box origin + [0, extent] (m)."""
    N = int(w.shape[0])
    extent = np.asarray(extent, dtype=np.float64)
    B = buckets_per_axis(N, extent)
    S = float(max(extent[a] / B[a] for a in range(3) if extent[a] > 0))
    B = tuple(max(1, int(math.ceil(extent[a] / S - 1e-9))) if extent[a] > 0 else 1 for a in range(3))
    head = np.empty(B[0] * B[1] * B[2], dtype=np.int64)
    nxt = np.empty(N, dtype=np.int64)
    prv = np.empty(N, dtype=np.int64)
    bof = np.empty(N, dtype=np.int64)
    o = np.ascontiguousarray(np.asarray(origin, dtype=np.float64))
    WK.build_float(np.ascontiguousarray(w, dtype=np.float64), o, 1.0 / S, np.int64(B[0]), np.int64(B[1]),
                   np.int64(B[2]), head, nxt, prv, bof)
    return BucketIndex(head, nxt, prv, bof, B, origin=o, S=S)


def winners_codes(w: np.ndarray, r_w: int, xq: np.ndarray, index: BucketIndex | None = None) -> np.ndarray:
    """Exact winners (M,) of integer queries ``xq`` (M, 3) among prototypes ``w`` (ties: lowest index)."""
    w = np.ascontiguousarray(w)
    idx = index or int_index(w, r_w)
    out = np.empty(len(xq), dtype=np.int64)
    WK.winners_int(np.ascontiguousarray(xq, dtype=np.int64), w, idx.head, idx.nxt, np.int64(idx.shift),
                   *(np.int64(b) for b in idx.B), out)
    return out


def winners_float(w: np.ndarray, x: np.ndarray, origin, extent, index: BucketIndex | None = None) -> np.ndarray:
    """Exact winners (M,) of float queries ``x`` (M, 3) among float prototypes ``w``."""
    idx = index or float_index(w, origin, extent)
    out = np.empty(len(x), dtype=np.int64)
    WK.winners_float(np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(w, dtype=np.float64),
                     idx.head, idx.nxt, idx.origin, idx.S, *(np.int64(b) for b in idx.B), out)
    return out


@dataclass
class CsrIndex:
    """Static bucket layout for lookups (see ``_winner_kernels.build_csr``)."""

    ws: np.ndarray
    order: np.ndarray
    start: np.ndarray
    B: tuple
    shift: int


def csr_index(w: np.ndarray, r_w: int, per_bucket: float = 2.0) -> CsrIndex:
    """Static CSR bucket index of integer prototypes ``w`` (N, 3) for lookups."""
    w = np.ascontiguousarray(w)
    N = int(w.shape[0])
    target = max(1.0, (N / per_bucket) ** (1.0 / 3.0))
    shift = min(r_w, max(0, int(round(math.log2((1 << r_w) / target)))))
    Bn = ((1 << r_w) + (1 << shift) - 1) >> shift
    start = np.empty(Bn ** 3 + 1, dtype=np.int64)
    order = np.empty(N, dtype=np.int64)
    ws = np.empty((N, 3), dtype=np.int64)
    WK.build_csr(w, np.int64(shift), np.int64(Bn), np.int64(Bn), np.int64(Bn), start, order, ws)
    return CsrIndex(ws, order, start, (Bn, Bn, Bn), shift)


def winners_codes_static(w: np.ndarray, r_w: int, xq: np.ndarray) -> np.ndarray:
    """:func:`winners_codes` through the static CSR layout (the lookup's path)."""
    idx = csr_index(w, r_w)
    out = np.empty(len(xq), dtype=np.int64)
    WK.winners_csr(np.ascontiguousarray(xq, dtype=np.int64), idx.ws, idx.order, idx.start, np.int64(idx.shift),
                   *(np.int64(b) for b in idx.B), out)
    return out
