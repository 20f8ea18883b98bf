"""The error protocol: e^LA, the measured e^MAX of a fixed-point table, the linear path, e^LA = C n^b.

Protocol
--------
Test points for a lattice n1 x n2 x n3 on cube (origin o, edge E):

* every cell corner  o + (i, j, k) E / n      ((n1+1)(n2+1)(n3+1) points),
* every cell centre  o + (i+1/2, j+1/2, k+1/2) E / n    (N points),
* ``n_random`` (default 10^5) points uniform in the cube from
  ``numpy.random.default_rng(seed)`` (default seed 0).

For each point x: the lookup gives Theta(x); the Cartesian error is
|FK(Theta(x)) - x| (the robot's wrist lands at FK(Theta)); the joint error is
max_i |Theta_i(x) - IK_i(x)| (a table of k > 3 joints: NaN unless the test set states the postures,
since a redundant arm has no one exact inverse).  Reported: max, mean, RMS and 99th percentile
(numpy's linear interpolation) of the Cartesian error in mm, and the max joint
error in degrees.

Protocol version 3 (issue 10) adds, for a fixed-point table, the candidates that maximise
the error, each code's error taken at the farthest corner of its rounding box
(docs/certify.md (C.1)), starting from the ``ASCENT_CELLS`` worst test points:

* their position codes;
* a grid table: in their winner cells, the corners of the cell's winner box and the corners
  where each joint's accumulator is extreme (where an output code saturates first)
  (:func:`fixedpoint_som.certify.worst_candidates`); and, at the ``CORNER_PICKS`` winner-box
  corners of largest *potential* (the unrounded (4.1) with every rounding residual at
  +-1/2 LSB, the worst sign pattern), every code of the ``CORNER_SIZE``^3 sub-box inward
  from the corner (:func:`fixedpoint_som.certify.corner_candidates`) -- the codes whose
  three rounding residuals align with the sensor's rounding-box corner, which a local
  ascent from the worst samples does not reach;
* any other table (learned, the exact search): a pattern search
  (:func:`fixedpoint_som.certify.pattern_climb`, steps from about a cell's width,
  :func:`pattern_step`, down to 1 LSB) from the worst test point and the prototype of each of
  the ``PATTERN_CELLS`` worst winner cells -- it reaches the far vertices of the winner
  regions (r_w > 30, no exact search: a +-4 LSB ascent from the ``ASCENT_STARTS`` worst codes).

e_max is the largest of the samples' and these codes' errors (mean, RMS and p99 stay
over the test points).  ``evaluate(..., bound=True)`` adds the certified bound e_bound_mm
(:func:`fixedpoint_som.certify.certify`) beside it.  The unquantised table's errors are e^LA; a fixed-point
table's errors include e^LA plus everything the integer formats add.  (Version 2 had the
corners and the ascent only; its rows are never mixed with version 3's: the sweep store and
the optimiser's cache key on the version.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.lookup import evaluate_points
from fixedpoint_som.table import FixedTable, FloatTable, parse_shape
from fixedpoint_som.robot import Workspace

DEFAULT_RANDOM = 100_000
DEFAULT_SEED = 0
PROTOCOL_VERSION = 3   # 2: e_max includes the local ascent from the worst samples; 3: corner sub-boxes, pattern search (issue 10)
ASCENT_STARTS = 4
ASCENT_STEPS = 6
ASCENT_CELLS = 256
CORNER_PICKS = 16
CORNER_SIZE = 8
PATTERN_CELLS = 8


@dataclass
class TestSet:
    """Points (M, 3) m and their exact joint angles (M, k) rad (NaN for a redundant arm's k > 3 joints:
    ``Workspace.table_ik``; give a TestSet of the criterion's postures for a joint error there)."""

    points: np.ndarray
    theta: np.ndarray
    n_corners: int
    n_centres: int
    n_random: int
    seed: int


def test_points(ws: Workspace, shape, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED) -> TestSet:
    """The protocol's points for a lattice ``shape``: corners, centres and seeded random points."""
    from fixedpoint_som.resources import BYTES_PER_TEST_POINT, require_memory
    shape = parse_shape(shape)
    m = math.prod(v + 1 for v in shape) + math.prod(shape) + int(n_random)
    require_memory(m * BYTES_PER_TEST_POINT, f"the {m} test points of the {'x'.join(map(str, shape))} lattice")
    o, E = ws.origin, ws.edge
    corners = np.stack([g.ravel() for g in np.meshgrid(
        *[o[a] + np.arange(shape[a] + 1) * E / shape[a] for a in range(3)], indexing="ij")], axis=1)
    # keep the upper faces exactly on the cube
    corners = np.minimum(corners, ws.upper)
    centres = np.stack([g.ravel() for g in np.meshgrid(
        *[o[a] + (np.arange(shape[a]) + 0.5) * E / shape[a] for a in range(3)], indexing="ij")], axis=1)
    rnd = o + E * np.random.default_rng(seed).random((int(n_random), 3))
    pts = np.ascontiguousarray(np.concatenate([corners, centres, rnd]))
    theta = ws.table_ik(pts)
    return TestSet(pts, np.ascontiguousarray(theta), len(corners), len(centres), int(n_random), int(seed))


def summarise(cart_err: np.ndarray, joint_err: np.ndarray, prefix: str = "e") -> dict:
    """max, mean, RMS, p99 of a Cartesian error (m -> mm) and the max joint error (rad -> deg)."""
    mm = cart_err * 1000.0
    return {f"{prefix}_max_mm": float(mm.max()), f"{prefix}_mean_mm": float(mm.mean()),
            f"{prefix}_rms_mm": float(math.sqrt(np.mean(mm * mm))),
            f"{prefix}_p99_mm": float(np.percentile(mm, 99)),
            f"{prefix}_joint_max_deg": float(np.degrees(joint_err.max()))}


def errors_float(table: FloatTable, ts: TestSet) -> tuple[np.ndarray, np.ndarray]:
    """Per-point Cartesian (m) and joint (rad) errors of the unquantised lookup (4.1)."""
    return evaluate_points(table, ts.points, ts.theta)


def errors_fixed(table: FixedTable, ts: TestSet, search: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Per-point Cartesian (m) and joint (rad) errors of the integer lookup."""
    return evaluate_points(table, ts.points, ts.theta, search)


def evaluate_steps(table, bound: bool = False) -> int:
    """How many ``progress`` ticks :func:`evaluate` reports: one per stage (the test set's errors, the
    worst-case ascent of a certifiable table, the certified bound); a float table or a table of another
    kind (its :meth:`fixedpoint_som.kinds.TableKind.evaluate`): one."""
    if not isinstance(table, FixedTable):
        return 1
    from fixedpoint_som.certify import uncertifiable_reason
    return 1 + (uncertifiable_reason(table) is None) + bool(bound)


def evaluate(table, ts: TestSet | None = None, n_random: int = DEFAULT_RANDOM,
             seed: int = DEFAULT_SEED, search: str = "auto", bound: bool = False, progress=None) -> dict:
    """Error statistics of a fixed or float llm table under the protocol (module docstring).

    A vertex table: :func:`fixedpoint_som.measure.evaluate_vertex`; any kind: its
    :meth:`fixedpoint_som.kinds.TableKind.evaluate`.

    ``bound``: also the certified bounds e_bound_mm and e_joint_bound_deg (fixed tables).
    ``progress(1)`` is called after each stage (:func:`evaluate_steps` of them).
    """
    if not isinstance(table, (FixedTable, FloatTable)):
        raise TypeError(f"evaluate takes the paper's table (FixedTable or FloatTable), not a {type(table).__name__}; "
                        f"any kind: fixedpoint_som.kinds.kind_of(table).evaluate")
    tick = progress or (lambda k: None)
    ts = ts or test_points(table.workspace, table.shape, n_random, seed)
    if isinstance(table, FloatTable):
        st = summarise(*errors_float(table, ts), prefix="e_la")
        tick(1)
        return st
    cart, joint = errors_fixed(table, ts, search)
    st = summarise(cart, joint)
    tick(1)
    from fixedpoint_som.certify import uncertifiable_reason
    if uncertifiable_reason(table) is None:   # the ascent's exact code errors use the arm's DH chain
        st["e_max_mm"] = max(st["e_max_mm"], worst_case_ascent(table, ts, cart, search) * 1000.0)
        tick(1)
    if bound:
        from fixedpoint_som.certify import certify
        cert = certify(table, search=search)
        st["e_bound_mm"] = cert.bound * 1000.0
        st["e_joint_bound_deg"] = math.degrees(cert.joint_bound)
        tick(1)
    return st


def worst_case_ascent(table: FixedTable, ts: TestSet, cart: np.ndarray, search: str = "auto",
                      starts: int = ASCENT_STARTS, steps: int = ASCENT_STEPS, cells: int = ASCENT_CELLS) -> float:
    """The largest exact code error (m) among the protocol's extra candidates (module docstring).

    The position codes of the ``cells`` worst test points; for a grid table, the extreme codes
    of each one's winner cell (:func:`fixedpoint_som.certify.worst_candidates`) and the sub-boxes
    at the corners of largest potential (:func:`fixedpoint_som.certify.corner_candidates`); for
    any other table a pattern search (:func:`fixedpoint_som.certify.pattern_climb`) from the worst
    point and the prototype of each of the ``PATTERN_CELLS`` worst winner cells (r_w > 30: a
    +-4 LSB ascent, at most ``steps`` moves, from the ``starts`` worst codes).  A code's error is
    its rounding box's farthest corner (C.1).  Serial kernels only: deterministic, and a parallel
    launch would cost more than these few thousand codes.
    """
    from fixedpoint_som.certify import corner_candidates, hill_climb, pattern_climb, point_candidates
    if not len(cart) or cells <= 0:
        return 0.0
    k = min(len(cart), max(starts, cells))
    worst = np.argpartition(-cart, k - 1)[:k]
    worst = worst[np.lexsort((worst, -cart[worst]))]     # the k worst, largest first (ties by index)
    v = table.kernel_view
    q, win, e = point_candidates(table, ts.points[worst], search)
    if v.grid and search in ("auto", "grid"):
        from fixedpoint_som.certify import worst_candidates
        _, e1 = worst_candidates(table, ts.points[worst], search)
        _, e2 = corner_candidates(table, win, CORNER_PICKS, CORNER_SIZE)
        return float(max(e.max(), e1.max(), e2.max() if len(e2) else 0.0))
    if int(v.rw) > 30:                                    # no exact search: the +-4 LSB ascent only
        pick = np.argsort(-e, kind="stable")[:starts]
        _, err = hill_climb(table, q[pick], steps=steps, search=search)
        return float(max(e.max(), err.max()))
    _, first = np.unique(win, return_index=True)
    first = np.sort(first)[:PATTERN_CELLS]                # the worst point of each of the worst cells
    st = np.concatenate([q[first], np.asarray(v.w, dtype=np.int64)[win[first]]])
    _, err = pattern_climb(table, st, pattern_step(table))
    return float(max(e.max(), err.max()))


def pattern_step(table) -> int:
    """The pattern search's first step: the largest power of two <= a cell's width, 2^r_w / N^(1/3) codes."""
    width = (int(table.kernel_view.code_max) + 1) / max(1, table.N) ** (1.0 / 3.0)
    return max(1, 1 << math.floor(math.log2(max(width, 1.0))))
