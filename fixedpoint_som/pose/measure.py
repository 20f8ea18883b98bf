"""Error over poses: the pose set (cube x orientations), tool-point and orientation errors, worst candidates.

The pose set (docs/pose.md section 5): wrist centres c uniform in the table's cube; orientations
either within a cone of half-angle beta about an approach direction a (the flange's z axis
uniform over the spherical cap, its spin about z uniform over the full turn), or uniform over
all rotations; the flange pose is (p = c + R t, R).  The error of a pose is measured by the
arm's six-joint forward kinematics of the decoded joints: the tool-point error |p_hat - p| (mm)
and the orientation error, the angle of R_hat R^T (deg).  A pose whose status has a bit set
(clamped, saturated, singular, limit, orientation) is counted by bit and kept out of the error
statistics: the lookup flags it rather than answering it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .core import (PoseError, PoseTable, flange_pose, matrix_from_quaternion, pose_lookup, quaternion_from_matrix,
                   rotation_angle, status_counts)

DEFAULT_APPROACH = "natural"             # the cube's natural approach direction (natural_approach)
PROBE_POSES = 2000
DEFAULT_CONE_DEG = 30.0
DEFAULT_POSES = 100_000
DEFAULT_SEED = 0
ORIENTATIONS = ("cone", "all")


@dataclass(frozen=True)
class PoseSet:
    """Poses: wrist centres (M, 3) m, tool points ``p`` (M, 3) m, rotations ``R`` (M, 3, 3), ``quat`` (M, 4)."""

    centre: np.ndarray
    p: np.ndarray
    R: np.ndarray
    quat: np.ndarray


def _frame_of(d: np.ndarray, spin: np.ndarray) -> np.ndarray:
    """Rotations (M, 3, 3) whose third column is the unit vector d (M, 3), turned by ``spin`` about it."""
    h = np.where(np.abs(d[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    x = np.cross(h, d)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(d, x)
    X = np.cos(spin)[:, None] * x + np.sin(spin)[:, None] * y
    return np.stack([X, np.cross(d, X), d], axis=2)


def orientations(n: int, rng: np.random.Generator, cone_deg: float = DEFAULT_CONE_DEG,
                 approach=DEFAULT_APPROACH, kind: str = "cone") -> np.ndarray:
    """``n`` rotations (n, 3, 3): the approach cone of half-angle ``cone_deg`` about ``approach``, or ``all``."""
    if kind not in ORIENTATIONS:
        raise PoseError(f"unknown orientation set {kind!r}; choose {', '.join(ORIENTATIONS)}")
    if kind == "all":
        q = rng.standard_normal((n, 4))
        return matrix_from_quaternion(q / np.linalg.norm(q, axis=1, keepdims=True))
    beta = math.radians(float(cone_deg))
    if not (math.isfinite(beta) and 0.0 <= beta <= math.pi):
        raise PoseError(f"the cone's half-angle must be between 0 and 180 deg, got {cone_deg!r}")
    a = np.asarray(approach, dtype=np.float64)
    if a.shape != (3,) or not np.isfinite(a).all() or np.linalg.norm(a) < 1e-9:
        raise PoseError(f"the approach direction must be a nonzero 3-vector, got {approach!r}")
    a = a / np.linalg.norm(a)
    ct = 1.0 - (1.0 - math.cos(beta)) * rng.random(n)
    st = np.sqrt(np.maximum(0.0, 1.0 - ct * ct))
    ph = 2.0 * math.pi * rng.random(n)
    B = _frame_of(a[None, :], np.zeros(1))[0]
    d = ct[:, None] * a + st[:, None] * (np.cos(ph)[:, None] * B[:, 0] + np.sin(ph)[:, None] * B[:, 1])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return _frame_of(d, 2.0 * math.pi * rng.random(n))


def approach_candidates(pt: PoseTable) -> list[tuple]:
    """The directions :func:`natural_approach` tries, in order: straight down, the radial direction from the
    base's z axis through the cube's centre (outward, then tilted 45 deg down), then +-x, +-y, +z."""
    c = np.asarray(pt.table.workspace.centre, dtype=np.float64)
    base = np.array(pt.arm.base, dtype=np.float64)
    r = c - base[:3, 3]
    z = base[:3, 2]
    radial = r - (r @ z) * z
    out = [tuple(-z)]
    if np.linalg.norm(radial) > 1e-9:
        u = radial / np.linalg.norm(radial)
        out += [tuple(u), tuple((u - z) / math.sqrt(2.0))]
    out += [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), tuple(z)]
    return out


def natural_approach(pt: PoseTable, cone_deg: float = DEFAULT_CONE_DEG, probe: int = PROBE_POSES,
                     seed: int = DEFAULT_SEED) -> tuple:
    """The cube's natural approach direction: of :func:`approach_candidates`, the first whose cone of
    half-angle ``cone_deg`` has the most poses the lookup answers unflagged (``probe`` poses, ``seed``)."""
    best, score = None, -1
    for a in approach_candidates(pt):
        ps = pose_set(pt, probe, seed, cone_deg, a)
        _, st = pose_lookup(pt, ps.p, ps.quat)
        k = int(np.count_nonzero(st == 0))
        if k > score:
            best, score = a, k
    return tuple(float(v) for v in best)


def pose_set(pt: PoseTable, n: int = DEFAULT_POSES, seed: int = DEFAULT_SEED, cone_deg: float = DEFAULT_CONE_DEG,
             approach=DEFAULT_APPROACH, kind: str = "cone") -> PoseSet:
    """``n`` poses of the set (module docstring), reproducible from ``seed``."""
    if int(n) != n or n < 1:
        raise PoseError(f"the number of poses must be a positive integer, got {n!r}")
    if isinstance(approach, str):
        if approach != "natural":
            raise PoseError(f"the approach direction is a 3-vector or 'natural', got {approach!r}")
        approach = natural_approach(pt, cone_deg, seed=seed)
    rng = np.random.default_rng(seed)
    ws = pt.table.workspace
    c = np.asarray(ws.origin, dtype=np.float64) + float(ws.edge) * rng.random((int(n), 3))
    R = orientations(int(n), rng, cone_deg, approach, kind)
    return PoseSet(c, c + np.einsum("mij,j->mi", R, pt.wrist.t), R, quaternion_from_matrix(R))


def pose_errors(pt: PoseTable, q6, p, R) -> tuple[np.ndarray, np.ndarray]:
    """(tool-point error (M,) m, orientation error (M,) rad) of joints ``q6`` (M, 6) for target poses p, R."""
    ph, Rh = flange_pose(pt, q6)
    return np.linalg.norm(ph - np.asarray(p), axis=1), rotation_angle(Rh, R)


def _jitter(ps: PoseSet, idx, k: int, rng, dp: float, dr: float):
    """``k`` poses near each pose ``idx``: the centre moved by up to dp (m) per axis, turned by up to dr (rad)."""
    c = np.repeat(ps.centre[idx], k, axis=0) + rng.uniform(-dp, dp, (len(idx) * k, 3))
    axis = rng.standard_normal((len(idx) * k, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = rng.uniform(0.0, dr, len(idx) * k)
    dq = np.concatenate([np.cos(ang / 2)[:, None], np.sin(ang / 2)[:, None] * axis], axis=1)
    R = matrix_from_quaternion(dq) @ np.repeat(ps.R[idx], k, axis=0)
    return c, R


def _stats(e: np.ndarray, name: str, unit: str, scale: float) -> dict:
    if e.size == 0:
        return {f"e_{name}_max_{unit}": math.nan, f"e_{name}_mean_{unit}": math.nan, f"e_{name}_p99_{unit}": math.nan}
    return {f"e_{name}_max_{unit}": float(e.max() * scale), f"e_{name}_mean_{unit}": float(e.mean() * scale),
            f"e_{name}_p99_{unit}": float(np.quantile(e, 0.99) * scale)}


def evaluate_pose(pt: PoseTable, n_random: int = DEFAULT_POSES, seed: int = DEFAULT_SEED,
                  cone_deg: float = DEFAULT_CONE_DEG, approach=DEFAULT_APPROACH, kind: str = "cone",
                  worst: int = 32, jitter: int = 64, search: str = "auto") -> dict:
    """Errors of the integer pose lookup over the pose set (module docstring).

    ``approach`` a 3-vector or "natural" (:func:`natural_approach`).  Returns the poses, the set, the count per status bit and ``ok``; over the unflagged poses the tool-point error
    (``e_tool_max_mm``, mean, p99) and the orientation error (``e_orient_max_deg``, mean, p99); then the
    worst-case candidates: ``jitter`` poses around each of the ``worst`` worst poses of either error (the
    wrist centre moved by up to 2 position LSB per axis, turned by up to 4 quaternion LSB), and the maxima
    over samples and candidates (``e_tool_worst_mm``, ``e_orient_worst_deg``) with the worst pose of each.
    """
    if isinstance(approach, str) and kind == "cone":
        approach = natural_approach(pt, cone_deg, seed=seed) if approach == "natural" else approach
    ps = pose_set(pt, n_random, seed, cone_deg, approach, kind)
    q6, status = pose_lookup(pt, ps.p, ps.quat, search)
    et, eo = pose_errors(pt, q6, ps.p, ps.R)
    ok = status == 0
    out = {"poses": int(n_random), "orientations": kind,
           "approach": [float(v) for v in approach] if kind == "cone" else None,
           "cone_deg": float(cone_deg) if kind == "cone" else None, **status_counts(status)}
    out.update(_stats(et[ok], "tool", "mm", 1e3))
    out.update(_stats(eo[ok], "orient", "deg", 180.0 / math.pi))
    wt, wo = et.copy(), eo.copy()
    wt[~ok] = -1.0
    wo[~ok] = -1.0
    best = {"tool": (float(wt.max()), ps.p[int(np.argmax(wt))], ps.quat[int(np.argmax(wt))]),
            "orient": (float(wo.max()), ps.p[int(np.argmax(wo))], ps.quat[int(np.argmax(wo))])}
    if worst > 0 and jitter > 0 and ok.any():
        rng = np.random.default_rng([int(seed), 1])
        k = min(int(worst), int(ok.sum()))
        idx = np.unique(np.concatenate([np.argsort(wt)[-k:], np.argsort(wo)[-k:]]))
        s = pt.fmt.position[0].scale
        c, R = _jitter(ps, idx, int(jitter), rng, 2.0 * s, 4.0 * 2.0 ** -pt.fmt.quat_frac)
        p = c + np.einsum("mij,j->mi", R, pt.wrist.t)
        quat = quaternion_from_matrix(R)
        jq, jst = pose_lookup(pt, p, quat, search)
        jt, jo = pose_errors(pt, jq, p, R)
        jok = jst == 0
        jt[~jok] = -1.0
        jo[~jok] = -1.0
        if jt.max() > best["tool"][0]:
            best["tool"] = (float(jt.max()), p[int(np.argmax(jt))], quat[int(np.argmax(jt))])
        if jo.max() > best["orient"][0]:
            best["orient"] = (float(jo.max()), p[int(np.argmax(jo))], quat[int(np.argmax(jo))])
        out["candidates"] = int(len(p))
        out["candidates_flagged"] = int(np.count_nonzero(~jok))
    out["e_tool_worst_mm"] = best["tool"][0] * 1e3 if best["tool"][0] >= 0 else math.nan
    out["e_orient_worst_deg"] = math.degrees(best["orient"][0]) if best["orient"][0] >= 0 else math.nan
    out["worst_tool_pose"] = [float(v) for v in (*best["tool"][1], *best["tool"][2])]
    out["worst_orient_pose"] = [float(v) for v in (*best["orient"][1], *best["orient"][2])]
    return out

