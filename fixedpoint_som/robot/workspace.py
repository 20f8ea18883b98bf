"""The Cartesian workspace: an axis-aligned cube, validated when it is created.

A cube (centre c, edge E, arm configuration) is accepted only if every point
of it satisfies, for the wrist centre p:

``shoulder``
    distance from the shoulder singularity: the reach in the arm plane
    |r| = sqrt(x^2 + y^2 - d3^2) >= ``shoulder_margin`` (default 0.10 m).
    (|r| = 0 is the singular cylinder of radius d3 around the base axis.)
``stretched``
    distance from the elbow singularity of the stretched arm: the
    shoulder-wrist distance in the arm plane sqrt(D) <= a2 + L - ``elbow_margin``
    (default 0.05 m), with D = |p - S|^2 - d3^2, S the shoulder, L = |(a3, d4)|.
``folded``
    the same for the folded arm: sqrt(D) >= |a2 - L| + ``elbow_margin``.
``limits``
    the closed-form joint angles of the chosen configuration lie inside the
    joint limits shrunk by ``limit_margin`` (default 1 deg).

The first three are exact: |r| and D are convex in p, so their extremes over
the cube are found in closed form (corners, or the nearest point of the cube).
The joint limits are checked on a regular grid of ``check_grid``^3 points
(corners and faces included) plus the points where D and |r| are extreme;
the limit margin covers the change of angle between grid points.

These four are the PUMA 560's closed-form path (an arm with named configurations and no
``posture``): the first three are the arm's own :meth:`~fixedpoint_som.robot.ArmModel.cube_checks`
(:class:`fixedpoint_som.robot.Puma560`), the limits are checked on its
:meth:`~fixedpoint_som.robot.ArmModel.ikine_a`.

Any other arm (or the PUMA with a ``posture``) takes the generic path; on the
``check_grid``^3 grid, solved by continuation (:func:`solve_cube`):

``reach``
    every grid point is solved to 1e-10 m on one continuous branch: the one of the
    seed ``posture`` (default the arm's), continued along the straight line from
    FK(posture) to the cube centre and from there node to node across the grid;
``singularity``
    the condition number kappa = sigma_max / sigma_min of the position Jacobian
    is at most ``kappa_max`` (default 10) at every grid point; the smallest
    singular value sigma_min (m/rad) is reported beside it;
``limits``
    the joint values lie inside the limits shrunk by ``limit_margin`` (revolute,
    rad) or ``prismatic_margin`` (m); a revolute branch is shifted by whole turns
    into the limits where that fits.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.robot import _kernels as KK
from fixedpoint_som.robot.arm import IK_MAXIT, IK_MAXSTEP, IK_TOL, STEP_H, ArmError, ArmModel, Check, solve_seeded
from fixedpoint_som.robot.models import PUMA560

DEFAULT_CENTRE = (0.0, -0.55, 0.65)
DEFAULT_EDGE = 0.35
DEFAULT_CONFIG = "right-up"
DEFAULT_KAPPA = 10.0
MAX_EXTENT = 1000.0   # m: a cube centre or edge beyond this is no robot's workspace (and its squares overflow)


class WorkspaceError(ValueError):
    """A cube that violates a reachability, singularity or joint-limit constraint."""


def _grid(origin, edge, g):
    t = np.linspace(0.0, 1.0, g)
    a, b, c = np.meshgrid(t, t, t, indexing="ij")
    return origin + edge * np.stack([a.ravel(), b.ravel(), c.ravel()], axis=1)


@functools.lru_cache(maxsize=16)
def lattice_order(shape, root) -> tuple[np.ndarray, np.ndarray]:
    """(order, parent) of a continuation across a regular lattice (C order, index (i, j, k) -> i n2 n3 + j n3 + k).

    Every node's parent is its neighbour one step nearer the ``root`` node along the axis of
    the largest offset (the first such axis on ties); ``order`` sorts by Manhattan distance
    to the root, so a parent is always solved before its children.  The root's parent is -1.
    """
    shape = tuple(int(v) for v in shape)
    idx = np.indices(shape).reshape(3, -1).T
    d = idx - np.asarray(root, dtype=np.int64)
    a = np.argmax(np.abs(d), axis=1)
    rows = np.arange(len(idx))
    step = np.zeros_like(idx)
    step[rows, a] = np.sign(d[rows, a])
    pidx = idx - step
    parent = np.ravel_multi_index(pidx.T, shape).astype(np.int64)
    parent[np.all(d == 0, axis=1)] = -1
    order = np.argsort(np.abs(d).sum(axis=1), kind="stable").astype(np.int64)
    order.setflags(write=False)
    parent.setflags(write=False)
    return order, parent


class CubeSolution(NamedTuple):
    """The branch of a generic arm over the check grid (see :meth:`Workspace.solution`)."""

    points: np.ndarray      # (g^3, 3) m, C order
    q: np.ndarray           # (g^3, 3) joint values, shifted by whole turns into the limits (NaN where unsolved)
    raw: np.ndarray         # (g^3, 3) the continuation's values before the shift (seeds for later solves)
    err: np.ndarray         # (g^3,) residual m (inf where unvisited)
    failed: int             # first grid index not solved, -1 when all are; -2 when the centre is not
    centre_q: np.ndarray    # (3,) joint values at the cube centre (unshifted)
    turns: np.ndarray       # (3,) the shift, rad (0 for prismatic joints)


def _shift_turns(q: np.ndarray, lim: np.ndarray, prismatic) -> np.ndarray:
    """Per revolute joint the multiple of 2 pi that moves the branch's range [min, max] inside the limits
    (the one nearest zero); 0 where none does or the joint is prismatic."""
    out = np.zeros(3)
    for j in range(3):
        if prismatic[j]:
            continue
        lo, hi = float(q[:, j].min()), float(q[:, j].max())
        if lim[j, 0] <= lo and hi <= lim[j, 1]:
            continue
        k0 = math.ceil((lim[j, 0] - lo) / (2 * math.pi))
        k1 = math.floor((lim[j, 1] - hi) / (2 * math.pi))
        if k0 <= k1:
            out[j] = 2 * math.pi * min(range(k0, k1 + 1), key=abs)
    return out


@dataclass(frozen=True)
class Workspace:
    """An axis-aligned cubic workspace of the table's point (the wrist centre, metres).

    ``arm`` is any :class:`ArmModel` (default the PUMA 560).  An arm with a closed form
    (named ``configs``: the PUMA's four) without a ``posture`` uses it and a named configuration (``config``);
    every other arm names its branch by ``posture`` (q1, q2, q3 in rad or m; default
    the arm's own) and is checked by continuation, see the module docstring.

    Raises :class:`WorkspaceError` on creation if the cube fails a constraint;
    the message names the constraint, where it fails, and the largest edge
    that passes at the same centre.
    """

    centre: tuple = DEFAULT_CENTRE
    edge: float = DEFAULT_EDGE
    config: str | None = None
    arm: ArmModel = field(default=PUMA560, repr=False)
    shoulder_margin: float = 0.10
    elbow_margin: float = 0.05
    limit_margin: float = math.radians(1.0)
    check_grid: int = 41
    posture: tuple | None = None
    kappa_max: float = DEFAULT_KAPPA
    prismatic_margin: float = 0.005

    def __post_init__(self):
        c = tuple(float(v) for v in self.centre)
        if len(c) != 3 or not all(math.isfinite(v) and abs(v) <= MAX_EXTENT for v in c):
            raise WorkspaceError(f"cube centre must be three finite numbers within {MAX_EXTENT:g} m, "
                                 f"got {self.centre!r}")
        object.__setattr__(self, "centre", c)
        e = float(self.edge)
        if not (math.isfinite(e) and 0 < e <= MAX_EXTENT):
            raise WorkspaceError(f"cube edge must be a positive length in metres up to {MAX_EXTENT:g}, "
                                 f"got {self.edge!r}")
        object.__setattr__(self, "edge", e)
        self._normalise()
        for name in ("shoulder_margin", "elbow_margin", "limit_margin", "prismatic_margin"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise WorkspaceError(f"{name} must be a non-negative number, got {v!r}")
        k = float(self.kappa_max)
        if not (math.isfinite(k) and k > 1):
            raise WorkspaceError(f"kappa_max (the largest Jacobian condition number) must exceed 1, got {k!r}")
        failed = [ch for ch in self.checks() if not ch.ok]
        if failed:
            ch = failed[0]
            best = largest_edge(self.centre, self.config, self.arm, self._margins_kw())
            hint = (f"; the largest cube that passes at this centre has edge {best:.3f} m"
                    if best > 0 else "; no cube passes at this centre")
            raise WorkspaceError(f"cube (centre {_fmt(self.centre)} m, edge {self.edge:.4g} m, "
                                 f"{self.branch}) refused: {ch.text}{hint}")

    def _normalise(self):
        """Check arm, config and posture; the PUMA's fast path gets its config, any other arm its posture."""
        if self.arm is None:            # a cube without an arm (a table learned from a log alone)
            if self.config is not None or self.posture is not None:
                raise WorkspaceError("a cube without an arm has no configuration or posture")
            return
        if not isinstance(self.arm, ArmModel):
            raise WorkspaceError(f"arm must be an ArmModel, got {type(self.arm).__name__}")
        if self.posture is None and self.arm.configs:
            cfg = (DEFAULT_CONFIG if DEFAULT_CONFIG in self.arm.configs else self.arm.configs[0]) \
                if self.config is None else self.config
            try:
                cfg = self.arm.check_config(cfg)
            except ArmError as exc:
                raise WorkspaceError(str(exc)) from None
            object.__setattr__(self, "config", cfg)   # one name per configuration
            return
        if self.config is not None:
            raise WorkspaceError(f"arm {self.arm.name!r} has no named configurations (a closed form's, as the "
                                 f"PUMA 560's) here; it names its branch by a posture")
        p = self.posture if self.posture is not None else self.arm.posture
        if p is None:
            raise WorkspaceError(f"arm {self.arm.name!r} states no posture: give the branch's seed posture "
                                 f"q1,q2,q3 (rad, m for a prismatic joint)")
        try:
            p = tuple(float(v) for v in p)
        except (TypeError, ValueError):
            raise WorkspaceError(f"a posture is three joint values, got {p!r}") from None
        if len(p) != 3 or not all(math.isfinite(v) for v in p):
            raise WorkspaceError(f"a posture is three finite joint values, got {p!r}")
        object.__setattr__(self, "posture", p)

    def __getstate__(self):     # pickles carry the fields, not the cached solution
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_cache")}

    def __setstate__(self, state):
        self.__dict__.update(state)

    @classmethod
    def _unchecked(cls, **kw) -> "Workspace":
        """An instance without validation, for searches over many candidate cubes."""
        w = object.__new__(cls)
        defaults = {f: getattr(cls, f) for f in ("centre", "edge", "config", "shoulder_margin", "elbow_margin",
                                                  "limit_margin", "check_grid", "posture", "kappa_max",
                                                  "prismatic_margin")}
        defaults["arm"] = PUMA560
        for k, v in {**defaults, **kw}.items():
            object.__setattr__(w, k, v)
        w._normalise()
        return w

    @classmethod
    def armless(cls, centre=DEFAULT_CENTRE, edge=DEFAULT_EDGE) -> "Workspace":
        """The cube alone, with no arm (``arm`` None): a table learned from a robot's log without an arm
        model.  Nothing is checked but the cube's numbers; what needs kinematics (the arm's, ``ik``, the
        protocol, building a converged table) raises :class:`WorkspaceError` saying so in one line."""
        return cls(centre=centre, edge=edge, arm=None)

    def require_arm(self, what: str = "this") -> ArmModel:
        """The arm; a cube without one raises :class:`WorkspaceError` saying that ``what`` needs it."""
        if self.arm is None:
            raise WorkspaceError(f"{what} needs an arm model, and the cube has none (a table learned from a log "
                                 f"without --arm); learn with --arm ARM, or use evaluate --samples HELDOUT.csv")
        return self.arm

    @classmethod
    def for_arm(cls, arm: ArmModel, centre=None, edge=None, **kw) -> "Workspace":
        """The workspace of ``arm`` at ``centre``/``edge``, each defaulting to the arm's stated cube."""
        if (centre is None or edge is None) and arm.cube is None:
            raise WorkspaceError(f"arm {arm.name!r} states no default cube: give its centre and edge "
                                 f"(`fpsom workspace --arm ... --largest` finds the largest)")
        c = arm.cube[0] if centre is None else centre
        e = arm.cube[1] if edge is None else edge
        return cls(centre=tuple(c), edge=e, arm=arm, **kw)

    # -- the arm -------------------------------------------------------------
    @property
    def fast(self) -> bool:
        """True on a closed-form path: a named configuration of the arm's :meth:`~ArmModel.ikine_a`, with the
        arm's exact cube constraints (the PUMA 560's shoulder/elbow checks); False on the generic path."""
        return self.config is not None

    def robot_record(self) -> dict:
        """The record of the arm on this cube's path (a table file's ``robot``): the closed form's
        (:meth:`ArmModel.closed_form_record`) on a named configuration, the whole arm otherwise."""
        self.require_arm("the arm's record")
        return self.arm.closed_form_record() if self.fast else self.arm.to_dict()

    @property
    def branch(self) -> str:
        """The solution branch in words: the PUMA's configuration name, or the seed posture."""
        if self.arm is None:
            return "no arm"
        if self.fast:
            return self.config
        return "posture " + ",".join(f"{v:.4g}" for v in self.posture)

    def ik(self, p) -> np.ndarray:
        """Joint values (rad or m) of points ``p`` (..., 3) m of the cube, on this workspace's branch.

        The PUMA's closed form on the fast path; otherwise a continuation from the nearest
        solved node of the check grid (:meth:`solution`), shifted by the branch's whole turns.
        A point not solved to 1e-10 m raises :class:`WorkspaceError`.
        """
        self.require_arm("the inverse kinematics")
        x = np.asarray(p, dtype=np.float64)
        if self.fast:
            return self.arm.ikine_a(x, self.config)
        sol = self.solved()
        flat = kernel_input(x.reshape(-1, 3), np.float64)
        g = int(self.check_grid)
        k = np.clip(np.rint((flat - self.origin) / self.edge * (g - 1)), 0, g - 1).astype(np.int64)
        src = np.ascontiguousarray((k[:, 0] * g + k[:, 1]) * g + k[:, 2])
        seeds = np.ascontiguousarray(np.concatenate([sol.points, sol.raw], axis=1))
        out = np.empty_like(flat)
        err = np.empty(len(flat))
        solve_seeded(self.arm.kernel_view, flat, seeds, src, STEP_H, IK_TOL, IK_MAXIT, IK_MAXSTEP, out, err)
        bad = ~(err <= IK_TOL)
        if bad.any():
            i = int(np.argmax(bad))
            raise WorkspaceError(f"point {_fmt(flat[i])} m is not solved to {IK_TOL:g} m on the branch "
                                 f"({self.branch}; residual {err[i]:.3g} m)")
        return (out + sol.turns).reshape(x.shape)

    def with_table_joints(self, joints, held=None) -> "Workspace":
        """This cube for a table answering the arm's joints ``joints`` (0-based: :meth:`ArmModel.with_table_joints`):
        the same cube and branch, every check the held arm's -- the first three joints, or the three of ``joints``
        that ``held`` names (the cube is then checked again on that held arm, the branch's posture read at its
        joints).  A closed form's named configuration has no k-joint chain: a redundant table takes the generic
        path (a posture)."""
        arm = self.require_arm("a table's joints").with_table_joints(joints, held)
        if arm == self.arm:
            return self
        if self.fast:
            raise WorkspaceError(f"arm {self.arm.name!r} on its closed form's configuration {self.config!r}: a table "
                                 f"of more joints takes the generic path (give a posture)")
        if arm.held_joint_indices == self.arm.held_joint_indices:
            return dataclasses.replace(self, arm=arm)
        posture = tuple(float(v) for v in self.arm.joint_values(np.array(self.posture))[list(arm.held_joint_indices)])
        return dataclasses.replace(self, arm=arm, posture=posture)

    def table_ik(self, p) -> np.ndarray:
        """The exact values (..., k) of the table's k joints at points ``p`` (..., 3) m: :meth:`ik` for a
        three-joint table; NaN for a table of k > 3 joints (``ArmModel.with_table_joints``), whose points each
        have a whole self-motion of postures and no one exact answer (a criterion picks one:
        ``fixedpoint_som.redundancy``)."""
        arm = self.require_arm("the inverse kinematics")
        x = np.asarray(p, dtype=np.float64)
        if arm.k == 3:
            return self.ik(x)
        return np.full(x.shape[:-1] + (arm.k,), np.nan)

    def ik_lattice(self, w, shape) -> np.ndarray:
        """Joint values of the regular lattice ``w`` (N, 3) of ``shape`` (C order): continuation across the
        lattice from the neuron nearest the centre, each neuron seeded from a solved neighbour.

        Every neuron is solved to 1e-10 m or :class:`WorkspaceError` names it; the result is checked
        against :meth:`ik` (seeded from the check grid, another path): the two agree to 1e-9 rad or m
        on one branch, else the build is refused with the neuron.  The PUMA's fast path: closed form.
        """
        self.require_arm("a converged table")
        w = kernel_input(w, np.float64)
        if self.fast:
            return self.arm.ikine_a(w, self.config)
        sol = self.solved()
        shape = tuple(int(v) for v in shape)
        root = tuple((n - 1) // 2 for n in shape)
        order, parent = lattice_order(shape, tuple(root))
        out = np.full_like(w, np.nan)
        err = np.full(len(w), np.inf)
        bad = KK.solve_lattice(self.arm.kernel_view, w, order, parent, kernel_input(self.centre, np.float64),
                               kernel_input(sol.centre_q, np.float64),
                               STEP_H, IK_TOL, IK_MAXIT, IK_MAXSTEP, out, err)
        if bad >= 0:
            ijk = np.unravel_index(bad, shape)
            raise WorkspaceError(f"the numerical inverse fails at neuron {tuple(int(v) for v in ijk)}, point "
                                 f"{_fmt(w[bad])} m (residual {err[bad]:.3g} m, branch {self.branch})")
        q = out + sol.turns
        other = self.ik(w)
        gap = np.abs(q - other).max(axis=1)
        if gap.max() > 1e-9:
            i = int(np.argmax(gap))
            ijk = np.unravel_index(i, shape)
            raise WorkspaceError(f"two continuation paths disagree at neuron {tuple(int(v) for v in ijk)}, point "
                                 f"{_fmt(w[i])} m, by {gap[i]:.3g} (the branch is not unique in this cube)")
        return q

    def inverse_jacobian(self, q) -> np.ndarray:
        """d q / d x (rad/m) of joint values q (..., 3), analytic: the arm's."""
        self.require_arm("the arm's kinematics")
        return self.arm.inverse_jacobian(q)

    # -- geometry -----------------------------------------------------------
    @property
    def origin(self) -> np.ndarray:
        """The cube's minimum corner (m)."""
        return np.array(self.centre) - self.edge / 2.0

    @property
    def upper(self) -> np.ndarray:
        return np.array(self.centre) + self.edge / 2.0

    def contains(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64)
        return np.all((p >= self.origin) & (p <= self.upper), axis=-1)

    def _margins_kw(self):
        if self.fast:
            return dict(shoulder_margin=self.shoulder_margin, elbow_margin=self.elbow_margin,
                        limit_margin=self.limit_margin, check_grid=self.check_grid)
        return dict(limit_margin=self.limit_margin, check_grid=self.check_grid, posture=self.posture,
                    kappa_max=self.kappa_max, prismatic_margin=self.prismatic_margin)

    def to_dict(self) -> dict:
        if self.arm is None:
            return {"centre": list(self.centre), "edge": self.edge, "config": None, "arm": None, "armless": True}
        if self.fast:
            return {"centre": list(self.centre), "edge": self.edge, "config": self.config,
                    "robot": self.robot_record(), **self._margins_kw()}
        kw = self._margins_kw()
        kw["posture"] = list(self.posture)
        return {"centre": list(self.centre), "edge": self.edge, "config": None, "arm": self.arm.to_dict(), **kw}

    @classmethod
    def from_dict(cls, d: dict) -> "Workspace":
        if d.get("armless"):
            return cls.armless(tuple(d["centre"]), d["edge"])
        if d.get("arm") is not None:
            try:
                arm = ArmModel.from_dict(d["arm"])
            except ArmError as exc:
                raise WorkspaceError(str(exc)) from None
            return cls(centre=tuple(d["centre"]), edge=d["edge"], arm=arm, posture=tuple(d["posture"]),
                       limit_margin=d["limit_margin"], check_grid=d["check_grid"], kappa_max=d["kappa_max"],
                       prismatic_margin=d["prismatic_margin"])
        robot = d.get("robot", {})
        if robot and robot.get("model") != PUMA560.closed_form:
            raise WorkspaceError(f"unknown robot model {robot.get('model')!r}")
        arm = PUMA560.with_record(robot) if robot else PUMA560
        return cls(centre=tuple(d["centre"]), edge=d["edge"], config=d["config"], arm=arm,
                   shoulder_margin=d["shoulder_margin"], elbow_margin=d["elbow_margin"],
                   limit_margin=d["limit_margin"], check_grid=d["check_grid"])

    # -- constraints ----------------------------------------------------------
    def _extreme_points(self) -> np.ndarray:
        """Points of the cube where the arm's exact constraints are tightest (:meth:`ArmModel.cube_extremes`)."""
        return self.arm.cube_extremes(self.centre, self.origin, self.upper)

    def checks(self) -> list[Check]:
        """Evaluate every constraint; see the module docstring (a cube without an arm: none)."""
        if self.arm is None:
            return []
        if not self.fast:
            return self._generic_checks()
        out = self.arm.cube_checks(self.centre, self.origin, self.upper,
                                   {"shoulder_margin": self.shoulder_margin, "elbow_margin": self.elbow_margin})
        if all(c.ok for c in out):
            out.append(self._limit_check())
        return out

    def sample(self, g: int | None = None) -> np.ndarray:
        """The check points: a g^3 grid (faces included), on the fast path also the extreme points."""
        g = self.check_grid if g is None else g
        if not self.fast:
            return _grid(self.origin, self.edge, g)
        return np.concatenate([_grid(self.origin, self.edge, g), self._extreme_points()])

    def _limit_check(self) -> Check:
        p = self.sample()
        th, ok = self.arm.ikine_a(p, self.config, strict=False)
        if not ok.all():
            i = int(np.argmin(ok))
            return Check("limits", False, float("nan"), 0.0, tuple(p[i]),
                         f"point {_fmt(p[i])} m is out of reach")
        q = self.arm.qlim_array
        slack = np.minimum(th - (q[:, 0] + self.limit_margin), (q[:, 1] - self.limit_margin) - th)
        i, j = np.unravel_index(int(np.argmin(slack)), slack.shape)
        worst = float(slack[i, j])
        return Check("limits", worst >= 0, worst, 0.0, tuple(p[i]),
                     f"joint limit: at {_fmt(p[i])} m joint {j + 1} = {math.degrees(th[i, j]):.2f} deg, "
                     f"outside its limits {math.degrees(q[j, 0]):.0f} ... {math.degrees(q[j, 1]):.0f} deg "
                     f"shrunk by the margin {math.degrees(self.limit_margin):.2f} deg")

    # -- the generic path --------------------------------------------------------
    def solution(self) -> CubeSolution:
        """The branch over the check grid: the centre solved from the posture (continuation along the
        straight line from FK(posture), else damped Newton from the posture itself), then every grid node
        from a solved neighbour (:func:`lattice_order`).  Cached on the (immutable) workspace."""
        cached = self.__dict__.get("_cache_solution")
        if cached is not None:
            return cached
        arm = self.arm
        g = int(self.check_grid)
        pts = np.ascontiguousarray(_grid(self.origin, self.edge, g))
        c = np.array(self.centre)
        qc, ok = arm.ik_along(self.posture, c, strict=False)
        if not ok:
            qc, ok = arm.ik(c, self.posture, strict=False)
        q = np.full_like(pts, np.nan)
        err = np.full(len(pts), np.inf)
        if not ok:
            sol = CubeSolution(pts, q, q.copy(), err, -2, qc, np.zeros(3))
        else:
            order, parent = lattice_order((g, g, g), ((g - 1) // 2,) * 3)
            failed = KK.solve_lattice(arm.kernel_view, kernel_input(pts, np.float64), order, parent,
                                      kernel_input(c, np.float64), kernel_input(qc, np.float64), STEP_H,
                                      IK_TOL, IK_MAXIT, IK_MAXSTEP, q, err)
            turns = np.zeros(3) if failed >= 0 else _shift_turns(q, arm.qlim_array, arm.prismatic)
            sol = CubeSolution(pts, q + turns, q, err, int(failed), qc, turns)
        for a in sol:
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
        self.__dict__["_cache_solution"] = sol
        return sol

    def solved(self) -> CubeSolution:
        """:meth:`solution`, refused (:class:`WorkspaceError`) unless every check point is solved on the branch."""
        sol = self.solution()
        if sol.failed != -1:
            raise WorkspaceError(f"the cube is not solved on its branch ({self.branch})")
        return sol

    def _margin_vector(self) -> np.ndarray:
        return np.array([self.prismatic_margin if p else self.limit_margin for p in self.arm.prismatic])

    def _generic_checks(self) -> list[Check]:
        sol = self.solution()
        if sol.failed == -2:
            return [Check("reach", False, float("inf"), IK_TOL, tuple(self.centre),
                          f"the cube centre {_fmt(self.centre)} m is not reached from the posture "
                          f"{_fmt(self.posture)} (continuation and damped Newton both fail)")]
        if sol.failed >= 0:
            i = sol.failed
            return [Check("reach", False, float(sol.err[i]), IK_TOL, tuple(sol.points[i]),
                          f"point {_fmt(sol.points[i])} m is out of reach on the branch (continuation from the "
                          f"centre stops with residual {sol.err[i]:.3g} m > {IK_TOL:g} m)")]
        out = [Check("reach", True, float(sol.err.max()), IK_TOL, tuple(sol.points[int(np.argmax(sol.err))]),
                     "every check point solved")]
        kappa, smin = self._conditioning(sol.q)
        i = int(np.argmax(kappa))
        out.append(Check("singularity", bool(kappa[i] <= self.kappa_max), float(kappa[i]), self.kappa_max,
                         tuple(sol.points[i]),
                         f"singularity: at {_fmt(sol.points[i])} m the Jacobian's condition number is "
                         f"{kappa[i]:.4g} (smallest singular value {smin[i]:.4g} m/rad); at most {self.kappa_max:g}"))
        lim = self.arm.qlim_array
        m = self._margin_vector()
        slack = np.minimum(sol.q - (lim[:, 0] + m), (lim[:, 1] - m) - sol.q)
        i, j = np.unravel_index(int(np.argmin(slack)), slack.shape)
        worst = float(slack[i, j])
        out.append(Check("limits", worst >= 0, worst, 0.0, tuple(sol.points[i]),
                         f"joint limit: at {_fmt(sol.points[i])} m joint {j + 1} = {_jv(self.arm, j, sol.q[i, j])}, "
                         f"outside its limits {_jv(self.arm, j, lim[j, 0], 0)} ... {_jv(self.arm, j, lim[j, 1], 0)} "
                         f"shrunk by the margin {_jv(self.arm, j, m[j])}"))
        return out

    def _conditioning(self, q):
        sv = self.arm.singular_values(q)
        with np.errstate(divide="ignore"):
            kappa = np.where(sv[:, 2] > 0, sv[:, 0] / np.where(sv[:, 2] > 0, sv[:, 2], 1.0), np.inf)
        return kappa, sv[:, 2]

    # -- derived ranges used by table formats --------------------------------
    def _sample_joints(self) -> np.ndarray:
        if self.fast:
            return self.arm.ikine_a(self.sample(), self.config)
        return self.solution().q

    def joint_ranges(self) -> np.ndarray:
        """(3, 2) min and max joint value (rad or m) over the check sample of the cube."""
        th = self._sample_joints()
        return np.stack([th.min(axis=0), th.max(axis=0)], axis=1)

    def gain_bounds(self) -> np.ndarray:
        """(3,) max |d theta_i / d x_j| over j and the check sample (rad/m), per joint i."""
        th = self._sample_joints()
        A = self.arm.inverse_jacobian(th)
        return np.abs(A).max(axis=(0, 2))

    def margins(self) -> list[dict]:
        """Rows describing every constraint's value, limit and slack (for ``fpsom workspace``).

        Typed: ``value`` and ``limit`` are numbers, or [low, high] for a joint range (deg, or m for a
        prismatic joint); ``where_m`` is the point (m) where the constraint is tightest, or None.
        """
        if not self.fast:
            return self._generic_margins()
        rows = []
        th = self.arm.ikine_a(self.sample(), self.config)
        for ch in self.checks():
            if ch.name == "limits":
                continue
            slack = ch.value - ch.limit if ch.name != "stretched" else ch.limit - ch.value
            rows.append({"constraint": ch.name, "value": round(ch.value, 6),
                         "limit": round(ch.limit, 6), "slack": round(slack, 6), "unit": "m",
                         "where_m": [round(float(v), 6) for v in ch.where]})
        q = self.arm.qlim_array
        for j in range(3):
            lo, hi = th[:, j].min(), th[:, j].max()
            rows.append({"constraint": f"joint {j + 1} range",
                         "value": [round(math.degrees(lo), 4), round(math.degrees(hi), 4)],
                         "limit": [round(math.degrees(q[j, 0]), 4), round(math.degrees(q[j, 1]), 4)],
                         "slack": round(math.degrees(min(lo - q[j, 0], q[j, 1] - hi)), 3),
                         "unit": "deg", "where_m": None})
        return rows

    def _generic_margins(self) -> list[dict]:
        sol = self.solution()
        ch = {c.name: c for c in self.checks()}

        def where(p):
            return [round(float(v), 6) for v in p]
        rows = [{"constraint": "reach residual", "value": float(f"{ch['reach'].value:.3g}"),
                 "limit": IK_TOL, "slack": float(f"{IK_TOL - ch['reach'].value:.3g}"), "unit": "m",
                 "where_m": where(ch["reach"].where)}]
        if "singularity" in ch:
            kappa, smin = self._conditioning(sol.q)
            k = ch["singularity"]
            rows.append({"constraint": "condition number", "value": round(k.value, 4), "limit": k.limit,
                         "slack": round(k.limit - k.value, 4), "unit": "", "where_m": where(k.where)})
            i = int(np.argmin(smin))
            rows.append({"constraint": "smallest singular value", "value": round(float(smin[i]), 6), "limit": None,
                         "slack": None, "unit": "m/rad", "where_m": where(sol.points[i])})
            lim = self.arm.qlim_array
            for j in range(3):
                lo, hi = sol.q[:, j].min(), sol.q[:, j].max()
                f = 1.0 if self.arm.prismatic[j] else 180.0 / math.pi
                rows.append({"constraint": f"joint {j + 1} range", "value": [round(lo * f, 4), round(hi * f, 4)],
                             "limit": [round(lim[j, 0] * f, 4), round(lim[j, 1] * f, 4)],
                             "slack": round(float(min(lo - lim[j, 0], lim[j, 1] - hi) * f), 3),
                             "unit": "m" if f == 1.0 else "deg", "where_m": None})
        return rows


def _jv(arm, j, v, digits=2) -> str:
    """A joint value in words: degrees for a revolute joint, metres for a prismatic one."""
    if arm.prismatic[j]:
        return f"{v:.{max(digits, 3) + 1}f} m"
    return f"{math.degrees(v):.{digits}f} deg"


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):.4f}" for v in p) + ")"


def cube_passes(centre, edge, config=None, arm=PUMA560, **margins) -> bool:
    """True if the cube passes every constraint (no exception, no hint search)."""
    w = Workspace._unchecked(centre=tuple(float(c) for c in centre), edge=float(edge),
                             config=config, arm=arm, **margins)
    return all(ch.ok for ch in w.checks())


def largest_edge(centre, config=None, arm=PUMA560, margins=None, tol=1e-3, hi=2.0, e_ray=None) -> float:
    """Largest edge (m, to ``tol``) of a cube at ``centre`` that passes; 0 if none does.

    Bisection: the constraints hold pointwise, so a smaller concentric cube
    passes whenever a larger one does.  For a generic arm the bracket comes from
    :func:`ray_edge` (the 26 rays to the corners, edge and face centres; ``e_ray``: its value when
    the caller has it already).
    """
    margins = margins or {}
    generic = not (arm.configs and margins.get("posture") is None)
    lo_e = 0.0
    if generic:
        e_ray = ray_edge(centre, arm, margins, hi) if e_ray is None else e_ray
        if e_ray < tol:
            return 0.0
        if cube_passes(centre, e_ray, config, arm, **margins):
            lo_e, hi = e_ray, min(hi, e_ray + 4 * RAY_STEP)
        else:
            # the grid fails just below the rays' estimate as a rule: bracket downward in doubling steps
            hi, step = e_ray, 4 * RAY_STEP
            while hi - step > tol:
                if cube_passes(centre, hi - step, config, arm, **margins):
                    lo_e = hi - step
                    break
                hi, step = hi - step, 2 * step
    if lo_e == 0.0:
        if not cube_passes(centre, tol, config, arm, **margins):
            return 0.0
        lo_e = tol
    hi_e = hi
    while hi_e - lo_e > tol:
        mid = 0.5 * (lo_e + hi_e)
        if cube_passes(centre, mid, config, arm, **margins):
            lo_e = mid
        else:
            hi_e = mid
    return math.floor(lo_e / tol) * tol


RAY_STEP = 0.005                       # m of the half edge per step along a ray
_RAYS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)],
                 dtype=np.float64)


def ray_edge(centre, arm: ArmModel, margins=None, hi=2.0) -> float:
    """An estimate (m) of the largest passing edge at ``centre`` for a generic arm: twice the largest half
    edge t for which the 26 rays c + t' s (s in {-1, 0, 1}^3, t' <= t) stay solved on the branch, inside the
    shrunk limits and below the condition-number bound; 0 if the centre fails.  Cheap (no grid); an upper
    bound up to the step ``RAY_STEP``, since interior grid points are not looked at."""
    ws = Workspace._unchecked(centre=tuple(float(v) for v in centre), edge=1e-3, arm=arm, **(margins or {}))
    c = np.array(ws.centre)
    qc, ok = arm.ik_along(ws.posture, c, strict=False)
    if not ok:
        qc, ok = arm.ik(c, ws.posture, strict=False)
    if not ok:
        return 0.0
    lim = arm.qlim_array
    m = ws._margin_vector()
    lo, up = lim[:, 0] + m, lim[:, 1] - m
    shift = _shift_turns(qc.reshape(1, 3), np.stack([lo, up], axis=1), arm.prismatic)
    t = KK.ray_reach(arm.kernel_view, c, np.ascontiguousarray(qc), shift, _RAYS, hi / 2.0, RAY_STEP, lo, up,
                     float(ws.kappa_max), IK_TOL, IK_MAXIT, IK_MAXSTEP)
    return 2.0 * float(t)


def _margins_key(margins) -> tuple:
    return tuple(sorted((k, v) for k, v in (margins or {}).items()))


_LARGEST: dict = {}     # (config, arm, margins, steps) -> (centre, edge) of the grid search: it is deterministic


def largest_cube_steps(steps: int = 9) -> int:
    """Steps of :func:`largest_cube`'s search, for a progress stage: ``steps``^3 centres in each of its
    three passes (coarse grid, two refinements) and the winner's full-grid check."""
    return 3 * int(steps) ** 3 + 1


def largest_cube(config=None, arm=PUMA560, margins=None, steps=9, start=None, cached=True, stage=None):
    """Search centres for the largest passing cube; returns (centre, edge), or (None, 0.0) if none passes.

    Needs the arm's model alone (its reach, limits and seed posture), no stated cube.
    A coarse grid of centres over the reachable box (``steps`` per axis),
    refined twice around the best; on the PUMA's fast path every candidate edge
    comes from :func:`largest_edge` with a 17^3 limit grid; for any other arm a
    candidate centre is first estimated by :func:`ray_edge` and only one that may improve on the best
    so far is bisected (13^3 grid).
    Every arm: a centre whose cube of the best edge so far fails is skipped after that one check.
    The winner is re-checked with the full grid.  The start centres -- ``start`` (one x, y, z in m) if
    given, and the arm's stated cube centre -- are then judged by the same full-grid bisection as the
    winner, so the cube returned is never smaller than the largest one at any of them.  (They do not
    seed the search: a good start would prune the coarse grid towards itself, a local optimum.)
    The grid search's result is kept for the process (it is deterministic), so a second call with the
    same arm and margins costs only the start centres; ``cached=False`` searches again (for timing).
    ``stage`` (``stage(total, label)``, a context manager with ``update(k)``, e.g. ``cli.progress.progress``)
    reports the search's :func:`largest_cube_steps` steps when it runs (not when the result is kept).
    """
    margins = dict(margins or {})
    starts = []
    for c in ([] if start is None else [start]) + ([] if arm.cube is None else [arm.cube[0]]):
        c = tuple(float(v) for v in c)
        if c not in starts:
            starts.append(c)
    key = (config, arm, _margins_key(margins), int(steps))
    if key not in _LARGEST or not cached:
        if stage is None:
            _LARGEST[key] = _search_largest(config, arm, margins, int(steps), lambda k: None)
        else:
            with stage(largest_cube_steps(steps), "searching centres for the largest cube") as bar:
                _LARGEST[key] = _search_largest(config, arm, margins, int(steps), bar.update)
    found_c, found_e = _LARGEST[key]
    for c in starts:            # the full grid may judge a start centre better than the winner
        if c == found_c:
            continue
        e = largest_edge(c, config, arm, margins, tol=1e-3)
        if e > found_e:
            found_c, found_e = c, e
    return found_c, found_e


def _search_largest(config, arm, margins, steps, tick):
    generic = not (arm.configs and margins.get("posture") is None)
    fast = {**margins, "check_grid": 13 if generic else 17}
    best_c, best_e = None, 0.0
    lo, hi = arm.reach_box() if generic else arm.search_box()

    def consider(c):
        nonlocal best_c, best_e
        e_r = ray_edge(c, arm, fast) if generic else None
        if generic and e_r <= best_e:
            return
        # a centre whose cube of the best edge so far fails cannot beat it (the checks are
        # monotone in the edge): one check instead of a bisection
        if best_e > 0 and not cube_passes(c, best_e, config, arm, **fast):
            return
        e = largest_edge(c, config, arm, fast, tol=2e-3, e_ray=e_r)
        if e > best_e:
            best_c, best_e = c, e

    for p in range(3):
        axes = [np.linspace(lo[k], hi[k], steps) for k in range(3)]
        for cx in axes[0]:
            for cy in axes[1]:
                for cz in axes[2]:
                    consider((float(cx), float(cy), float(cz)))
                tick(steps)
        if best_c is None:
            tick((2 - p) * steps ** 3 + 1)      # no refinement, no winner to check: the stage's rest
            return None, 0.0
        span = (hi - lo) / (steps - 1)
        lo, hi = np.array(best_c) - span, np.array(best_c) + span
    e = largest_edge(best_c, config, arm, margins, tol=1e-3, hi=best_e + 0.01)
    tick(1)
    return best_c, e


def search_workspace(arm: ArmModel, centre=None, edge=None, stage=None, **kw) -> tuple["Workspace", str | None]:
    """The cube ``fpsom workspace --largest`` reports on, from the arm's model alone if need be, and a
    one-line note when it is not the cube asked for (None when it is): the given (or the arm's stated)
    cube if it passes; else, at that centre, the largest cube that passes there; else (no centre given
    or stated, or none passes at it) the largest cube anywhere (:func:`largest_cube`).  Raises
    :class:`WorkspaceError` only if no cube passes anywhere."""
    c = centre if centre is not None else (None if arm.cube is None else arm.cube[0])
    e = edge if edge is not None else (None if arm.cube is None else arm.cube[1])
    why = f"arm {arm.name!r} states no cube"
    if c is not None and e is not None:
        try:
            return Workspace(centre=tuple(c), edge=e, arm=arm, **kw), None
        except WorkspaceError as exc:
            why = str(exc).split("; the largest cube that passes")[0].split("; no cube passes")[0]
    probe = Workspace._unchecked(arm=arm, **kw)
    margins = _search_margins(probe)
    if c is not None:
        best = largest_edge(c, probe.config, arm, margins)
        if best > 0:
            return (Workspace(centre=tuple(c), edge=best, arm=arm, **kw),
                    f"{why}; reporting on the largest cube that passes at this centre (edge {best:.3f} m)")
    found, best = largest_cube(probe.config, arm, margins, start=c, stage=stage)
    if found is None:
        raise WorkspaceError(f"no cube passes anywhere for arm {arm.name!r} on this branch with these margins")
    return (Workspace(centre=tuple(found), edge=best, arm=arm, **kw),
            f"{why}{'' if c is None else ' and no cube passes at this centre'}; reporting on the largest cube "
            f"found anywhere (centre {_fmt(found)} m, edge {best:.3f} m)")


def _search_margins(ws: "Workspace") -> dict:
    if ws.fast:
        return dict(shoulder_margin=ws.shoulder_margin, elbow_margin=ws.elbow_margin)
    return ws._margins_kw()


def workspace_report(ws: Workspace, largest: bool = False, stage=None) -> list[dict]:
    """The rows of ``fpsom workspace``: :meth:`Workspace.margins`, the largest passing edge at
    this centre, and (``largest``) the largest passing cube anywhere with its centre (``stage``: the
    search's progress, :func:`largest_cube`)."""
    margins = _search_margins(ws)
    rows = ws.margins()
    rows.append({"constraint": "largest edge at this centre", "value": largest_edge(ws.centre, ws.config, ws.arm,
                                                                                      margins),
                 "limit": None, "slack": None, "unit": "m", "where_m": None})
    if largest:
        c, e = largest_cube(ws.config, ws.arm, margins, start=ws.centre, stage=stage)
        rows.append({"constraint": "largest cube anywhere", "value": e, "limit": None, "slack": None,
                     "unit": "m", "where_m": None if c is None else [round(float(v), 6) for v in np.asarray(c)]})
    return rows
