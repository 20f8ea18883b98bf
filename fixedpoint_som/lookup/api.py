"""The integer table lookup, public API (validation and dtype handling).

The arithmetic is written down once, in :mod:`fixedpoint_som._lookup_kernels`;
this module converts inputs, picks the winner search and calls the kernel.
Results are the same for any number of numba threads: every query is
computed independently and written to its own output slot.
"""
from __future__ import annotations

import numpy as np

from fixedpoint_som.lookup import _kernels as LK
from fixedpoint_som.table import FixedTable

STATUS_CLAMPED = 1      # an input coordinate was outside the position code range
STATUS_SATURATED = 2    # an output joint code was saturated


def _search(table: FixedTable, search: str) -> bool:
    if search == "auto":
        return table.grid
    if search == "grid":
        if not table.grid:
            raise ValueError("grid search needs prototypes on a product lattice; use search='brute'")
        return True
    if search == "brute":
        return False
    raise ValueError(f"unknown search {search!r}; choose auto, grid, brute or exact")


def _use_exact(table: FixedTable, search: str) -> bool:
    """True for search='exact', and for 'auto' on off-grid (e.g. learned) prototypes.

    The exact bucket search (:mod:`fixedpoint_som.search`) returns the same
    winner as brute force, ties to the lowest index.
    """
    if search == "exact" and table.fmt.r_w > 30:
        raise ValueError("search='exact' compares squared code distances in int64 and needs r_w <= 30; "
                         "use search='brute'")
    return (search == "exact" or (search == "auto" and not table.grid)) and table.fmt.r_w <= 30


def _lookup_raw_exact(table: FixedTable, q: np.ndarray, out: np.ndarray, status: np.ndarray) -> None:
    from fixedpoint_som.lookup import _search_kernels as WK
    from fixedpoint_som.lookup.search import csr_index
    idx = csr_index(table.w, table.fmt.r_w)
    _, _, _, _, shifts, tmax = _kernel_args(table, False)
    WK.lookup_raw_exact(q, table.w, idx, table.records, shifts, tmax, np.int64(table.fmt.r_w), out, status)


def _kernel_args(table: FixedTable, grid: bool):
    f = table.fmt
    empty = np.zeros(1, dtype=np.int64)
    W0, W1, W2 = table.axes if grid else (empty, empty, empty)
    recip = np.array([(len(W) << 32) // ((1 << f.r_w) - 1) for W in (W0, W1, W2)], dtype=np.int64)
    shifts = np.array(f.gain_shift, dtype=np.int64)
    tmax = np.array([j.code_max for j in f.joints], dtype=np.int64)
    return W0, W1, W2, recip, shifts, tmax


MAX_BUCKETS = 1 << 16   # per axis; a product lattice needing more uses the walk of lookup_raw


def axis_buckets(W: np.ndarray, r_w: int):
    """Bucket table of one axis for :func:`fixedpoint_som._lookup_kernels.bucket_axis_winner`.

    ``W`` are the axis codes (strictly increasing).  T_k = floor((W_k + W_{k+1}) / 2) + 1
    is the first code nearer W_{k+1} than W_k (a tie stays with W_k, the lower index).
    The bucket width 2^shift is the largest power of two not above the smallest gap
    between thresholds, so a bucket holds at most one.  Returns (shift, base, thr), or
    None when more than ``MAX_BUCKETS`` buckets would be needed.
    """
    W = np.asarray(W, dtype=np.int64)
    T = (W[:-1] + W[1:]) // 2 + 1
    gap = int(np.diff(T).min()) if len(T) > 1 else 1 << r_w
    shift = min(gap.bit_length() - 1, r_w)
    nb = (((1 << r_w) - 1) >> shift) + 1
    if nb > MAX_BUCKETS:
        return None
    lo = np.arange(nb, dtype=np.int64) << shift
    base = np.searchsorted(T, lo, side="right").astype(np.int64)
    nxt = T[np.minimum(base, max(len(T) - 1, 0))] if len(T) else np.zeros(nb, np.int64)
    inside = (base < len(T)) & (nxt < lo + (1 << shift))
    thr = np.where(inside, nxt, np.int64(1) << 62).astype(np.int64)
    return shift, base, thr


def _grid_index(table: FixedTable):
    """The three axes' bucket tables (cached on the table), or None if any axis needs too many."""
    gi = getattr(table, "_grid_index_cache", None)
    if gi is None:
        tabs = [axis_buckets(W, table.fmt.r_w) for W in table.axes]
        gi = (False,) if any(t is None for t in tabs) else (
            True, np.array([t[0] for t in tabs], dtype=np.int64), *(a for t in tabs for a in t[1:]))
        table._grid_index_cache = gi
    return gi if gi[0] else None


def encode_positions(table: FixedTable, x) -> tuple[np.ndarray, np.ndarray]:
    """Position codes (M, 3) int64 of points ``x`` (M, 3) in metres, and a clamped flag per point.

    Nearest code (ties up), saturated to the code range.  NaN is refused.
    """
    x = _points(x)
    f = table.fmt.positions
    out = np.empty(x.shape, dtype=np.int64)
    clamped = np.empty(x.shape[0], dtype=np.bool_)
    LK.encode_positions(x, np.array([p.offset for p in f]), f[0].scale, np.int64(table.fmt.r_w),
                        out, clamped)
    return out, clamped


def _points(x) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"points must have shape (M, 3), got {np.shape(x)}")
    if not np.isfinite(a).all():
        raise ValueError("points contain NaN or infinite values")
    return np.ascontiguousarray(a)


def lookup_codes(table: FixedTable, xq, search: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Integer lookup of raw position codes ``xq`` (M, 3).

    Returns joint codes (M, 3) int64 and a status (M,) uint8: bit 0 when an
    input was clamped into the code range, bit 1 when an output saturated.
    """
    q = np.asarray(xq)
    if q.ndim == 1:
        q = q.reshape(1, -1)
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"raw inputs must have shape (M, 3), got {np.shape(xq)}")
    if q.dtype.kind not in "iu":
        if q.dtype.kind == "f" and np.isfinite(q).all() and np.all(q == np.round(q)):
            q = q.astype(np.int64)
        else:
            raise ValueError("raw inputs must be integers")
    # int64 without a copy when already int64; the kernels clamp every code to the range
    # [0, 2^r_w - 1] first, so any int64 is a valid input (uint64 beyond 2^62 is capped)
    if q.dtype.kind == "u":
        q = np.minimum(q, np.uint64(2 ** 62)).astype(np.int64)
    q = np.ascontiguousarray(q, dtype=np.int64)
    if _use_exact(table, search):
        out = np.empty(q.shape, dtype=np.int64)
        status = np.empty(q.shape[0], dtype=np.uint8)
        _lookup_raw_exact(table, q, out, status)
        return out, status
    grid = _search(table, search)
    W0, W1, W2, recip, shifts, tmax = _kernel_args(table, grid)
    out = np.empty(q.shape, dtype=np.int64)
    status = np.empty(q.shape[0], dtype=np.uint8)
    gi = _grid_index(table) if grid else None
    if gi is not None:
        LK.lookup_grid(q, W0, W1, W2, *gi[1:], table.records, shifts, tmax, np.int64(table.fmt.r_w),
                       out, status)
        return out, status
    LK.lookup_raw(q, grid, W0, W1, W2, recip, table.w, table.records, shifts, tmax,
                  np.int64(table.fmt.r_w), out, status)
    return out, status


def decode_joints(table: FixedTable, codes) -> np.ndarray:
    """Joint angles (rad) of joint codes (M, 3)."""
    c = np.asarray(codes)
    return np.stack([table.fmt.joints[i].dequantise(c[:, i]) for i in range(3)], axis=1)


def lookup(table: FixedTable, x, search: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (rad) for wrist positions ``x`` (M, 3) in metres, and the status per point."""
    xq, clamped = encode_positions(table, x)
    codes, status = lookup_codes(table, xq, search)
    status = status | clamped.astype(np.uint8)
    return decode_joints(table, codes), status
