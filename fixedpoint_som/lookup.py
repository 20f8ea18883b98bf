"""The integer table lookup, public API (validation and dtype handling).

The arithmetic is written down once, in :mod:`fixedpoint_som._lookup_kernels`;
this module converts inputs, picks the winner search and calls the kernel.
Results are the same for any number of numba threads: every query is
computed independently and written to its own output slot.
"""
from __future__ import annotations

import numpy as np

from . import _lookup_kernels as LK
from .table import FixedTable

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
    from . import _winner_kernels as WK
    from .search import csr_index
    idx = csr_index(table.w, table.fmt.r_w)
    _, _, _, _, shifts, tmax = _kernel_args(table, False)
    WK.lookup_raw_exact(q, table.w, idx.ws, idx.order, idx.start, np.int64(idx.shift), *(np.int64(b) for b in idx.B),
                        table.records, shifts, tmax, np.int64(table.fmt.r_w), out, status)


def _kernel_args(table: FixedTable, grid: bool):
    f = table.fmt
    empty = np.zeros(1, dtype=np.int64)
    W0, W1, W2 = table.axes if grid else (empty, empty, empty)
    recip = np.array([(len(W) << 32) // ((1 << f.r_w) - 1) for W in (W0, W1, W2)], dtype=np.int64)
    shifts = np.array(f.gain_shift, dtype=np.int64)
    tmax = np.array([j.code_max for j in f.joints], dtype=np.int64)
    return W0, W1, W2, recip, shifts, tmax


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
    # bring the inputs into int64 without a copy when they are already int64 and moderate;
    # values beyond +-2^62 are clipped first (the kernels clamp to the code range anyway)
    if q.dtype.kind == "u":
        q = np.minimum(q, np.uint64(2 ** 62)).astype(np.int64)
    q = np.ascontiguousarray(q, dtype=np.int64)
    if q.size and (q.min() < -(2 ** 62) or q.max() > 2 ** 62):
        q = np.clip(q, -(2 ** 62), 2 ** 62)
    if _use_exact(table, search):
        out = np.empty(q.shape, dtype=np.int64)
        status = np.empty(q.shape[0], dtype=np.uint8)
        _lookup_raw_exact(table, q, out, status)
        return out, status
    grid = _search(table, search)
    W0, W1, W2, recip, shifts, tmax = _kernel_args(table, grid)
    out = np.empty(q.shape, dtype=np.int64)
    status = np.empty(q.shape[0], dtype=np.uint8)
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
