"""The arm as a serial chain, and the bound on its forward kinematics' second derivatives.

The certificate (docs/certify.md, section 3) bounds the arm's forward kinematics from the
chain's geometry alone, for any serial arm the tool models (standard or modified DH, URDF;
revolute and prismatic joints; held joints after the third folded into the tip):

    p(q) = P_0 M_0(q_0 + o_0) P_1 M_1(q_1 + o_1) ... P_{k-1} M_{k-1}(q_{k-1} + o_{k-1}) t,

``P_j`` the fixed rigid transform before joint j's motion (the base included in P_0), M_j a
rotation about (revolute) or a translation along (prismatic) the local z axis, ``t`` the
table's point in the last joint's frame -- exactly the robot stage's chain kernel view of the table's k
joints (:attr:`fixedpoint_som.robot.ArmModel.table_kernel_view` of :meth:`~fixedpoint_som.robot.ArmModel.as_chain`;
k = 3, or a redundant arm's table joints, the other joints held and folded into the P_j and t).
An arm with a closed form (the PUMA) is bounded through the chain of the same DH values (the
same function; the robot stage's arm contract tests that the two agree).

* (C.2) ``axis_distance_bounds``: rho_j >= the table point's distance from revolute joint j's
  axis for every joint value in a given range (the limits by default): the in-plane part of
  P_{j+1}'s translation, plus the norms of the translations distal of it, plus the largest
  prismatic extensions distal of joint j, plus |t|;
* (C.3) ``hessian_bounds``: |d^2 p / dq_i dq_j| <= H_ij with, for k = min(i, j) (the proximal
  joint) and l = max(i, j): H = rho_l (m/rad^2) when k and l are revolute, 1 (1/rad) when k is
  revolute and l prismatic, 0 when k is prismatic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RIGID_TOL = 1e-9     # |R^T R - I| of a fixed transform's rotation part; beyond it the chain is refused
RHO_REL = 1e-8       # rho rounded up (covers RIGID_TOL and the few float additions), docs/certify.md section 5


class ChainError(ValueError):
    """The arm offers no serial chain the certificate can bound."""


@dataclass(frozen=True)
class SerialChain:
    """The chain of the table's k joints (module docstring), in m and rad.

    ``pre`` (k, 3, 4): P_j as rotation | translation; ``prismatic`` (k,) bool; ``offset`` (k,) the
    joints' zeros; ``tip`` (3,) the table's point in the frame after the last table joint's motion (held
    joints folded in); ``limits`` (k, 2) the table joints' limits (rad or m).
    """

    name: str
    pre: np.ndarray
    prismatic: np.ndarray
    offset: np.ndarray
    tip: np.ndarray
    limits: np.ndarray

    @property
    def units(self) -> tuple:
        return tuple("m" if p else "rad" for p in self.prismatic)


def _arm_of(x):
    """The ArmModel of an arm, a workspace or a table (anything with ``.arm`` or ``.workspace.arm``)."""
    from fixedpoint_som.robot import ArmModel
    if isinstance(x, ArmModel):
        return x
    ws = getattr(x, "workspace", x)
    arm = getattr(ws, "arm", None)
    if isinstance(arm, ArmModel):
        return arm
    if hasattr(ws, "require_arm"):
        ws.require_arm("a certificate")    # a cube without an arm (learned from a log): the workspace's one-line error
    raise ChainError(f"{type(x).__name__} is no arm model (an ArmModel, a Workspace or a table)")


def serial_chain(x) -> SerialChain:
    """The :class:`SerialChain` of an :class:`fixedpoint_som.robot.ArmModel` (or of a workspace's or
    table's arm), from the robot stage's own chain form of the arm (its kernel view without the
    closed-form fast path).  ChainError if a fixed transform is not rigid (never for a valid model)."""
    arm = _arm_of(x)
    v = arm.as_chain().table_kernel_view
    pre = np.array(v.pre, dtype=np.float64)
    for j in range(len(pre)):
        R = pre[j, :, :3]
        if not (np.isfinite(pre[j]).all() and np.abs(R.T @ R - np.eye(3)).max() <= RIGID_TOL):
            raise ChainError(f"arm {arm.name!r}: the fixed transform before joint {j + 1} is not rigid")
    tip = np.array(v.tip, dtype=np.float64)
    if not np.isfinite(tip).all():
        raise ChainError(f"arm {arm.name!r}: the table's point is not finite")
    return SerialChain(arm.name, pre, np.array(v.prismatic, dtype=bool), np.array(v.offset, dtype=np.float64),
                       tip, arm.table_chain.limits)


def joint_range(table) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (k,) rad or m: every joint value the certificate of ``table`` evaluates its bounds at.

    The union of the arm's limits (where the inverse kinematics' solutions lie) and the table's
    decoded output range widened by one joint LSB each side (the outputs, and the unrounded
    (4.1) between them, docs/certify.md section 3).  Only prismatic joints' ranges enter H.
    """
    v = table.kernel_view
    lim = _arm_of(table).table_chain.limits
    a = np.asarray(v.th_offset, dtype=np.float64) - np.asarray(v.th_scale, dtype=np.float64)
    b = np.asarray(v.th_offset, dtype=np.float64) + np.asarray(v.th_scale, dtype=np.float64) * (
        np.asarray(v.tmax, dtype=np.float64) + 1.0)
    return np.minimum(lim[:, 0], np.minimum(a, b)), np.maximum(lim[:, 1], np.maximum(a, b))


def _range(chain: SerialChain, lo, hi):
    k = len(chain.limits)
    lo = chain.limits[:, 0] if lo is None else np.asarray(lo, dtype=np.float64).reshape(k)
    hi = chain.limits[:, 1] if hi is None else np.asarray(hi, dtype=np.float64).reshape(k)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and np.all(lo <= hi)):
        raise ValueError(f"a joint range needs finite lo <= hi, got {lo} .. {hi}")
    return lo, hi


def axis_distance_bounds(x, lo=None, hi=None) -> np.ndarray:
    """rho_j (m), j = 1..k: the table point's distance from joint j's axis is at most rho_j for every
    joint value q in [lo, hi] (default the limits); docs/certify.md (C.2).

    rho_j = |(P_{j+1} translation)_xy| + sum_{k > j+1} |P_k translation| + sum_{k > j prismatic}
    max |q_k + o_k| + |t| (rounded up by ``RHO_REL``); rho_k = |t_xy| exactly (the last joint).  Defined for
    every joint; it is a distance from the axis only for a revolute joint.
    """
    ch = x if isinstance(x, SerialChain) else serial_chain(x)
    lo, hi = _range(ch, lo, hi)
    n = len(ch.pre)
    trans = [float(np.linalg.norm(ch.pre[k, :, 3])) for k in range(n)]
    ext = [max(abs(lo[k] + ch.offset[k]), abs(hi[k] + ch.offset[k])) if ch.prismatic[k] else 0.0 for k in range(n)]
    tip = float(np.linalg.norm(ch.tip))
    rho = np.empty(n)
    for j in range(n):
        if j == n - 1:
            rho[j] = math.hypot(ch.tip[0], ch.tip[1])
            continue
        rho[j] = (math.hypot(ch.pre[j + 1, 0, 3], ch.pre[j + 1, 1, 3]) + sum(trans[j + 2:])
                  + sum(ext[j + 1:]) + tip)
    return rho * (1.0 + RHO_REL)


def hessian_bounds(x, lo=None, hi=None) -> np.ndarray:
    """H (k, k): |d^2 p / dq_i dq_j| <= H_ij for every q in [lo, hi] (default the limits); (C.3).

    With k = min(i, j), l = max(i, j): rho_l (m/rad^2) if joints k and l are revolute, 1 (m/(rad m)
    = 1/rad) if k is revolute and l prismatic, 0 (1/m) if k is prismatic.  ``x``: an ArmModel, a
    workspace, a table, or a :class:`SerialChain`.
    """
    ch = x if isinstance(x, SerialChain) else serial_chain(x)
    rho = axis_distance_bounds(ch, lo, hi)
    n = len(ch.pre)
    H = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            k, l = min(i, j), max(i, j)
            if ch.prismatic[k]:
                H[i, j] = 0.0
            elif ch.prismatic[l]:
                H[i, j] = 1.0
            else:
                H[i, j] = rho[l]
    return H


def table_hessian_bounds(table) -> np.ndarray:
    """:func:`hessian_bounds` of ``table``'s arm over :func:`joint_range` (what :func:`certify` uses)."""
    return hessian_bounds(table, *joint_range(table))


def arm_view(table):
    """The kernel view (:class:`fixedpoint_som.robot.ArmView`) of the arm of ``table``: what every
    certify kernel evaluates FK and the Jacobian through (the PUMA's closed form, or the arm's chain of the
    table's k joints: ``table_kernel_view``)."""
    return table.workspace.arm.table_kernel_view


def uncertifiable_reason(table) -> str | None:
    """Why ``table`` cannot be certified, or None.  Every arm the tool models and every table kind
    (llm, and the vertex kinds of docs/certify.md section 9) is certified; refused is an arm whose
    chain is not rigid.  A table without an arm (learned from a log) raises the workspace's
    WorkspaceError: nothing to bound."""
    try:           # every kind: the vertex kinds' bound is docs/certify.md section 9
        serial_chain(table)
    except ChainError as exc:
        return str(exc)
    return None


# -- description only: the standard-DH rows of an arm that has them ---------------------------------

@dataclass(frozen=True)
class DHChain:
    """Standard DH rows (3, 4) [d, a, alpha, offset] (m, rad) of revolute joints, and the tool point (3,) m."""

    dh: np.ndarray
    tool: np.ndarray

    @property
    def joints(self) -> int:
        return int(self.dh.shape[0])


def dh_chain(arm) -> DHChain:
    """The standard-DH rows of ``arm`` (its :meth:`~fixedpoint_som.robot.ArmModel.dh_chain`).

    A description of arms that have one; the certificate itself uses :func:`serial_chain`,
    which every arm has.  ChainError for an arm without standard-DH revolute rows.
    """
    from fixedpoint_som.robot import ArmError
    own = getattr(arm, "dh_chain", None)
    if not callable(own):
        raise ChainError(f"{type(arm).__name__} is no arm model (it gives no dh_chain())")
    try:
        rows, tool = own()
    except ArmError as exc:
        raise ChainError(str(exc)) from None
    return _checked(np.asarray(rows, dtype=np.float64), np.asarray(tool, dtype=np.float64))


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
