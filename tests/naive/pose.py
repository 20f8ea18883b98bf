"""Slow obvious references of the pose lookup (fixedpoint_som.pose): Python integers and float64.

``naive_pose_codes`` follows docs/pose.md section 3 step by step with Python's unbounded
integers (every constant recomputed here from the wrist's facts and the formats, the
rounding rule written out again); joints 1-3 come from the position table's public lookup
(which has its own bit-exact tests).  ``float_pose_ik`` is the exact inverse kinematics of a
pose in float64 by the same decomposition (the workspace's exact position inverse for joints
1-3), the float reference of the errors.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

TURN = 2 ** 32
HALF = 2 ** 31
QUARTER = 2 ** 30
ONE = 2 ** 30
BAM = TURN / (2 * math.pi)


def rshift(v: int, s: int) -> int:
    """round(v / 2^s), ties up: the floor of v / 2^s + 1/2, in exact rationals."""
    if s <= 0:
        return v
    return math.floor(Fraction(v, 1 << s) + Fraction(1, 2))


def wrap(a: int) -> int:
    r = a % TURN
    return r - TURN if r >= HALF else r


def sincos(a: int):
    """cos, sin (Q30) of a binary angle: the nearest of 256 table angles and a Taylor polynomial of the rest."""
    u = (a + 2 ** 23) % TURN
    j, r = u >> 24, (u & (2 ** 24 - 1)) - 2 ** 23
    cj = round(math.cos(2 * math.pi * j / 256) * ONE)
    sj = round(math.sin(2 * math.pi * j / 256) * ONE)
    d = rshift(r * round(math.pi * 2 ** 28), 29)          # the rest in Q30 radians
    h = rshift(d * d, 31)                                  # delta^2 / 2
    t = rshift(d * rshift(h * round(ONE / 3), 30), 30)     # delta^3 / 6
    cd, sd = ONE - h, d - t
    return rshift(cj * cd - sj * sd, 30), rshift(sj * cd + cj * sd, 30)


def _taylor(j: int):
    """Segment j (centre j/32) of t in Q15: atan (BAM) and sqrt(1 + t^2) (Q30) Taylor coefficients per unit
    of t - j 2^10, scaled for the Horner shifts 7 (outer) and 15 (inner): c1 2^(7-15), c2 2^(7+15-30)."""
    t = j / 32
    g = math.sqrt(1 + t * t)
    return ([round(math.atan(t) * BAM), round(BAM / (1 + t * t) / 256), round(-BAM * t / (1 + t * t) ** 2 / 256)],
            [round(g * ONE), round(t / g * ONE / 256), round(0.5 / g ** 3 * ONE / 256)])


def atan2(y: int, x: int):
    """(atan2 in BAM, |(x, y)|): the octant fold, y/x by one floor division of the normalised pair, the
    segment's quadratics, unfolded."""
    z = 0
    if x < 0:
        x, y, z = -x, -y, HALF
    neg = y < 0
    y = abs(y)
    swap = y > x
    if swap:
        x, y = y, x
    X, Y = max(x, 1), y
    while X < 2 ** 30:
        X, Y = 2 * X, 2 * Y
    t = Y // (X // 2 ** 15)
    j = (t + 512) // 1024
    u = t - 1024 * j
    ca, cg = _taylor(j)
    p = ca[0] + rshift(u * (ca[1] + rshift(u * ca[2], 15)), 7)
    if swap:
        p = QUARTER - p
    if neg:
        p = -p
    return wrap(z + p), rshift(x * (cg[0] + rshift(u * (cg[1] + rshift(u * cg[2], 15)), 7)), 30)


def matmul(A, B):
    return [[rshift(sum(A[i][k] * B[k][j] for k in range(3)), 30) for j in range(3)] for i in range(3)]


def q30(M):
    return [[int(round(float(v) * ONE)) for v in row] for row in np.asarray(M)]


def naive_pose_codes(pt, p_codes, quat_codes, search="auto"):
    """Joint codes (M, 6) and status (M,) of raw pose codes, the obvious way."""
    from fixedpoint_som.pose import table_joint_codes
    w, f = pt.wrist, pt.fmt
    pos = pt.table.fmt.positions
    th = pt.table.fmt.joints
    s = pos[0].scale
    fq = f.quat_frac
    tmax = float(np.abs(w.t).max())
    gt = 0 if tmax == 0.0 else min(30, math.floor(28 - math.log2(tmax / s)))
    kt = [round(v / s * 2.0 ** gt) for v in w.t]
    pmin, pmax = f.position[0].code_min, f.position[0].code_max
    M = len(p_codes)
    rots, centres, st = [], [], []
    for m in range(M):
        pc = [int(v) for v in p_codes[m]]
        bad_p = any(v < pmin or v > pmax for v in pc)
        pc = [min(max(v, pmin), pmax) for v in pc]
        qw, qx, qy, qz = [min(max(int(v), -(1 << fq)), (1 << fq) - 1) for v in quat_codes[m]]
        raw = [[qw * qw + qx * qx - qy * qy - qz * qz, 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
               [2 * (qx * qy + qw * qz), qw * qw - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - qw * qx)],
               [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), qw * qw - qx * qx - qy * qy + qz * qz]]
        n2 = qw * qw + qx * qx + qy * qy + qz * qz
        up = 30 - 2 * fq
        sc = (lambda v: v << up) if up >= 0 else (lambda v: rshift(v, -up))
        R = [[sc(v) for v in row] for row in raw]
        n2 = sc(n2)
        if abs(n2 - ONE) > ONE // 16:          # not an orientation: the identity
            R = [[ONE, 0, 0], [0, ONE, 0], [0, 0, ONE]]
        c = [pc[i] - rshift(sum(R[i][j] * kt[j] for j in range(3)), 30 + gt) for i in range(3)]
        rots.append(R)
        centres.append(c)
        st.append((16 if abs(n2 - ONE) > ONE // 16 else 0) | (1 if bad_p else 0))
    q123, st1 = table_joint_codes(pt.table, np.array(centres, dtype=np.int64), search)
    GS = 24
    ks = [round(j.scale * BAM * 2 ** GS) for j in th]
    ko = [round((j.offset + o) * BAM * 2 ** GS) for j, o in zip(th, w.offset)]
    pre = [q30(P) for P in w.pre]
    H = q30(w.H)
    sb0 = f.branch * w.branch_sign
    band = round(math.radians(f.singular_deg) * BAM)
    const = [round(c * BAM) for c in w.const]
    lo = [math.ceil(v * BAM) for v in w.limits[:, 0]]
    hi = [math.floor(v * BAM) for v in w.limits[:, 1]]
    out = np.zeros((M, 6), dtype=np.int64)
    status = np.zeros(M, dtype=np.uint8)
    ident = [P == [[ONE, 0, 0], [0, ONE, 0], [0, 0, ONE]] for P in pre]
    for m in range(M):
        th = [rshift(ks[k] * int(q123[m, k]) + ko[k], GS) if w.revolute[k] else None for k in range(3)]
        for k in range(2):      # Rz(a) I Rz(b) = Rz(a + b)
            if th[k] is not None and th[k + 1] is not None and ident[k + 1]:
                th[k + 1] += th[k]
                th[k] = None
        R03 = pre[0]
        for k in range(3):
            if th[k] is not None:
                cth, sth = sincos(th[k])
                R03 = matmul(R03, [[cth, -sth, 0], [sth, cth, 0], [0, 0, ONE]])
            R03 = matmul(R03, pre[k + 1])
        R = rots[m]

        def euler(sb):
            u = [rshift(sum(R[i][k] * H[2][k] for k in range(3)), 30) for i in range(3)]
            m13, m23, m33 = [rshift(sum(R03[k][i] * u[k] for k in range(3)), 30) for i in range(3)]
            wv = [rshift(sum(R03[i][2] * R[i][k] for i in range(3)), 30) for k in range(3)]
            m31, m32 = [rshift(sum(wv[k] * H[j][k] for k in range(3)), 30) for j in range(2)]
            a, r = atan2(sb * m23, sb * m13)
            b, _ = atan2(sb * r, m33)
            c, _ = atan2(sb * m32, -sb * m31)
            return [a, b, c], r, m33

        def joints(e):
            q, inside = [], True
            for j in range(3):
                v = wrap(int(w.sign[j]) * e[j] + const[j])
                if not lo[j] <= v <= hi[j]:
                    if lo[j] <= v + TURN <= hi[j]:
                        v += TURN
                    elif lo[j] <= v - TURN <= hi[j]:
                        v -= TURN
                    else:
                        inside = False
                q.append(v)
            return q, inside

        e, r, m33 = euler(sb0)
        s_m = st[m] | int(st1[m])
        if min(abs(e[1]), HALF - abs(e[1])) < band:
            s_m |= 4
        q, inside = joints(e)
        if not inside and f.fallback:
            # the other branch: a + pi, c + pi, b again from (-sb r, m33)
            q2, in2 = joints([wrap(e[0] + HALF), atan2(-sb0 * r, m33)[0], wrap(e[2] + HALF)])
            if in2:
                q, inside = q2, True
        if not inside:
            s_m |= 8
        for j in range(3):
            jf = f.joints[j]
            kc0 = 1.0 / (BAM * jf.scale)
            g = min(40, math.floor(27 - math.log2(kc0)))
            kc, kd = round(kc0 * 2.0 ** g), round(jf.offset / jf.scale * 2.0 ** g)
            out[m, 3 + j] = min(max(rshift(q[j] * kc - kd, g), 0), jf.code_max)
        out[m, :3] = q123[m]
        status[m] = s_m
    return out, status


def float_pose_ik(pt, p, R, branch=None):
    """The exact six joints (M, 6) of flange poses (p (M, 3) m, R (M, 3, 3)) on the pose table's branch and
    fallback rule, float64: c = p - R t, joints 1-3 by the workspace's exact inverse, then ZYZ of
    R03^T R H^T.  Returns (q (M, 6), singular (M,) bool, inside (M,) bool)."""
    w, f = pt.wrist, pt.fmt
    p = np.asarray(p, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    c = p - np.einsum("mij,j->mi", R, w.t)
    q123 = pt.table.workspace.ik(c)
    Mx = np.swapaxes(w.r03(q123), -1, -2) @ R @ w.H.T
    sb0 = (f.branch if branch is None else branch) * w.branch_sign

    def solve(sb):
        a = np.arctan2(sb * Mx[:, 1, 2], sb * Mx[:, 0, 2])
        b = np.arctan2(sb * np.hypot(Mx[:, 0, 2], Mx[:, 1, 2]), Mx[:, 2, 2])
        cc = np.arctan2(sb * Mx[:, 2, 1], -sb * Mx[:, 2, 0])
        e = np.stack([a, b, cc], axis=1)
        q = (e * w.sign + w.const + np.pi) % (2 * np.pi) - np.pi
        lo, hi = w.limits[:, 0], w.limits[:, 1]
        for turn in (2 * np.pi, -2 * np.pi):
            move = ((q < lo) | (q > hi)) & (q + turn >= lo) & (q + turn <= hi)
            q = np.where(move, q + turn, q)
        return e, q, np.all((q >= lo) & (q <= hi), axis=1)

    e, q, inside = solve(sb0)
    if f.fallback:
        _, q2, in2 = solve(-sb0)
        use = ~inside & in2
        q[use] = q2[use]
        inside = inside | in2
    band = math.radians(f.singular_deg)
    singular = (np.abs(e[:, 1]) < band) | (np.pi - np.abs(e[:, 1]) < band)
    return np.concatenate([q123, q], axis=1), singular, inside
