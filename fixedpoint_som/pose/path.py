"""The path a pose takes through the integer wrist lookup: the structural quantities its branches test.

:func:`wrist_path` recomputes, pose by pose, what ``_kernels.wrist_lookup`` (and the C, step for step)
branches on: the quaternion's saturations, the tool point's clamps, for each of the three arctangent calls
its octant fold (x < 0, y < 0, |y| > |x|), and the branch fallback and whether the other branch is inside; and
the orientation flag (the C chooses R = I for a flagged pose by masks, so its fitted cost is 0 there).
Everything else the C computes without a branch (the roundings, the orientation and singular tests, each
joint's limit tests -- int32 intervals fixed at export --, the codes' saturation and, on ARMv6-M, the
products' signs), so no other value changes the count.
``firmware_model.wcet.certify_pose`` fits the C's instruction count to them (docs/pose.md section 8).
"""
from __future__ import annotations

import numpy as np

from . import _kernels as PK
from .core import PoseTable, table_joint_codes

# summed over a lookup's three arctangent calls (one function; the other branch takes none):
# the folds x < 0, y < 0 and |y| > |x| of the octant fold (the division and the polynomial are straight-line)
JOINT_PATHS = ("up", "down", "below", "above")     # a joint moved a turn up, down, or outside below, above
ATAN_FEATURES = ("atan_fold", "atan_neg", "atan_swap")


def _atan2_path(y: int, x: int):
    """(fold, neg, swap) of one arctangent's octant fold (0/1 each: x < 0, then y < 0, then |y| > x) and its
    (angle, magnitude) (``_kernels.atan2m``'s values)."""
    a, mag = PK.atan2m(np.int64(y), np.int64(x), PK.ATAN_TAB)
    fold = x < 0
    if fold:
        x, y = -x, -y
    return (int(fold), int(y < 0), int(abs(y) > x)), (int(a), int(mag))


def _euler_path(R03, rot, H, sb):
    """The three arctangent paths of pose_euler on branch sb and its angles."""
    rs = lambda v: int(PK.rshift(np.int64(v), PK.ONE_BITS))    # noqa: E731
    u = [rs(sum(int(rot[i, k]) * int(H[2, k]) for k in range(3))) for i in range(3)]
    m13, m23, m33 = (rs(sum(int(R03[k, i]) * u[k] for k in range(3))) for i in range(3))
    w = [rs(sum(int(R03[i, 2]) * int(rot[i, k]) for i in range(3))) for k in range(3)]
    m31, m32 = (rs(sum(w[k] * int(H[j, k]) for k in range(3))) for j in range(2))
    pa, (a, r) = _atan2_path(sb * m23, sb * m13)
    pc, (c, _) = _atan2_path(sb * m32, -sb * m31)
    pb, (b, _) = _atan2_path(sb * r, m33)
    return (pa, pc, pb), [a, b, c]


def _joints_path(e, v):
    """pose_joints: per joint 0 inside, 1 moved up a turn, 2 moved down, 3 below, 4 above; the q and inside."""
    out, q, inside = [], [], True
    for j in range(3):
        val = int(PK.wrap(np.int64(int(v.sign[j]) * e[j] + int(v.const[j]))))
        lo, hi = int(v.lo[j]), int(v.hi[j])
        k = 0
        if val < lo or val > hi:
            if lo <= val + PK.TURN <= hi:
                val, k = val + PK.TURN, 1
            elif lo <= val - PK.TURN <= hi:
                val, k = val - PK.TURN, 2
            else:
                k, inside = (3 if val < lo else 4), False
        out.append(k)
        q.append(val)
    return out, q, inside


def _prepared(pt: PoseTable, p_codes, quat_codes):
    """The pose kernels' first step on raw codes: (p codes, quaternion codes, R, wrist-centre codes, status)."""
    v = pt.view
    pc = np.ascontiguousarray(p_codes, dtype=np.int64)
    qc = np.ascontiguousarray(quat_codes, dtype=np.int64)
    M = pc.shape[0]
    rot = np.empty((M, 3, 3), dtype=np.int64)
    centre = np.empty((M, 3), dtype=np.int64)
    st0 = np.empty(M, dtype=np.uint8)
    PK.prepare(pc, qc, v.f2, v.pmin, v.pmax, v.kt, v.gt, rot, centre, st0)
    return pc, qc, rot, centre, st0


def wrist_path(pt: PoseTable, p_codes, quat_codes) -> dict:
    """Per pose (M,) int64 arrays of the branch quantities (module docstring), keyed by name."""
    v = pt.view
    pc, qc, rot, centre, st0 = _prepared(pt, p_codes, quat_codes)
    M = pc.shape[0]
    q123, _ = table_joint_codes(pt.table, centre)
    R03 = np.empty((3, 3), dtype=np.int64)
    tmp = np.empty((3, 3), dtype=np.int64)
    s3 = [np.empty(3, dtype=np.int64) for _ in range(3)]
    act = np.empty(3, dtype=np.bool_)
    qmax = (1 << (int(v.f2) // 2)) - 1
    names = ["qsat_lo", "qsat_hi", "orientation", "clamp_lo", "clamp_hi", "fallback", "other_inside"] + list(ATAN_FEATURES)
    F = {n: np.zeros(M, dtype=np.int64) for n in names}
    sb = int(v.sb)
    for m in range(M):
        for x in qc[m]:
            F["qsat_lo"][m] += int(x) < -qmax - 1
            F["qsat_hi"][m] += int(x) > qmax
        F["orientation"][m] = int(st0[m]) & PK.STATUS_ORIENTATION != 0
        for x in pc[m]:
            F["clamp_lo"][m] += int(x) < int(v.pmin)
            F["clamp_hi"][m] += int(x) > int(v.pmax)
        PK.r03_int(q123[m], v.ks, v.ko, v.gs, v.revolute, v.ident, v.pre, PK.ATAN_TAB, R03, tmp, s3[0], act, s3[1], s3[2])
        def count(p):
            for name, n in zip(ATAN_FEATURES, p):
                F[name][m] += n
        paths, e = _euler_path(R03, rot[m], v.H, sb)
        for p in paths:
            count(p)
        _, _, inside = _joints_path(e, v)
        if not inside and bool(v.fallback):
            F["fallback"][m] = 1       # the other branch: a + pi, -b, c + pi (no fourth arctangent)
            e2 = [int(PK.wrap(np.int64(e[0] + PK.HALF))), int(PK.wrap(np.int64(-e[1]))),
                  int(PK.wrap(np.int64(e[2] + PK.HALF)))]
            F["other_inside"][m] = int(_joints_path(e2, v)[2])
    return F


def joint_paths_possible(pt: PoseTable) -> set:
    """The joint-limit paths (``JOINT_PATHS``) some wrapped angle in [-2^31, 2^31) takes on this arm's joints 4-6.

    The conditions of :func:`_joints_path` are comparisons of v, v + TURN and v - TURN with lo and hi, so they
    are constant between the points lo, hi, lo +- TURN, hi +- TURN and the ends of the range: trying each of
    those points and its neighbours tries every piece."""
    v = pt.view
    out = set()
    for j in range(3):
        lo, hi = int(v.lo[j]), int(v.hi[j])
        pts = {-PK.HALF, PK.HALF - 1}
        for b in (lo, hi):
            for s in (-PK.TURN, 0, PK.TURN):
                pts.update({b + s - 1, b + s, b + s + 1})
        for val in pts:
            if not -PK.HALF <= val < PK.HALF or lo <= val <= hi:
                continue
            if lo <= val + PK.TURN <= hi:
                out.add("up")
            elif lo <= val - PK.TURN <= hi:
                out.add("down")
            else:
                out.add("below" if val < lo else "above")
    return out


def other_branch_inside_possible(pt: PoseTable) -> bool:
    """Whether a pose can take the fallback and find the other branch inside (``wrist_path``'s ``other_inside``).

    An upper bound, exact when joints 4-6's angles are independent: the other branch's angles are
    m(e) = (a + pi, -b, c + pi) of this branch's e = (a, b, c) (wrapped), and joint j's limit test
    (:func:`_joints_path`) is a function I_j of e_j alone.  For independent e_j some e has "not every I_j(e_j)"
    and "every I_j(m_j(e_j))" iff each I_j(m_j(.)) holds somewhere and for some j it holds where I_j does not.
    I_j is constant between the angles where sign_j e_j + const_j meets lo or hi (modulo the turn, every one of
    the limit test's comparisons) or wraps, and at the range's ends; I_j(m_j(.)) between their images under
    m_j (an involution).  Trying those angles, their images and their neighbours tries every piece of both.
    (An arm whose joints 4 and 6 hold every angle and whose joint 5 limits are symmetric about its constant,
    the KR 5's, never finds the other branch inside where this one leaves them: False.)"""
    v = pt.view
    if not bool(v.fallback):
        return False
    half = PK.HALF
    maps = (lambda e: e + half, lambda e: -e, lambda e: e + half)

    def wrap(e):
        return int(PK.wrap(np.int64(e)))

    def inside(j, e):
        ee = [0, 0, 0]
        ee[j] = e
        return _joints_path(ee, v)[0][j] < 3

    some, strict = [], False
    for j in range(3):
        s, k = int(v.sign[j]), int(v.const[j])
        pts = {-half, half - 1} | {wrap(s * (b - k)) for b in (int(v.lo[j]), int(v.hi[j]), -half)}
        pts = {wrap(p + d) for p in pts | {wrap(maps[j](p)) for p in pts} for d in (-1, 0, 1)}
        other = [e for e in pts if inside(j, wrap(maps[j](e)))]
        some.append(bool(other))
        strict = strict or any(not inside(j, e) for e in other)
    return all(some) and strict
