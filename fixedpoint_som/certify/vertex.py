"""The certified maximum error of a vertex table (trilinear, blend, curvature) over its whole cube.

docs/certify.md, section 9.  Every sensor position rounds to a position code; every code lies
in one cell of the vertex grid (the kernel's ``cell_fraction``), so the code space is covered
exactly by one box per cell.  On a box :func:`fixedpoint_som.certify._kernels_vertex.vertex_box_bound`
bounds the error from the kind's exact integer rule (its polynomial in the cell fractions, the
fraction's and the output's rounding, saturation) and the arm's FK second-derivative bound
(:func:`fixedpoint_som.certify.hessian_bounds`, (C.3)).  Branch and bound splits, level by level,
every box whose bound exceeds the largest error actually found (times 1 + ``gap``) and that a
split can still lower; lower bounds are real codes' exact errors (:func:`vertex_code_errors`)
at the boxes' worst vertices and a hill climb from them (:func:`vertex_hill_climb`).
"""
from __future__ import annotations

import math

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.lookup import encode_positions, vertex_lookup_codes

from . import _kernels as CK
from . import _kernels_vertex as VK
from .bound import (
    CLIMB_STARTS,
    CLIMB_STEPS,
    DEFAULT_GAP,
    JOINT_BUDGET,
    MAX_ACTIVE,
    MAX_LEVELS,
    Certificate,
    raise_found,
    refine_joint,
    settle_boxes,
)
from .chain import arm_view, table_hessian_bounds
from .search import NEIGHBOURS, ascend


def _hessian(table) -> np.ndarray:
    """H (3, 3): |d^2 p / dq_i dq_j| <= H_ij over every joint value the bounds evaluate (docs/certify.md (C.3))."""
    return np.ascontiguousarray(table_hessian_bounds(table), dtype=np.float64)


def vertex_code_errors(table, xq) -> np.ndarray:
    """Exact worst error (m) over the sensor positions of each position code ``xq`` (M, 3) (C.1), a vertex table."""
    v = table.kernel_view
    q = kernel_input(np.asarray(xq, dtype=np.int64).reshape(-1, 3), np.int64)
    if q.size and (q.min() < 0 or q.max() > int(v.X)):
        raise ValueError(f"position codes must lie in [0, {int(v.X)}]")
    t, _ = vertex_lookup_codes(table, q)
    out = np.empty(len(q))
    CK.code_errors(q, kernel_input(t, np.int64), v.th_offset, v.th_scale, v.pos_offset, float(v.pos_scale), float(v.X), arm_view(table),
                   out)     # the llm certificate's own (C.1), through the arm's fk_scalar
    return out


def vertex_hill_climb(table, starts, radius: int = NEIGHBOURS, steps: int = 30):
    """Local ascent of :func:`vertex_code_errors` from each start: move to the worst code within +-``radius``.

    Returns (codes (M, 3), errors (M,) m); deterministic (ties: the first offset, d2 fastest).
    """
    return ascend(lambda q: vertex_code_errors(table, q), starts, int(table.kernel_view.X),
                  CK.climb_offsets(int(radius)), 1, int(steps))


def vertex_adversarial_max(table, starts, radius: int = NEIGHBOURS, steps: int = 30):
    """The largest exact code error a hill climb from ``starts`` finds on a vertex table: (error m, code (3,))."""
    codes, err = vertex_hill_climb(table, starts, radius, steps)
    k = int(np.argmax(err))
    return float(err[k]), codes[k]


def vertex_worst_case(table, points, cart, starts: int = 4, steps: int = 6, cells: int = 256) -> float:
    """The largest exact code error (m) among the protocol's extra candidates of a vertex table.

    As :func:`fixedpoint_som.measure.protocol.worst_case_ascent` for an llm table: the position
    codes of the ``cells`` worst test points (errors ``cart``) and the 8 corner codes of each one's
    cell box (:func:`vertex_cell_boxes`), then a local ascent (:func:`vertex_hill_climb`, +-4 LSB, at
    most ``steps`` moves) from the ``starts`` worst of them.  A code's error is (C.1).
    """
    cart = np.asarray(cart)
    if not len(cart) or cells <= 0:
        return 0.0
    k = min(len(cart), max(starts, cells))
    worst = np.argpartition(-cart, k - 1)[:k]
    worst = worst[np.lexsort((worst, -cart[worst]))]
    q, _ = encode_positions(table.position_view, np.asarray(points)[worst])
    v = table.kernel_view
    lo, hi, _ = vertex_cell_boxes(table)
    n1, n2 = int(v.shape[1]), int(v.shape[2])
    ic = [np.minimum((q[:, a] * int(v.shape[a])) // int(v.X), int(v.shape[a]) - 1) for a in range(3)]
    c = (ic[0] * n1 + ic[1]) * n2 + ic[2]
    bits = np.array([[(b >> a) & 1 for a in range(3)] for b in range(8)], dtype=bool)
    corners = np.where(bits[None], hi[c][:, None, :], lo[c][:, None, :]).reshape(-1, 3)
    cand = np.concatenate([q, corners])
    e = vertex_code_errors(table, cand)
    pick = np.argsort(-e, kind="stable")[:starts]
    _, err = vertex_hill_climb(table, cand[pick], steps=steps)
    return float(max(e.max(), err.max()))


def vertex_cell_boxes(table):
    """The code box (lo, hi) (C, 3) of every cell of the vertex grid and its flat cell index (C,).

    Per axis, cell i holds the codes q with min(q n div X, n - 1) = i: ceil(i X / n) .. ceil((i + 1) X / n) - 1
    (the last cell up to X).
    """
    v = table.kernel_view
    X = int(v.X)
    ax = []
    for a in range(3):
        n = int(v.shape[a])
        start = np.array([-(-(i * X) // n) for i in range(n + 1)], dtype=np.int64)
        ax.append((start[:-1], np.concatenate([start[1:-1] - 1, [X]])))
    n0, n1, n2 = (int(s) for s in v.shape)
    i, j, k = (g.ravel() for g in np.meshgrid(np.arange(n0), np.arange(n1), np.arange(n2), indexing="ij"))
    lo = np.stack([ax[0][0][i], ax[1][0][j], ax[2][0][k]], 1)
    hi = np.stack([ax[0][1][i], ax[1][1][j], ax[2][1][k]], 1)
    return np.ascontiguousarray(lo), np.ascontiguousarray(hi), (i * n1 + j) * n2 + k


def box_bounds(table, lo, hi) -> np.ndarray:
    """The bound of each box lo[m]..hi[m] (inside one cell each): (M, 6) [bound, irreducible, joint bound, code]."""
    lo = np.ascontiguousarray(lo, dtype=np.int64)
    hi = np.ascontiguousarray(hi, dtype=np.int64)
    out = np.empty((len(lo), 6))
    VK.vertex_bound_boxes(table.kernel_view, arm_view(table), lo, hi, _hessian(table), out)
    return out


VERTEX_CHUNK = 256        # cells refined together, the worst (by their whole-cell bound) first


def certify_vertex(table, gap: float = DEFAULT_GAP, max_levels: int = MAX_LEVELS, max_active: int | None = None,
                   climb_starts: int = CLIMB_STARTS, progress=None, joint: bool = True) -> Certificate:
    """Certified upper bounds of the Cartesian and joint error of a vertex table over its whole cube.

    ``cell_bound[c]`` is the bound of cell c of the vertex grid (flat index (i n1 + j) n2 + k).
    ``gap`` and ``max_active`` steer only the effort, as for the llm table
    (:func:`fixedpoint_som.certify.certify`): every final box's bound is valid.  The cells are
    bounded whole first and a search is run from the worst ones (so the largest error found is
    high from the start), then refined ``VERTEX_CHUNK`` at a time, the worst first.  ``joint`` False: no
    joint pass (the same Cartesian bound, a looser joint bound).
    """
    max_active = MAX_ACTIVE if max_active is None else int(max_active)
    if gap < 0 or not math.isfinite(gap):
        raise ValueError(f"gap must be a finite number >= 0, got {gap}")
    v = table.kernel_view
    arm = arm_view(table)
    H = _hessian(table)
    lo, hi, cell = vertex_cell_boxes(table)
    C = len(cell)
    cell_bound = np.zeros(C)
    cell_joint = np.zeros(C)
    state = {"found": 0.0, "code": np.zeros(3, np.int64), "boxes": 0, "levels": 0}
    out = np.empty((C, 6))
    VK.vertex_bound_boxes(v, arm, lo, hi, H, out)
    order = np.argsort(-out[:, 0], kind="stable")
    starts = out[order[:climb_starts], 3:6].astype(np.int64)
    codes, err = vertex_hill_climb(table, starts, steps=CLIMB_STEPS)
    k = int(np.argmax(err))
    state["found"], state["code"] = float(err[k]), codes[k].copy()
    lo, hi, cell = lo[order], hi[order], cell[order]
    deferred = []
    for c0 in range(0, C, VERTEX_CHUNK):
        sl = slice(c0, c0 + VERTEX_CHUNK)
        _refine(table, v, arm, H, lo[sl], hi[sl], cell[sl], cell_bound, cell_joint, state, gap, max_levels,
                max_active, climb_starts, progress, deferred if joint else None)
    joint_boxes = 0
    if deferred:
        def bound(lo, hi, cell, _):
            out = np.empty((len(lo), 7))
            VK.vertex_bound_boxes(v, arm, lo, hi, H, out)
            return out

        def split(lo, hi, cell, _, go):
            lo, hi, cell = _split(lo[go], hi[go], cell[go])
            return lo, hi, cell, None
        boxes = tuple(np.ascontiguousarray(np.concatenate([d[k] for d in deferred])) for k in range(3)) + (None,)
        rows = np.concatenate([d[3] for d in deferred])
        joint_boxes, _ = refine_joint(boxes, rows, bound, split, cell_joint, gap, max_levels, max_active,
                                      JOINT_BUDGET * state["boxes"])
    return Certificate(float(cell_bound.max()), float(cell_joint.max()), cell_bound, cell_joint, state["found"],
                       state["code"], state["boxes"], state["levels"], float(gap), {"joint_boxes": joint_boxes})


def _refine(table, v, arm, H, lo, hi, cell, cell_bound, cell_joint, state, gap, max_levels, max_active,
            climb_starts, progress, deferred):
    """Branch and bound of one chunk of boxes (module docstring); final bounds into cell_bound/cell_joint, the
    boxes whose joint bound a split can still lower into ``deferred`` (:func:`fixedpoint_som.certify.bound.refine_joint`)."""
    level = 0
    while len(lo):
        level += 1
        out = np.empty((len(lo), 7))
        VK.vertex_bound_boxes(v, arm, lo, hi, H, out)
        state["boxes"] += len(lo)
        raise_found(state, out, climb_starts, lambda q: vertex_code_errors(table, q),
                    lambda q: vertex_hill_climb(table, q, steps=CLIMB_STEPS))
        probe_found(v, arm, lo, hi, out, state)
        split = settle_boxes(lo, hi, cell, out, level, state, cell_bound, cell_joint, gap, max_levels, max_active,
                             progress, None if deferred is None else lambda m: deferred.append((lo[m], hi[m], cell[m], out[m])))
        if not split.any():
            break
        lo, hi, cell = _split(lo[split], hi[split], cell[split])


PROBES = 32        # the worst boxes of a level whose worst corner is enumerated exactly (V.7)
PROBE_LIMIT = 512  # ... over at most this many cell-fraction triples


def probe_found(v, arm, lo, hi, out, state) -> None:
    """Raise the largest error found (``state``) by (V.7) on a corner of the ``PROBES`` boxes of largest bound:
    the sub-boxes of codes within 1.5 fraction steps of each one's worst vertex (``out[:, 3:6]``) and centre, enumerated
    exactly (every run of one cell-fraction triple, its whole sensor box): a real code's error."""
    top = np.argsort(-out[:, 0], kind="stable")[:PROBES]
    c = np.concatenate([out[top, 3:6].astype(np.int64), (lo[top] + hi[top]) // 2])
    top = np.concatenate([top, top])
    step = np.ceil(1.5 * float(v.X) / (np.asarray(v.shape, dtype=np.float64) * 2.0 ** int(v.F))).astype(np.int64)
    slo = np.ascontiguousarray(np.maximum(lo[top], c - step[None, :]))
    shi = np.ascontiguousarray(np.minimum(hi[top], c + step[None, :]))
    err = np.empty(len(top))
    code = np.zeros((len(top), 3), np.int64)
    VK.vertex_probe_boxes(v, arm, slo, shi, PROBE_LIMIT, err, code)
    k = int(np.argmax(err))
    if err[k] > state["found"]:
        state["found"], state["code"] = float(err[k]), code[k].copy()


def _split(lo, hi, cell):
    """Halve every box along each axis wider than one code: up to 8 children each (lower half up to the middle)."""
    mid = (lo + hi) // 2
    kids_lo, kids_hi, kids_cell = [], [], []
    for c in range(8):
        up = np.array([(c >> a) & 1 for a in range(3)], dtype=bool)
        ok = np.all(~up[None, :] | (hi > lo), axis=1)       # no upper half along an axis one code wide
        clo = np.where(up[None, :], mid + 1, lo)
        chi = np.where(up[None, :], hi, np.where(hi > lo, mid, hi))
        kids_lo.append(clo[ok])
        kids_hi.append(chi[ok])
        kids_cell.append(cell[ok])
    return (np.ascontiguousarray(np.concatenate(kids_lo)), np.ascontiguousarray(np.concatenate(kids_hi)),
            np.concatenate(kids_cell))


def vertex_certificate_report(table, cert: Certificate, cells: bool = False, worst: int = 10):
    """Rows of a vertex table's certificate: (summary row, cell rows): the ``worst`` cells, or all with ``cells``.

    A cell row gives the cell's flat index and (i, j, k), its certified Cartesian bound (mm) and
    joint bound (deg).
    """
    f = table.fmt
    row = {"kind": table.kind, "n": "x".join(str(s) for s in table.shape), "N": table.V, "r_w": f.r_w,
           "r_theta": f.r_theta, "r_A": f.r_A, **cert.summary()}
    row["worst_code"] = ",".join(str(s) for s in row["worst_code"])
    order = np.argsort(-cert.cell_bound, kind="stable")
    order = np.arange(len(cert.cell_bound)) if cells else order[:max(0, int(worst))]
    n1, n2 = table.shape[1], table.shape[2]
    rows = [{"cell": int(c), "i": int(c) // (n1 * n2), "j": (int(c) // n2) % n1, "k": int(c) % n2,
             "e_bound_mm": float(cert.cell_bound[c] * 1e3),
             "joint_bound_deg": float(math.degrees(cert.cell_joint_bound[c]))} for c in order]
    return row, rows
