"""The vertex table kinds' data: formats, the float and the integer vertex table, (5.1)'s counterpart, the file.

The registry of every kind (llm among them) is :mod:`fixedpoint_som.kinds`; a vertex kind's lookup
is :mod:`fixedpoint_som.lookup.vertex`, its protocol :mod:`fixedpoint_som.measure.vertex`, its
certificate :mod:`fixedpoint_som.certify.vertex`; its memory image, range plan and C export are in
``firmware_model.kinds`` (the target side: one entry per kind), keyed by the same names.

What each kind stores and answers: the table in :mod:`fixedpoint_som.kinds`'s docstring.
The arithmetic of the vertex kinds is in :mod:`.vertex` (docstring) and ``docs/kinds.md``.
A table file without a ``kind`` field is ``llm``.
"""
from __future__ import annotations

from .. import core as _core
from .vertex import (  # noqa: F401
    CORRECTED,
    MAX_FRAC_BITS,
    VERTEX_KINDS,
    VertexFloat,
    VertexFormat,
    VertexTable,
    VertexView,
    vertex_build_bytes,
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
