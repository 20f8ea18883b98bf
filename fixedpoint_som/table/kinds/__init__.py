"""Table kinds: one interface object per kind, and the registry ``KINDS`` (llm, trilinear, blend, curvature).

A kind says how a table is built from the workspace, quantised, stored (its (5.1)
counterpart), answered (integer kernel and float reference) and measured (the error
protocol of :mod:`fixedpoint_som.measure`); its memory image, range plan and C export are in
``firmware_model.kinds`` (the target side: one entry per kind), keyed by the same names.

========== ========================================================== ===========================
kind       stores                                                     answer
========== ========================================================== ===========================
llm        w, Theta, A at the N = n^3 neurons (the paper's table)     nearest neuron's (4.1)
trilinear  Theta at the (n+1)^3 cell corners                          trilinear interpolation
blend      Theta and G = d theta/d x at the (n+1)^3 cell corners      trilinear + 1/2 blend of the
                                                                      vertex models' linear terms
curvature  Theta and D = G(v) - G(v + e_a) along the cell edges       the blend rule from D
========== ========================================================== ===========================

The arithmetic of the vertex kinds is in :mod:`.vertex` (docstring) and ``docs/kinds.md``.
A table file without a ``kind`` field is ``llm``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import core as _core
from .. import storage as _storage
from . import _kernels as _K
from .vertex import (  # noqa: F401
    CORRECTED,
    MAX_FRAC_BITS,
    VERTEX_KINDS,
    VertexFloat,
    VertexFormat,
    VertexTable,
    bits_per_vertex,
    build_vertex_float,
    build_vertex_table,
    edge_differences,
    frac_bits,
    quantise_vertex,
    vertex_points,
    vertex_storage_bits,
    vertices,
)

DEFAULT_KIND = "llm"


class KindError(ValueError):
    """An unknown table kind, or a kind a command cannot take; ``kind`` and ``choices`` are the facts."""

    def __init__(self, kind, choices=None, what: str | None = None):
        self.kind, self.choices, self.what = kind, tuple(choices or ()), what
        if what:
            msg = f"{what} takes only {', '.join(self.choices)} tables, not {kind!r}"
        else:
            msg = f"unknown table kind {kind!r}; choose {', '.join(self.choices)}"
        super().__init__(msg)


@dataclass(frozen=True)
class TableKind:
    """The interface of one table kind (every member a plain function)."""

    name: str
    summary: str
    entries: Callable          # n -> number of stored entries (neurons or vertices)
    bits_per_entry: Callable   # (r_w, r_theta, r_A) -> bits per entry
    storage_bits: Callable     # (n, r_w, r_theta, r_A) -> bits: (5.1) or its counterpart
    build_float: Callable      # (ws, n) -> unquantised table
    quantise: Callable         # (float table, r_w, r_theta, r_A) -> integer table
    uses_r_w_storage: bool     # r_w is stored (llm) or only the input format (vertex kinds)
    uses_r_A: bool

    def build(self, ws, n, r_w: int, r_theta: int, r_A: int):
        """The integer table of this kind on lattice/grid ``n`` at the given resolutions."""
        return self.quantise(self.build_float(ws, n), r_w, r_theta, r_A)


def _vertex_kind(name, summary, uses_A):
    return TableKind(
        name, summary, entries=vertices,
        bits_per_entry=lambda r_w, r_theta, r_A, _k=name: bits_per_vertex(_k, r_theta, r_A),
        storage_bits=lambda n, r_w, r_theta, r_A, _k=name: vertex_storage_bits(_k, n, r_theta, r_A),
        build_float=lambda ws, n, _k=name: build_vertex_float(ws, _k, n),
        quantise=lambda ft, r_w, r_theta, r_A: quantise_vertex(ft, r_w, r_theta, r_A),
        uses_r_w_storage=False, uses_r_A=uses_A)


KINDS = {
    "llm": TableKind("llm", "the paper's table: w, Theta, A per neuron, nearest neuron's local linear model (4.1)",
                     entries=_storage.neurons, bits_per_entry=_storage.bits_per_neuron,
                     storage_bits=_storage.storage_bits, build_float=_core.build_converged,
                     quantise=_core.quantise_table, uses_r_w_storage=True, uses_r_A=True),
    "trilinear": _vertex_kind("trilinear", "Theta at the cell corners, integer trilinear interpolation", False),
    "blend": _vertex_kind("blend", "Theta and d theta/dx at the cell corners: trilinear + half the blend of the "
                          "vertex models' linear terms (exact for quadratics)", True),
    "curvature": _vertex_kind("curvature", "Theta and the gradient differences along the cell edges at the cell "
                              "corners: the blend rule with what enters it stored (smaller codes, half the loads)",
                              True),
}


def get_kind(name) -> TableKind:
    """The :class:`TableKind` called ``name`` (KindError if none)."""
    k = KINDS.get(str(name).strip().lower() if name is not None else DEFAULT_KIND)
    if k is None:
        raise KindError(name, KINDS)
    return k


def parse_kinds(text) -> list[str]:
    """Kind names from 'llm,trilinear' (or a sequence), validated, in order, without repeats."""
    parts = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for p in parts:
        k = get_kind(p).name
        if k not in out:
            out.append(k)
    if not out:
        raise KindError("", KINDS)
    return out


def kind_of(table) -> str:
    """The kind of a table (FixedTable/FloatTable: llm)."""
    if isinstance(table, (VertexTable, VertexFloat)):
        return table.kind
    return "llm"


def build_kind_table(ws, kind: str, n, r_w: int, r_theta: int, r_A: int):
    """The integer table of ``kind`` (see :data:`KINDS`)."""
    return get_kind(kind).build(ws, n, r_w, r_theta, r_A)


def require_llm(table, what: str) -> None:
    """KindError unless ``table`` is an llm table: for commands that exist only for the paper's table."""
    k = kind_of(table)
    if k != "llm":
        raise KindError(k, ("llm",), what)


# ------------------------------------------------------------------- answering a query

def vertex_lookup_codes(table: VertexTable, xq) -> tuple[np.ndarray, np.ndarray]:
    """Integer lookup of raw position codes (M, 3): joint codes (M, 3) int64, status (M,) uint8.

    Status bit 0: an input was clamped into [0, 2^r_w - 1]; bit 1: an output saturated (blend only).
    """
    from fixedpoint_som.lookup import raw_codes   # the one validation of raw inputs
    q = raw_codes(xq)
    out = np.empty(q.shape, dtype=np.int64)
    status = np.empty(q.shape[0], dtype=np.uint8)
    _K.lookup_raw(table.kernel_view, q, out, status)
    return out, status


def lookup_codes(table, xq, search: str = "auto"):
    """Raw-code lookup of any kind (``search`` is the llm table's winner search; vertex kinds have none)."""
    if isinstance(table, VertexTable):
        return vertex_lookup_codes(table, xq)
    from fixedpoint_som.lookup import lookup_codes as llm_codes
    return llm_codes(table, xq, search)


def lookup(table, x, search: str = "auto"):
    """Joint angles (rad) of wrist positions x (M, 3) m and the status per point, any kind."""
    from fixedpoint_som.lookup import encode_positions
    from fixedpoint_som.lookup import lookup as llm_lookup
    if not isinstance(table, VertexTable):
        return llm_lookup(table, x, search)
    xq, clamped = encode_positions(table_position_view(table), x)
    codes, status = vertex_lookup_codes(table, xq)
    th = np.stack([table.fmt.joints[i].dequantise(codes[:, i]) for i in range(3)], axis=1)
    return th, status | clamped.astype(np.uint8)


def table_position_view(table: VertexTable):
    """A one-neuron llm view in the table's position format, for :func:`fixedpoint_som.lookup.encode_positions`."""
    f = table.fmt.base
    one = np.zeros((1, 3), dtype=np.int64)
    return _core.fixed_view(f, one, one, np.zeros((1, 3, 3), dtype=np.int64))


def float_lookup(vf: VertexFloat, x) -> np.ndarray:
    """The float reference of a vertex kind: unquantised interpolation at x (M, 3) m, rad."""
    x = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1, 3))
    if not np.isfinite(x).all():
        raise ValueError("points contain NaN or infinite values")
    out = np.empty(x.shape)
    _K.lookup_float(vf.theta, _float_G(vf), _mode(vf), np.array(vf.shape, np.int64),
                    np.ascontiguousarray(vf.workspace.origin, dtype=np.float64), vf.cell, x, out)
    return out


def _mode(vf) -> int:
    return VERTEX_KINDS.index(vf.kind)


def _float_G(vf) -> np.ndarray:
    return vf.D if vf.kind == "curvature" else vf.G


# ------------------------------------------------------------------- the error protocol

def vertex_errors(table, points, true_theta) -> tuple[np.ndarray, np.ndarray]:
    """Per-point Cartesian (m) and joint (rad) errors of a VertexTable (integer) or VertexFloat (float)."""
    x = np.ascontiguousarray(points, dtype=np.float64)
    th = np.ascontiguousarray(true_theta, dtype=np.float64)
    cart = np.empty(len(x))
    joint = np.empty(len(x))
    geom = table.workspace.arm.kernel_view   # the arm (robot.ArmView), for fk_scalar
    if isinstance(table, VertexFloat):
        _K.eval_float(table.theta, _float_G(table), _mode(table), np.array(table.shape, np.int64),
                      np.ascontiguousarray(table.workspace.origin, dtype=np.float64), table.cell, x, th, geom,
                      cart, joint)
    else:
        _K.eval_fixed(table.kernel_view, x, th, geom, cart, joint)
    return cart, joint


def evaluate_vertex(table, ts=None, n_random: int | None = None, seed: int | None = None,
                    bound: bool = False) -> dict:
    """Error statistics of a vertex table under the protocol of :mod:`fixedpoint_som.measure` (same points).

    The test set of a grid of n cells is the llm protocol's for lattice n: its corners are the vertices.
    As for an llm table (protocol version 2), an integer table's e_max also takes the exact code
    errors of the worst samples' codes, their cells' corner codes and a local ascent from them
    (:func:`fixedpoint_som.certify.vertex.vertex_worst_case`).  ``bound``: also the certified bounds
    e_bound_mm and e_joint_bound_deg (:func:`fixedpoint_som.certify.certify`, docs/certify.md section 9).
    """
    import math

    from fixedpoint_som.measure.protocol import (
        ASCENT_CELLS,
        ASCENT_STARTS,
        ASCENT_STEPS,
        DEFAULT_RANDOM,
        DEFAULT_SEED,
        summarise,
        test_points,
    )
    ts = ts or test_points(table.workspace, table.shape, DEFAULT_RANDOM if n_random is None else n_random,
                           DEFAULT_SEED if seed is None else seed)
    cart, joint = vertex_errors(table, ts.points, ts.theta)
    st = summarise(cart, joint, prefix="e_la" if isinstance(table, VertexFloat) else "e")
    if isinstance(table, VertexTable):
        from fixedpoint_som.certify import certify
        from fixedpoint_som.certify.vertex import vertex_worst_case
        worst = vertex_worst_case(table, ts.points, cart, ASCENT_STARTS, ASCENT_STEPS, ASCENT_CELLS)
        st["e_max_mm"] = max(st["e_max_mm"], worst * 1000.0)
        if bound:
            cert = certify(table)
            st["e_bound_mm"] = cert.bound * 1000.0
            st["e_joint_bound_deg"] = math.degrees(cert.joint_bound)
    return st


def resample_llm(table, kind: str, n, r_w: int | None = None, r_theta: int | None = None, r_A: int | None = None):
    """A vertex table of ``kind`` resampled from an llm table (e.g. a learned map; docs/kinds.md).

    Theta at every vertex is the llm table's own answer there (its integer lookup, dequantised:
    the winner's local linear model (4.1)); for ``blend`` the gradient at a vertex is the
    winner's A.  Resolutions default to the llm table's.
    """
    from fixedpoint_som.lookup import winners
    if kind not in VERTEX_KINDS:
        raise KindError(kind, VERTEX_KINDS)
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


# ------------------------------------------------------------------- the table file

def vertex_from_file(path, meta: dict, arrays: dict) -> VertexTable:
    """The VertexTable of a verified table file's metadata and arrays (TableFileError on bad metadata)."""
    import math

    from fixedpoint_som.robot import Workspace, WorkspaceError

    from ..fileformat import FIELD_VALIDATORS, MetadataError, TableFileError, validate_metadata
    kind = meta.get("kind")
    if not isinstance(kind, str) or kind not in VERTEX_KINDS:
        raise TableFileError(f"{path}: unknown table kind {kind!r} (this tool reads llm, "
                             f"{', '.join(VERTEX_KINDS)})")

    def _formats(v, m):      # checked below against the workspace (VertexFormat.for_workspace)
        if not isinstance(v, dict):
            raise MetadataError("formats must be an object")

    def _source(v, m):
        if not isinstance(v, str) or len(v) > 200:
            raise MetadataError("source must be a short text")

    def _shape(v, m):        # cells per axis (a vertex kind may have one)
        if not isinstance(v, list) or len(v) != 3 or not all(type(c) is int and 1 <= c <= 2 ** 20 for c in v):
            raise MetadataError(f"shape must be three integers 1 .. 2^20, got {str(v)[:60]}")
    try:      # every other field exactly as an llm table's (issue 15's validators)
        validate_metadata(meta, {**FIELD_VALIDATORS, "kind": (True, lambda v, m: None), "formats": (True, _formats),
                                 "source": (False, _source), "shape": (True, _shape)})
    except MetadataError as exc:
        raise TableFileError(f"{path}: invalid metadata ({exc})") from None
    try:
        ws = Workspace.from_dict(meta["workspace"])
        fmt = VertexFormat.from_dict(kind, meta["formats"])
        shape = _core.parse_shape(meta["shape"])
    except (KeyError, TypeError, ValueError, WorkspaceError) as exc:
        raise TableFileError(f"{path}: invalid metadata ({exc})") from None
    try:
        expect = VertexFormat.for_workspace(ws, kind, shape, fmt.r_w, fmt.r_theta, fmt.r_A)
    except (TypeError, ValueError) as exc:
        raise TableFileError(f"{path}: invalid metadata ({exc})") from None
    if expect != fmt:
        raise TableFileError(f"{path}: the {kind} formats do not match its workspace and resolutions")
    V = math.prod(v + 1 for v in shape)
    th, A, w = arrays["theta"], arrays["A"], arrays["w"]
    nA = V if kind in CORRECTED else 0
    if th.shape != (V, 3) or A.shape != (nA, 3, 3) or w.shape != (0, 3):
        raise TableFileError(f"{path}: array shapes do not match a {kind} table on {shape} cells")
    for name, a, dt in (("theta", th, fmt.theta_dtype), ("A", A, fmt.A_dtype), ("w", w, fmt.w_dtype)):
        if a.dtype != dt:
            raise TableFileError(f"{path}: array {name} has dtype {a.dtype}, expected {dt}")
    tmax = (1 << fmt.r_theta) - 1
    if th.size and (int(th.min()) < 0 or int(th.max()) > tmax):
        raise TableFileError(f"{path}: joint codes outside 0 .. {tmax}")
    if A.size:   # the range plan's accumulator bounds (vertex_plan) assume r_A-bit signed codes
        lo, hi = -(1 << (fmt.r_A - 1)), (1 << (fmt.r_A - 1)) - 1
        if int(A.min()) < lo or int(A.max()) > hi:
            raise TableFileError(f"{path}: gradient codes outside {lo} .. {hi} (r_A = {fmt.r_A})")
    extra = {k: v for k, v in meta.items() if k not in ("format", "version", "robot", "workspace", "shape",
                                                         "formats", "checksum")}
    return VertexTable(ws, shape, fmt, th, A, extra)
