"""The integer table lookup, public API (validation and dtype handling).

The arithmetic is written down once, in :mod:`fixedpoint_som.lookup._kernels`;
this module converts inputs, picks the winner search and calls the kernel
with the table's kernel view (:attr:`fixedpoint_som.table.FixedTable.kernel_view`,
built once per table).  Every function taking a ``table`` also takes a
:class:`fixedpoint_som.table.FixedView` (e.g. one built by
:func:`fixedpoint_som.table.fixed_view` of a few neurons).  Results are the same
for any number of numba threads: every query is computed independently and
written to its own output slot.
"""
from __future__ import annotations

import weakref

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.lookup import _kernels as LK
from fixedpoint_som.table import MAX_BUCKETS, FixedTable, FixedView, FloatTable, axis_buckets  # noqa: F401

STATUS_CLAMPED = 1      # an input coordinate was outside the position code range
STATUS_SATURATED = 2    # an output joint code was saturated
SEARCHES = ("auto", "grid", "brute", "exact")


def _view(table) -> FixedView:
    if isinstance(table, FixedView):
        return table
    if isinstance(table, FixedTable):
        return table.kernel_view
    raise TypeError(f"expected a FixedTable or FixedView, got {type(table).__name__}")


def _use_grid(v: FixedView, search: str) -> bool:
    if search == "auto":
        return v.grid
    if search == "grid":
        if not v.grid:
            raise ValueError("grid search needs prototypes on a product lattice; use search='brute'")
        return True
    if search == "brute":
        return False
    raise ValueError(f"unknown search {search!r}; choose auto, grid, brute or exact")


def _use_exact(v: FixedView, search: str) -> bool:
    """True for search='exact', and for 'auto' on off-grid (e.g. learned) prototypes.

    The exact bucket search (:mod:`fixedpoint_som.lookup.search`) returns the same
    winner as brute force, ties to the lowest index.
    """
    if search == "exact" and v.rw > 30:
        raise ValueError("search='exact' compares squared code distances in int64 and needs r_w <= 30; "
                         "use search='brute'")
    return (search == "exact" or (search == "auto" and not v.grid)) and v.rw <= 30


_EXACT_INDEX: dict = {}   # id(w) -> (weakref to w, r_w, the static bucket index of w)


def _csr(v: FixedView):
    """The exact search's static bucket index of ``v.w``, built once per read-only prototype array.

    A table's arrays are read-only (FixedTable), so its index cannot go stale; a view
    over writeable arrays gets a fresh index on every call.
    """
    from fixedpoint_som.lookup.search import csr_index
    w, rw = v.w, int(v.rw)
    if w.flags.writeable:
        return csr_index(w, rw)
    key = id(w)
    hit = _EXACT_INDEX.get(key)
    if hit is not None and hit[0]() is w and hit[1] == rw:
        return hit[2]
    idx = csr_index(w, rw)
    _EXACT_INDEX[key] = (weakref.ref(w, lambda _, k=key: _EXACT_INDEX.pop(k, None)), rw, idx)
    return idx


def _lookup_raw_exact(v: FixedView, q: np.ndarray, out: np.ndarray, status: np.ndarray) -> None:
    from fixedpoint_som.lookup import _search_kernels as WK
    WK.lookup_raw_exact(q, v.w, _csr(v), v.rec, v.shifts, v.tmax, v.rw, out, status)


def _points(x) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"points must have shape (M, 3), got {np.shape(x)}")
    if not np.isfinite(a).all():
        raise ValueError("points contain NaN or infinite values")
    return kernel_input(a, np.float64)


def raw_codes(xq, width: int | None = None) -> np.ndarray:
    """Raw position codes as C-contiguous int64 (M, 3): the one validation of raw inputs (the lookup,
    the table kinds, the neural chip, the emulated controller).

    Any integers (or integer-valued floats); one point may be given as a (3,) row.  The kernels
    clamp every code to [0, 2^r_w - 1] first, so any int64 is a valid input (uint64 beyond 2^62 is
    capped).  ``width`` (32 for the C API's ``int32_t``): values outside the signed ``width``-bit
    range are refused.  ValueError (one line) otherwise.
    """
    q = np.asarray(xq)
    if q.ndim == 1:
        q = q.reshape(1, -1)
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"raw inputs must have shape (M, 3), got {np.shape(xq)}")
    if q.dtype.kind not in "iu":
        if q.dtype.kind == "f" and np.isfinite(q).all() and np.all(q == np.round(q)) and \
                (q.size == 0 or np.abs(q).max() < 2.0 ** 63):
            q = q.astype(np.int64)
        else:
            raise ValueError(f"raw inputs must be integers, got {q.dtype}")
    if width is not None and q.size and (q.min() < -(1 << (width - 1)) or q.max() > (1 << (width - 1)) - 1):
        raise ValueError(f"raw inputs of the C API are int{width}_t: values outside "
                         f"[-2^{width - 1}, 2^{width - 1} - 1]")
    # int64 without a copy when already int64; read-only, so the kernels see one type (formats.kernel_input)
    if q.dtype.kind == "u":
        q = np.minimum(q, np.uint64(2 ** 62)).astype(np.int64)
    return kernel_input(q, np.int64)


def encode_positions(table, x) -> tuple[np.ndarray, np.ndarray]:
    """Position codes (M, 3) int64 of points ``x`` (M, 3) in metres, and a clamped flag per point.

    Nearest code (ties up), saturated to the code range.  NaN is refused.
    """
    v = _view(table)
    x = _points(x)
    out = np.empty(x.shape, dtype=np.int64)
    clamped = np.empty(x.shape[0], dtype=np.bool_)
    LK.encode_positions(v, x, out, clamped)
    return out, clamped


def lookup_codes_into(table, q: np.ndarray, out: np.ndarray, status: np.ndarray, search: str = "auto") -> None:
    """:func:`lookup_codes` into preallocated outputs, with no conversion of the inputs.

    ``q`` (M, 3) C-contiguous int64 raw codes, ``out`` (M, k) int64 (k the table's joints), ``status`` (M,) uint8.
    """
    v = _view(table)
    M = q.shape[0] if q.ndim == 2 else -1
    k = v.tmax.shape[0]
    if not (q.dtype == np.int64 and q.ndim == 2 and q.shape[1] == 3 and q.flags.c_contiguous):
        raise ValueError("raw inputs must be a C-contiguous int64 array of shape (M, 3)")
    if not (out.dtype == np.int64 and out.shape == (M, k) and status.dtype == np.uint8 and status.shape == (M,)):
        raise ValueError(f"outputs must be int64 of shape ({M}, {k}) and uint8 of shape ({M},)")
    q = kernel_input(q, np.int64)   # a read-only view (no copy): one kernel type for any caller's array
    if _use_exact(v, search):
        _lookup_raw_exact(v, q, out, status)
        return
    grid = _use_grid(v, search)
    if grid and v.buckets:
        LK.joint_kernel("lookup_grid", k)(v, q, out, status)
    else:
        LK.joint_kernel("lookup_raw", k)(v, grid, q, out, status)


def lookup_codes(table, xq, search: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Integer lookup of raw position codes ``xq`` (M, 3).

    Returns joint codes (M, k) int64 (k the table's joints, 3 for the paper's) and a status (M,) uint8:
    bit 0 when an input was clamped into the code range, bit 1 when an output saturated.
    """
    q = raw_codes(xq)
    out = np.empty((q.shape[0], _view(table).tmax.shape[0]), dtype=np.int64)
    status = np.empty(q.shape[0], dtype=np.uint8)
    lookup_codes_into(table, q, out, status, search)
    return out, status


def winner_codes(table, xq, search: str = "auto") -> np.ndarray:
    """The winner (2.1) of raw position codes ``xq`` (M, 3): flat neuron index (M,) int64.

    Codes are clamped into the range first; the same winner the lookup uses
    (grid, brute force or exact search, ties to the lowest index).
    """
    v = _view(table)
    q = raw_codes(xq)
    out = np.empty(q.shape[0], dtype=np.int64)
    if _use_exact(v, search):
        from fixedpoint_som.lookup.search import winners_codes
        return winners_codes(v.w, int(v.rw), np.clip(q, 0, int(v.code_max)), _csr(v))
    LK.winners_raw(v, _use_grid(v, search), q, out)
    return out


def winners(table, x, search: str = "auto") -> np.ndarray:
    """The integer lookup's winner (2.1) for points ``x`` (M, 3) in metres: flat neuron index (M,) int64."""
    xq, _ = encode_positions(table, x)
    return winner_codes(table, xq, search)


def lookup_given_winners(table, x, win) -> tuple[np.ndarray, np.ndarray]:
    """The integer lookup of points ``x`` (M, 3) in metres with the winner of each given.

    Steps 2-5 of the lookup (position codes, integer (4.1), saturation) with neuron
    ``win[m]`` answering ``x[m]``: joint codes (M, k) int64 and the status (M,) uint8.
    """
    v = _view(table)
    xq, clamped = encode_positions(v, x)
    c = kernel_input(np.asarray(win, dtype=np.int64).reshape(-1), np.int64)
    if c.shape[0] != xq.shape[0]:
        raise ValueError(f"{xq.shape[0]} points but {c.shape[0]} winners")
    if c.size and (c.min() < 0 or c.max() >= v.w.shape[0]):
        raise ValueError(f"winners must be neuron indices in [0, {v.w.shape[0] - 1}]")
    out = np.empty((xq.shape[0], v.tmax.shape[0]), dtype=np.int64)
    status = np.empty(xq.shape[0], dtype=np.uint8)
    LK.lookup_given(v, xq, c, out, status)
    return out, status | clamped.astype(np.uint8)


def linear_float_batch(ft: FloatTable, win, x) -> np.ndarray:
    """(4.1) in float64 with the winners given: Theta_c + A_c (x - w_c) (M, k) rad for c = ``win``, x in m."""
    x = _points(x)
    c = kernel_input(np.asarray(win, dtype=np.int64).reshape(-1), np.int64)
    if c.shape[0] != x.shape[0]:
        raise ValueError(f"{x.shape[0]} points but {c.shape[0]} winners")
    if c.size and (c.min() < 0 or c.max() >= ft.N):
        raise ValueError(f"winners must be neuron indices in [0, {ft.N - 1}]")
    fv = ft.kernel_view
    out = np.empty((x.shape[0], ft.k), dtype=np.float64)
    LK.linear_float_batch(fv.w, fv.theta, fv.A, c, x, out)
    return out


def evaluate_points(table, points, true_theta, search: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Per-point Cartesian error |FK(Theta(x)) - x| (m) and joint error max_i |Theta_i(x) - true_i| (rad).

    ``table`` a FixedTable (the integer lookup by ``search``) or a FloatTable
    (the unquantised lookup (4.1) on its regular lattice; ``search`` unused);
    ``points`` (M, 3) m and ``true_theta`` (M, k) rad, the exact joint angles of the table's k joints
    (NaN where there is none: the joint error is then NaN).  FK is the arm's of the table's k joints
    (``ArmModel.table_kernel_view``).
    """
    x = _points(points)
    th = kernel_input(true_theta, np.float64)
    k = int(table.theta.shape[1])
    if th.shape != (x.shape[0], k):
        raise ValueError(f"true joint angles must have shape {(x.shape[0], k)}, got {th.shape}")
    cart = np.empty(len(x))
    joint = np.empty(len(x))
    arm = table.workspace.require_arm("the error of a table")
    if arm.k != k:
        raise ValueError(f"a table of {k} joints on an arm whose table answers {arm.k}")
    geom = arm.table_kernel_view   # the arm's table joints (robot.ArmView), for fk_vec
    if isinstance(table, FloatTable):
        LK.eval_float(table.kernel_view, x, th, geom, cart, joint)
        return cart, joint
    v = _view(table)
    if _use_exact(v, search):
        from fixedpoint_som.lookup import _search_kernels as WK
        WK.eval_fixed_exact(x, th, geom, v.pos_offset, v.pos_scale, v.rw, v.w, _csr(v), v.rec, v.shifts, v.tmax,
                            v.th_offset, v.th_scale, cart, joint)
        return cart, joint
    LK.eval_fixed(v, _use_grid(v, search), x, th, geom, cart, joint)
    return cart, joint


def decode_joints(table, codes) -> np.ndarray:
    """Joint angles (rad) of joint codes (M, k)."""
    c = np.asarray(codes)
    if isinstance(table, FixedView):
        return table.th_offset + table.th_scale * c.astype(np.float64)
    return np.stack([table.fmt.joints[i].dequantise(c[:, i]) for i in range(table.fmt.k)], axis=1)


def lookup(table, x, search: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (rad) for wrist positions ``x`` (M, 3) in metres, and the status per point."""
    xq, clamped = encode_positions(table, x)
    codes, status = lookup_codes(table, xq, search)
    status = status | clamped.astype(np.uint8)
    return decode_joints(table, codes), status


def float_lookup(ft: FloatTable, x) -> np.ndarray:
    """The float reference of the paper's table: (4.1) in float64 at the exact nearest prototype of each x (M, 3) m, rad."""
    from fixedpoint_som.lookup.search import winners_float
    x = _points(x)
    ws = ft.workspace
    win = winners_float(ft.w, x, ws.origin, np.full(3, float(ws.edge)))
    return linear_float_batch(ft, win, x)
