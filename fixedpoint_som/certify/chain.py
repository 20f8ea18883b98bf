"""The arm as a chain of standard Denavit-Hartenberg transforms, and its second-derivative bounds.

The certificate (docs/certify.md, section 3) bounds the arm's forward kinematics from the
chain's geometry alone, for any serial arm of revolute joints:

* ``dh`` rows (d, a, alpha, theta_offset) in metres and radians, one per joint, with
  T_k = Rz(theta_k + offset_k) Tz(d_k) Tx(a_k) Rx(alpha_k) (standard DH);
* ``tool``: the point the table positions (the wrist centre), in the last frame (m).

``axis_distance_bounds`` gives rho_j >= the distance of the tool point from joint j's axis
for *every* joint angle: |a_j| + sum_{k > j} sqrt(d_k^2 + a_k^2) + |tool| (the translation
d_j runs along joint j's own axis).  Then every second derivative of the tool position obeys
|d^2 p / d theta_i d theta_j| <= rho_max(i, j) (docs/certify.md, (C.3)): the Hessian bound
``hessian_bounds``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class ChainError(ValueError):
    """The arm offers no Denavit-Hartenberg chain the certificate can bound."""


@dataclass(frozen=True)
class DHChain:
    """Standard DH rows (J, 4) [d, a, alpha, offset] (m, rad) of revolute joints, and the tool point (3,) m."""

    dh: np.ndarray
    tool: np.ndarray

    @property
    def joints(self) -> int:
        return int(self.dh.shape[0])


def dh_chain(robot) -> DHChain:
    """The DH chain of ``robot``.

    An arm that models itself as a DH chain exposes ``dh_chain()`` returning
    ``(rows, tool)`` (rows (J, 4) [d, a, alpha, offset], tool (3,) in the last frame); that
    is used as is.  The PUMA 560 of :mod:`fixedpoint_som.robot` is translated from its
    standard DH parameters (joints 1-3, the wrist centre d4 along z3).
    """
    own = getattr(robot, "dh_chain", None)
    if callable(own):
        rows, tool = own()
        return _checked(np.asarray(rows, dtype=np.float64), np.asarray(tool, dtype=np.float64))
    names = ("d1", "a2", "d3", "a3", "d4")
    if all(hasattr(robot, k) for k in names):
        d1, a2, d3, a3, d4 = (float(getattr(robot, k)) for k in names)
        rows = np.array([[d1, 0.0, math.pi / 2, 0.0],
                         [0.0, a2, 0.0, 0.0],
                         [d3, a3, -math.pi / 2, 0.0]])
        return _checked(rows, np.array([0.0, 0.0, d4]))
    raise ChainError(f"the arm {type(robot).__name__} gives no DH chain (dh_chain()); it cannot be certified")


def arm_view(table):
    """The kernel view (:class:`fixedpoint_som.robot.ArmView`) of the arm of ``table``: what every
    certify kernel evaluates FK and the Jacobian through (the PUMA's closed form, or the arm's chain)."""
    return table.workspace.robot.kernel_view


def uncertifiable_reason(table) -> str | None:
    """Why ``table`` cannot be certified (its kind, or its arm gives no standard-DH revolute chain), or None."""
    from fixedpoint_som.robot import ArmError
    try:
        dh_chain(table.workspace.robot)
    except (ChainError, ArmError) as exc:
        return str(exc)
    return None


def _checked(rows: np.ndarray, tool: np.ndarray) -> DHChain:
    if rows.ndim != 2 or rows.shape[1] != 4 or rows.shape[0] != 3 or tool.shape != (3,):
        raise ChainError(f"a DH chain of the 3 table joints needs rows (3, 4) and a tool point (3,), "
                         f"got {rows.shape} and {tool.shape}")
    if not (np.isfinite(rows).all() and np.isfinite(tool).all()):
        raise ChainError("the DH chain has non-finite parameters")
    rows = np.ascontiguousarray(rows)
    tool = np.ascontiguousarray(tool)
    rows.flags.writeable = False
    tool.flags.writeable = False
    return DHChain(rows, tool)


def axis_distance_bounds(chain: DHChain) -> np.ndarray:
    """rho_j (m), j = 1..J: an upper bound on the tool point's distance from joint j's axis, any angles.

    docs/certify.md (C.2): |a_j| + sum_{k>j} sqrt(d_k^2 + a_k^2) + |tool|, rounded up by 1e-12
    relative (the sums are a few float additions).
    """
    d, a = chain.dh[:, 0], chain.dh[:, 1]
    J = chain.joints
    tool = float(np.linalg.norm(chain.tool))
    rho = np.array([abs(a[j]) + sum(math.hypot(d[k], a[k]) for k in range(j + 1, J)) + tool for j in range(J)])
    return rho * (1.0 + 1e-12)


def hessian_bounds(chain: DHChain) -> np.ndarray:
    """H (J, J): |d^2 p / d theta_i d theta_j| <= H_ij = rho_max(i, j) (m/rad^2), docs/certify.md (C.3)."""
    rho = axis_distance_bounds(chain)
    J = chain.joints
    return np.array([[rho[max(i, j)] for j in range(J)] for i in range(J)], dtype=np.float64)
