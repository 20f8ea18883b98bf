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
max_i |Theta_i(x) - IK_i(x)|.  Reported: max, mean, RMS and 99th percentile
(numpy's linear interpolation) of the Cartesian error in mm, and the max joint
error in degrees.  The unquantised table's errors are e^LA; a fixed-point
table's errors include e^LA plus everything the integer formats add.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.lookup import _kernels as LK
from fixedpoint_som.lookup.api import _kernel_args, _search, _use_exact
from fixedpoint_som.table.core import FixedTable, FloatTable, build_converged, converged_entries, parse_shape
from fixedpoint_som.robot.workspace import Workspace

DEFAULT_RANDOM = 100_000
DEFAULT_SEED = 0
PROTOCOL_VERSION = 1


@dataclass
class TestSet:
    """Points (M, 3) m and their exact joint angles (M, 3) rad."""

    points: np.ndarray
    theta: np.ndarray
    n_corners: int
    n_centres: int
    n_random: int
    seed: int


def test_points(ws: Workspace, shape, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED) -> TestSet:
    """The protocol's points for a lattice ``shape``: corners, centres and seeded random points."""
    shape = parse_shape(shape)
    o, E = ws.origin, ws.edge
    corners = np.stack([g.ravel() for g in np.meshgrid(
        *[o[a] + np.arange(shape[a] + 1) * E / shape[a] for a in range(3)], indexing="ij")], axis=1)
    # keep the upper faces exactly on the cube
    corners = np.minimum(corners, ws.upper)
    centres = np.stack([g.ravel() for g in np.meshgrid(
        *[o[a] + (np.arange(shape[a]) + 0.5) * E / shape[a] for a in range(3)], indexing="ij")], axis=1)
    rnd = o + E * np.random.default_rng(seed).random((int(n_random), 3))
    pts = np.ascontiguousarray(np.concatenate([corners, centres, rnd]))
    theta = ws.robot.ik(pts, ws.config)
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
    ws = table.workspace
    cart = np.empty(len(ts.points))
    joint = np.empty(len(ts.points))
    LK.eval_float(ts.points, ts.theta, ws.robot.geom, ws.origin, table.cell,
                  np.array(table.shape, dtype=np.int64), table.w, table.theta, table.A, cart, joint)
    return cart, joint


def errors_fixed(table: FixedTable, ts: TestSet, search: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Per-point Cartesian (m) and joint (rad) errors of the integer lookup."""
    ws = table.workspace
    f = table.fmt
    cart = np.empty(len(ts.points))
    joint = np.empty(len(ts.points))
    if _use_exact(table, search):
        from fixedpoint_som.lookup import _search_kernels as WK
        from fixedpoint_som.lookup.search import csr_index
        idx = csr_index(table.w, f.r_w)
        _, _, _, _, shifts, tmax = _kernel_args(table, False)
        WK.eval_fixed_exact(ts.points, ts.theta, ws.robot.geom, np.array([p.offset for p in f.positions]),
                            f.positions[0].scale, np.int64(f.r_w), table.w, idx.ws, idx.order, idx.start,
                            np.int64(idx.shift), *(np.int64(b) for b in idx.B), table.records, shifts,
                            tmax, np.array([j.offset for j in f.joints]), np.array([j.scale for j in f.joints]),
                            cart, joint)
        return cart, joint
    grid = _search(table, search)
    W0, W1, W2, recip, shifts, tmax = _kernel_args(table, grid)
    LK.eval_fixed(ts.points, ts.theta, ws.robot.geom, np.array([p.offset for p in f.positions]),
                  f.positions[0].scale, np.int64(f.r_w), grid, W0, W1, W2, recip, table.w,
                  table.records, shifts, tmax, np.array([j.offset for j in f.joints]),
                  np.array([j.scale for j in f.joints]), cart, joint)
    return cart, joint


def evaluate(table, ts: TestSet | None = None, n_random: int = DEFAULT_RANDOM,
             seed: int = DEFAULT_SEED, search: str = "auto") -> dict:
    """Error statistics of a fixed or float table under the protocol (module docstring)."""
    ts = ts or test_points(table.workspace, table.shape, n_random, seed)
    if isinstance(table, FloatTable):
        return summarise(*errors_float(table, ts), prefix="e_la")
    return summarise(*errors_fixed(table, ts, search))


# -- the linear path (Fig. 4a / 4b) -----------------------------------------------------

def default_path(ws: Workspace) -> tuple[np.ndarray, np.ndarray]:
    """A generic straight segment through the cube (fractions 0.031,0.107,0.053 -> 0.967,0.883,0.941)."""
    return (ws.origin + ws.edge * np.array([0.031, 0.107, 0.053]),
            ws.origin + ws.edge * np.array([0.967, 0.883, 0.941]))


def path_errors(ws: Workspace, n, start=None, end=None, samples_per_cell: int = 33,
                quantise=None) -> list[dict]:
    """Maximum Cartesian error per neuron along a straight segment (Fig. 4b).

    Only the neurons the segment visits are built (Theta_c = IK(w_c), A_c =
    J^-1 at w_c), so n = 1000 (10^9 neurons) costs a few thousand neurons.
    The segment is split where it crosses cell faces; each piece lies in one
    cell (its winner) and is sampled at ``samples_per_cell`` equally spaced
    points, ends included.  ``quantise`` (r_w, r_theta, r_A) adds the integer
    formats' error to the linear approximation's.

    Returns one row per visited neuron in path order: index along the path,
    lattice index (i, j, k), the piece's parameter interval, and the max error in mm.
    """
    shape = parse_shape(n)
    p0, p1 = (default_path(ws) if start is None else (np.asarray(start, float), np.asarray(end, float)))
    if not (ws.contains(p0) and ws.contains(p1)):
        raise ValueError("the path's end points must lie inside the workspace cube")
    h = ws.edge / np.array(shape, dtype=np.float64)
    d = p1 - p0
    ts = [0.0, 1.0]
    for a in range(3):
        if d[a] == 0:
            continue
        ka = (np.arange(shape[a] + 1) * h[a] + ws.origin[a] - p0[a]) / d[a]
        ts.extend(ka[(ka > 0) & (ka < 1)].tolist())
    ts = np.unique(np.array(ts))
    mids = 0.5 * (ts[:-1] + ts[1:])
    pm = p0 + mids[:, None] * d
    idx = np.clip(np.floor((pm - ws.origin) / h).astype(np.int64), 0, np.array(shape) - 1)
    w = ws.origin + (idx + 0.5) * h
    theta, A = converged_entries(ws, w)
    u = np.linspace(0.0, 1.0, samples_per_cell)
    tt = ts[:-1, None] + (ts[1:] - ts[:-1])[:, None] * u[None, :]
    pts = p0 + tt[..., None] * d                       # (cells, samples, 3)
    if quantise is None:
        dth = np.einsum("cij,csj->csi", A, pts - w[:, None, :])
        th = theta[:, None, :] + dth
    else:
        th = _path_quantised(ws, shape, idx, w, theta, A, pts, quantise)
    err = np.linalg.norm(ws.robot.fk(th) - pts, axis=-1) * 1000.0
    rows = []
    for c in range(len(mids)):
        i, j, k = (int(v) for v in idx[c])
        rows.append({"step": c, "i": i, "j": j, "k": k, "neuron": (i * shape[1] + j) * shape[2] + k,
                     "t_from": float(ts[c]), "t_to": float(ts[c + 1]), "e_max_mm": float(err[c].max())})
    return rows


def _path_quantised(ws, shape, idx, w, theta, A, pts, res):
    """Integer lookup of the path samples with only the visited neurons quantised."""
    from fixedpoint_som.formats.fixedpoint import quantise as q
    from fixedpoint_som.table.core import TableFormat
    fmt = TableFormat.for_workspace(ws, *res)
    gf = fmt.gain_format
    wq = np.stack([q(w[:, a], fmt.positions[a]) for a in range(3)], axis=1)
    thq = np.stack([q(theta[:, i], fmt.joints[i]) for i in range(3)], axis=1)
    Aq = np.stack([q(A[:, i, :], gf[i]) for i in range(3)], axis=1)
    flat = pts.reshape(-1, 3)
    xq = np.stack([q(flat[:, a], fmt.positions[a]) for a in range(3)], axis=1).reshape(pts.shape)
    d = xq - wq[:, None, :]
    acc = np.einsum("cij,csj->csi", Aq, d)
    out = np.empty_like(acc)
    from fixedpoint_som.formats.fixedpoint import shift_round
    for i, s in enumerate(fmt.gain_shift):
        delta = shift_round(acc[..., i], s) if s >= 0 else acc[..., i] << -s
        out[..., i] = np.clip(thq[:, None, i] + delta, 0, fmt.joints[i].code_max)
    return np.stack([fmt.joints[i].dequantise(out[..., i]) for i in range(3)], axis=-1)


# -- e^LA = C n^b (4.3, 4.4) ----------------------------------------------------------------

def fit_power_law(n, e) -> dict:
    """Least-squares fit of lg e = a + b lg n (4.3); C = 10^a (4.4).

    Returns a, b, C and their standard errors (from the residual variance,
    ordinary least squares) and R^2.  ``e`` in any unit; C carries it.
    """
    x = np.log10(np.asarray(n, dtype=np.float64))
    y = np.log10(np.asarray(e, dtype=np.float64))
    if len(x) < 3:
        raise ValueError("a fit needs at least three values of n")
    X = np.stack([np.ones_like(x), x], axis=1)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    dof = len(x) - 2
    s2 = float(resid @ resid) / dof if dof > 0 else 0.0
    cov = s2 * np.linalg.inv(X.T @ X)
    a, b = float(coef[0]), float(coef[1])
    se_a, se_b = float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1]))
    ss_tot = float(((y - y.mean()) ** 2).sum())
    return {"a": a, "a_se": se_a, "b": b, "b_se": se_b, "C": 10 ** a,
            "C_se": 10 ** a * math.log(10) * se_a,
            "r2": 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 1.0}


def measure_la(ws: Workspace, ns, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED,
               progress=None) -> list[dict]:
    """e^LA statistics of the converged float table for each n in ``ns``."""
    rows = []
    for n in ns:
        ft = build_converged(ws, n)
        st = evaluate(ft, test_points(ws, ft.shape, n_random, seed))
        rows.append({"n": int(n), "N": ft.N, **st})
        if progress:
            progress(1)
    return rows
