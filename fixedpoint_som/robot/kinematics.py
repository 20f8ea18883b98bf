"""PUMA 560 kinematics of the first three joints, to the wrist centre.

Model
-----
Standard Denavit-Hartenberg parameters as in the Robotics Toolbox for
Python's ``Puma560`` model (Corke & Armstrong-Helouvry 1994), the base
height including the pedestal (26.45 in = 0.67183 m):

=====  =========  ========  ==========  ========
joint  d (m)      a (m)     alpha       limits
=====  =========  ========  ==========  ========
1      0.67183    0         +90 deg     -160 ... 160 deg
2      0          0.4318    0           -45 ... 225 deg
3      0.15005    0.0203    -90 deg     -225 ... 45 deg
=====  =========  ========  ==========  ========

and the wrist centre lies d4 = 0.4318 m along z3.  The joint limits are those
the toolbox's ``Puma560`` model states (``qlim``, after Wang & Chen, IEEE
Trans. RA 7(4), 1991).

Arm configurations
------------------
``right``/``left``: the sign of the reach r in the arm plane (right: r > 0,
the toolbox's 'r'); ``up``/``down``: the elbow above/below the straight line
from the shoulder (joint-2 axis) to the wrist centre.  The closed-form inverse
returns joint angles inside the joint limits (shifted by 2 pi where needed),
so that joint angles are continuous over any connected region of one
configuration away from the singularities: no table straddles a +-pi wrap.

All functions take and return arrays (the last axis has length 3) and have
numba scalar twins in :mod:`fixedpoint_som.robot._kernels` (``fk_scalar`` is public as
:func:`fixedpoint_som.robot.fk_scalar`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fixedpoint_som.robot import _kernels as KK
DEG = math.pi / 180.0

CONFIGS = ("right-up", "right-down", "left-up", "left-down")


def parse_config(config: str) -> tuple[int, int]:
    """(arm, elbow) signs of a configuration name such as ``right-up``."""
    c = str(config).strip().lower()
    if c not in CONFIGS:
        raise ValueError(f"unknown arm configuration {config!r}; choose from {', '.join(CONFIGS)}")
    arm, elbow = c.split("-")
    return (1 if arm == "right" else -1), (1 if elbow == "up" else -1)


@dataclass(frozen=True)
class Puma560:
    """Geometry (m) and joint limits (rad) of the PUMA 560's first three joints."""

    d1: float = 0.67183
    a2: float = 0.4318
    d3: float = 0.15005
    a3: float = 0.0203
    d4: float = 0.4318
    qlim: tuple = ((-160 * DEG, 160 * DEG), (-45 * DEG, 225 * DEG), (-225 * DEG, 45 * DEG))
    name: str = field(default="PUMA 560 (RTB standard DH, 3 joints to the wrist centre)")

    @property
    def geom(self) -> np.ndarray:
        return np.array([self.d1, self.a2, self.d3, self.a3, self.d4], dtype=np.float64)

    @property
    def qlim_array(self) -> np.ndarray:
        return np.array(self.qlim, dtype=np.float64)

    @property
    def kernel_view(self) -> KK.ArmView:
        """The closed-form :class:`ArmView` (kind ``KIND_PUMA``) of this geometry."""
        return KK.arm_view(KK.KIND_PUMA, self.geom, np.zeros((3, 3, 4)), np.zeros(3), np.zeros(3), np.zeros(3))

    @property
    def forearm(self) -> float:
        """Distance L = sqrt(a3^2 + d4^2) from the elbow to the wrist centre (m)."""
        return math.hypot(self.a3, self.d4)

    @property
    def shoulder(self) -> np.ndarray:
        """Position of the shoulder (joint-2 axis on the base axis), m."""
        return np.array([0.0, 0.0, self.d1])

    def to_dict(self) -> dict:
        return {"model": "puma560", "d1": self.d1, "a2": self.a2, "d3": self.d3,
                "a3": self.a3, "d4": self.d4, "qlim": [list(q) for q in self.qlim]}

    # -- kinematics ---------------------------------------------------------
    def fk(self, theta) -> np.ndarray:
        """Forward kinematics: wrist-centre position (m) of joint angles (rad), shape (..., 3)."""
        t = np.asarray(theta, dtype=np.float64)
        flat = np.ascontiguousarray(t.reshape(-1, 3))
        out = np.empty_like(flat)
        KK.fk_batch(self.kernel_view, flat, out)
        return out.reshape(t.shape)

    def ik(self, p, config: str = "right-up", strict: bool = True):
        """Closed-form inverse kinematics of wrist positions ``p`` (m), shape (..., 3).

        Returns joint angles (rad) inside the joint limits where the limit
        interval allows.  With ``strict`` an unreachable point raises
        ValueError; otherwise ``(theta, ok)`` is returned with NaN rows where
        ``ok`` is False.
        """
        arm, elbow = parse_config(config)
        x = np.asarray(p, dtype=np.float64)
        flat = np.ascontiguousarray(x.reshape(-1, 3))
        out = np.empty_like(flat)
        ok = np.empty(flat.shape[0], dtype=np.bool_)
        KK.ik_batch(self.geom, self.qlim_array, arm, elbow, flat, out, ok)
        if strict:
            if not ok.all():
                bad = flat[np.argmin(ok)]
                raise ValueError(f"point ({bad[0]:.4f}, {bad[1]:.4f}, {bad[2]:.4f}) m is out of reach")
            return out.reshape(x.shape)
        out[~ok] = np.nan
        return out.reshape(x.shape), ok.reshape(x.shape[:-1])

    def jacobian(self, theta) -> np.ndarray:
        """Analytic Jacobian d x / d theta (m/rad), shape (..., 3, 3)."""
        t = np.asarray(theta, dtype=np.float64)
        flat = np.ascontiguousarray(t.reshape(-1, 3))
        out = np.empty((flat.shape[0], 3, 3))
        KK.jac_batch(self.kernel_view, flat, out)
        return out.reshape(t.shape + (3,))

    def inverse_jacobian(self, theta, return_det: bool = False):
        """Analytic inverse Jacobian d theta / d x (rad/m), shape (..., 3, 3)."""
        t = np.asarray(theta, dtype=np.float64)
        flat = np.ascontiguousarray(t.reshape(-1, 3))
        out = np.empty((flat.shape[0], 3, 3))
        det = np.empty(flat.shape[0])
        KK.jinv_batch(self.kernel_view, flat, out, det)
        out = out.reshape(t.shape + (3,))
        if return_det:
            return out, det.reshape(t.shape[:-1])
        return out

    def within_limits(self, theta, margin: float = 0.0) -> np.ndarray:
        """True where every joint angle lies inside its limits shrunk by ``margin`` rad."""
        t = np.asarray(theta, dtype=np.float64)
        q = self.qlim_array
        return np.all((t >= q[:, 0] + margin) & (t <= q[:, 1] - margin), axis=-1)

    # -- geometry helpers used by the workspace checks ----------------------
    def reach_squared(self, p) -> np.ndarray:
        """D = r^2 + h^2: squared distance (m^2) from the shoulder to the wrist in the arm plane."""
        x = np.asarray(p, dtype=np.float64)
        return x[..., 0] ** 2 + x[..., 1] ** 2 - self.d3 ** 2 + (x[..., 2] - self.d1) ** 2


PUMA560 = Puma560()
