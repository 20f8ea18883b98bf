"""A chain of chosen moving joints of an arm, vectorised in numpy: FK, axes, body transforms, Jacobians.

:class:`KChain` is built from an :class:`fixedpoint_som.robot.ArmModel`'s public description (its
joints, convention, base, tool and tip frame).  The moving joints are ``joints`` (0-based indices
into the arm's joints, increasing, below the tip frame): by default the arm's table joints when the
arm answers k > 3 joints (:meth:`ArmModel.with_table_joints`), else every joint up to the tip frame
(``k`` of them: the first k).  Every other joint up to the tip frame is held at its ``hold`` value (0 if none)
and becomes part of the fixed transforms.  Vectorised over N postures q (N, k) (rad; m for a prismatic joint):

* :meth:`KChain.kinematics`: the tip point p (N, 3) m, every moving joint's axis origin o_j and unit
  axis z_j (N, k, 3) in the base frame, and the body transforms T_j (N, k, 4, 4) after each moving joint;
* :meth:`KChain.fk` and :meth:`KChain.jacobian`: p and the position Jacobian dp/dq (N, 3, k)
  (revolute column z_j x (p - o_j), prismatic z_j);
* :meth:`KChain.point_jacobian`: the Jacobian of any point c (N, 3) fixed in body s (the body
  after moving joint s, 0-based): columns j <= s as above, zero beyond;
* :meth:`KChain.segments`: the link segments o_0 -> o_1 -> ... -> o_{k-1} -> p, segment s fixed in
  body s (the links as capsules of :mod:`fixedpoint_som.redundancy.criteria`).

The elementary transforms are the ones docs/arms.md states (standard DH: Rz(theta) Tz(d) Tx(a)
Rx(alpha); modified: Rx(alpha) Tx(a) Rz(theta) Tz(d); URDF: origin, then a rotation about /
translation along the joint axis): each joint's transform is the arm module's ``joint_split`` /
``joint_motion``, the same text the arm's own FK and kernel view use.
"""
from __future__ import annotations

import numpy as np

from fixedpoint_som.robot.arm import _motion as joint_motion, _split as joint_split


class KChain:
    """The moving joints of an arm as one chain (module docstring); immutable."""

    def __init__(self, arm, k: int | None = None, joints=None):
        if joints is None:
            if k is None and arm.table_indices is not None:
                joints = arm.table_indices
            else:
                k = int(arm.tip_frame if k is None else k)
                if not 1 <= k <= arm.tip_frame:
                    raise ValueError(f"arm {arm.name!r}: a chain of {k} joints needs 1 <= k <= its tip frame "
                                     f"{arm.tip_frame}")
                joints = tuple(range(k))
        idx = tuple(int(i) for i in joints)
        if not idx or list(idx) != sorted(set(idx)) or idx[0] < 0 or idx[-1] >= arm.tip_frame:
            raise ValueError(f"arm {arm.name!r}: the moving joints must be increasing indices below its tip frame "
                             f"{arm.tip_frame}, got {list(idx)}")
        self.arm = arm
        self.indices = idx
        self.k = len(idx)
        self.joints = tuple(arm.joints[i] for i in idx)
        self.names = tuple(j.name for j in self.joints)
        self.prismatic = np.array([j.prismatic for j in self.joints])
        self.limits = np.array([[j.lower, j.upper] for j in self.joints], dtype=np.float64)
        # per moving joint: the fixed transform before its motion (held joints before it folded in), its
        # zero offset, and the one after it; the held joints after the last moving joint end in the tip
        before, offset, after = [], [], []
        T = np.eye(4)
        for i, j in enumerate(arm.joints[:arm.tip_frame]):
            b, off, a = joint_split(j, arm.convention)
            if i in idx:
                before.append(T @ b)
                offset.append(off)
                after.append(a)
                T = np.eye(4)
            else:
                T = T @ b @ joint_motion(j.prismatic, (j.hold or 0.0) + off) @ a
        self._before = np.stack(before)
        self._offset = np.array(offset)
        self._after = np.stack(after)
        self._tip = (T @ np.array([*arm.tool, 1.0]))
        self._base = np.array(arm.base, dtype=np.float64)

    def held_posture(self, q3) -> np.ndarray:
        """The k-joint posture (N, k) of the held arm's three joints q3 (N, 3), every other moving joint at
        the arm's held value (``hold``, 0 if none)."""
        q3 = np.atleast_2d(np.asarray(q3, dtype=np.float64))
        out = np.empty((len(q3), self.k))
        for c, (i, j) in enumerate(zip(self.indices, self.joints)):
            out[:, c] = q3[:, i] if i < 3 else (j.hold or 0.0)
        return out

    def kinematics(self, q):
        """(p (N, 3), o (N, k, 3), z (N, k, 3), T (N, k, 4, 4)) of postures q (N, k): the tip, each moving joint's
        axis origin and unit axis, and the body transform after each moving joint (base frame, m)."""
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        if q.shape[1] != self.k:
            raise ValueError(f"postures of the {self.k}-joint chain have {self.k} columns, got {q.shape[1]}")
        N = len(q)
        T = np.broadcast_to(self._base, (N, 4, 4)).copy()
        o = np.empty((N, self.k, 3))
        z = np.empty((N, self.k, 3))
        Ts = np.empty((N, self.k, 4, 4))
        for j in range(self.k):
            T = T @ self._before[j]
            o[:, j] = T[:, :3, 3]
            z[:, j] = T[:, :3, 2]
            v = q[:, j] + self._offset[j]
            M = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
            if self.prismatic[j]:
                M[:, 2, 3] = v
            else:
                c, s = np.cos(v), np.sin(v)
                M[:, 0, 0], M[:, 0, 1], M[:, 1, 0], M[:, 1, 1] = c, -s, s, c
            T = T @ M @ self._after[j]
            Ts[:, j] = T
        p = (T @ self._tip)[:, :3]
        return p, o, z, Ts

    def fk(self, q) -> np.ndarray:
        """The tip point (N, 3) m of postures q (N, k)."""
        return self.kinematics(q)[0]

    def point_jacobian(self, c, body, o, z) -> np.ndarray:
        """d c / d q (N, 3, k) of points c (N, 3) fixed in body ``body`` (an int, or (N,) ints), from o, z of
        :meth:`kinematics`: column j = z_j x (c - o_j) (revolute) or z_j (prismatic) for j <= body, else 0."""
        cols = np.where(self.prismatic[None, :, None], z, np.cross(z, c[:, None, :] - o))
        mask = np.arange(self.k)[None, :] <= np.broadcast_to(np.asarray(body), (len(c),))[:, None]
        return np.transpose(cols * mask[:, :, None], (0, 2, 1))

    def jacobian(self, q) -> np.ndarray:
        """The tip's position Jacobian (N, 3, k) (m/rad, m/m for a prismatic column)."""
        p, o, z, _ = self.kinematics(q)
        return self.point_jacobian(p, self.k - 1, o, z)

    def link_lengths(self) -> np.ndarray:
        """Upper bounds (k,) m of |o_{s+1} - o_s| over the joints' limits, o_s moving joint s's axis origin (o_k the
        tip): the length of link s (fixed in body s).  A revolute joint's rotation about its axis keeps it; a
        prismatic joint s adds at most the largest |q + offset| within its limits."""
        ends = [(self._after[s] @ self._before[s + 1])[:3, 3] for s in range(self.k - 1)]
        ends.append((self._after[-1] @ self._tip)[:3])
        L = np.array([float(np.linalg.norm(v)) for v in ends])
        for s in range(self.k):
            if self.prismatic[s]:
                L[s] += float(np.abs(self.limits[s] + self._offset[s]).max())
        return L

    def segments(self, o, p) -> np.ndarray:
        """The link segments (N, k, 2, 3): segment s from o_s to o_{s+1} (o_k = the tip p), fixed in body s."""
        ends = np.concatenate([o, p[:, None, :]], axis=1)
        return np.stack([ends[:, :-1], ends[:, 1:]], axis=2)
