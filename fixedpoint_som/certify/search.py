"""The exact error of a position code, and an adversarial search for the largest one.

Every real sensor position x of the cube rounds to one code q; the lookup answers q with
joint angles theta(q), and the error over all x of q is the distance from FK(theta(q)) to
the farthest corner of q's rounding box (docs/certify.md (C.1)).  :func:`code_errors`
computes exactly that, through the lookup's public :func:`fixedpoint_som.lookup.lookup_codes`,
so it is the quantity the certificate bounds and every search here maximises.
"""
from __future__ import annotations

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.lookup import csr_index, encode_positions, lookup_codes

from . import _kernels as CK
from .chain import arm_view

NEIGHBOURS = 4   # the hill climb's step: every code within +-4 LSB per axis
CORNER_PICKS = 16   # corner_candidates: the winner-box corners of largest potential enumerated ...
CORNER_SIZE = 8     # ... each as the size^3 sub-box of codes inward from the corner
PATTERN_STEP = 64   # pattern_climb's first step (LSB), halved down to 1


def code_errors(table, xq, search: str = "auto") -> np.ndarray:
    """Exact worst error (m) over the sensor positions of each position code ``xq`` (M, 3) of the cube.

    Codes outside [0, 2^r_w - 1] are refused (they are no position of the cube).
    """
    v = table.kernel_view
    q = np.ascontiguousarray(np.asarray(xq, dtype=np.int64).reshape(-1, 3))
    if q.size and (q.min() < 0 or q.max() > int(v.code_max)):
        raise ValueError(f"position codes must lie in [0, {int(v.code_max)}]")
    t, _ = lookup_codes(table, q, search)
    return answer_code_errors(table, q, t)


def answer_code_errors(table, xq, theta_codes) -> np.ndarray:
    """Exact worst error (m) over the sensor positions of each code ``xq`` of joint codes ``theta_codes``
    answered for it (by the table, or another answerer in the table's formats: the neuron chip)."""
    v = table.kernel_view
    q = kernel_input(np.asarray(xq, dtype=np.int64).reshape(-1, 3), np.int64)
    t = kernel_input(np.asarray(theta_codes, dtype=np.int64).reshape(-1, v.tmax.shape[0]), np.int64)
    if q.size and (q.min() < 0 or q.max() > int(v.code_max)):
        raise ValueError(f"position codes must lie in [0, {int(v.code_max)}]")
    out = np.empty(q.shape[0])
    CK.code_errors(q, t, v.th_offset, v.th_scale, v.pos_offset, float(v.pos_scale), float(v.code_max),
                   arm_view(table), out)
    return out


def ascend(errors, starts, top: int, offsets, h0: int = 1, steps: int = 30):
    """The climb of :func:`hill_climb` and :func:`pattern_climb` for any table kind, batched in numpy.

    ``errors(codes (K, 3)) -> (K,)`` m is the exact code error of the table (:func:`code_errors`, or
    the vertex kinds' :func:`fixedpoint_som.certify.vertex_code_errors`).  From each start (clipped
    to [0, top]): step h = h0, h0 / 2, ..., 1; move to the worst of the codes cur + h offsets[k]
    (clipped; the first k on ties) while it is strictly worse, at most ``steps`` moves per h.  The
    same rule as the jitted copies (``_kernels._ascend``), so either gives the same codes.
    Returns (codes (M, 3), errors (M,) m).  Deterministic.
    """
    off = np.asarray(offsets, dtype=np.int64)
    cur = np.clip(np.ascontiguousarray(np.asarray(starts, dtype=np.int64).reshape(-1, 3)), 0, top)
    if not len(cur):
        return cur, np.empty(0)
    err = errors(cur)
    h = int(h0)
    while h >= 1:
        active = np.ones(len(cur), dtype=bool)
        for _ in range(steps):
            idx = np.flatnonzero(active)
            if not len(idx):
                break
            cand = np.clip(cur[idx, None, :] + h * off[None], 0, top).reshape(-1, 3)
            e = errors(cand).reshape(len(idx), len(off))
            k = np.argmax(e, axis=1)
            best = e[np.arange(len(idx)), k]
            up = best > err[idx]
            cur[idx[up]] = cand.reshape(len(idx), len(off), 3)[up, k[up]]
            err[idx[up]] = best[up]
            active[idx[~up]] = False
        h //= 2
    return cur, err


def hill_climb(table, starts, radius: int = NEIGHBOURS, steps: int = 30, search: str = "auto"):
    """Local ascent of :func:`code_errors` from each start code: move to the worst code within +-``radius``.

    Returns (codes (M, 3), errors (M,) m): where each climb stopped (no neighbour worse) or
    ran out of ``steps``.  Deterministic.  The climb is :func:`ascend` (h0 = 1, the (2 radius + 1)^3
    cube); a grid table with the grid search runs its jitted copy in one serial call.
    """
    v = table.kernel_view
    top = int(v.code_max)
    off = CK.climb_offsets(int(radius))
    if v.grid and search in ("auto", "grid"):      # the same climb, one serial jitted call
        cur = np.clip(np.ascontiguousarray(np.asarray(starts, dtype=np.int64).reshape(-1, 3)), 0, top)
        err = np.empty(len(cur))
        if len(cur):
            CK.ASCEND_GRID(v, 0, cur, err, off, 1, int(steps), arm_view(table))
        return cur, err
    return ascend(lambda q: code_errors(table, q, search), starts, top, off, 1, int(steps))


def adversarial_max(table, starts, radius: int = NEIGHBOURS, steps: int = 30, search: str = "auto"):
    """The largest exact code error a hill climb from ``starts`` finds: (error m, code (3,))."""
    codes, err = hill_climb(table, starts, radius, steps, search)
    k = int(np.argmax(err))
    return float(err[k]), codes[k]


def axis_winner_ranges(v) -> list:
    """Per axis of a grid view ``v``: (lo, hi) arrays, cell k of the axis wins the codes lo[k] .. hi[k],
    lo = T_{k-1}, hi = T_k - 1 with T_k = floor((W_k + W_{k+1}) / 2) + 1 (docs/certify.md (C.6))."""
    top = int(v.code_max)
    ends = []
    for W in (v.W0, v.W1, v.W2):
        W = np.asarray(W, dtype=np.int64)
        T = (W[:-1] + W[1:]) // 2 + 1
        ends.append((np.concatenate([[0], T]), np.concatenate([T - 1, [top]])))
    return ends


def grid_cell_boxes(table, cells=None):
    """Exact winner boxes (lo, hi) (M, 3) of grid cells ``cells`` (default all): docs/certify.md (C.6).

    Per axis cell k wins the codes T_{k-1} .. T_k - 1 with T_k = floor((W_k + W_{k+1}) / 2) + 1.
    """
    v = table.kernel_view
    if not v.grid:
        raise ValueError("winner boxes are per cell only on a product lattice (grid table)")
    ends = axis_winner_ranges(v)
    n1, n2 = len(v.W1), len(v.W2)
    c = np.arange(len(v.W0) * n1 * n2) if cells is None else np.asarray(cells, dtype=np.int64)
    idx = (c // (n1 * n2), (c // n2) % n1, c % n2)
    lo = np.stack([ends[a][0][idx[a]] for a in range(3)], 1)
    hi = np.stack([ends[a][1][idx[a]] for a in range(3)], 1)
    return lo, hi


def cell_candidates(table, cells) -> np.ndarray:
    """The codes of grid cells ``cells`` that maximise the error first (issue 10, point 5), (14 M, 3).

    Per cell: the 8 corners of its winner box (the extreme position codes, each evaluated at the
    farthest corner of its rounding box by :func:`code_errors`) and, per joint, the two corners
    where the accumulator of (4.1) is smallest and largest (where the output code saturates
    first).
    """
    cells = np.asarray(cells, dtype=np.int64)
    lo, hi = grid_cell_boxes(table, cells)
    bits = np.array([[(k >> a) & 1 for a in range(3)] for k in range(8)], dtype=bool)
    corners = np.where(bits[None], hi[:, None, :], lo[:, None, :])            # (M, 8, 3)
    g = np.asarray(table.A, dtype=np.int64)[cells]                             # (M, 3, 3) gains
    amax = np.where(g > 0, hi[:, None, :], lo[:, None, :])                     # per joint row
    amin = np.where(g > 0, lo[:, None, :], hi[:, None, :])
    return np.concatenate([corners, amax, amin], axis=1).reshape(-1, 3)


def worst_candidates(table, points, search: str = "auto"):
    """Per point (m), the worst code among its own and its grid cell's extreme codes: (codes (M, 3), errors m).

    The candidates of :func:`cell_candidates` for each point's winner cell, in one serial call
    (a grid table with the grid search); any other table: the points' own codes only.
    """
    v = table.kernel_view
    pts = kernel_input(np.asarray(points, dtype=np.float64).reshape(-1, 3), np.float64)
    if v.grid and search in ("auto", "grid"):
        codes = np.empty((len(pts), 3), np.int64)
        err = np.empty(len(pts))
        CK.grid_candidates(v, pts, arm_view(table), codes, err)
        return codes, err
    q, _ = encode_positions(table, pts)
    return q, code_errors(table, q, search)


def corner_candidates(table, cells, picks: int = CORNER_PICKS, size: int = CORNER_SIZE):
    """Codes of aligned rounding residuals at the worst winner-box corners of grid cells ``cells``.

    Per cell, each of its winner box's 8 corners gets a *potential*: the farthest-corner error
    (C.1) of the unrounded (4.1) there with every joint's rounding residual at +-1/2 LSB, the
    worst of the 8 sign patterns (what a code near the corner reaches if its residuals happen to
    align; no real code need reach it).  The ``picks`` corners of largest potential (ties: lower
    cell, lower corner) are enumerated, every code of the ``size``^3 sub-box inward from the
    corner: the residuals step by A_ij 2^-s per LSB, so a few codes per axis cover their torus.
    Returns (codes (K, 3), exact errors (K,) m), the worst code of each sub-box.  Deterministic.
    """
    v = table.kernel_view
    if not v.grid:
        raise ValueError("winner boxes are per cell only on a product lattice (grid table)")
    cells = np.unique(np.asarray(cells, dtype=np.int64).ravel())
    if cells.size and (cells.min() < 0 or cells.max() >= len(v.w)):
        raise ValueError(f"cells must lie in [0, {len(v.w) - 1}]")
    if picks <= 0 or size <= 0 or not cells.size:
        return np.empty((0, 3), np.int64), np.empty(0)
    arm = arm_view(table)
    pot = np.empty((len(cells), 8))
    CK.grid_corner_potentials(v, cells, arm, pot)
    flat = np.argsort(-pot.ravel(), kind="stable")[:int(picks)]
    pc = np.ascontiguousarray(cells[flat // 8])
    pt = np.ascontiguousarray(flat % 8, dtype=np.int64)
    codes = np.empty((len(pc), 3), np.int64)
    err = np.empty(len(pc))
    CK.grid_corner_boxes(v, pc, pt, int(size), arm, codes, err)
    return codes, err


def pattern_climb(table, starts, step: int = PATTERN_STEP):
    """Pattern search of :func:`code_errors` from each start code, steps ``step``, step/2, ..., 1 LSB.

    At each step h: move to the worst of the 26 codes start + h d (d in {-1, 0, 1}^3) while it
    is strictly worse; then halve h.  One serial jitted call over the lookup's exact winner
    search (the same winner as every search, ties to the lowest index); the large first steps
    reach the far vertices of a learned table's winner regions, which a +-4 LSB climb does not.
    Returns (codes (M, 3), errors (M,) m).  Deterministic (serial: the same for any thread count).
    """
    v = table.kernel_view
    if int(v.rw) > 30:
        raise ValueError("pattern_climb uses the exact search, which needs r_w <= 30")
    if step < 1:
        raise ValueError(f"step must be >= 1, got {step}")
    cur = np.clip(np.ascontiguousarray(np.asarray(starts, dtype=np.int64).reshape(-1, 3)), 0, int(v.code_max))
    err = np.empty(len(cur))
    if len(cur):          # the climb of ascend: steps step, step / 2, ..., 1 over the 26 directions
        CK.ASCEND_EXACT(v, csr_index(v.w, int(v.rw)), cur, err, CK.PATTERN, int(step), 4096, arm_view(table))
    return cur, err


def point_candidates(table, points, search: str = "auto"):
    """Per point (metres): its position code, winner and the code's exact error (C.1), in one serial call.

    Returns (codes (M, 3), winners (M,), errors (M,) m): the same as :func:`fixedpoint_som.lookup.encode_positions`,
    :func:`fixedpoint_som.lookup.winner_codes` and :func:`code_errors`, without three parallel launches
    (which cost more than the work for a few hundred points).  Grid tables by the grid search, any other
    by the exact search (the same winner).
    """
    v = table.kernel_view
    pts = kernel_input(np.asarray(points, dtype=np.float64).reshape(-1, 3), np.float64)
    if not np.isfinite(pts).all():
        raise ValueError("points contain NaN or infinite values")
    codes = np.empty((len(pts), 3), np.int64)
    win = np.empty(len(pts), np.int64)
    err = np.empty(len(pts))
    if v.grid and search in ("auto", "grid"):
        CK.grid_point_codes(v, pts, arm_view(table), codes, win, err)
    elif int(v.rw) <= 30:
        CK.exact_point_codes(v, csr_index(v.w, int(v.rw)), pts, arm_view(table), codes, win, err)
    else:
        from fixedpoint_som.lookup import winner_codes
        codes, _ = encode_positions(table, pts)
        win, err = winner_codes(table, codes, search), code_errors(table, codes, search)
    return codes, win, err
