"""Answering a query on a vertex table (trilinear, blend, curvature): the integer lookup and its float reference.

The arithmetic is the docstring of :mod:`fixedpoint_som.table.kinds.vertex`, written once in
:mod:`fixedpoint_som.lookup._vertex_kernels`; a vertex table indexes its cell directly (no
winner search).  Status bits as :func:`fixedpoint_som.lookup.lookup_codes`: bit 0 an input was
clamped into [0, 2^r_w - 1] (or a point lay outside the cube), bit 1 an output saturated.
"""
from __future__ import annotations

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.table.kinds import CORRECTED, VERTEX_KINDS, VertexFloat, VertexTable, build_vertex_float, \
    quantise_vertex, vertex_points

from . import _vertex_kernels as VK
from .api import encode_positions, lookup, raw_codes, winners


def _table(table) -> VertexTable:
    if not isinstance(table, VertexTable):
        raise TypeError(f"expected a VertexTable, got {type(table).__name__}")
    return table


def vertex_lookup_codes(table: VertexTable, xq) -> tuple[np.ndarray, np.ndarray]:
    """Integer lookup of raw position codes (M, 3): joint codes (M, 3) int64, status (M,) uint8."""
    q = raw_codes(xq)   # the one validation of raw inputs
    out = np.empty(q.shape, dtype=np.int64)
    status = np.empty(q.shape[0], dtype=np.uint8)
    VK.lookup_raw(_table(table).kernel_view, q, out, status)
    return out, status


def vertex_unsaturated_codes(table: VertexTable, xq) -> np.ndarray:
    """Joint codes (M, 3) int64 of raw position codes (M, 3) *before* the output saturation: a code below 0 or
    above the joint's largest code is where :func:`vertex_lookup_codes` saturates it (status bit 1)."""
    q = raw_codes(xq)
    out = np.empty(q.shape, dtype=np.int64)
    VK.unsaturated_raw(_table(table).kernel_view, q, out)
    return out


def vertex_correction_terms(table: VertexTable, xq) -> np.ndarray:
    """Per raw position code (M, 3) the correction terms E_a of every joint row, (M, 3, 3) int64 ``[m, j, a]``
    (units 2^-2F of the stored codes; zeros for a kind without a correction)."""
    q = raw_codes(xq)
    out = np.empty((q.shape[0], 3, 3), dtype=np.int64)
    VK.correction_terms_raw(_table(table).kernel_view, q, out)
    return out


def vertex_lookup(table: VertexTable, x) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (rad) of wrist positions x (M, 3) m and the status per point."""
    xq, clamped = encode_positions(_table(table).position_view, x)
    codes, status = vertex_lookup_codes(table, xq)
    th = np.stack([table.fmt.joints[i].dequantise(codes[:, i]) for i in range(3)], axis=1)
    return th, status | clamped.astype(np.uint8)


def vertex_float_lookup(vf: VertexFloat, x) -> np.ndarray:
    """The float reference of a vertex kind: unquantised interpolation at x (M, 3) m, rad."""
    x = kernel_input(np.asarray(x, dtype=np.float64).reshape(-1, 3), np.float64)
    if not np.isfinite(x).all():
        raise ValueError("points contain NaN or infinite values")
    out = np.empty(x.shape)
    VK.lookup_float(kernel_input(vf.theta, np.float64), kernel_input(vf.correction, np.float64), vf.mode, np.array(vf.shape, np.int64),
                    np.ascontiguousarray(vf.workspace.origin, dtype=np.float64), vf.cell, x, out)
    return out


def vertex_errors(table, points, true_theta) -> tuple[np.ndarray, np.ndarray]:
    """Per-point Cartesian (m) and joint (rad) errors of a VertexTable (integer) or VertexFloat (float)."""
    x = kernel_input(points, np.float64)
    th = kernel_input(true_theta, np.float64)
    cart = np.empty(len(x))
    joint = np.empty(len(x))
    geom = table.workspace.arm.kernel_view   # the arm (robot.ArmView), for fk_scalar
    if isinstance(table, VertexFloat):
        VK.eval_float(kernel_input(table.theta, np.float64), kernel_input(table.correction, np.float64), table.mode, np.array(table.shape, np.int64),
                      np.ascontiguousarray(table.workspace.origin, dtype=np.float64), table.cell, x, th, geom,
                      cart, joint)
    else:
        VK.eval_fixed(_table(table).kernel_view, x, th, geom, cart, joint)
    return cart, joint


def resample_llm(table, kind: str, n, r_w: int | None = None, r_theta: int | None = None, r_A: int | None = None):
    """A vertex table of ``kind`` resampled from an llm table (e.g. a learned map; docs/kinds.md).

    Theta at every vertex is the llm table's own answer there (its integer lookup, dequantised:
    the winner's local linear model (4.1)); for ``blend`` the gradient at a vertex is the
    winner's A.  Resolutions default to the llm table's.
    """
    if kind not in VERTEX_KINDS:
        raise ValueError(f"unknown vertex kind {kind!r}; choose {', '.join(VERTEX_KINDS)}")
    ws = table.workspace
    p = vertex_points(ws, n)
    th, _ = lookup(table, p)
    G = np.zeros((len(p), 3, 3))
    if kind in CORRECTED:
        c = winners(table, p)
        A = np.stack([table.A[:, i, :].astype(np.float64) * table.fmt.gain_scale(i) for i in range(3)], axis=1)
        G = A[c]
    vf = build_vertex_float(ws, kind, n, th, G)
    f = table.fmt
    return quantise_vertex(vf, r_w or f.r_w, r_theta or f.r_theta, r_A or f.r_A,
                           meta={"source": f"resampled from {table.meta.get('source', 'llm')}"})
