"""The maximum error per neuron along a straight path through the cube (Fig. 4a / 4b)."""
from __future__ import annotations

import numpy as np

from fixedpoint_som.lookup import lookup_given_winners
from fixedpoint_som.robot import Workspace
from fixedpoint_som.table import TableFormat, converged_entries, fixed_view, parse_shape, quantise_entries


# -- the linear path (Fig. 4a / 4b) -----------------------------------------------------

def default_path(ws: Workspace) -> tuple[np.ndarray, np.ndarray]:
    """A generic straight segment through the cube (fractions 0.031,0.107,0.053 -> 0.967,0.883,0.941)."""
    return (ws.origin + ws.edge * np.array([0.031, 0.107, 0.053]),
            ws.origin + ws.edge * np.array([0.967, 0.883, 0.941]))


PATH_MAXIMA = ("cell", "piece")
"""Over what each visited neuron's maximum is taken: its whole cell (Fig. 4b) or the path's piece in it."""


def path_errors(ws: Workspace, n, start=None, end=None, samples_per_cell: int = 33,
                quantise=None, over: str = "piece", entries=None, fmt=None) -> list[dict]:
    """Maximum Cartesian error per neuron along a straight segment (Fig. 4b).

    Only the neurons the segment visits are built (Theta_c = IK(w_c), A_c =
    J^-1 at w_c), so n = 1000 (10^9 neurons) costs a few thousand neurons.
    The segment is split where it crosses cell faces; each piece lies in one
    cell (its winner) and is sampled at ``samples_per_cell`` equally spaced
    points, ends included.  ``quantise`` (r_w, r_theta, r_A) adds the integer
    formats' error to the linear approximation's.  ``over="cell"`` takes each visited
    neuron's maximum over its whole cell instead (the paper's Fig. 4b, "the maximal
    error for every neuron"): a grid of ``samples_per_cell`` points per axis, corners
    included.

    A table of k joints: ``entries(w) -> (theta (M, k), A (M, k, 3))`` gives the visited neurons' entries
    (the prototypes ``w`` (M, 3) in path order, each a lattice neighbour of the one before; default: the
    section-4 inverse, :func:`fixedpoint_som.table.converged_entries`, for a three-joint table), and ``fmt``
    the table's formats for ``quantise`` (default: the workspace's, for a three-joint table).  FK is the
    arm's of the table's k joints.

    Returns one row per visited neuron in path order: index along the path,
    lattice index (i, j, k), the piece's parameter interval, and the max error in mm.
    """
    from fixedpoint_som.resources import BYTES_PER_TEST_POINT, require_memory
    shape = parse_shape(n)
    if over not in PATH_MAXIMA:
        raise ValueError(f"the path maximum is taken over {' or '.join(PATH_MAXIMA)}, got {over!r}")
    k = ws.require_arm("the path's errors").k
    if entries is None and k != 3:
        raise ValueError(f"a table of {k} joints: the path needs its entries (entries(w) -> theta, A)")
    if quantise is not None:
        if fmt is None and k != 3:
            raise ValueError(f"a table of {k} joints: the path's quantised errors need the table's formats (fmt)")
        fmt = TableFormat.for_workspace(ws, *quantise) if fmt is None else fmt   # validates the bit widths
        if (1 << fmt.r_w) < max(shape):
            raise ValueError(f"r_w={fmt.r_w} gives {1 << fmt.r_w} position codes per axis, fewer than "
                             f"the {max(shape)} cells per axis: prototypes would coincide")
    cells = sum(shape)                  # a straight segment visits at most n1 + n2 + n3 - 2 cells
    require_memory(cells * (int(samples_per_cell) + 8) * BYTES_PER_TEST_POINT,
                   f"the path through the {'x'.join(map(str, shape))} lattice")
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
    theta, A = converged_entries(ws, w) if entries is None else entries(w)
    u = np.linspace(0.0, 1.0, samples_per_cell)
    if over == "cell":
        g = np.stack(np.meshgrid(u, u, u, indexing="ij"), -1).reshape(-1, 3) - 0.5
        pts = w[:, None, :] + g[None, :, :] * h           # (cells, samples^3, 3)
    else:
        tt = ts[:-1, None] + (ts[1:] - ts[:-1])[:, None] * u[None, :]
        pts = p0 + tt[..., None] * d                       # (cells, samples, 3)
    if quantise is None:
        dth = np.einsum("cij,csj->csi", A, pts - w[:, None, :])
        th = theta[:, None, :] + dth
    else:
        th = _path_quantised(fmt, w, theta, A, pts)
    err = np.linalg.norm(ws.arm.table_fk(th) - pts, axis=-1) * 1000.0
    rows = []
    for c in range(len(mids)):
        i, j, k = (int(v) for v in idx[c])
        rows.append({"step": c, "i": i, "j": j, "k": k, "neuron": (i * shape[1] + j) * shape[2] + k,
                     "t_from": float(ts[c]), "t_to": float(ts[c + 1]), "e_max_mm": float(err[c].max())})
    return rows


def _path_quantised(fmt, w, theta, A, pts):
    """The integer lookup of the path samples, each piece's cell as its winner.

    Only the visited neurons are quantised (the table formats ``fmt``), into a
    kernel view of just those neurons; the lookup's own kernel then computes
    position codes, (4.1) in integers and saturation, bit for bit as for a full table.
    """
    view = fixed_view(fmt, *quantise_entries(fmt, w, theta, A))
    cells, samples = pts.shape[:2]
    codes, _ = lookup_given_winners(view, pts.reshape(-1, 3), np.repeat(np.arange(cells), samples))
    codes = codes.reshape(pts.shape[:2] + (fmt.k,))
    return np.stack([fmt.joints[i].dequantise(codes[..., i]) for i in range(fmt.k)], axis=-1)
