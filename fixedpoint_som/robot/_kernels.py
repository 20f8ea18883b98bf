"""Numba kernels for the arm kinematics (private: no validation).

Every kernel takes the arm as one :class:`ArmView` (built by
:attr:`fixedpoint_som.robot.ArmModel.kernel_view`).  Two kinds:

``KIND_PUMA`` (0), the PUMA 560's closed form
    ``geom`` is the float64 array ``[d1, a2, d3, a3, d4]`` (metres).  The wrist
    centre in base coordinates is, with standard DH (alpha = +90, 0, -90 deg)::

        r = a2 c2 + a3 c23 - d4 s23          (reach in the arm plane)
        h = a2 s2 + a3 s23 + d4 c23          (height above the shoulder)
        x = c1 r + s1 d3,   y = s1 r - c1 d3,   z = d1 + h

    where c23 = cos(theta2 + theta3).  See :mod:`fixedpoint_som.robot.kinematics`.

``KIND_CHAIN`` (1), any serial chain of three joints
    T = P_0 M_0(q_0 + o_0) P_1 M_1(q_1 + o_1) P_2 M_2(q_2 + o_2), tip = T (t, 1):
    ``pre[j]`` (3 x 4, rotation | translation) is the fixed transform before joint
    j's motion, M_j a rotation about (revolute) or a translation along (prismatic)
    the local z axis, ``offset[j]`` the joint's zero and ``tip`` the table's point
    in the frame after the last motion.  DH (standard or modified) and URDF chains
    are all brought to this form by :mod:`fixedpoint_som.robot.arm`.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

KIND_PUMA = 0
KIND_CHAIN = 1


class ArmView(NamedTuple):
    """What the kinematics kernels read of one arm (numba takes it as one argument)."""

    kind: np.int64          # KIND_PUMA or KIND_CHAIN
    geom: np.ndarray        # (5,) float64 PUMA [d1, a2, d3, a3, d4], m (chain: unused)
    pre: np.ndarray         # (3, 3, 4) float64 fixed transform before each joint's motion (PUMA: unused)
    prismatic: np.ndarray   # (3,) int64 1 for a prismatic joint
    offset: np.ndarray      # (3,) float64 joint zero: the motion is q + offset (rad or m)
    tip: np.ndarray         # (3,) float64 the table's point in the last joint's frame, m


def arm_view(kind, geom, pre, prismatic, offset, tip) -> ArmView:
    """An :class:`ArmView` of C-contiguous, read-only copies of the arrays.

    Every arm's view is read-only (no kernel writes it): numba compiles a kernel once per
    argument type, and a writable and a read-only array are two types.
    """
    arrays = []
    for a, dtype in ((geom, np.float64), (pre, np.float64), (prismatic, np.int64), (offset, np.float64),
                     (tip, np.float64)):
        a = np.array(a, dtype=dtype, order="C")
        a.setflags(write=False)
        arrays.append(a)
    return ArmView(np.int64(kind), *arrays)


# -- the PUMA 560's closed form ---------------------------------------------------------------------

@njit(cache=True, inline="always")
def arm_plane(geom, t1, t2, t3):
    """cos/sin of t1 and of t2 + t3, and the reach r and height h in the arm plane (m)."""
    a2, a3, d4 = geom[1], geom[3], geom[4]
    c1 = math.cos(t1)
    s1 = math.sin(t1)
    c2 = math.cos(t2)
    s2 = math.sin(t2)
    c23 = math.cos(t2 + t3)
    s23 = math.sin(t2 + t3)
    r = a2 * c2 + a3 * c23 - d4 * s23
    h = a2 * s2 + a3 * s23 + d4 * c23
    return c1, s1, c23, s23, r, h


@njit(cache=True, inline="always")
def puma_fk(geom, t1, t2, t3):
    """Wrist-centre position (m) of the PUMA's joint angles (rad), closed form."""
    c1, s1, _, _, r, h = arm_plane(geom, t1, t2, t3)
    d1, d3 = geom[0], geom[2]
    return c1 * r + s1 * d3, s1 * r - c1 * d3, d1 + h


@njit(cache=True, inline="always")
def wrap_into(theta, lo, hi):
    """theta + 2 pi k inside [lo, hi] if such k exists, else the value nearest the interval's centre."""
    two_pi = 2.0 * math.pi
    mid = 0.5 * (lo + hi)
    t = theta - two_pi * np.floor((theta - mid) / two_pi + 0.5)
    if t < lo and t + two_pi <= hi:
        t += two_pi
    elif t > hi and t - two_pi >= lo:
        t -= two_pi
    return t


@njit(cache=True, inline="always")
def ik_scalar(geom, qlim, arm, elbow, x, y, z):
    """Closed-form inverse kinematics of the PUMA's wrist centre.

    ``arm`` = +1 (right: positive reach r) or -1 (left); ``elbow`` = +1 (up)
    or -1 (down): the elbow (frame-2 origin) lies above (below) the line from
    the shoulder to the wrist.  Angles are brought into the joint limits
    ``qlim`` (3x2) by multiples of 2 pi where possible.  Returns
    (t1, t2, t3, ok); ok is False if the point is out of reach.
    """
    d1, a2, d3, a3, d4 = geom[0], geom[1], geom[2], geom[3], geom[4]
    rho2 = x * x + y * y
    rr2 = rho2 - d3 * d3
    if rr2 < 0.0:
        return 0.0, 0.0, 0.0, False
    r = arm * math.sqrt(rr2)
    # (x, y) = Rz(t1) (r, -d3)
    t1 = math.atan2(y, x) - math.atan2(-d3, r)
    h = z - d1
    L = math.sqrt(a3 * a3 + d4 * d4)
    beta = math.atan2(d4, a3)
    k = (r * r + h * h - a2 * a2 - L * L) / (2.0 * a2 * L)
    if k > 1.0 or k < -1.0:
        return 0.0, 0.0, 0.0, False
    # phi = t3 + beta is the bend of the (a3, d4) link against link 2.
    # Elbow above the shoulder-wrist line <=> arm * sin(phi) < 0.
    phi = -elbow * arm * math.acos(k)
    t3 = phi - beta
    t2 = math.atan2(h, r) - math.atan2(L * math.sin(phi), a2 + L * math.cos(phi))
    t1 = wrap_into(t1, qlim[0, 0], qlim[0, 1])
    t2 = wrap_into(t2, qlim[1, 0], qlim[1, 1])
    t3 = wrap_into(t3, qlim[2, 0], qlim[2, 1])
    return t1, t2, t3, True


@njit(cache=True, inline="always")
def puma_jac(geom, t1, t2, t3, J):
    """Analytic Jacobian d(x, y, z)/d(t1, t2, t3) (m/rad) of the PUMA, written into the 3x3 ``J``."""
    d3, a3, d4 = geom[2], geom[3], geom[4]
    c1, s1, c23, s23, r, h = arm_plane(geom, t1, t2, t3)
    r3 = -a3 * s23 - d4 * c23          # dr/dt3 ; dr/dt2 = -h
    h3 = a3 * c23 - d4 * s23           # dh/dt3 ; dh/dt2 = r
    J[0, 0] = -s1 * r + c1 * d3
    J[0, 1] = -c1 * h
    J[0, 2] = c1 * r3
    J[1, 0] = c1 * r + s1 * d3
    J[1, 1] = -s1 * h
    J[1, 2] = s1 * r3
    J[2, 0] = 0.0
    J[2, 1] = r
    J[2, 2] = h3


# -- any chain ------------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _compose(F, M):
    """F . M for the frame F = (R row-major, p) (12 floats) and the 3 x 4 transform M."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = F
    return (r00 * M[0, 0] + r01 * M[1, 0] + r02 * M[2, 0], r00 * M[0, 1] + r01 * M[1, 1] + r02 * M[2, 1],
            r00 * M[0, 2] + r01 * M[1, 2] + r02 * M[2, 2],
            r10 * M[0, 0] + r11 * M[1, 0] + r12 * M[2, 0], r10 * M[0, 1] + r11 * M[1, 1] + r12 * M[2, 1],
            r10 * M[0, 2] + r11 * M[1, 2] + r12 * M[2, 2],
            r20 * M[0, 0] + r21 * M[1, 0] + r22 * M[2, 0], r20 * M[0, 1] + r21 * M[1, 1] + r22 * M[2, 1],
            r20 * M[0, 2] + r21 * M[1, 2] + r22 * M[2, 2],
            px + r00 * M[0, 3] + r01 * M[1, 3] + r02 * M[2, 3],
            py + r10 * M[0, 3] + r11 * M[1, 3] + r12 * M[2, 3],
            pz + r20 * M[0, 3] + r21 * M[1, 3] + r22 * M[2, 3])


@njit(cache=True, inline="always")
def _move(F, prismatic, q):
    """F . M(q): a rotation by q about the local z axis, or a translation by q along it."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = F
    if prismatic:
        return (r00, r01, r02, r10, r11, r12, r20, r21, r22, px + q * r02, py + q * r12, pz + q * r22)
    c = math.cos(q)
    s = math.sin(q)
    return (r00 * c + r01 * s, r01 * c - r00 * s, r02, r10 * c + r11 * s, r11 * c - r10 * s, r12,
            r20 * c + r21 * s, r21 * c - r20 * s, r22, px, py, pz)


@njit(cache=True)
def chain_frames(v, t1, t2, t3):
    """The tip (m) and, per joint, its axis z_j and origin o_j in base coordinates (before its motion)."""
    F = _compose((1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0), v.pre[0])
    a0 = (F[2], F[5], F[8], F[9], F[10], F[11])
    F = _move(F, v.prismatic[0], t1 + v.offset[0])
    F = _compose(F, v.pre[1])
    a1 = (F[2], F[5], F[8], F[9], F[10], F[11])
    F = _move(F, v.prismatic[1], t2 + v.offset[1])
    F = _compose(F, v.pre[2])
    a2 = (F[2], F[5], F[8], F[9], F[10], F[11])
    F = _move(F, v.prismatic[2], t3 + v.offset[2])
    t = v.tip
    x = F[9] + F[0] * t[0] + F[1] * t[1] + F[2] * t[2]
    y = F[10] + F[3] * t[0] + F[4] * t[1] + F[5] * t[2]
    z = F[11] + F[6] * t[0] + F[7] * t[1] + F[8] * t[2]
    return x, y, z, a0, a1, a2


@njit(cache=True, inline="always")
def _column(J, j, prismatic, ax, x, y, z):
    """Column j of the position Jacobian: z_j (prismatic) or z_j x (tip - o_j) (revolute)."""
    if prismatic:
        J[0, j] = ax[0]
        J[1, j] = ax[1]
        J[2, j] = ax[2]
    else:
        dx = x - ax[3]
        dy = y - ax[4]
        dz = z - ax[5]
        J[0, j] = ax[1] * dz - ax[2] * dy
        J[1, j] = ax[2] * dx - ax[0] * dz
        J[2, j] = ax[0] * dy - ax[1] * dx


# -- the arm's kinematics, either kind --------------------------------------------------------------

@njit(cache=True, inline="always")
def fk_scalar(v, t1, t2, t3):
    """The table's point (m) of joint values (rad for revolute, m for prismatic joints) of the arm ``v``."""
    if v.kind == KIND_PUMA:
        return puma_fk(v.geom, t1, t2, t3)
    x, y, z, _, _, _ = chain_frames(v, t1, t2, t3)
    return x, y, z


@njit(cache=True, inline="always")
def tip_of(v, F):
    """The table's point (m) in the frame F (12 floats) after the chain's last motion."""
    t = v.tip
    return (F[9] + F[0] * t[0] + F[1] * t[1] + F[2] * t[2], F[10] + F[3] * t[0] + F[4] * t[1] + F[5] * t[2],
            F[11] + F[6] * t[0] + F[7] * t[1] + F[8] * t[2])


@njit(cache=True, inline="always")
def fk_vec(v, q):
    """The table's point (m) of the K joint values ``q`` (K,) of the arm ``v`` with K joints (its ``prismatic``
    entries; an arm's ``table_kernel_view``): the PUMA's closed form (K = 3), or the chain's joints in turn,
    the operations of :func:`chain_frames` in its order (the same bits as :func:`fk_scalar` for K = 3)."""
    if v.kind == KIND_PUMA:
        return puma_fk(v.geom, q[0], q[1], q[2])
    F = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    for j in range(v.prismatic.shape[0]):
        F = _move(_compose(F, v.pre[j]), v.prismatic[j], q[j] + v.offset[j])
    return tip_of(v, F)


@njit(cache=True, inline="always")
def jac_vec(v, q, J):
    """Analytic Jacobian d(x, y, z)/d(q_0 .. q_K-1) (m/rad or m/m) of the K joint values ``q`` into the 3 x K ``J``;
    the same bits as :func:`jac_scalar` for K = 3."""
    if v.kind == KIND_PUMA:
        puma_jac(v.geom, q[0], q[1], q[2], J)
        return
    K = v.prismatic.shape[0]
    ax = np.empty((K, 6))                    # each joint's axis z_j and origin o_j, before its motion
    F = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    for j in range(K):
        F = _compose(F, v.pre[j])
        ax[j, 0], ax[j, 1], ax[j, 2], ax[j, 3], ax[j, 4], ax[j, 5] = F[2], F[5], F[8], F[9], F[10], F[11]
        F = _move(F, v.prismatic[j], q[j] + v.offset[j])
    x, y, z = tip_of(v, F)
    for j in range(K):
        _column(J, j, v.prismatic[j], ax[j], x, y, z)


@njit(cache=True, inline="always")
def jac_scalar(v, t1, t2, t3, J):
    """Analytic Jacobian d(x, y, z)/d(q1, q2, q3) (m/rad or m/m) written into the 3x3 ``J``."""
    if v.kind == KIND_PUMA:
        puma_jac(v.geom, t1, t2, t3, J)
        return
    x, y, z, a0, a1, a2 = chain_frames(v, t1, t2, t3)
    _column(J, 0, v.prismatic[0], a0, x, y, z)
    _column(J, 1, v.prismatic[1], a1, x, y, z)
    _column(J, 2, v.prismatic[2], a2, x, y, z)


@njit(cache=True, inline="always")
def inv3(J, A):
    """A = J^-1 by the adjugate formula; returns det J."""
    c00 = J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
    c01 = J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]
    c02 = J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]
    det = J[0, 0] * c00 + J[0, 1] * c01 + J[0, 2] * c02
    inv = 1.0 / det
    A[0, 0] = c00 * inv
    A[1, 0] = c01 * inv
    A[2, 0] = c02 * inv
    A[0, 1] = (J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]) * inv
    A[1, 1] = (J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]) * inv
    A[2, 1] = (J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]) * inv
    A[0, 2] = (J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]) * inv
    A[1, 2] = (J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]) * inv
    A[2, 2] = (J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]) * inv
    return det


@njit(cache=True, inline="always")
def det3(J):
    """det J of a 3 x 3 matrix (the first-row expansion :func:`inv3` uses)."""
    return (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]) + J[0, 1] * (J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2])
            + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))


@njit(cache=True)
def condition(J):
    """kappa = sigma_max / sigma_min of the 3 x 3 J: square roots of the extreme eigenvalues of J^T J
    (closed form for a symmetric 3 x 3 matrix, Smith 1961); inf when J is singular."""
    m = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            m[a, b] = J[0, a] * J[0, b] + J[1, a] * J[1, b] + J[2, a] * J[2, b]
    p1 = m[0, 1] ** 2 + m[0, 2] ** 2 + m[1, 2] ** 2
    tr = (m[0, 0] + m[1, 1] + m[2, 2]) / 3.0
    p2 = (m[0, 0] - tr) ** 2 + (m[1, 1] - tr) ** 2 + (m[2, 2] - tr) ** 2 + 2.0 * p1
    if p2 <= 1e-300:
        return 1.0
    pp = math.sqrt(p2 / 6.0)
    b00, b11, b22 = (m[0, 0] - tr) / pp, (m[1, 1] - tr) / pp, (m[2, 2] - tr) / pp
    b01, b02, b12 = m[0, 1] / pp, m[0, 2] / pp, m[1, 2] / pp
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    lmax = tr + 2.0 * pp * math.cos(phi)
    lmin = tr + 2.0 * pp * math.cos(phi + 2.0 * math.pi / 3.0)
    if lmin <= 0.0:
        return math.inf
    return math.sqrt(lmax / lmin)


@njit(cache=True)
def ray_reach(v, c, qc, shift, dirs, tmax, h, lo, hi, kappa_max, tol, maxit, maxstep):
    """The largest t <= tmax (to the step h) such that every point c + t' s, t' <= t, of every ray s in
    ``dirs`` is solved by continuation from (c, qc) to ``tol``, lies inside [lo, hi] after adding ``shift``
    and has a Jacobian condition number <= kappa_max.  0 if the centre itself fails."""
    J = np.empty((3, 3))
    best = tmax
    for r in range(dirs.shape[0]):
        q0, q1, q2 = qc[0], qc[1], qc[2]
        t = 0.0
        first = True
        while first or t < best:
            tn = 0.0 if first else min(t + h, best)
            x = c[0] + tn * dirs[r, 0]
            y = c[1] + tn * dirs[r, 1]
            z = c[2] + tn * dirs[r, 2]
            q0, q1, q2, err, _ = solve_point(v, x, y, z, q0, q1, q2, tol, maxit, maxstep)
            good = err <= tol
            if good:
                good = (lo[0] <= q0 + shift[0] <= hi[0] and lo[1] <= q1 + shift[1] <= hi[1]
                        and lo[2] <= q2 + shift[2] <= hi[2])
            if good:
                jac_scalar(v, q0, q1, q2, J)
                good = condition(J) <= kappa_max
            if not good:
                best = 0.0 if first else t
                break
            t = tn
            first = False
    return best


@njit(cache=True, inline="always")
def jinv_scalar(v, t1, t2, t3, A):
    """Inverse Jacobian d(q)/d(x) (rad/m) by the adjugate formula, into ``A``; returns det J.

    For the PUMA det J = r (h dh/dt3 + r dr/dt3): zero at the shoulder singularity
    (r = 0) and at the elbow singularity (stretched or folded arm).
    """
    J = np.empty((3, 3))
    jac_scalar(v, t1, t2, t3, J)
    return inv3(J, A)


# -- damped Newton (Levenberg-Marquardt) on the position ----------------------------------------------

@njit(cache=True)
def solve_point(v, x, y, z, q0, q1, q2, tol, maxit, maxstep):
    """Joint values q with |FK(q) - (x, y, z)| <= tol (m), from the start q0..q2.

    Levenberg-Marquardt on the 3 x 3 position Jacobian: the step solves
    (J^T J + lam I) dq = J^T e, lam shrinks tenfold on success and grows tenfold
    on failure (starting at 1e-9, so near a solution it is Newton's step, quadratic);
    a step is at most ``maxstep`` long (rad or m) so that the iteration stays on
    the branch of its start.  Returns (q0, q1, q2, |e| m, iterations); the caller
    checks |e| <= tol.
    """
    J = np.empty((3, 3))
    M = np.empty((3, 3))
    fx, fy, fz = fk_scalar(v, q0, q1, q2)
    ex, ey, ez = x - fx, y - fy, z - fz
    err = math.sqrt(ex * ex + ey * ey + ez * ez)
    lam = 1e-9
    it = 0
    while err > tol and it < maxit:
        it += 1
        jac_scalar(v, q0, q1, q2, J)
        g0 = J[0, 0] * ex + J[1, 0] * ey + J[2, 0] * ez
        g1 = J[0, 1] * ex + J[1, 1] * ey + J[2, 1] * ez
        g2 = J[0, 2] * ex + J[1, 2] * ey + J[2, 2] * ez
        scale = 0.0
        for a in range(3):
            for b in range(3):
                s = J[0, a] * J[0, b] + J[1, a] * J[1, b] + J[2, a] * J[2, b]
                M[a, b] = s
            scale = max(scale, M[a, a])
        improved = False
        for _ in range(30):
            for a in range(3):
                M[a, a] = (J[0, a] * J[0, a] + J[1, a] * J[1, a] + J[2, a] * J[2, a]) + lam * scale
            c00 = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
            c01 = M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]
            c02 = M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]
            det = M[0, 0] * c00 + M[0, 1] * c01 + M[0, 2] * c02
            if det == 0.0 or not math.isfinite(det):
                lam *= 10.0
                continue
            d0 = (c00 * g0 + (M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2]) * g1
                  + (M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]) * g2) / det
            d1 = (c01 * g0 + (M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]) * g1
                  + (M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]) * g2) / det
            d2 = (c02 * g0 + (M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]) * g1
                  + (M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]) * g2) / det
            n = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if n > maxstep:
                d0 *= maxstep / n
                d1 *= maxstep / n
                d2 *= maxstep / n
            n0, n1, n2 = q0 + d0, q1 + d1, q2 + d2
            fx, fy, fz = fk_scalar(v, n0, n1, n2)
            nx, ny, nz = x - fx, y - fy, z - fz
            ne = math.sqrt(nx * nx + ny * ny + nz * nz)
            if ne < err:
                q0, q1, q2, ex, ey, ez, err = n0, n1, n2, nx, ny, nz, ne
                lam = max(lam * 0.1, 1e-12)
                improved = True
                break
            lam *= 10.0
        if not improved:
            break
    if err <= tol and it > 0:
        # one more Newton step polishes a solution found to tol down to rounding (kept if better)
        jac_scalar(v, q0, q1, q2, J)
        det = det3(J)
        if det != 0.0 and math.isfinite(det):
            inv3(J, M)
            n0 = q0 + M[0, 0] * ex + M[0, 1] * ey + M[0, 2] * ez
            n1 = q1 + M[1, 0] * ex + M[1, 1] * ey + M[1, 2] * ez
            n2 = q2 + M[2, 0] * ex + M[2, 1] * ey + M[2, 2] * ez
            fx, fy, fz = fk_scalar(v, n0, n1, n2)
            ne = math.sqrt((x - fx) ** 2 + (y - fy) ** 2 + (z - fz) ** 2)
            if ne < err:
                q0, q1, q2, err = n0, n1, n2, ne
    return q0, q1, q2, err, it


@njit(cache=True)
def solve_segment(v, q, ax, ay, az, bx, by, bz, hmax, tol, maxit, maxstep, out):
    """Continuation from the solution ``q`` at point a to point b (m): steps of at most ``hmax`` m,
    each solved from the previous one; ``out`` gets q at b.  Returns |e| at b (or at the failing step)."""
    d = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2 + (bz - az) ** 2)
    k = max(1, int(math.ceil(d / hmax)))
    q0, q1, q2 = q[0], q[1], q[2]
    err = 0.0
    for s in range(1, k + 1):
        f = s / k
        q0, q1, q2, err, _ = solve_point(v, ax + f * (bx - ax), ay + f * (by - ay), az + f * (bz - az),
                                         q0, q1, q2, tol if s == k else 10.0 * tol, maxit, maxstep)
        if not (err <= (tol if s == k else 10.0 * tol)):
            break
    out[0] = q0
    out[1] = q1
    out[2] = q2
    return err


@njit(cache=True)
def solve_lattice(v, pts, order, parent, root_p, root_q, hmax, tol, maxit, maxstep, out, err):
    """Continuation over a set of points: ``order`` visits every point once, each solved from the solution
    of its ``parent`` (already solved), the root (parent -1) from ``root_q`` at the point ``root_p``, by
    :func:`solve_segment`.  Stops at the first point whose error exceeds ``tol`` and returns its index
    (-1 when every point is solved); err of unvisited points stays as given."""
    q = np.empty(3)
    r = np.empty(3)
    for k in range(order.shape[0]):
        i = order[k]
        p = parent[i]
        if p < 0:
            q[0], q[1], q[2] = root_q[0], root_q[1], root_q[2]
            ee = solve_segment(v, q, root_p[0], root_p[1], root_p[2], pts[i, 0], pts[i, 1], pts[i, 2],
                               hmax, tol, maxit, maxstep, r)
        else:
            q[0], q[1], q[2] = out[p, 0], out[p, 1], out[p, 2]
            ee = solve_segment(v, q, pts[p, 0], pts[p, 1], pts[p, 2], pts[i, 0], pts[i, 1], pts[i, 2],
                               hmax, tol, maxit, maxstep, r)
        out[i, 0], out[i, 1], out[i, 2] = r[0], r[1], r[2]
        err[i] = ee
        if not (ee <= tol):
            return i
    return -1


@njit(cache=True, inline="always")
def _seeded_row(v, pts, seeds, src, hmax, tol, maxit, maxstep, out, err, i):
    q = np.empty(3)
    r = np.empty(3)
    s = src[i]
    q[0], q[1], q[2] = seeds[s, 3], seeds[s, 4], seeds[s, 5]
    err[i] = solve_segment(v, q, seeds[s, 0], seeds[s, 1], seeds[s, 2], pts[i, 0], pts[i, 1], pts[i, 2],
                           hmax, tol, maxit, maxstep, r)
    out[i, 0], out[i, 1], out[i, 2] = r[0], r[1], r[2]


@njit(cache=True, parallel=True)
def solve_seeded(v, pts, seeds, src, hmax, tol, maxit, maxstep, out, err):
    """Each point i solved by continuation from the solved point src[i] (seeds (M, 6): point, q)."""
    for i in prange(pts.shape[0]):
        _seeded_row(v, pts, seeds, src, hmax, tol, maxit, maxstep, out, err, i)


@njit(cache=True)
def solve_seeded_serial(v, pts, seeds, src, hmax, tol, maxit, maxstep, out, err):
    """:func:`solve_seeded` on one thread (a few points: no thread-pool start)."""
    for i in range(pts.shape[0]):
        _seeded_row(v, pts, seeds, src, hmax, tol, maxit, maxstep, out, err, i)


# -- batch drivers ----------------------------------------------------------------------------------

@njit(cache=True, parallel=True)
def fk_batch(v, theta, out):
    for i in prange(theta.shape[0]):
        x, y, z = fk_scalar(v, theta[i, 0], theta[i, 1], theta[i, 2])
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = z


@njit(cache=True, parallel=True)
def fk_rows(v, theta, out):
    """:func:`fk_vec` of every row of ``theta`` (M, K) into ``out`` (M, 3)."""
    for i in prange(theta.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = fk_vec(v, theta[i])


@njit(cache=True)
def fk_serial(v, theta, out):
    """:func:`fk_batch` on one thread (a few points)."""
    for i in range(theta.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = fk_scalar(v, theta[i, 0], theta[i, 1], theta[i, 2])


@njit(cache=True, parallel=True)
def ik_batch(geom, qlim, arm, elbow, p, out, ok):
    for i in prange(p.shape[0]):
        t1, t2, t3, good = ik_scalar(geom, qlim, arm, elbow, p[i, 0], p[i, 1], p[i, 2])
        out[i, 0] = t1
        out[i, 1] = t2
        out[i, 2] = t3
        ok[i] = good


@njit(cache=True, parallel=True)
def jac_batch(v, theta, out):
    for i in prange(theta.shape[0]):
        jac_scalar(v, theta[i, 0], theta[i, 1], theta[i, 2], out[i])


@njit(cache=True, parallel=True)
def jinv_batch(v, theta, out, det):
    for i in prange(theta.shape[0]):
        det[i] = jinv_scalar(v, theta[i, 0], theta[i, 1], theta[i, 2], out[i])
