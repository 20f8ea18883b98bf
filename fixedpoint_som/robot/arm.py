"""Any serial arm: the model every consumer calls for FK, the Jacobian and the numerical inverse.

An :class:`ArmModel` is a serial chain whose **first three joints place the table's point**
(revolute: radians; prismatic: metres); further joints up to the tip frame are held at stated
values.  A table may answer more joints than three (a redundant arm): :meth:`ArmModel.with_table_joints`
names them (the first three and any held ones, e.g. ``(0, 1, 2, 3)``); the rest stay held.  Such an
arm's cube, branch and every workspace check are those of the same arm with its extra joints held
(the three-joint arm, :attr:`ArmModel.held`: by default its first three joints; ``held`` names another three of
the table's joints, e.g. ``(0, 1, 3)`` for an arm whose first three axes meet, built by
:func:`fixedpoint_som.robot.held_arm`), so a held table and a k-joint table are compared on one cube; the
three-joint kinematics of such an arm (:meth:`ArmModel.fk`, :meth:`ArmModel.ik`, the limits, ``posture``) are
its held arm's; the k joints' FK and Jacobian are :meth:`ArmModel.table_fk` / :meth:`ArmModel.table_jacobian`
(the chain of :class:`fixedpoint_som.robot.KChain`) and, for kernels, :attr:`ArmModel.table_kernel_view`.  The table's point is a point ``tool`` (m) fixed in the tip frame
(the wrist centre for a wrist-partitioned arm, the foot for a leg).

Conventions (per joint: a, alpha, d, theta; lengths in m, angles in rad)
-----------------------------------------------------------------------
``standard`` DH (Denavit-Hartenberg; the Robotics Toolbox's ``RevoluteDH``)::

    T_j = Rz(theta_j) Tz(d_j) Tx(a_j) Rx(alpha_j)

``modified`` DH (Craig; the toolbox's ``RevoluteMDH``)::

    T_j = Rx(alpha_j) Tx(a_j) Rz(theta_j) Tz(d_j)

``urdf``: T_j = origin_j R(axis_j, q) (revolute) or origin_j Tr(axis_j q) (prismatic).

For a revolute joint theta_j = q_j + ``theta`` (``theta`` is the joint's zero offset,
the toolbox's ``offset``) and d_j is fixed; for a prismatic joint d_j = q_j + ``d``
and theta_j is fixed.  Joint limits ``lower`` .. ``upper`` bound q_j.

The base frame is ``base`` (4 x 4) times the chain.  Forward kinematics, the analytic
position Jacobian (columns z_j x (p - o_j), revolute, or z_j, prismatic) and damped
Newton (Levenberg-Marquardt) are numba kernels over the arm's :class:`ArmView`
(:attr:`ArmModel.kernel_view`), which every other stage's kernels take as well
(``fixedpoint_som.robot.fk_scalar``).

A closed form is a method, not a flag: a subclass of :class:`ArmModel` (the PUMA 560's
:class:`fixedpoint_som.robot.Puma560`, as the Robotics Toolbox's ``Puma560(DHRobot)``
overrides ``ikine_a``) names its configurations (``configs``) and overrides
:meth:`ArmModel.ikine_a`, the kernel view (:meth:`ArmModel.view_kind`), and the exact cube
constraints of its named branches (:meth:`ArmModel.cube_checks`, :meth:`ArmModel.cube_extremes`,
:meth:`ArmModel.search_box`); the workspace calls these and never asks which arm it has.  A
subclass registers itself by its ``closed_form`` name (the arm record's ``closed_form`` field,
:data:`CLOSED_FORMS`).  Every arm derived by :meth:`ArmModel.with_offset` and friends, and
:meth:`ArmModel.as_chain`, is the plain chain.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.robot import _kernels as KK

JOINT_KINDS = ("revolute", "prismatic")
CONVENTIONS = ("standard", "modified", "urdf")
IK_TOL = 1e-10          # m: every numerically solved point meets this
IK_MAXIT = 60
IK_MAXSTEP = 0.25       # rad or m per Newton step: keeps the iteration on its start's branch
STEP_H = 0.01           # m: longest continuation step between solved points

_I4 = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))


SERIAL_MAX = 256         # batches up to this size run on one thread (no thread-pool start)


def solve_seeded(v, pts, *args):
    """``_kernels.solve_seeded``, serial for a few points."""
    (KK.solve_seeded if len(pts) > SERIAL_MAX else KK.solve_seeded_serial)(v, pts, *args)


class ArmError(ValueError):
    """An arm model that is malformed or inconsistent (the message is one line)."""


@dataclass(frozen=True)
class Check:
    """Outcome of one workspace constraint: ``value`` must be >= ``limit`` (or <= for 'max')."""

    name: str
    ok: bool
    value: float
    limit: float
    where: tuple
    text: str


CLOSED_FORMS: dict = {}
"""closed-form name (the arm record's ``closed_form``) -> the :class:`ArmModel` subclass that has it."""


@dataclass(frozen=True)
class Joint:
    """One joint: its kind, DH parameters (or URDF origin and axis), limits and held value.

    Lengths in metres, angles in radians; ``lower``/``upper`` and ``hold`` are joint
    coordinates (rad or m).  ``hold`` is None for the table's three joints.
    """

    name: str
    kind: str = "revolute"
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    lower: float = -math.pi
    upper: float = math.pi
    hold: float | None = None
    origin: tuple | None = None      # URDF: 4 x 4 fixed transform before the joint (rows)
    axis: tuple | None = None        # URDF: unit axis in the joint frame

    @property
    def prismatic(self) -> bool:
        return self.kind == "prismatic"

    @property
    def unit(self) -> str:
        """Unit of the joint coordinate: 'rad' or 'm'."""
        return "m" if self.prismatic else "rad"

    def to_dict(self) -> dict:
        d = {"name": self.name, "kind": self.kind, "a": self.a, "alpha": self.alpha, "d": self.d,
             "theta": self.theta, "lower": self.lower, "upper": self.upper, "hold": self.hold}
        if self.origin is not None:
            d["origin"] = [list(r) for r in self.origin]
            d["axis"] = list(self.axis)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Joint":
        origin = d.get("origin")
        return cls(name=str(d["name"]), kind=str(d["kind"]), a=float(d["a"]), alpha=float(d["alpha"]),
                   d=float(d["d"]), theta=float(d["theta"]), lower=float(d["lower"]), upper=float(d["upper"]),
                   hold=None if d.get("hold") is None else float(d["hold"]),
                   origin=None if origin is None else tuple(tuple(float(v) for v in r) for r in origin),
                   axis=None if origin is None else tuple(float(v) for v in d["axis"]))


# -- elementary transforms (4 x 4 numpy) ------------------------------------------------------------

def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)


def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]], dtype=np.float64)


def _tr(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _align_z(u) -> np.ndarray:
    """A rotation (4 x 4) whose third column is the unit vector u."""
    u = np.asarray(u, dtype=np.float64)
    u = u / np.linalg.norm(u)
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    y = np.cross(u, x)
    R = np.eye(4)
    R[:3, 0], R[:3, 1], R[:3, 2] = x, y, u
    if np.allclose(u, (0.0, 0.0, 1.0)):
        return np.eye(4)
    return R


def _split(j: Joint, convention: str):
    """(before, offset, after): T_j(q) = before M(q + offset) after, M about / along local z."""
    off = j.d if j.prismatic else j.theta
    if convention == "standard":
        after = (_rz(j.theta) if j.prismatic else _tr(0, 0, j.d)) @ _tr(j.a, 0, 0) @ _rx(j.alpha)
        return np.eye(4), off, after
    if convention == "modified":
        before = _rx(j.alpha) @ _tr(j.a, 0, 0)
        return before, off, (_rz(j.theta) if j.prismatic else _tr(0, 0, j.d))
    R = _align_z(j.axis)
    return np.array(j.origin, dtype=np.float64) @ R, off, R.T


def _motion(prismatic: bool, q: float) -> np.ndarray:
    return _tr(0, 0, q) if prismatic else _rz(q)


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):.4f}" for v in p) + ")"


@dataclass(frozen=True)
class ArmModel:
    """A serial arm (see the module docstring); immutable, its kernel view cached.

    ``tip_frame`` = k: the table's point is ``tool`` in the frame after joint k
    (k >= 3; joints 4 .. k are held at their ``hold`` value, default 0).  ``units``
    are the length and angle units of the file it came from (for reading and
    writing joint values in them; the model itself is in m and rad).  ``posture``
    (q1, q2, q3) names the default solution branch; ``cube`` (centre, edge) is the
    default workspace, both optional.

    A subclass with a closed-form inverse sets the class attributes ``closed_form`` (its
    name in the arm record) and ``configs`` (its named configurations) and overrides
    :meth:`ikine_a` and the hooks below; see the module docstring.
    """

    closed_form: ClassVar[str | None] = None      # the name a closed-form subclass records itself by
    configs: ClassVar[tuple] = ()                 # named configurations of the closed form (none: a posture)

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.__dict__.get("closed_form") is not None:
            CLOSED_FORMS[cls.closed_form] = cls

    name: str
    joints: tuple
    convention: str = "standard"
    tip_frame: int | None = None
    tool: tuple = (0.0, 0.0, 0.0)
    base: tuple = _I4
    units: tuple = ("m", "rad")
    posture: tuple | None = None
    cube: tuple | None = None
    source: str = ""
    table_indices: tuple | None = None    # the table's joints (0-based), k > 3 of them; None: the first three
    held_indices: tuple | None = None     # the held arm's three of the table's joints (0-based); None: the first three

    def __post_init__(self):
        js = tuple(self.joints)
        object.__setattr__(self, "joints", js)
        if self.convention not in CONVENTIONS:
            raise ArmError(f"arm {self.name!r}: convention must be one of {', '.join(CONVENTIONS)}, "
                           f"got {self.convention!r}")
        if len(js) < 3:
            raise ArmError(f"arm {self.name!r}: a table needs three joints, the model has {len(js)}")
        k = len(js) if self.tip_frame is None else int(self.tip_frame)
        if not 3 <= k <= len(js):
            raise ArmError(f"arm {self.name!r}: tip frame {k} must be between 3 and the number of joints "
                           f"({len(js)})")
        object.__setattr__(self, "tip_frame", k)
        for i, j in enumerate(js):
            where = f"arm {self.name!r} joint {i + 1} ({j.name})"
            if j.kind not in JOINT_KINDS:
                raise ArmError(f"{where}: kind must be revolute or prismatic, got {j.kind!r}")
            vals = (j.a, j.alpha, j.d, j.theta, j.lower, j.upper)
            if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
                raise ArmError(f"{where}: a, alpha, d, theta and the limits must be finite numbers")
            if not j.lower < j.upper:
                raise ArmError(f"{where}: lower limit {j.lower:g} is not below the upper limit {j.upper:g}")
            if i < 3 and j.hold is not None:
                raise ArmError(f"{where}: the first three joints are the table's joints and cannot be held")
            if j.hold is not None and not (math.isfinite(j.hold) and j.lower <= j.hold <= j.upper):
                raise ArmError(f"{where}: held value {j.hold:g} lies outside the limits {j.lower:g} .. {j.upper:g}")
            if (self.convention == "urdf") != (j.origin is not None):
                raise ArmError(f"{where}: a URDF joint has an origin and an axis, a DH joint has none")
            if j.axis is not None and not (len(j.axis) == 3 and np.linalg.norm(j.axis) > 0.5):
                raise ArmError(f"{where}: the joint axis must be a nonzero 3-vector")
        tool = tuple(float(v) for v in self.tool)
        if len(tool) != 3 or not all(math.isfinite(v) for v in tool):
            raise ArmError(f"arm {self.name!r}: the tool point must be three finite numbers (m)")
        object.__setattr__(self, "tool", tool)
        base = np.array(self.base, dtype=np.float64)
        if base.shape != (4, 4) or not np.isfinite(base).all() or \
                np.abs(base[:3, :3] @ base[:3, :3].T - np.eye(3)).max() > 1e-9 or \
                np.abs(base[3] - (0, 0, 0, 1)).max() > 0:
            raise ArmError(f"arm {self.name!r}: the base must be a 4 x 4 rigid transform")
        object.__setattr__(self, "base", tuple(tuple(float(v) for v in r) for r in base))
        if self.posture is not None:
            p = tuple(float(v) for v in self.posture)
            if len(p) != 3 or not all(math.isfinite(v) for v in p):
                raise ArmError(f"arm {self.name!r}: the posture must be three finite joint values")
            object.__setattr__(self, "posture", p)
        if self.cube is not None:
            c, e = self.cube
            object.__setattr__(self, "cube", (tuple(float(v) for v in c), float(e)))
        if self.table_indices is not None:
            try:
                idx = tuple(int(i) for i in self.table_indices)
            except (TypeError, ValueError):
                raise ArmError(f"arm {self.name!r}: the table's joints are joint indices, got "
                               f"{self.table_indices!r}") from None
            if idx[:3] != (0, 1, 2) or list(idx) != sorted(set(idx)) or idx[-1] >= k:
                raise ArmError(f"arm {self.name!r}: the table's joints are joints 1, 2, 3 and any of the held "
                               f"joints 4 .. {k} (the tip frame), each once in increasing order; got "
                               f"{', '.join(str(i + 1) for i in idx)}")
            object.__setattr__(self, "table_indices", None if idx == (0, 1, 2) else idx)
        if self.held_indices is not None:
            table = self.table_joint_indices
            try:
                h = tuple(int(i) for i in self.held_indices)
            except (TypeError, ValueError):
                raise ArmError(f"arm {self.name!r}: the held arm's joints are joint indices, got "
                               f"{self.held_indices!r}") from None
            if len(h) != 3 or list(h) != sorted(set(h)) or not set(h) <= set(table):
                raise ArmError(f"arm {self.name!r}: the held arm answers three of the table's joints "
                               f"{', '.join(str(i + 1) for i in table)}, each once in increasing order; got "
                               f"{', '.join(str(i + 1) for i in h)}")
            object.__setattr__(self, "held_indices", None if h == (0, 1, 2) else h)
            if self.held_indices is not None:
                try:
                    self.held           # noqa: B018 -- built now: a held joint outside its limits is refused here
                except ValueError as exc:
                    raise ArmError(str(exc)) from None

    # -- the table's joints ---------------------------------------------------------------------------
    @property
    def table_joints(self) -> tuple:
        """The held arm's three joints: the first three, or the k-joint table's ``held`` ones (a k-joint table's k
        joints: :attr:`table_joint_models`)."""
        return self.joints[:3] if self.held_indices is None else tuple(self.joints[i] for i in self.held_indices)

    @property
    def prismatic(self) -> tuple:
        """(3,) True for a prismatic table joint."""
        return tuple(j.prismatic for j in self.table_joints)

    @property
    def joint_units(self) -> tuple:
        """Units of the three table joints' coordinates in this model: 'rad' or 'm'."""
        return tuple(j.unit for j in self.table_joints)

    @property
    def qlim_array(self) -> np.ndarray:
        """(3, 2) lower and upper limits of the table joints (rad or m)."""
        return np.array([[j.lower, j.upper] for j in self.table_joints], dtype=np.float64)

    def within_limits(self, q, margin=0.0) -> np.ndarray:
        """True where every table joint lies inside its limits shrunk by ``margin`` (scalar or (3,))."""
        t = np.asarray(q, dtype=np.float64)
        lim = self.qlim_array
        m = np.broadcast_to(np.asarray(margin, dtype=np.float64), (3,))
        return np.all((t >= lim[:, 0] + m) & (t <= lim[:, 1] - m), axis=-1)

    def file_scale(self) -> np.ndarray:
        """(3,) factor from a table joint in the file's units to this model's (rad or m)."""
        length, angle = self.units
        return np.array([LENGTH_UNITS[length] if p else ANGLE_UNITS[angle] for p in self.prismatic])

    def to_file_units(self, q) -> np.ndarray:
        """Joint values (rad or m) in the file's units (``units``)."""
        return np.asarray(q, dtype=np.float64) / self.file_scale()

    def from_file_units(self, q) -> np.ndarray:
        """Joint values in the file's units to this model's (rad or m)."""
        return np.asarray(q, dtype=np.float64) * self.file_scale()

    # -- a table of k joints (the held arm's three and chosen held ones) -----------------------------
    @property
    def k(self) -> int:
        """How many joints the table answers: 3, or the number of :meth:`with_table_joints`'s joints."""
        return 3 if self.table_indices is None else len(self.table_indices)

    @property
    def table_joint_indices(self) -> tuple:
        """The table's joints as 0-based indices into ``joints``: (0, 1, 2), or the chosen k."""
        return (0, 1, 2) if self.table_indices is None else self.table_indices

    @property
    def table_joint_models(self) -> tuple:
        """The k :class:`Joint` s the table answers (the first three for a three-joint table); their limits and
        kinds: :attr:`table_chain` (``limits`` (k, 2), ``prismatic`` (k,))."""
        return tuple(self.joints[i] for i in self.table_joint_indices)

    @property
    def held_joint_indices(self) -> tuple:
        """The held arm's three joints as 0-based indices into ``joints``: (0, 1, 2), or the table's ``held`` ones."""
        return (0, 1, 2) if self.held_indices is None else self.held_indices

    @functools.cached_property
    def held(self) -> "ArmModel":
        """The three-joint arm whose cube, branch and checks a k-joint table shares: this arm with its table reduced
        to the first three joints (every other joint held), or, where the table names other ``held`` joints, the
        three-joint arm of those (:func:`fixedpoint_som.robot.held_arm`: the others folded in at their ``hold``
        values, 0 if none; its posture this arm's).  The arm itself when k = 3."""
        if self.held_indices is not None:
            from fixedpoint_som.robot.held import held_arm
            return held_arm(self, self.held_indices, posture=self.posture, cube=self.cube)
        return self if self.table_indices is None else dataclasses.replace(self, table_indices=None)

    def joint_values(self, q3) -> np.ndarray:
        """The values (..., tip frame) of every joint up to the tip frame at the held arm's three joint values q3
        (..., 3): the held arm's joints from q3, every other joint at its ``hold`` value (0 if none)."""
        q3 = np.asarray(q3, dtype=np.float64)
        out = np.empty(q3.shape[:-1] + (self.tip_frame,))
        held = self.held_joint_indices
        for i, j in enumerate(self.joints[:self.tip_frame]):
            out[..., i] = q3[..., held.index(i)] if i in held else (j.hold or 0.0)
        return out

    def with_table_joints(self, joints, held=None) -> "ArmModel":
        """This arm with a table answering ``joints`` (0-based indices: 0, 1, 2 and any held joints below the tip
        frame, e.g. ``(0, 1, 2, 3)``); the other joints stay held.  The workspace cube of the result is the cube
        of its held arm (:attr:`held`): the three of ``joints`` named by ``held`` (default the first three, e.g.
        ``(0, 1, 3)``), the other table joints held at their ``hold`` values (0 if none); every workspace check
        runs on it, and ``posture`` becomes the held arm's (this arm's posture, read at those joints).  For
        ``(0, 1, 2)`` the three-joint arm; otherwise the plain chain (:meth:`as_chain`) with the joints recorded."""
        idx = tuple(int(i) for i in joints)
        h = (0, 1, 2) if held is None else tuple(int(i) for i in held)
        if idx == (0, 1, 2) and h != (0, 1, 2):
            raise ArmError(f"arm {self.name!r}: a three-joint table is its own held arm; a held arm of joints "
                           f"{', '.join(str(i + 1) for i in h)} needs a table of more joints")
        if idx == (0, 1, 2) and self.table_indices is None and self.held_indices is None:
            return self
        arm = dataclasses.replace(self if idx == (0, 1, 2) else self.as_chain(), table_indices=idx,
                                  held_indices=h, posture=None)          # validates the joints and the held arm
        posture = None if self.posture is None else \
            tuple(float(v) for v in self.joint_values(np.array(self.posture))[list(h)])
        return dataclasses.replace(arm, posture=posture)

    def table_posture(self, q3) -> np.ndarray:
        """The table's k-joint posture (N, k) of the held arm's joint values q3 (N, 3): the extra joints at their
        ``hold`` values (0 if none)."""
        return self.table_chain.held_posture(q3)

    @functools.cached_property
    def table_chain(self):
        """The :class:`fixedpoint_som.robot.KChain` of the table's k joints (the others held)."""
        from fixedpoint_som.robot.chain import KChain
        return KChain(self, joints=self.table_joint_indices)

    @functools.cached_property
    def table_kernel_view(self) -> KK.ArmView:
        """The :class:`ArmView` of the table's k joints (``kernel_view`` itself when k = 3): what the k-joint
        kernels (:func:`fixedpoint_som.robot.fk_vec`) take."""
        if self.table_indices is None:
            return self.kernel_view
        return KK.arm_view(KK.KIND_CHAIN, np.zeros(5), *self._chain_arrays(self.table_indices))

    def _chain_arrays(self, idx) -> tuple:
        """(pre (k, 3, 4), prismatic (k,), offset (k,), tip (3,)) of the chain whose joints ``idx`` move (the
        others up to the tip frame held): the kernel view's arrays (module ``_kernels``)."""
        pre = np.zeros((len(idx), 3, 4))
        prism = np.array([1 if self.joints[i].prismatic else 0 for i in idx], dtype=np.int64)
        offs = np.zeros(len(idx))
        T = np.array(self.base, dtype=np.float64)
        c = 0
        for i, j in enumerate(self.joints[:self.tip_frame]):
            before, off, after = _split(j, self.convention)
            if i in idx:
                pre[c] = (T @ before)[:3]
                offs[c] = off
                T = after
                c += 1
            else:
                T = T @ before @ _motion(j.prismatic, (j.hold or 0.0) + off) @ after
        return pre, prism, offs, (T @ np.array([*self.tool, 1.0]))[:3]

    def table_fk(self, q) -> np.ndarray:
        """The table's point (m) of the table's k joint values q (..., k) (rad or m), shape (..., 3)."""
        t = np.asarray(q, dtype=np.float64)
        flat = kernel_input(t.reshape(-1, self.k), np.float64)
        out = np.empty((flat.shape[0], 3))
        KK.fk_rows(self.table_kernel_view, flat, out)
        return out.reshape(t.shape[:-1] + (3,))

    def table_jacobian(self, q) -> np.ndarray:
        """Position Jacobian d x / d q (m/rad, m/m) of the table's k joints, shape (..., 3, k)."""
        t = np.asarray(q, dtype=np.float64)
        if self.table_indices is None:
            return self.jacobian(t)
        J = self.table_chain.jacobian(t.reshape(-1, self.k))
        return J.reshape(t.shape[:-1] + (3, self.k))

    # -- the kernel view --------------------------------------------------------------------------------
    def view_kind(self) -> tuple:
        """(kind, geom) of the kernel view: the chain (``geom`` unused).  A closed-form subclass returns
        its kernel kind and geometry (the numba kernels' one discriminator, private to the robot stage)."""
        return KK.KIND_CHAIN, np.zeros(5)

    @functools.cached_property
    def kernel_view(self) -> KK.ArmView:
        """The :class:`ArmView` of this arm (built on first use, then the same object)."""
        if self.held_indices is not None:        # the held arm's three joints (robot.held_arm)
            return self.held.kernel_view
        kind, geom = self.view_kind()
        return KK.arm_view(kind, geom, *self._chain_arrays((0, 1, 2)))

    def as_chain(self) -> "ArmModel":
        """This arm as the plain chain (the same values, no closed form): what the certificate bounds,
        and what every derived arm (:meth:`with_joint`) is."""
        if type(self) is ArmModel:
            return self
        return ArmModel(**{f.name: getattr(self, f.name) for f in dataclasses.fields(ArmModel)})

    # -- the closed form and its named branches (overridden by a closed-form subclass) -----------------
    @property
    def title(self) -> str:
        """The arm's name in words (generated code's header): the name unless a subclass says more."""
        return self.name

    def check_config(self, config) -> str:
        """The canonical name of the configuration ``config`` of this arm's closed form; ArmError if the arm
        has no such configuration (an arm without a closed form names its branch by a posture)."""
        c = str(config).strip().lower()
        if not self.configs:
            raise ArmError(f"arm {self.name!r} has no closed form with named configurations; "
                           f"it names its branch by a posture")
        if c not in self.configs:
            raise ArmError(f"unknown arm configuration {config!r}; choose from {', '.join(self.configs)}")
        return c

    def ikine_a(self, p, config, strict: bool = True):
        """The closed-form inverse of points ``p`` (m), (..., 3), on the named configuration ``config``.

        Overridden by an arm that has one (the Robotics Toolbox's ``ikine_a``); with ``strict`` an
        unreachable point raises ArmError, otherwise ``(q, ok)`` with NaN rows where not ok.  The
        chain has none: ArmError."""
        raise ArmError(f"arm {self.name!r} has no closed-form inverse; solve it numerically (ik, ik_along)")

    def cube_checks(self, centre, lo, hi, margins: dict) -> list:
        """The exact constraints (:class:`Check`) of the cube [lo, hi] (m, centre ``centre``) on a named configuration, checked
        before the joint limits; ``margins`` the workspace's (shoulder_margin, elbow_margin).  None here."""
        return []

    def cube_extremes(self, centre, lo, hi) -> np.ndarray:
        """(k, 3) points (m) of the cube [lo, hi] where the exact constraints are tightest, added to the
        joint-limit check sample on a named configuration.  None here."""
        return np.empty((0, 3))

    def reach_box(self) -> tuple:
        """A box (lo, hi) in m containing every point the arm's table point can reach: the base origin
        plus or minus the sum of the chain's fixed translations, the tip offset and the prismatic strokes."""
        v = self.as_chain().kernel_view
        r = float(np.linalg.norm(v.tip)) + sum(float(np.linalg.norm(v.pre[j][:, 3])) for j in range(1, 3))
        for j, jt in enumerate(self.table_joints):
            if jt.prismatic:
                r += max(abs(jt.lower + v.offset[j]), abs(jt.upper + v.offset[j]))
        o = v.pre[0][:, 3]
        return o - r, o + r

    def search_box(self) -> tuple:
        """The box (lo, hi) m the largest-cube search scans on a named configuration (:meth:`reach_box`)."""
        return self.reach_box()

    def closed_form_record(self) -> dict:
        """The record of this arm on a named configuration (a table file's ``robot``): :meth:`to_dict`
        unless a subclass keeps a shorter one."""
        return self.to_dict()

    # -- kinematics ------------------------------------------------------------------------------------
    def fk(self, q) -> np.ndarray:
        """Forward kinematics: the table's point (m) of joint values q (rad or m), shape (..., 3)."""
        t = np.asarray(q, dtype=np.float64)
        flat = kernel_input(t.reshape(-1, 3), np.float64)
        out = np.empty_like(flat)
        (KK.fk_batch if len(flat) > SERIAL_MAX else KK.fk_serial)(self.kernel_view, flat, out)
        return out.reshape(t.shape)

    def jacobian(self, q) -> np.ndarray:
        """Analytic position Jacobian d x / d q (m/rad, m/m for prismatic columns), shape (..., 3, 3)."""
        t = np.asarray(q, dtype=np.float64)
        flat = kernel_input(t.reshape(-1, 3), np.float64)
        out = np.empty((flat.shape[0], 3, 3))
        KK.jac_batch(self.kernel_view, flat, out)
        return out.reshape(t.shape + (3,))

    def inverse_jacobian(self, q, return_det: bool = False):
        """d q / d x (rad/m, m/m) = J^-1 by the adjugate, shape (..., 3, 3); with ``return_det`` also det J."""
        t = np.asarray(q, dtype=np.float64)
        flat = kernel_input(t.reshape(-1, 3), np.float64)
        out = np.empty((flat.shape[0], 3, 3))
        det = np.empty(flat.shape[0])
        KK.jinv_batch(self.kernel_view, flat, out, det)
        out = out.reshape(t.shape + (3,))
        return (out, det.reshape(t.shape[:-1])) if return_det else out

    def singular_values(self, q) -> np.ndarray:
        """Singular values of the position Jacobian, descending, shape (..., 3) (m/rad)."""
        return np.linalg.svd(self.jacobian(q), compute_uv=False)

    def ik(self, p, seed, tol: float = IK_TOL, strict: bool = True):
        """Damped Newton from ``seed`` (one (3,) start, or one per point) to the points ``p`` (m), (..., 3).

        Converges to the solution of the seed's branch when the seed is near it (steps are at
        most ``IK_MAXSTEP``).  For a whole region use continuation (:meth:`ik_along`,
        :func:`fixedpoint_som.robot.solve_cube`).  With ``strict`` a point not solved to
        ``tol`` m raises ArmError; otherwise ``(q, ok)`` with NaN rows where not ok.
        """
        x = np.asarray(p, dtype=np.float64)
        flat = kernel_input(x.reshape(-1, 3), np.float64)
        s = np.broadcast_to(np.asarray(seed, dtype=np.float64), flat.shape)
        seeds = np.ascontiguousarray(np.concatenate([self.fk(s), s], axis=1))
        out = np.empty_like(flat)
        err = np.empty(len(flat))
        # a jump of the seed's own point: one Newton solve (hmax = inf)
        solve_seeded(self.kernel_view, flat, seeds, np.arange(len(flat), dtype=np.int64), np.inf,
                        float(tol), IK_MAXIT, IK_MAXSTEP, out, err)
        return self._result(x, flat, out, err, tol, strict)

    def ik_along(self, q_start, p, tol: float = IK_TOL, h: float = STEP_H, strict: bool = True):
        """Continuation: from the posture ``q_start`` (its point FK(q_start)) along straight lines to each
        point ``p`` (m), in steps of at most ``h`` m, each solved from the previous one (stays on the branch)."""
        x = np.asarray(p, dtype=np.float64)
        flat = kernel_input(x.reshape(-1, 3), np.float64)
        q0 = np.asarray(q_start, dtype=np.float64).reshape(1, 3)
        seeds = np.ascontiguousarray(np.concatenate([self.fk(q0), q0], axis=1))
        out = np.empty_like(flat)
        err = np.empty(len(flat))
        solve_seeded(self.kernel_view, flat, seeds, np.zeros(len(flat), dtype=np.int64), float(h), float(tol),
                        IK_MAXIT, IK_MAXSTEP, out, err)
        return self._result(x, flat, out, err, tol, strict)

    def _result(self, x, flat, out, err, tol, strict):
        ok = err <= tol
        if strict:
            if not ok.all():
                i = int(np.argmin(ok))
                raise ArmError(f"arm {self.name!r}: point {_fmt(flat[i])} m not solved to {tol:g} m "
                               f"(residual {err[i]:.3g} m)")
            return out.reshape(x.shape)
        out[~ok] = np.nan
        return out.reshape(x.shape), ok.reshape(x.shape[:-1])

    def dh_chain(self):
        """(rows (3, 4) [d, a, alpha, theta offset], tool (3,)) of the table's three joints in standard DH,
        the tool point in frame 3 (m): what ``fixedpoint_som.certify`` bounds.  Standard-DH chains of
        revolute table joints only (the certificate's assumption); ArmError otherwise.  The base
        transform is left out: a rigid motion changes no derivative's length."""
        if self.held_indices is not None:
            return self.held.dh_chain()
        if self.convention != "standard" or any(self.prismatic):
            raise ArmError(f"arm {self.name!r}: the certified bound needs a standard-DH chain of revolute joints "
                           f"(this arm is {self.convention}, joints {''.join('P' if p else 'R' for p in self.prismatic)})")
        rows = np.array([[j.d, j.a, j.alpha, j.theta] for j in self.table_joints], dtype=np.float64)
        T = np.eye(4)
        for j in self.joints[3:self.tip_frame]:
            before, off, after = _split(j, self.convention)
            T = T @ before @ _motion(j.prismatic, (j.hold or 0.0) + off) @ after
        return rows, (T @ np.array([*self.tool, 1.0]))[:3]

    # -- derived arms (a worn joint, a changed link) ---------------------------------------------------
    def with_joint(self, joint: int, **changes) -> "ArmModel":
        """This arm with fields of joint ``joint`` (1-based) replaced, e.g. ``with_joint(2, a=0.44)``.

        The result is the plain chain (:meth:`as_chain`, no closed form) and records the change in ``source``.
        """
        i = self._index(joint)
        js = list(self.joints)
        js[i] = dataclasses.replace(js[i], **changes)
        what = ", ".join(f"{k} = {v:.9g}" if isinstance(v, float) else f"{k} = {v}" for k, v in changes.items())
        return dataclasses.replace(self.as_chain(), name=f"{self.name} (joint {joint}: {what})", joints=tuple(js),
                                   source=f"{self.source}; joint {joint} changed: {what}")

    def with_offset(self, joint: int, delta: float) -> "ArmModel":
        """Joint ``joint``'s zero moved by ``delta`` (rad, or m for a prismatic joint): the arm's true
        coordinate is q + delta where the controller commands q (a worn or re-mounted joint)."""
        j = self.joints[self._index(joint)]
        if j.prismatic:
            return self.with_joint(joint, d=j.d + float(delta))
        return self.with_joint(joint, theta=j.theta + float(delta))

    def with_link_scale(self, joint: int, factor: float) -> "ArmModel":
        """The link lengths of joint ``joint`` (a and, for a revolute joint, d; URDF: the origin's
        translation) multiplied by ``factor`` (1.01 = 1 % longer)."""
        f = float(factor)
        j = self.joints[self._index(joint)]
        if j.origin is not None:
            o = np.array(j.origin)
            o[:3, 3] *= f
            return self.with_joint(joint, origin=tuple(tuple(r) for r in o))
        if j.prismatic:
            return self.with_joint(joint, a=j.a * f)
        return self.with_joint(joint, a=j.a * f, d=j.d * f)

    def _index(self, joint: int) -> int:
        if not 1 <= int(joint) <= len(self.joints):
            raise ArmError(f"arm {self.name!r} has joints 1 .. {len(self.joints)}, got {joint}")
        return int(joint) - 1

    # -- record ------------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The complete model (JSON-able): every joint, base, tool, tip frame, units, source."""
        return {"model": "arm", "name": self.name, "convention": self.convention,
                "joints": [j.to_dict() for j in self.joints], "tip_frame": self.tip_frame,
                "tool": list(self.tool), "base": [list(r) for r in self.base], "units": list(self.units),
                "posture": None if self.posture is None else list(self.posture),
                "cube": None if self.cube is None else [list(self.cube[0]), self.cube[1]],
                "source": self.source, "closed_form": self.closed_form,
                **({} if self.table_indices is None else {"table_joints": list(self.table_indices)}),
                **({} if self.held_indices is None else {"held_joints": list(self.held_indices)})}

    @classmethod
    def from_dict(cls, d: dict) -> "ArmModel":
        try:
            if d.get("model") != "arm":
                raise ArmError(f"not an arm record (model {d.get('model')!r})")
            cube = d.get("cube")
            form = d.get("closed_form")
            if form is not None and form not in CLOSED_FORMS:
                raise ArmError(f"arm record: unknown closed form {form!r}; known: {', '.join(CLOSED_FORMS)}")
            cls = ArmModel if form is None else CLOSED_FORMS[form]
            return cls(name=str(d["name"]), joints=tuple(Joint.from_dict(j) for j in d["joints"]),
                       convention=str(d["convention"]), tip_frame=int(d["tip_frame"]), tool=tuple(d["tool"]),
                       base=tuple(tuple(r) for r in d["base"]), units=tuple(d["units"]),
                       posture=None if d.get("posture") is None else tuple(d["posture"]),
                       cube=None if cube is None else (tuple(cube[0]), float(cube[1])),
                       source=str(d.get("source", "")),
                       table_indices=None if d.get("table_joints") is None else tuple(d["table_joints"]),
                       held_indices=None if d.get("held_joints") is None else tuple(d["held_joints"]))
        except ArmError:
            raise
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ArmError(f"invalid arm record ({type(exc).__name__}: {exc})") from None

    def summary(self) -> dict:
        """One row for ``fpsom arms``."""
        kinds = "".join("P" if p else "R" for p in self.prismatic)
        return {"name": self.name, "joints": kinds, "convention": self.convention, "tip_frame": self.tip_frame,
                "closed_form": self.closed_form or "numerical",
                "posture": ",".join(f"{v:.4g}" for v in self.posture) if self.posture else "",
                "cube": (",".join(f"{v:g}" for v in self.cube[0]) + f" edge {self.cube[1]:g}") if self.cube else "",
                "source": self.source}


LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254}
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
