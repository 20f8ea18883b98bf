"""Exact accelerated winner search (2.1) for off-grid prototypes: the bucket index.

The algorithm and its exactness argument are in :mod:`fixedpoint_som.lookup._search_kernels`:
a uniform grid of buckets over the positions (integer codes or float metres),
searched ring by ring until the distance bound to every unvisited bucket
exceeds the best distance found, so the winner equals brute force's (ties to
the lowest index).  :class:`BucketIndex` is the kernel view that every kernel
of that module takes; the builders here make its two layouts.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.lookup import _search_kernels as WK


class BucketIndex(NamedTuple):
    """Kernel view of a bucket grid over prototypes (numba specialises it by the type of ``coords``).

    Integer codes: ``coords`` int64, origin 0, S = 2**shift, down = shift, step 1, shrink 1, slack 0.
    Float metres: ``coords`` float64, origin the box corner, S the bucket edge, down = 1 / S, step 0,
    shrink 1 - 1e-12, slack 2**-40 (max|origin| + max B S).  Buckets hold *positions* p of
    ``coords`` (linked lists, or contiguous runs when ``end`` is an array); ``order[p]`` is the
    prototype's original index (module docstring of the kernels).
    """

    coords: np.ndarray       # (N, 3) int64 codes or float64 m
    order: np.ndarray        # (N,) int64 original index of position p
    head: np.ndarray         # (B0 B1 B2,) int64 first position of each bucket (learning layout: -1 if empty)
    end: object              # lookup layout: (B0 B1 B2,) int64 end of each bucket's run; learning layout: None
    nxt: np.ndarray          # learning layout: (N,) int64 next position in the bucket, -1 at the end (lookup: empty)
    prv: np.ndarray          # learning layout: (N,) int64 previous position, -1 at the head (lookup: empty)
    bof: np.ndarray          # learning layout: (N,) int64 bucket of position p (lookup: empty)
    origin: np.ndarray       # (3,) lower corner, the type of coords
    S: object                # bucket edge, the type of coords (codes: 2**shift)
    down: object             # bucket of a coordinate d: d >> down for codes (down = shift, int64), floor(d down) for m (1 / S)
    step: object             # code step: 1 (int) or 0.0 (float)
    shrink: object           # factor on distance bounds: 1 (int) or 1 - 1e-12 (float)
    slack: object            # absolute slack on distance bounds: 0 (int) or float
    B0: np.int64             # buckets per axis
    B1: np.int64
    B2: np.int64

    @property
    def B(self) -> tuple:
        return (int(self.B0), int(self.B1), int(self.B2))


def _view(coords, order, origin, S, B, static=False) -> BucketIndex:
    """A view over ``coords`` (int64 codes or float64 m) with unfilled buckets (``static``: the lookup layout)."""
    N = int(coords.shape[0])
    nb = B[0] * B[1] * B[2]
    integer = coords.dtype == np.int64
    if integer:
        shift = int(S).bit_length() - 1
        if 1 << shift != int(S):
            raise ValueError(f"an integer bucket edge must be a power of two, got {S}")
        extra = (np.int64(S), np.int64(shift), np.int64(1), np.int64(1), np.int64(0))
    else:
        slack = 2.0 ** -40 * (float(np.max(np.abs(origin))) + max(B) * float(S))
        extra = (float(S), 1.0 / float(S), 0.0, 1.0 - 1e-12, slack)
    nl = 0 if static else N
    start = np.empty(nb + 1, dtype=np.int64)       # static: head = start[:-1], end = start[1:] (adjacent in memory)
    return BucketIndex(coords, order, start[:nb], start[1:] if static else None,
                       np.empty(nl, dtype=np.int64), np.empty(nl, dtype=np.int64), np.empty(nl, dtype=np.int64),
                       origin, *extra,
                       np.int64(B[0]), np.int64(B[1]), np.int64(B[2]))


def _link(coords, order, origin, S, B) -> BucketIndex:
    """A view over ``coords`` with freshly linked lists (the learning layout)."""
    ix = _view(coords, order, origin, S, B)
    WK.bucket_link(ix)
    return ix


def _int_grid(N: int, r_w: int, per_bucket: float) -> tuple:
    """Bucket edge 2**shift codes (about ``per_bucket`` prototypes a bucket for a uniform spread) and B per axis."""
    target = max(1.0, (N / per_bucket) ** (1.0 / 3.0))
    shift = min(r_w, max(0, int(round(math.log2((1 << r_w) / target)))))
    Bn = ((1 << r_w) + (1 << shift) - 1) >> shift
    return 1 << shift, (Bn, Bn, Bn)


def buckets_per_axis(N: int, extents) -> tuple:
    """About one prototype per bucket: B_a ~ N^(1/d) on the d axes of non-zero extent."""
    ext = [float(e) for e in extents]
    d = sum(1 for e in ext if e > 0)
    b = max(1, int(math.ceil(N ** (1.0 / max(d, 1)))))
    return tuple(b if e > 0 else 1 for e in ext)


def int_index(w: np.ndarray, r_w: int, per_bucket: float = 2.0) -> BucketIndex:
    """Learning-layout bucket index of integer prototypes ``w`` (N, 3) of r_w-bit codes.

    Bucket edge 2**shift codes with shift chosen so that a uniform spread puts
    about ``per_bucket`` prototypes in a bucket.  ``coords`` is ``w`` itself
    when ``w`` is C-contiguous int64 (else an int64 copy); ``order`` = arange(N).
    """
    w = np.ascontiguousarray(w, dtype=np.int64)
    N = int(w.shape[0])
    S, B = _int_grid(N, r_w, per_bucket)
    return _link(w, np.arange(N, dtype=np.int64), np.zeros(3, dtype=np.int64), S, B)


def float_index(w: np.ndarray, origin, extent) -> BucketIndex:
    """Learning-layout bucket index of float prototypes ``w`` (N, 3) in the box origin + [0, extent] (m).

    ``coords`` is ``w`` itself when ``w`` is C-contiguous float64 (else a copy).
    """
    w = np.ascontiguousarray(w, dtype=np.float64)
    N = int(w.shape[0])
    extent = np.asarray(extent, dtype=np.float64)
    B = buckets_per_axis(N, extent)
    S = float(max(extent[a] / B[a] for a in range(3) if extent[a] > 0))
    B = tuple(max(1, int(math.ceil(extent[a] / S - 1e-9))) if extent[a] > 0 else 1 for a in range(3))
    o = np.ascontiguousarray(np.asarray(origin, dtype=np.float64))
    return _link(w, np.arange(N, dtype=np.int64), o, S, B)


def csr_index(w: np.ndarray, r_w: int, per_bucket: float = 2.0) -> BucketIndex:
    """Lookup-layout (static) bucket index of integer prototypes ``w`` (N, 3) of r_w-bit codes.

    The buckets of :func:`int_index`, with ``coords`` an int64 copy of ``w``
    sorted by bucket (stable), so each bucket's members are one contiguous run.
    """
    w = kernel_input(w, np.int64)                  # any integer codes: one int64, read-only type
    N = int(w.shape[0])
    S, B = _int_grid(N, r_w, per_bucket)
    ix = _view(np.empty((N, 3), dtype=np.int64), np.empty(N, dtype=np.int64), np.zeros(3, dtype=np.int64), S, B, True)
    WK.bucket_sort(w, ix)
    return ix


def winners_codes(w: np.ndarray, r_w: int, xq: np.ndarray, index: BucketIndex | None = None) -> np.ndarray:
    """Exact winners (M,) of integer queries ``xq`` (M, 3) among prototypes ``w`` (ties: lowest index)."""
    idx = index if index is not None else int_index(w, r_w)
    out = np.empty(len(xq), dtype=np.int64)
    WK.winners_exact(np.ascontiguousarray(xq, dtype=np.int64), idx, out)
    return out


def winners_float(w: np.ndarray, x: np.ndarray, origin, extent, index: BucketIndex | None = None) -> np.ndarray:
    """Exact winners (M,) of float queries ``x`` (M, 3) among float prototypes ``w``."""
    idx = index if index is not None else float_index(w, origin, extent)
    out = np.empty(len(x), dtype=np.int64)
    WK.winners_exact(np.ascontiguousarray(x, dtype=np.float64), idx, out)
    return out


def winners_codes_static(w: np.ndarray, r_w: int, xq: np.ndarray) -> np.ndarray:
    """:func:`winners_codes` through the static layout of :func:`csr_index` (the lookup's path)."""
    return winners_codes(w, r_w, xq, csr_index(w, r_w))
