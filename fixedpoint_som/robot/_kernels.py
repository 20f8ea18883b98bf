"""Numba kernels for the PUMA 560 arm kinematics (private: no validation).

``geom`` is the float64 array ``[d1, a2, d3, a3, d4]`` (metres).  The wrist
centre in base coordinates is, with standard DH (alpha = +90, 0, -90 deg)::

    r = a2 c2 + a3 c23 - d4 s23          (reach in the arm plane)
    h = a2 s2 + a3 s23 + d4 c23          (height above the shoulder)
    x = c1 r + s1 d3,   y = s1 r - c1 d3,   z = d1 + h

where c23 = cos(theta2 + theta3).  See :mod:`fixedpoint_som.robot.kinematics`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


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
def fk_scalar(geom, t1, t2, t3):
    """Wrist-centre position (m) of joint angles (rad)."""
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
    """Closed-form inverse kinematics of the wrist centre.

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
def jac_scalar(geom, t1, t2, t3, J):
    """Analytic Jacobian d(x, y, z)/d(t1, t2, t3) (m/rad) written into the 3x3 ``J``."""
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


@njit(cache=True, inline="always")
def jinv_scalar(geom, t1, t2, t3, A):
    """Inverse Jacobian d(theta)/d(x) (rad/m) by the adjugate formula, into ``A``.

    det J = r (h dh/dt3 + r dr/dt3): zero at the shoulder singularity (r = 0)
    and at the elbow singularity (stretched or folded arm).  Returns det J.
    """
    J = np.empty((3, 3))
    jac_scalar(geom, t1, t2, t3, J)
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


@njit(cache=True, parallel=True)
def fk_batch(geom, theta, out):
    for i in prange(theta.shape[0]):
        x, y, z = fk_scalar(geom, theta[i, 0], theta[i, 1], theta[i, 2])
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = z


@njit(cache=True, parallel=True)
def ik_batch(geom, qlim, arm, elbow, p, out, ok):
    for i in prange(p.shape[0]):
        t1, t2, t3, good = ik_scalar(geom, qlim, arm, elbow, p[i, 0], p[i, 1], p[i, 2])
        out[i, 0] = t1
        out[i, 1] = t2
        out[i, 2] = t3
        ok[i] = good


@njit(cache=True, parallel=True)
def jac_batch(geom, theta, out):
    for i in prange(theta.shape[0]):
        jac_scalar(geom, theta[i, 0], theta[i, 1], theta[i, 2], out[i])


@njit(cache=True, parallel=True)
def jinv_batch(geom, theta, out, det):
    for i in prange(theta.shape[0]):
        det[i] = jinv_scalar(geom, theta[i, 0], theta[i, 1], theta[i, 2], out[i])
