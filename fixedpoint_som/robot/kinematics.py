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

:class:`Puma560` is an :class:`~fixedpoint_som.robot.ArmModel` (the built-in ``puma560`` is one)
that overrides the closed-form hooks: :meth:`Puma560.ikine_a` (the Robotics Toolbox's name),
its kernel view's kind (``view_kind``: numba's closed-form FK and Jacobian), the exact
shoulder/elbow constraints of a cube on a named configuration (``cube_checks``,
``cube_extremes``, docs in :mod:`fixedpoint_som.robot.workspace`) and the search box.  Its
FK, Jacobian, numerical inverse and limits are the ``ArmModel``'s own methods.  The scalar
kernels are in :mod:`fixedpoint_som.robot._kernels` (``fk_scalar`` is public as
:func:`fixedpoint_som.robot.fk_scalar`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.robot import _kernels as KK
from fixedpoint_som.robot.arm import ArmError, ArmModel, Check
DEG = math.pi / 180.0

CONFIGS = ("right-up", "right-down", "left-up", "left-down")


def parse_config(config: str) -> tuple[int, int]:
    """(arm, elbow) signs of a configuration name such as ``right-up``."""
    c = str(config).strip().lower()
    if c not in CONFIGS:
        raise ValueError(f"unknown arm configuration {config!r}; choose from {', '.join(CONFIGS)}")
    arm, elbow = c.split("-")
    return (1 if arm == "right" else -1), (1 if elbow == "up" else -1)


TITLE = "PUMA 560 (RTB standard DH, 3 joints to the wrist centre)"


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):.4f}" for v in p) + ")"


@dataclass(frozen=True)
class Puma560(ArmModel):
    """The PUMA 560's chain (standard DH, wrist centre = origin of frame 4) with its closed form.

    Created like any :class:`ArmModel`; refused (ArmError) unless the DH values have the
    PUMA's structure (the module docstring's table, any lengths and limits).  Geometry (m):
    :attr:`d1`, :attr:`a2`, :attr:`d3`, :attr:`a3`, :attr:`d4`.
    """

    closed_form = "puma560"
    configs = CONFIGS

    def __post_init__(self):
        super().__post_init__()
        js = self.joints
        ok = (self.convention == "standard" and self.tip_frame == 4 and len(js) >= 4
              and not any(j.prismatic for j in js[:4]) and np.allclose(np.array(self.base), np.eye(4), atol=0)
              and self.tool == (0.0, 0.0, 0.0)
              and [j.alpha for j in js[:4]] == [math.pi / 2, 0.0, -math.pi / 2, math.pi / 2]
              and [j.theta for j in js[:3]] == [0.0, 0.0, 0.0]
              and js[0].a == 0.0 and js[1].d == 0.0 and js[3].a == 0.0 and (js[3].hold or 0.0) == 0.0)
        if not ok:
            raise ArmError(f"arm {self.name!r}: the PUMA 560 closed form needs its DH structure")

    # -- geometry ---------------------------------------------------------------------------------------
    @property
    def d1(self) -> float:
        return self.joints[0].d

    @property
    def a2(self) -> float:
        return self.joints[1].a

    @property
    def d3(self) -> float:
        return self.joints[2].d

    @property
    def a3(self) -> float:
        return self.joints[2].a

    @property
    def d4(self) -> float:
        return self.joints[3].d

    @property
    def geom(self) -> np.ndarray:
        """[d1, a2, d3, a3, d4] (m): the closed form's parameters."""
        return np.array([self.d1, self.a2, self.d3, self.a3, self.d4], dtype=np.float64)

    @property
    def forearm(self) -> float:
        """Distance L = sqrt(a3^2 + d4^2) from the elbow to the wrist centre (m)."""
        return math.hypot(self.a3, self.d4)

    @property
    def shoulder(self) -> np.ndarray:
        """Position of the shoulder (joint-2 axis on the base axis), m."""
        return np.array([0.0, 0.0, self.d1])

    def reach_squared(self, p) -> np.ndarray:
        """D = r^2 + h^2: squared distance (m^2) from the shoulder to the wrist in the arm plane."""
        x = np.asarray(p, dtype=np.float64)
        return x[..., 0] ** 2 + x[..., 1] ** 2 - self.d3 ** 2 + (x[..., 2] - self.d1) ** 2

    @property
    def title(self) -> str:
        return TITLE

    # -- the closed form ---------------------------------------------------------------------------------
    def view_kind(self) -> tuple:
        return KK.KIND_PUMA, self.geom

    def ikine_a(self, p, config: str = "right-up", strict: bool = True):
        """Closed-form inverse kinematics of wrist positions ``p`` (m), shape (..., 3).

        Returns joint angles (rad) inside the joint limits where the limit interval allows.
        With ``strict`` an unreachable point raises ArmError; otherwise ``(theta, ok)`` is
        returned with NaN rows where ``ok`` is False.
        """
        arm, elbow = parse_config(config)
        x = np.asarray(p, dtype=np.float64)
        flat = kernel_input(x.reshape(-1, 3), np.float64)
        out = np.empty_like(flat)
        ok = np.empty(flat.shape[0], dtype=np.bool_)
        KK.ik_batch(self.geom, self.qlim_array, arm, elbow, flat, out, ok)
        if strict:
            if not ok.all():
                bad = flat[np.argmin(ok)]
                raise ArmError(f"point ({bad[0]:.4f}, {bad[1]:.4f}, {bad[2]:.4f}) m is out of reach")
            return out.reshape(x.shape)
        out[~ok] = np.nan
        return out.reshape(x.shape), ok.reshape(x.shape[:-1])

    # -- the exact cube constraints of a named configuration (fixedpoint_som.robot.workspace) -------------
    def cube_extremes(self, centre, lo, hi) -> np.ndarray:
        """Points of the cube [lo, hi] where |r| and D are smallest and D is largest (module workspace)."""
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        S = self.shoulder
        p_rho = np.array([np.clip(0.0, lo[0], hi[0]), np.clip(0.0, lo[1], hi[1]), centre[2]])
        p_dmin = np.clip(S, lo, hi)
        corners = np.array([[lo[0] if i & 1 == 0 else hi[0], lo[1] if i & 2 == 0 else hi[1],
                             lo[2] if i & 4 == 0 else hi[2]] for i in range(8)])
        p_dmax = corners[np.argmax(np.sum((corners - S) ** 2, axis=1))]
        return np.array([p_rho, p_dmin, p_dmax])

    def cube_checks(self, centre, lo, hi, margins: dict) -> list:
        """``shoulder``, ``stretched`` and ``folded`` of the cube [lo, hi] (module workspace's docstring)."""
        shoulder_margin, elbow_margin = margins["shoulder_margin"], margins["elbow_margin"]
        L = self.forearm
        p_rho, p_dmin, p_dmax = self.cube_extremes(centre, lo, hi)
        out = []
        rho2 = p_rho[0] ** 2 + p_rho[1] ** 2
        r_min = math.sqrt(max(rho2 - self.d3 ** 2, 0.0)) if rho2 >= self.d3 ** 2 else -1.0
        if r_min < 0:
            text = (f"point {_fmt(p_rho)} m lies inside the cylinder of radius d3 = {self.d3} m "
                    f"around the base axis, which the wrist cannot reach")
        else:
            text = (f"shoulder singularity: at {_fmt(p_rho)} m the reach |r| = {r_min:.4f} m is "
                    f"below the margin {shoulder_margin:.4f} m")
        out.append(Check("shoulder", r_min >= shoulder_margin, r_min, shoulder_margin, tuple(p_rho), text))
        dmax = math.sqrt(max(float(self.reach_squared(p_dmax)), 0.0))
        lim = self.a2 + L - elbow_margin
        out.append(Check("stretched", dmax <= lim, dmax, lim, tuple(p_dmax),
                         f"elbow singularity (stretched arm): corner {_fmt(p_dmax)} m is "
                         f"{dmax:.4f} m from the shoulder in the arm plane; at most {lim:.4f} m "
                         f"(reach a2 + L = {self.a2 + L:.4f} m less the margin {elbow_margin} m)"))
        dmin2 = float(self.reach_squared(p_dmin))
        dmin = math.sqrt(max(dmin2, 0.0))
        lim2 = abs(self.a2 - L) + elbow_margin
        out.append(Check("folded", dmin >= lim2, dmin, lim2, tuple(p_dmin),
                         f"elbow singularity (folded arm): point {_fmt(p_dmin)} m is {dmin:.4f} m "
                         f"from the shoulder in the arm plane; at least {lim2:.4f} m"))
        return out

    def reach_box(self) -> tuple:
        """The ball of radius a2 + L + d3 about the shoulder, as a box (m)."""
        o = self.shoulder
        r = self.a2 + self.forearm + self.d3
        return o - r, o + r

    def search_box(self) -> tuple:
        """The box of radius a2 + L about the shoulder (m): where the wrist centre can be on a named branch."""
        reach = self.a2 + self.forearm
        return (np.array([-reach, -reach, self.d1 - reach]), np.array([reach, reach, self.d1 + reach]))

    # -- the record of a named configuration (table files) ------------------------------------------------
    def closed_form_record(self) -> dict:
        """The table file's ``robot`` record: the geometry and the table joints' limits."""
        return {"model": "puma560", "d1": self.d1, "a2": self.a2, "d3": self.d3,
                "a3": self.a3, "d4": self.d4, "qlim": [list(q) for q in self.qlim_array.tolist()]}

    def with_record(self, record: dict) -> "Puma560":
        """This arm with the geometry and limits of a :meth:`closed_form_record` (an older table file's)."""
        import dataclasses
        q = record["qlim"]
        js = list(self.joints)
        js[0] = dataclasses.replace(js[0], d=record["d1"], lower=q[0][0], upper=q[0][1])
        js[1] = dataclasses.replace(js[1], a=record["a2"], lower=q[1][0], upper=q[1][1])
        js[2] = dataclasses.replace(js[2], d=record["d3"], a=record["a3"], lower=q[2][0], upper=q[2][1])
        js[3] = dataclasses.replace(js[3], d=record["d4"])
        return dataclasses.replace(self, joints=tuple(js))
