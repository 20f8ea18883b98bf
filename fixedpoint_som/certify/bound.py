"""The certified maximum error of a fixed table over its whole cube (docs/certify.md).

Every sensor position of the cube rounds to a position code; every code is answered by
one neuron (the exact winner (2.1) of the table's search).  The code space is covered by
boxes each answered by one neuron: for a grid table the exact winner region of each cell
(per axis an interval of codes between the bucket thresholds of
:func:`fixedpoint_som.table.axis_buckets`), for any other (a learned table, the exact search)
tiles of the code cube paired with every neuron that can win in them (C.6).  On each box
:func:`fixedpoint_som.certify._kernels.box_bound` bounds the error from the integer (4.1), the
arm's own FK and the second-derivative bound of its serial chain (C.3-C.5).  Branch and bound
then splits, level by level, every box whose bound exceeds the largest error actually found
(times 1 + ``gap``) and that a split can still lower; lower bounds are real codes' exact errors (:func:`fixedpoint_som.certify.code_errors`),
from the boxes' worst vertices and a hill climb from them.  A neuron's bound is the maximum
over its final boxes; the table's bound is the maximum over neurons.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fixedpoint_som.lookup import evaluate_points
from fixedpoint_som.table import FixedTable

from . import _kernels as CK
from .chain import arm_view, table_hessian_bounds
from .search import axis_winner_ranges, code_errors, hill_climb

DEFAULT_GAP = 0.03          # split while a box's bound exceeds (1 + gap) x the largest error found
MAX_LEVELS = 24
MAX_ACTIVE = 2_000_000      # boxes in one level; beyond it the bound stops refining (still valid)
CLIMB_STARTS = 32           # worst vertices climbed per level (those within 3 % of the best found)
CLIMB_STEPS = 12
CHUNK = 8192                # initial boxes refined together (bounds the memory of deep levels)


@dataclass
class Certificate:
    """A table's certified error bounds and the largest error a search found (all in m and rad).

    ``cell_bound[c]`` bounds the error of every position neuron c answers (0 if it answers none);
    ``bound`` is their maximum; ``found``/``found_code`` the largest exact error of a real code
    (a lower bound: ``found <= true maximum <= bound``).
    """

    bound: float
    joint_bound: float
    cell_bound: np.ndarray
    cell_joint_bound: np.ndarray
    found: float
    found_code: np.ndarray
    boxes: int
    levels: int
    gap: float
    stats: dict = field(default_factory=dict)

    @property
    def ratio(self) -> float:
        """bound / found: how far the certificate can be above the true maximum."""
        return self.bound / self.found if self.found > 0 else math.inf

    def summary(self) -> dict:
        return {"e_bound_mm": self.bound * 1e3, "e_found_mm": self.found * 1e3, "bound_over_found": self.ratio,
                "joint_bound_deg": math.degrees(self.joint_bound), "boxes": self.boxes, "levels": self.levels,
                "worst_code": [int(v) for v in self.found_code]}


def _grid_boxes(v):
    """Exact winner boxes of a grid table: per axis [T_{k-1}, T_k - 1], T_k = floor((W_k + W_{k+1}) / 2) + 1."""
    ax = axis_winner_ranges(v)
    n0, n1, n2 = (len(a[0]) for a in ax)
    i, j, k = (g.ravel() for g in np.meshgrid(np.arange(n0), np.arange(n1), np.arange(n2), indexing="ij"))
    lo = np.stack([ax[0][0][i], ax[1][0][j], ax[2][0][k]], 1)
    hi = np.stack([ax[0][1][i], ax[1][1][j], ax[2][1][k]], 1)
    cell = (i * n1 + j) * n2 + k
    keep = np.all(hi >= lo, axis=1)    # a winner region can be empty only if two axis codes are adjacent
    return (np.ascontiguousarray(lo[keep]), np.ascontiguousarray(hi[keep]), np.ascontiguousarray(cell[keep]),
            np.full(int(keep.sum()), -1, np.int64), np.zeros(1, np.int64), np.zeros(0, np.int64))


def _tile_boxes(v, per_neuron: float = 8.0):
    """Tiles of the code cube with every neuron that can win in each (C.6): the boxes of an off-grid table."""
    w = np.ascontiguousarray(v.w, dtype=np.int64)
    N = w.shape[0]
    codes = int(v.code_max) + 1
    nt = max(1, min(codes, math.ceil((per_neuron * N) ** (1 / 3))))
    edges = np.unique(np.linspace(0, codes, nt + 1).round().astype(np.int64))
    tl, th = edges[:-1], edges[1:] - 1
    g = np.meshgrid(np.arange(len(tl)), np.arange(len(tl)), np.arange(len(tl)), indexing="ij")
    i, j, k = (a.ravel() for a in g)
    tlo = np.ascontiguousarray(np.stack([tl[i], tl[j], tl[k]], 1))
    thi = np.ascontiguousarray(np.stack([th[i], th[j], th[k]], 1))
    order = np.argsort(w[:, 0], kind="stable").astype(np.int64)
    xs = np.ascontiguousarray(w[order, 0])
    counts = np.zeros(len(tlo), np.int64)
    CK.tile_candidates(tlo, thi, w, order, xs, counts, np.zeros(0, np.int64), False)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    cand = np.zeros(int(start[-1]), np.int64)
    CK.tile_candidates(tlo, thi, w, order, xs, counts, cand, True)
    tile = np.repeat(np.arange(len(tlo), dtype=np.int64), counts)
    return (np.ascontiguousarray(tlo[tile]), np.ascontiguousarray(thi[tile]), cand.copy(), tile, start, cand)


def _exact_errors(table, codes, search):
    return code_errors(table, codes, search)


def certify(table: FixedTable, gap: float = DEFAULT_GAP, max_levels: int = MAX_LEVELS,
            max_active: int = MAX_ACTIVE, climb_starts: int = CLIMB_STARTS, search: str = "auto",
            progress=None, joint: bool = True) -> Certificate:
    """Certified upper bounds of the Cartesian and joint error of ``table`` over its whole cube.

    ``search`` is the winner search the bound is for (``auto``: the lookup's default, grid
    for a product lattice, the exact search otherwise; the bound holds for either, since
    both give the same winner).  ``gap`` steers only the effort: boxes are split while their
    bound exceeds (1 + gap) x the largest error found and a split can still lower it.
    ``progress(level, active, bound, found)`` is called after each level.  ``joint`` False: no joint pass
    (:func:`refine_joint`; the Cartesian bound is the same, the joint bound looser; for the optimiser).
    """
    if not isinstance(table, FixedTable):
        raise TypeError(f"certify takes a FixedTable, got {type(table).__name__} (a vertex table: "
                        f"certify_vertex; any kind: fixedpoint_som.kinds.kind_of(table).certify)")
    if gap < 0 or not math.isfinite(gap):
        raise ValueError(f"gap must be a finite number >= 0, got {gap}")
    v = table.kernel_view
    H = table_hessian_bounds(table)      # (C.3) over every joint value the bounds evaluate (chain.joint_range)
    grid = bool(v.grid) and search in ("auto", "grid")
    lo, hi, cell, tile, cstart, cand = _grid_boxes(v) if grid else _tile_boxes(v)
    w = np.ascontiguousarray(v.w, dtype=np.int64)
    args = (w, v.rec, v.shifts, v.tmax, v.th_offset, v.th_scale, v.pos_offset, float(v.pos_scale),
            float(v.code_max), arm_view(table), H)
    N = w.shape[0]
    cell_bound = np.zeros(N)
    cell_joint = np.zeros(N)
    state = {"found": 0.0, "code": np.zeros(3, np.int64), "boxes": 0, "levels": 0}
    chunk = CHUNK
    deferred = []
    for c0 in range(0, len(lo), chunk):
        sl = slice(c0, c0 + chunk)
        _refine(table, search, args, lo[sl], hi[sl], cell[sl], tile[sl], cstart, cand, w, cell_bound, cell_joint,
                state, gap, max_levels, max_active, climb_starts, progress, deferred if joint else None)
    joint_boxes, joint_found = _refine_joint(table, search, grid, args, deferred, cstart, cand, w, cell_joint, gap,
                                             max_levels, max_active, JOINT_BUDGET * state["boxes"])
    found, found_code, boxes, level = state["found"], state["code"], state["boxes"], state["levels"]
    return Certificate(float(cell_bound.max()), float(cell_joint.max()), cell_bound, cell_joint, found,
                       found_code, boxes, level, float(gap), {"joint_boxes": joint_boxes, "joint_found": joint_found})


def _split_llm(lo, hi, cell, tile, split, cstart, cand, w):
    """The children of the boxes ``split`` (a mask): up to 8 each (:func:`fixedpoint_som.certify._kernels.split_boxes`)."""
    sel = np.flatnonzero(split).astype(np.int64)
    m = len(sel) * 8
    nlo = np.empty((m, 3), np.int64)
    nhi = np.empty((m, 3), np.int64)
    ncell = np.empty(m, np.int64)
    ntile = np.empty(m, np.int64)
    count = np.empty(len(sel), np.int64)
    CK.split_boxes(lo, hi, cell, tile, sel, cstart, cand, w, nlo, nhi, ncell, ntile, count)
    keep = (np.arange(8)[None, :] < count[:, None]).ravel()
    return tuple(np.ascontiguousarray(a[keep]) for a in (nlo, nhi, ncell, ntile))


def code_joint_errors(table, codes, search: str = "auto") -> np.ndarray:
    """The exact joint error max_i |Theta_i(x) - Theta*_i(x)| (rad, m for a prismatic joint) at the position x of each
    position code ``codes`` (M, 3) (its centre, a point of the cube): a real joint error, so a lower bound of the
    maximum the joint bound bounds (NaN for a redundant arm's table: no one exact answer)."""
    v = table.kernel_view
    x = v.pos_offset[None, :] + float(v.pos_scale) * np.asarray(codes, dtype=np.float64).reshape(-1, 3)
    return evaluate_points(table, x, table.workspace.table_ik(x), search)[1]


def _refine_joint(table, search, grid, args, deferred, cstart, cand, w, cell_joint, gap, max_levels, max_active,
                  budget) -> tuple[int, float]:
    """:func:`refine_joint` of an llm table's deferred boxes (pure where the table is a grid table searched as one)."""
    if not deferred:
        return 0, 0.0
    boxes = tuple(np.ascontiguousarray(np.concatenate([d[k] for d in deferred])) for k in range(4))
    rows = np.concatenate([d[4] for d in deferred])

    def bound(lo, hi, cell, tile):
        out = np.empty((len(lo), 7))
        CK.bound_kernel(args[3].shape[0])(lo, hi, cell, *args, out)
        return out
    return refine_joint(boxes, rows, bound, lambda lo, hi, cell, tile, go: _split_llm(lo, hi, cell, tile, go, cstart,
                                                                                   cand, w),
                        cell_joint, gap, max_levels, max_active, budget, pure=grid,
                        joint_errors=lambda q: code_joint_errors(table, q, search))


def raise_found(state, out, climb_starts, errors, climb) -> None:
    """The lower bound of one level of the branch and bound (any table kind), into ``state``.

    The worst vertices (``out[:, 3:6]``) of the boxes of largest bound (``out[:, 0]``), their exact
    errors ``errors(codes)``, and a climb ``climb(codes) -> (codes, errors)`` from those near the best
    found (within 3 %): ``state["found"]`` and ``state["code"]`` rise to the worst code seen."""
    top = np.argsort(-out[:, 0], kind="stable")[:max(climb_starts * 16, 1)]
    vert = out[top, 3:6].astype(np.int64)
    e = errors(vert)
    k = int(np.argmax(e))
    if e[k] > state["found"]:
        state["found"], state["code"] = float(e[k]), vert[k].copy()
    # climb from the vertices near the best found (the promising ones) only
    pick = np.argsort(-e, kind="stable")[:climb_starts]
    pick = pick[e[pick] >= 0.97 * state["found"]]
    if len(pick):
        codes, err = climb(vert[pick])
        k = int(np.argmax(err))
        if err[k] > state["found"]:
            state["found"], state["code"] = float(err[k]), codes[k].copy()


def _refine(table, search, args, lo, hi, cell, tile, cstart, cand, w, cell_bound, cell_joint, state, gap,
            max_levels, max_active, climb_starts, progress, deferred):
    """Branch and bound of one chunk of boxes (module docstring); final bounds into cell_bound/cell_joint, the
    boxes whose joint bound a split can still lower into ``deferred`` (:func:`refine_joint`)."""
    level = 0
    while len(lo):
        level += 1
        out = np.empty((len(lo), 7))
        CK.bound_kernel(args[3].shape[0])(lo, hi, cell, *args, out)
        state["boxes"] += len(lo)
        raise_found(state, out, climb_starts, lambda q: code_errors(table, q, search),
                    lambda q: hill_climb(table, q, steps=CLIMB_STEPS, search=search))
        split = settle_boxes(lo, hi, cell, out, level, state, cell_bound, cell_joint, gap, max_levels, max_active,
                             progress, None if deferred is None else
                             lambda m: deferred.append((lo[m], hi[m], cell[m], tile[m], out[m])),
                             pure=not bool((tile >= 0).any()))
        if not split.any():
            break
        lo, hi, cell, tile = _split_llm(lo, hi, cell, tile, split, cstart, cand, w)


EXHAUSTIVE_CHUNK = 1 << 21    # codes per batch of the exhaustive enumeration of an off-grid table


def exhaustive_cell_errors(table: FixedTable, search: str = "auto") -> np.ndarray:
    """The exact maximum error (m) of every neuron over all the position codes it wins: (N,), 0 if none.

    Enumerates every code of the cube (2^(3 r_w) of them: for small tables; the true maximum the
    certificate bounds, ``max() <= certify(table).bound``).  A grid table (grid search): one
    parallel jitted pass; any other: batches of :func:`code_errors` and the lookup's winners.
    """
    from fixedpoint_som.lookup import winner_codes
    v = table.kernel_view
    out = np.zeros(table.N)
    if v.grid and search in ("auto", "grid"):
        CK.grid_exhaustive(v, arm_view(table), out)
        return out
    top = int(v.code_max) + 1
    g = np.arange(top, dtype=np.int64)
    plane = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    per = max(1, EXHAUSTIVE_CHUNK // len(plane))
    for a in range(0, top, per):
        x0 = np.repeat(g[a:a + per], len(plane))
        q = np.ascontiguousarray(np.column_stack([x0, np.tile(plane, (len(g[a:a + per]), 1))]))
        np.maximum.at(out, winner_codes(table, q, search), code_errors(table, q, search))
    return out


def certificate_report(table: FixedTable, cert: Certificate, cells: bool = False, worst: int = 10):
    """Rows of a certificate: (summary row, cell rows) -- the ``worst`` cells by bound, or all with ``cells``.

    A cell row gives the neuron, its lattice index (i, j, k) for a grid table, its certified
    Cartesian bound (mm) and joint bound (deg).  A table built with obstacles: the summary adds
    ``blocked_neurons`` and ``e_bound_answered_mm`` (the bound over the unblocked neurons: the targets the
    lookup answers without STATUS_BLOCKED), each cell row ``blocked``.
    """
    f = table.fmt
    row = {"n": "x".join(str(v) for v in table.shape), "N": table.N, "r_w": f.r_w, "r_theta": f.r_theta,
           "r_A": f.r_A, **cert.summary()}
    row["worst_code"] = ",".join(str(v) for v in row["worst_code"])
    blocked = table.blocked
    if blocked is not None:     # built with obstacles: a blocked neuron refuses its cell (STATUS_BLOCKED)
        ok = ~blocked
        row["blocked_neurons"] = int(blocked.sum())
        row["e_bound_answered_mm"] = float(cert.cell_bound[ok].max() * 1e3) if ok.any() else 0.0
    order = np.argsort(-cert.cell_bound, kind="stable")
    if not cells:
        order = order[:max(0, int(worst))]
    else:
        order = np.arange(table.N)
    n1, n2 = table.shape[1], table.shape[2]
    rows = []
    for c in order:
        c = int(c)
        r = {"neuron": c}
        if table.grid:
            r.update({"i": c // (n1 * n2), "j": (c // n2) % n1, "k": c % n2})
        r.update({"e_bound_mm": float(cert.cell_bound[c] * 1e3),
                  "joint_bound_deg": float(math.degrees(cert.cell_joint_bound[c]))})
        if blocked is not None:
            r["blocked"] = bool(blocked[c])
        rows.append(r)
    return row, rows



def _worst_only(split, score, max_active: int) -> None:
    """Keep, in place, only the ``max_active // 8`` highest-``score`` boxes of ``split`` when splitting all of
    them (8 children each) would pass ``max_active`` boxes; ties by index (stable)."""
    if split.sum() * 8 > max_active:
        idx = np.flatnonzero(split)
        keep = idx[np.argsort(-score[idx], kind="stable")[:max_active // 8]]
        split[:] = False
        split[keep] = True

def settle_boxes(lo, hi, cell, out, level, state, cell_bound, cell_joint, gap, max_levels, max_active, progress,
                 defer=None, pure: bool = True):
    """The branch and bound's split rule (docs/certify.md section 4); records the boxes it does not split.

    ``out[:, 0]`` are the boxes' bounds, ``out[:, 1]`` their irreducible parts, ``out[:, 2]`` their
    joint bounds.  A box is split while its bound exceeds the largest error found by more than
    ``gap``, it holds more than one code, a split can still lower it by half the gap and the depth is
    below ``max_levels``; over ``max_active`` new boxes only the worst are split.  The others'
    bounds go into their cells' ``cell_bound`` / ``cell_joint``.  With ``defer`` (and a 7th column of ``out``,
    the joint bound at the box's centre output alone) a settled box whose joint bound a split could still lower
    (:func:`joint_loose`) keeps its Cartesian bound but not its joint bound: ``defer(mask)`` receives those boxes
    for :func:`refine_joint`.  Returns the split mask.
    """
    b = out[:, 0]
    single = np.all(lo == hi, axis=1)
    thresh = state["found"] * (1.0 + gap)
    split = (b > thresh) & ~single & ((b - out[:, 1]) > 0.5 * gap * b) & (level < max_levels)
    _worst_only(split, b, max_active)          # over budget: split only the worst boxes
    done = ~split
    np.maximum.at(cell_bound, cell[done], b[done])
    if defer is not None and out.shape[1] > 6:
        loose = done & joint_loose(lo, hi, out, gap, pure)
        defer(loose)
        done = done & ~loose
    np.maximum.at(cell_joint, cell[done], out[done, 2])
    state["levels"] = max(state["levels"], level)
    if progress is not None:
        progress(level, int(split.sum()), float(max(cell_bound.max(), b[split].max() if split.any() else 0)),
                 state["found"])
    return split


def joint_loose(lo, hi, out, gap, pure: bool = True) -> np.ndarray:
    """Boxes whose joint bound (``out[:, 2]``) a split can still lower: holding more than one code and above
    (1 + gap) x the joint bound at their centre output alone (``out[:, 6]``, finite) -- or any, when the boxes are
    not ``pure`` (a learned table's tiles: a box's neuron need not answer its centre, a split may drop it) and
    either bound is finite."""
    many = ~np.all(lo == hi, axis=1)
    if not pure:        # ... unless neither bound is finite (a redundant arm's table: no joint bound to lower)
        return many & (np.isfinite(out[:, 6]) | np.isfinite(out[:, 2]))
    return many & np.isfinite(out[:, 6]) & (out[:, 2] > (1.0 + gap) * out[:, 6])


JOINT_GAP = 0.10       # the joint refinement stops once its largest bound is within 1 + JOINT_GAP of its floor
JOINT_BUDGET = 4       # ... or once it has bounded JOINT_BUDGET x the Cartesian pass's boxes (at least JOINT_MIN_BOXES)
JOINT_MIN_BOXES = 500_000
JOINT_ROUNDS = 96
JOINT_BATCH = 4096     # a round splits at least this many boxes (the worst), when there are
JOINT_PROBES = 64      # the centre codes of the worst boxes of a round whose exact joint error is measured


def refine_joint(boxes, rows, bound, split, cell_joint, gap, max_levels, max_active, budget: int | None = None,
                 pure: bool = True, joint_errors=None) -> tuple[int, float]:
    """The joint bound's own branch and bound (docs/certify.md section 6), after the Cartesian one: worst first.

    ``boxes``: (lo, hi, cell, extra) of the boxes the Cartesian pass settled with a joint bound a split can
    lower (:func:`joint_loose`), ``rows`` (M, 7) their rows from that pass; ``bound(lo, hi, cell, extra) -> out``
    the rows of new boxes; ``split(lo, hi, cell, extra, mask) -> (lo, hi, cell, extra)`` their children;
    ``pure``: every code of a box is answered by its neuron (then a box's centre bound ``out[:, 6]`` is what no
    split removes); ``joint_errors(codes) -> (M,)`` rad, the exact joint error at the position of each code (a
    real error: a lower bound of the true maximum), or None.  The floor is the largest of the joint bounds
    settled without refinement, the centre bounds of pure boxes and the joint errors measured at the centre codes
    of the worst boxes of each round.  Round by round the loose boxes (:func:`joint_loose`) whose joint bound
    exceeds (1 + ``JOINT_GAP``) x the floor and is within 1 + ``JOINT_GAP`` of the largest one left (at least
    ``JOINT_BATCH`` of them, the worst first) are split, until none is, ``budget`` boxes (at least
    :data:`JOINT_MIN_BOXES`) have been bounded, or ``JOINT_ROUNDS`` rounds; over ``max_active`` children only the
    worst are split.  Every final box's joint bound goes into ``cell_joint`` (the Cartesian bounds are left as
    the first pass settled them).  Returns (boxes bounded, the largest joint error measured, rad).
    """
    lo, hi, cell, extra = boxes
    if not len(lo):
        return 0, 0.0
    budget = JOINT_MIN_BOXES if budget is None else max(int(budget), JOINT_MIN_BOXES)
    count = 0
    found = 0.0
    floor = float(cell_joint.max()) if len(cell_joint) else 0.0

    def probe(lo, hi, jb, out):
        nonlocal found, floor
        if pure:
            fin = np.isfinite(out[:, 6])
            if fin.any():
                floor = max(floor, float(out[fin, 6].max()))
        if joint_errors is not None:
            top = np.argsort(-jb, kind="stable")[:JOINT_PROBES]
            e = np.nan_to_num(joint_errors((lo[top] + hi[top]) // 2), nan=0.0)
            found = max(found, float(e.max(initial=0.0)))
            floor = max(floor, found)

    jg = 1.0 + JOINT_GAP
    jb, loose = rows[:, 2], joint_loose(lo, hi, rows, gap, pure)
    probe(lo, hi, jb, rows)
    for _ in range(min(JOINT_ROUNDS, 4 * max_levels)):
        top = float(jb.max())
        cand = loose & (jb > jg * floor)
        go = cand & (jb >= top / jg)
        if go.sum() < JOINT_BATCH:            # at least JOINT_BATCH boxes a round (the worst candidates)
            idx = np.flatnonzero(cand)
            go[idx[np.argsort(-jb[idx], kind="stable")[:JOINT_BATCH]]] = True
        room = (budget - count) // 8
        if room <= 0 or not go.any():
            break
        _worst_only(go, jb, min(max_active, 8 * room))
        keep = ~go
        klo, khi, kcell, kextra = split(lo, hi, cell, extra, go)
        kout = bound(klo, khi, kcell, kextra)
        count += len(klo)
        probe(klo, khi, kout[:, 2], kout)
        lo = np.concatenate([lo[keep], klo])
        hi = np.concatenate([hi[keep], khi])
        cell = np.concatenate([cell[keep], kcell])
        extra = None if extra is None else np.concatenate([extra[keep], kextra])
        jb = np.concatenate([jb[keep], kout[:, 2]])
        loose = np.concatenate([loose[keep], joint_loose(klo, khi, kout, gap, pure)])
    np.maximum.at(cell_joint, cell, jb)
    return count, found
