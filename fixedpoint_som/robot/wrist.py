"""The spherical wrist of a six-joint arm: detection, the wrist-to-tool offset, the wrist's Euler form.

A six-joint serial arm (DH, modified DH or URDF; :class:`ArmModel` with six joints) has a
*spherical wrist* when the axes of joints 4, 5 and 6 meet in one point, the wrist centre
(to :data:`SPHERICAL_TOL` = 1e-9 m).  Then the pose of the flange (the frame after joint 6)

    T(q) = F3(q1, q2, q3) . Rz(phi4) E Rz(phi5) F Rz(phi6) G,     phi_j = q_j + o_j,

(F3 the frame in which joint 4 turns about z, E, F, G the fixed parts between the joints,
o_j the joints' zero offsets) splits into the position of the wrist centre, a function of
q1..q3 alone, and the orientation.  With E and F each turning z by 90 degrees (an
*orthogonal* wrist; every built-in six-axis arm) the wrist's rotation is one ZYZ Euler
rotation after a change of signs and offsets (docs/pose.md section 2):

    R03(q)^T R H^T = Rz(a) Ry(b) Rz(c),      q4 = s4 a + k4,  q5 = s5 b + k5,  q6 = s6 c + k6,

R03 = rot(F3), H a fixed rotation (``SphericalWrist.H``), s_j = +-1 and k_j (rad) constants.
The wrist centre is the point ``t`` before the flange: c = p - R t (p, R the flange's
position and rotation, t in the flange frame, m).

:func:`spherical_wrist` derives all of this from the model and refuses (``WristError``, one
line) an arm that does not have six revolute wrist-capable joints, whose last three axes do
not meet, or whose wrist is not orthogonal.  :func:`pose_fk` is the six-joint forward
kinematics (flange pose) every consumer of the wrist uses: the frame after joint 6 by the
model's joints alone (for a URDF, the last actuated joint's child link; a fixed offset beyond
it is only the table point's ``tool``); :func:`wrist_centre_arm` the
arm whose table point is the wrist centre (for a URDF or DH file whose tip is the flange).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .arm import ArmError, ArmModel, _motion, _split

SPHERICAL_TOL = 1e-9      # m: the wrist axes meet in one point to this distance
ORTHO_TOL = 1e-9          # |cos| of the angle between consecutive wrist axes for "orthogonal"


class WristError(ArmError):
    """An arm without a (supported) spherical wrist; the message is one line."""


def _rot(T) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(T, dtype=np.float64)[..., :3, :3])


def _rz3(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx3(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _motion_batch(prismatic: bool, q: np.ndarray) -> np.ndarray:
    M = np.zeros(q.shape + (4, 4))
    M[..., 0, 0] = M[..., 1, 1] = M[..., 2, 2] = M[..., 3, 3] = 1.0
    if prismatic:
        M[..., 2, 3] = q
    else:
        c, s = np.cos(q), np.sin(q)
        M[..., 0, 0], M[..., 0, 1], M[..., 1, 0], M[..., 1, 1] = c, -s, s, c
    return M


def _chain(arm: ArmModel, q: np.ndarray, upto: int) -> np.ndarray:
    """base . T_1(q_1) ... T_upto(q_upto), (M, 4, 4), for q of shape (M, >= upto)."""
    T = np.broadcast_to(np.array(arm.base, dtype=np.float64), (q.shape[0], 4, 4)).copy()
    for i, j in enumerate(arm.joints[:upto]):
        before, off, after = _split(j, arm.convention)
        T = T @ before @ _motion_batch(j.prismatic, q[:, i] + off) @ after
    return T


def pose_fk(arm: ArmModel, q) -> np.ndarray:
    """The flange pose (4 x 4, m) of a six-joint ``arm`` at joint values ``q`` (..., 6) (rad or m): base
    times every joint's transform (the arm's convention), the frame after joint 6; shape (..., 4, 4)."""
    if len(arm.joints) != 6:
        raise WristError(f"arm {arm.name!r}: the pose needs six joints, the model has {len(arm.joints)}")
    t = np.asarray(q, dtype=np.float64)
    if t.shape[-1:] != (6,):
        raise ValueError(f"joint values must have shape (..., 6), got {t.shape}")
    flat = t.reshape(-1, 6)
    return _chain(arm, flat, 6).reshape(t.shape[:-1] + (4, 4))


@dataclass(frozen=True)
class SphericalWrist:
    """The facts of an arm's spherical wrist (see the module docstring); m and rad.

    ``pre`` (4, 3, 3): R03 = pre[0] Rz(th1) pre[1] Rz(th2) pre[2] Rz(th3) pre[3], th_j = q_j + ``offset[j]``
    for a revolute table joint, no Rz for a prismatic one (``revolute``); ``H`` (3, 3); ``sign``, ``const``
    (3,) the map from the Euler angles (a, b, c) to q4..q6; ``t`` (3,) the wrist centre to flange origin in
    the flange frame; ``centre3`` (3,) the wrist centre in the frame after joint 3 (the table's tool point);
    ``limits`` (3, 2) of joints 4..6; ``branch_sign`` = -sigma_1: sin(phi5') = branch_sign * sin(b)
    (phi5' = q5's angle from the wrist's aligned position, where axes 4 and 6 are parallel).
    """

    arm_name: str
    pre: np.ndarray
    offset: np.ndarray
    revolute: np.ndarray
    H: np.ndarray
    sign: np.ndarray
    const: np.ndarray
    t: np.ndarray
    centre3: np.ndarray
    limits: np.ndarray
    branch_sign: int
    names: tuple

    def r03(self, q3) -> np.ndarray:
        """R03 (..., 3, 3) of the table joints q3 (..., 3) in float64."""
        q = np.asarray(q3, dtype=np.float64)
        R = np.broadcast_to(self.pre[0], q.shape[:-1] + (3, 3))
        for i in range(3):
            if self.revolute[i]:
                th = q[..., i] + self.offset[i]
                c, s = np.cos(th), np.sin(th)
                Z = np.zeros(q.shape[:-1] + (3, 3))
                Z[..., 0, 0], Z[..., 0, 1], Z[..., 1, 0], Z[..., 1, 1], Z[..., 2, 2] = c, -s, s, c, 1.0
                R = R @ Z
            R = R @ self.pre[i + 1]
        return R


def _zxz_90(E: np.ndarray, what: str, name: str):
    """(e1, sigma, e2) with E = Rz(e1) Rx(sigma 90 deg) Rz(e2), or WristError if E z is not orthogonal to z."""
    if abs(E[2, 2]) > ORTHO_TOL:
        ang = math.degrees(math.acos(max(-1.0, min(1.0, E[2, 2]))))
        raise WristError(f"arm {name!r}: wrist axes {what} meet at {ang:.6g} deg, not 90 deg: only orthogonal "
                         f"spherical wrists are supported")
    sigma = 1 if E[1, 2] < 0 else -1          # E[:, 2] = (s_e1 sigma, -c_e1 sigma, 0)
    e1 = math.atan2(E[0, 2] * sigma, -E[1, 2] * sigma)
    e2 = math.atan2(E[2, 0] * sigma, E[2, 1] * sigma)
    back = _rz3(e1) @ _rx3(sigma * math.pi / 2) @ _rz3(e2)
    assert np.abs(back - E).max() < 1e-9, (E, back)
    return e1, sigma, e2


def _meet(origins, dirs):
    """The point closest to the lines (o_i, u_i) and the largest distance of it to a line (m)."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for o, u in zip(origins, dirs):
        P = np.eye(3) - np.outer(u, u)
        A += P
        b += P @ o
    if np.linalg.cond(A) > 1e9:
        return None, math.inf
    c = np.linalg.solve(A, b)
    dist = max(float(np.linalg.norm((np.eye(3) - np.outer(u, u)) @ (c - o))) for o, u in zip(origins, dirs))
    return c, dist


def spherical_wrist(arm: ArmModel) -> SphericalWrist:
    """The :class:`SphericalWrist` of a six-joint ``arm`` (WristError, one line, if it has none)."""
    name = arm.name
    js = arm.joints
    if len(js) != 6:
        raise WristError(f"arm {name!r} has {len(js)} joints: a pose (six joints out) needs a six-joint arm "
                         f"with a spherical wrist")
    if any(j.prismatic for j in js[3:]):
        raise WristError(f"arm {name!r}: a wrist joint (4, 5 or 6) is prismatic: not a spherical wrist")
    parts = [_split(j, arm.convention) for j in js]
    offs = np.array([p[1] for p in parts])
    # the wrist axes in the frame F3 (joint 4 turns about its z), at one generic wrist configuration
    q = np.array([0.3, 0.7, -0.4])
    E = parts[3][2] @ parts[4][0]
    F = parts[4][2] @ parts[5][0]
    T4 = _motion(False, q[0] + offs[3]) @ E
    T5 = T4 @ _motion(False, q[1] + offs[4]) @ F
    origins = [np.zeros(3), T4[:3, 3], T5[:3, 3]]
    dirs = [np.array([0.0, 0.0, 1.0]), T4[:3, 2], T5[:3, 2]]
    c, dist = _meet(origins, dirs)
    if c is None or dist > SPHERICAL_TOL:
        what = "two of them are parallel" if c is None else f"they pass {dist * 1e3:.6g} mm apart"
        raise WristError(f"arm {name!r}: the axes of joints 4, 5 and 6 do not meet in one point ({what}): "
                         f"not a spherical wrist")
    e1, s1, e2 = _zxz_90(_rot(E), "4 and 5", name)
    f1, s2, f2 = _zxz_90(_rot(F), "5 and 6", name)
    G = _rot(parts[5][2])
    if s2 == -s1:
        H, s6 = G, 1.0
    else:                                   # Rx(s 90) Rz(b) Rx(s 90) = Ry(-s b) Rx(180), Rx(180) Rz(c) = Rz(-c) Rx(180)
        H, s6 = _rx3(math.pi) @ G, -1.0
    # q4 = a - e1 - o4; b = -s1 (q5 + o5 + e2 + f1); c = s6 (q6 + o6 + f2)
    sign = np.array([1.0, -float(s1), s6])
    const = np.array([-e1 - offs[3], -e2 - f1 - offs[4], -f2 - offs[5]])
    # R03 = rot(base before_1) Rz Rot(after_1 before_2) Rz ... rot(after_3 before_4)
    pre = np.zeros((4, 3, 3))
    P = np.array(arm.base, dtype=np.float64) @ parts[0][0]
    pre[0] = _rot(P)
    for i in range(3):
        pre[i + 1] = _rot(parts[i][2] @ parts[i + 1][0])
    # the wrist centre c is on axis 4 (z of F3): in the frame after joint 3 it is before_4 c
    centre3 = (parts[3][0] @ np.array([*c, 1.0]))[:3]
    # t: flange frame coordinates of the wrist centre, negated (c = p - R t); constant in q
    W = _motion(False, offs[3]) @ E @ _motion(False, offs[4]) @ F @ _motion(False, offs[5]) @ parts[5][2]
    t = -(np.linalg.inv(W) @ np.array([*c, 1.0]))[:3]
    limits = np.array([[j.lower, j.upper] for j in js[3:]])
    return SphericalWrist(name, pre, offs[:3].copy(), np.array([not j.prismatic for j in js[:3]]), H, sign, const,
                          t, centre3, limits, -int(s1), tuple(j.name for j in js[3:]))


def wrist_centre_arm(arm: ArmModel) -> ArmModel:
    """``arm`` with its table point at the wrist centre (tip frame 3, tool = the centre in frame 3): the arm a
    pose table's joints 1-3 are built for, when the model's tip is the flange (a URDF or DH file to joint 6)."""
    w = spherical_wrist(arm)
    return dataclasses.replace(arm.as_chain(), tip_frame=3, tool=tuple(float(v) for v in w.centre3),
                               source=f"{arm.source}; table point = the spherical wrist's centre")


def centre_offset(arm: ArmModel, samples: int = 16, seed: int = 0) -> float:
    """Largest distance (m) between the arm's table point and its wrist centre over random table joints:
    0 (to rounding) when the table answers the wrist centre."""
    w = spherical_wrist(arm)
    rng = np.random.default_rng(seed)
    lim = arm.qlim_array
    q = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * rng.random((samples, 3))
    q6 = np.zeros((samples, 6))
    q6[:, :3] = q
    T3 = _chain(arm, q6, 3)
    c = (T3 @ np.array([*w.centre3, 1.0]))[:, :3]
    return float(np.abs(arm.fk(q) - c).max())
