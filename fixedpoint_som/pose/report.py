"""The pose stage as the command line uses it: a pose file read, a table's poses answered, measured, certified.

* :func:`read_poses`: CSV with a header, columns ``x_m,y_m,z_m`` and either a unit quaternion
  ``qw,qx,qy,qz`` or a rotation matrix ``r11,r12,r13,r21,...,r33`` (row by row); one-line PoseError.
* :func:`lookup_poses`: six joints and the status of each pose (``pose_table`` + ``pose_lookup``).
* :func:`pose_accuracy`: the sampled errors over the pose set (``evaluate_pose``) and, with ``bound``,
  the certified ones (the position table's certificate through ``pose_bound``).
"""
from __future__ import annotations

import csv
import io
import math

import numpy as np

from .bound import pose_bound
from .core import DEFAULT_R_R, DEFAULT_SINGULAR_DEG, PoseError, pose_lookup, pose_table, quaternion_from_matrix
from .measure import DEFAULT_APPROACH, DEFAULT_CONE_DEG, DEFAULT_POSES, DEFAULT_SEED, evaluate_pose

POSITION_COLUMNS = ("x_m", "y_m", "z_m")
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")
MATRIX_COLUMNS = tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
ROTATION_TOL = 1e-6


def read_poses(source) -> tuple[np.ndarray, np.ndarray]:
    """(tool points (M, 3) m, unit quaternions (M, 4) w, x, y, z) of a pose CSV (a path or a text stream)."""
    if hasattr(source, "read"):
        text = source.read()
        name = "stdin"
    else:
        name = str(source)
        try:
            with open(source, encoding="utf-8", newline="") as fh:
                text = fh.read()
        except UnicodeDecodeError:
            raise PoseError(f"{name} is not a text (CSV) file") from None
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise PoseError(f"{name} holds no poses (expected a header x_m,y_m,z_m,qw,qx,qy,qz)")
    head = [c.strip() for c in rows[0]]
    if not set(POSITION_COLUMNS) <= set(head):
        raise PoseError(f"{name}: the header must name x_m,y_m,z_m and qw,qx,qy,qz (or r11..r33), got {','.join(head)}")
    quat = set(QUATERNION_COLUMNS) <= set(head)
    if not quat and not set(MATRIX_COLUMNS) <= set(head):
        raise PoseError(f"{name}: an orientation needs the columns qw,qx,qy,qz or r11,r12,...,r33")
    cols = POSITION_COLUMNS + (QUATERNION_COLUMNS if quat else MATRIX_COLUMNS)
    idx = [head.index(c) for c in cols]
    vals = np.empty((len(rows) - 1, len(cols)))
    for k, r in enumerate(rows[1:]):
        try:
            vals[k] = [float(r[i]) for i in idx]
        except (IndexError, ValueError):
            raise PoseError(f"{name} line {k + 2}: expected {len(head)} numbers, got {','.join(r)!r}") from None
    if not np.isfinite(vals).all():
        k = int(np.argmax(~np.isfinite(vals).all(axis=1)))
        raise PoseError(f"{name} line {k + 2}: NaN or infinite value")
    p = vals[:, :3]
    if quat:
        q = vals[:, 3:]
        n = np.linalg.norm(q, axis=1)
        bad = np.abs(n - 1.0) > ROTATION_TOL
        if bad.any():
            k = int(np.argmax(bad))
            raise PoseError(f"{name} line {k + 2}: the quaternion has norm {n[k]:.9g}, not 1 (to {ROTATION_TOL:g})")
        return p, q / n[:, None]
    R = vals[:, 3:].reshape(-1, 3, 3)
    err = np.abs(np.einsum("mij,mkj->mik", R, R) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R) if len(R) else np.zeros(0)
    bad = (err > ROTATION_TOL) | (det < 0)
    if bad.any():
        k = int(np.argmax(bad))
        raise PoseError(f"{name} line {k + 2}: r11..r33 is not a rotation matrix (R R^T off I by {err[k]:.3g}, "
                        f"det {det[k]:.6g})")
    return p, quaternion_from_matrix(R)


def lookup_poses(table, p, quat, r_R: int = DEFAULT_R_R, branch=1, singular_deg: float = DEFAULT_SINGULAR_DEG,
                 search: str = "auto"):
    """Six joints (M, 6) (rad; m for a prismatic joint) and the status (M,) of flange poses on ``table``."""
    pt = pose_table(table, r_R=r_R, branch=branch, singular_deg=singular_deg)
    q6, st = pose_lookup(pt, p, quat, search)
    return q6, st


def pose_accuracy(table, r_R: int = DEFAULT_R_R, branch=1, singular_deg: float = DEFAULT_SINGULAR_DEG,
                  n_random: int = DEFAULT_POSES, seed: int = DEFAULT_SEED, orientations: str = "cone",
                  cone_deg: float = DEFAULT_CONE_DEG, approach=DEFAULT_APPROACH, sampled: bool = True,
                  bound: bool = True, gap: float = 0.03, progress=None) -> dict:
    """The pose errors of ``table``: sampled over the pose set (``evaluate_pose``: tool point mm, orientation deg,
    with worst-case candidates) and, with ``bound``, certified over every unflagged pose (``pose_bound`` of the
    position table's certificate, which holds for any orientation set).  ``progress()`` is called per step."""
    pt = pose_table(table, r_R=r_R, branch=branch, singular_deg=singular_deg)
    out = {"r_R": pt.fmt.r_R, "wrist_bits": pt.fmt.joints[0].bits, "branch": pt.fmt.branch,
           "singular_deg": pt.fmt.singular_deg}
    if sampled:
        r = evaluate_pose(pt, n_random, seed, cone_deg, approach, orientations)
        out.update(r)
        if progress:
            progress()
    if bound:
        from fixedpoint_som.kinds import kind_of
        cert = kind_of(table).certify(table, gap=gap)
        b = pose_bound(pt, cert.bound)
        out.update({"e_position_bound_mm": cert.bound * 1e3, "e_tool_bound_mm": b["tool_mm"],
                    "e_orient_bound_deg": b["orient_deg"]})
        out.update({f"bound_{k}": v for k, v in b["terms"].items()})
        if progress:
            progress()
    for k, v in list(out.items()):
        if isinstance(v, float) and not math.isfinite(v):
            out[k] = None
    return out


POSE_ROW_COLUMNS = ("e_tool_worst_mm", "e_orient_worst_deg")
POSE_BOUND_COLUMNS = ("e_tool_bound_mm", "e_orient_bound_deg")


def pose_figures(table, r_R: int = DEFAULT_R_R, branch=1, singular_deg: float = DEFAULT_SINGULAR_DEG,
                 n_random: int = DEFAULT_POSES, seed: int = DEFAULT_SEED, orientations: str = "cone",
                 cone_deg: float = DEFAULT_CONE_DEG, approach=DEFAULT_APPROACH, bound: bool = False,
                 position_bound_mm: float | None = None) -> dict:
    """The pose figures of one table as a sweep or optimum row carries them, under the names
    :func:`pose_accuracy` (``evaluate --pose``) gives them: ``e_tool_worst_mm`` and ``e_orient_worst_deg``,
    the largest sampled errors over the pose set with its worst-case candidates (``evaluate_pose``), and with
    ``bound`` the certified ``e_tool_bound_mm`` and ``e_orient_bound_deg`` (``pose_bound``; the position table's
    certificate is ``position_bound_mm`` when the caller has it, else computed here).  None: no pose
    of the set was answered unflagged."""
    pt = pose_table(table, r_R=r_R, branch=branch, singular_deg=singular_deg)
    r = evaluate_pose(pt, n_random, seed, cone_deg, approach, orientations)
    out = {"e_tool_worst_mm": r["e_tool_worst_mm"], "e_orient_worst_deg": r["e_orient_worst_deg"]}
    if bound:
        if position_bound_mm is None:
            from fixedpoint_som.kinds import kind_of
            position_bound_mm = kind_of(table).certify(table).bound * 1e3
        b = pose_bound(pt, position_bound_mm * 1e-3)
        out.update({"e_tool_bound_mm": b["tool_mm"], "e_orient_bound_deg": b["orient_deg"]})
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def with_pose_columns(ws, rows, kind, bound: bool = False, progress=None, **pose_set) -> list[dict]:
    """``rows`` of a sweep (``fixedpoint_som.sweep``; each with n, r_w, r_theta, r_A) of table kind ``kind``,
    each with its :func:`pose_figures` (``pose_set``: that function's pose-set arguments).  A row that already
    carries the position certificate ``e_bound_mm`` (``fixedpoint_som.sweep.with_bounds``) lends it to the pose
    bound.  Deterministic from the configuration and the pose set's seed, so not kept in the results store."""
    out = []
    for row in rows:
        tb = kind.build(ws, row["n"], row["r_w"], row["r_theta"], row["r_A"])
        out.append({**row, **pose_figures(tb, bound=bound, position_bound_mm=row.get("e_bound_mm"), **pose_set)})
        if progress:
            progress(1)
    return out
