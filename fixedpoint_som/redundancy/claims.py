"""The paper's movement restrictions measured on a redundant arm: a table whose postures a criterion chose,
against the three-joint table that holds the extra joint fixed (``benchmarks/redundancy_claims.py``,
``fpsom reproduce``, docs/redundancy.md).

A :class:`Case` is an arm with more joints than its point needs (k = 4, or the Panda's six to its hand's tool
centre point), the three-joint arm that holds the others (:func:`fixedpoint_som.redundancy.held_arm`), the cube, the branch seed, the expected joint,
the link masses, the link capsules' radii and a box obstacle.  Over the n^3 lattice of the cube:

* the **held** table: today's converged table of the held arm (Theta_c = its inverse, A_c = J^-1), read
  as k-joint postures with the held joint at its value;
* a **resolved** table: Theta_c (k joints) minimises the criterion on each neuron's self-motion
  (:func:`fixedpoint_som.redundancy.resolve_lattice`, continuation) 3 degrees inside the joint limits,
  A_c (k x 3) the k-joint table's ``pinv`` gain J^+ (so that J A_c = I, as the held table's J^-1;
  :func:`fixedpoint_som.redundancy.table.gain_matrices`); the expected-angle claim prints its
  ``derivative`` gain (d q*/d x) beside it.

Both answer a target x by (4.1) Theta_c + A_c (x - w_c) at its nearest neuron: in float64, or (``bits``)
both stored at the same n and bits and answered by the integer lookup (the k-joint table as a FloatTable
of the arm's k table joints, :func:`fixedpoint_som.table.quantise_table`).  Every number comes from M
uniform random targets of the cube (seeded) and the answer's FK: the Cartesian error |FK(Theta(x)) - x|
(e_max, e_mean), and each criterion's statistic.

Obstacles: a neuron whose answers (4.1) may still let a link capsule meet the box somewhere in its cell
(decided over every position of the cell: the table builder's rule,
:func:`fixedpoint_som.redundancy.blocked_neurons`) is **blocked**; a target whose nearest neuron is blocked
is refused (reported, counted, never answered): stored in fixed point, the table carries the flag and the
lookup's own STATUS_BLOCKED refuses it.
Every answered target's posture is checked against the box: the count of answered targets whose links
meet it is printed (it must be 0).  For an obstacle inside the cube (``post``), :func:`free_posture`
searches the refused targets' self-motion for a clear posture: the fraction of the cube that cannot be
reached without meeting the box is estimated from above.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from fixedpoint_som.robot import Workspace, builtin, load_arm
from fixedpoint_som.lookup import STATUS_BLOCKED, lookup, winners
from fixedpoint_som.table import FloatTable, build_converged, build_table, lattice_centres, quantise_table

from .chain import KChain
from .criteria import Box, Masses, criterion, min_clearance
from .selfmotion import resolve_lattice, resolve_points
from .blocked import blocked_neurons
from .table import gain_matrices, keep_cells_within_limits, obstacle_dict, quantise_resolved

PANDA4_FILE = __file__.rsplit("/", 2)[0] + "/robot/arms/panda4.dh"
"""The shipped DH file of the Franka Panda's first four joints to its wrist centre."""
PANDA6_FILE = __file__.rsplit("/", 2)[0] + "/robot/arms/panda6.dh"
"""The shipped DH file of the Franka Panda's first six joints to its hand's tool centre point (joint 7 does not
move it): a three-dimensional self-motion."""


@dataclass
class Case:
    """One redundant arm and everything its claims need (module docstring)."""

    name: str
    chain: KChain                  # the k joints that move the point
    held: object                   # the three-joint ArmModel holding joints ``held_joints`` at ``held_values``
    held_joints: tuple             # 0-based indices into the chain's joints (k - 3 of them)
    held_values: tuple
    centre: tuple
    edge: float
    seed: tuple                    # the resolved tables' branch: a k-joint posture near the cube
    expected_joint: int
    expected_value: float
    masses: Masses
    mass_note: str
    radii: tuple                   # link capsule radii (m), one per chain link
    box: Box
    influence: float = 0.03        # the clearance criterion's d0 (m)
    post: Box | None = None        # an obstacle inside the cube: some targets cannot be reached without meeting it
    notes: list = field(default_factory=list)

    @functools.cached_property
    def workspace(self) -> Workspace:
        """The held arm's workspace on the case's cube (built once: its checks run over a grid of the cube)."""
        return Workspace.for_arm(self.held, centre=self.centre, edge=self.edge)

    @functools.cached_property
    def stored_workspace(self) -> Workspace:
        """The workspace a k-joint table of the case is stored on (:func:`k_workspace`), built once."""
        k = self.chain.k
        arm = self.chain.arm.with_table_joints(tuple(range(k)), held=self.answered)
        return Workspace.for_arm(arm, centre=self.centre, edge=self.edge, posture=self.workspace.posture)

    @property
    def answered(self) -> tuple:
        """The three chain joints the held arm answers (0-based)."""
        return tuple(c for c in range(self.chain.k) if c not in self.held_joints)

    def held_posture(self, q3) -> np.ndarray:
        """k-joint postures (N, k) of the held arm's three joint values (N, 3)."""
        q3 = np.atleast_2d(q3)
        out = np.empty((len(q3), self.chain.k))
        out[:, list(self.answered)] = q3
        out[:, list(self.held_joints)] = self.held_values
        return out

    def held_text(self) -> str:
        """What the held table holds, in words."""
        return ", ".join(f"joint {j + 1} ({self.chain.names[j]}) held at {v:g} rad"
                         for j, v in zip(self.held_joints, self.held_values))


def _frame_points_mdh(rows, q):
    """Origins of the modified-DH frames 1..len(rows) (base frame) for joint values q: rows (a, alpha, d)."""
    T = np.eye(4)
    out = []
    for (a, alpha, d), qi in zip(rows, q):
        ca, sa, cq, sq = math.cos(alpha), math.sin(alpha), math.cos(qi), math.sin(qi)
        Ti = np.array([[cq, -sq, 0, a], [sq * ca, cq * ca, -sa, -sa * d], [sq * sa, cq * sa, ca, ca * d], [0, 0, 0, 1.0]])
        T = T @ Ti
        out.append(T[:3, 3].copy())
    return np.array(out)


# the toolbox's Panda (roboticstoolbox.models.DH.Panda, 1.5.0): a, alpha, d of rows 1-7 and each link's mass m
PANDA_MDH = ((0.0, 0.0, 0.333), (0.0, -math.pi / 2, 0.0), (0.0, math.pi / 2, 0.316), (0.0825, math.pi / 2, 0.0),
             (-0.0825, -math.pi / 2, 0.384), (0.0, math.pi / 2, 0.0), (0.088, math.pi / 2, 0.107))
PANDA_MASS = (4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522)


def panda_masses(chain) -> Masses:
    """The toolbox Panda's seven link masses, each at its link frame's origin (the model states no centre of
    mass: r = 0), fixed in the body that carries it: link i in body i - 1 up to the chain's last body (k - 1), the
    links beyond it there with their joints at 0 (points from the DH rows at q = 0, moved into that body's frame):
    k = 4, links 5-7 in body 3; k = 6, link 7 in body 5."""
    k = chain.k
    pts_base = _frame_points_mdh(PANDA_MDH, np.zeros(7))
    _, _, _, T = chain.kinematics(np.zeros((1, k)))
    body = tuple(min(i, k - 1) for i in range(7))
    pts = []
    for i, b in enumerate(body):
        Tb = T[0, b]
        pts.append(tuple(np.linalg.solve(Tb, np.array([*pts_base[i], 1.0]))[:3]))
    return Masses(PANDA_MASS, body, tuple(pts), (0.5,) * 7)


def px150_masses(chain, urdf_path) -> Masses:
    """The px150's link masses and centres of mass from its URDF (``<inertial>``, tests/redundancy/px150.urdf),
    each moved into the chain body that carries it (the URDF and the built-in agree at q = 0: the links are
    placed at q = 0 in the base frame, then expressed in the body's frame)."""
    import xml.etree.ElementTree as ET
    root = ET.parse(urdf_path).getroot()
    joints = {j.find("child").get("link"): j for j in root.iter("joint")}

    def xyz(el):
        o = el.find("origin")
        return np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
    moving = {name: s for s, name in enumerate(chain.names)}
    _, _, _, T = chain.kinematics(np.zeros((1, chain.k)))
    m, b, pts = [], [], []
    for link in root.iter("link"):
        inert = link.find("inertial")
        if inert is None:
            continue
        # the link's origin at q = 0 (every URDF origin of this arm has rpy = 0) and the chain body carrying it
        p, name, body = np.zeros(3), link.get("name"), None
        while name in joints:
            j = joints[name]
            p = p + xyz(j)
            if body is None and j.get("name") in moving:
                body = moving[j.get("name")]
            name = j.find("parent").get("link")
        if body is None:                      # fixed to the base: its energy never changes
            continue
        c = p + xyz(inert)
        m.append(float(inert.find("mass").get("value")))
        b.append(body)
        pts.append(tuple(np.linalg.solve(T[0, body], np.array([*c, 1.0]))[:3]))
    return Masses(tuple(m), tuple(b), tuple(pts), (0.5,) * len(m))


def px150_case(urdf_path) -> Case:
    arm = builtin("px150")
    chain = KChain(arm)
    seed = np.array([0.0, 0.0, 0.0, math.radians(-45)])
    seed[:3] = Workspace.for_arm(arm).ik(np.array([arm.cube[0]]))[0]
    seed[3] = math.radians(-45)
    return Case("px150", chain, arm, (3,), (0.0,), arm.cube[0], arm.cube[1], tuple(seed), 1, 0.0,
                px150_masses(chain, urdf_path), "link masses and centres of mass from Interbotix's URDF "
                "(tests/redundancy/px150.urdf; fingers and gripper prop left out)",
                (0.02, 0.02, 0.02, 0.02), Box((-0.09, 0.0, 0.27), (0.05, 0.10, 0.03)),
                post=Box((0.28, 0.03, 0.12), (0.015, 0.015, 0.05)))


PANDA4_HELD = (0, 1, 3)
"""The joints the Panda's held arm answers (0-based): joints 1, 2 and 4, joint 3 held at 0 (its axes 1-3 meet)."""


def panda4_case() -> Case:
    arm = load_arm(PANDA4_FILE)
    chain = KChain(arm)
    held = arm.with_table_joints((0, 1, 2, 3), held=PANDA4_HELD).held    # robot.held_arm: joint 3 at 0
    centre, edge = (0.45, 0.0, 0.45), 0.3
    ws = Workspace.for_arm(held, centre=centre, edge=edge)
    q3 = ws.ik(np.array([centre]))[0]
    seed = (q3[0], q3[1], 0.0, q3[2])
    return Case("panda4", chain, held, (2,), (0.0,), centre, edge, seed, 0, 0.0, panda_masses(chain),
                "the Robotics Toolbox Panda's link masses at its link frames' origins (the model states no "
                "centre of mass); links 5-7 with joints 5-7 at 0", (0.06, 0.06, 0.06, 0.06),
                Box((0.10, 0.0, 0.70), (0.10, 0.10, 0.04)))


def panda6_case() -> Case:
    """The Panda's first six joints to the Franka Hand's tool centre point (a three-dimensional self-motion): the
    held arm answers joints 1, 2 and 4 as the four-joint case's does, joint 3 held at 0, joint 5 at 0 and joint 6
    at the toolbox's qr value 2 rad (the file's ``hold``); the four-joint case's cube, expected joint, link radii
    and box; only its expected-angle, limits and energy claims are measured (the free-posture search of an
    obstacle inside the cube steps one held joint)."""
    arm = load_arm(PANDA6_FILE)
    chain = KChain(arm)
    hj = (2, 4, 5)
    held_arm = arm.with_table_joints(tuple(range(6)), held=tuple(c for c in range(6) if c not in hj)).held
    hv = tuple(float(arm.joints[j].hold or 0.0) for j in hj)
    centre, edge = (0.45, 0.0, 0.45), 0.3
    ws = Workspace.for_arm(held_arm, centre=centre, edge=edge)
    q3 = ws.ik(np.array([centre]))[0]
    seed = np.empty(6)
    seed[[0, 1, 3]] = q3
    seed[list(hj)] = hv
    return Case("panda6", chain, held_arm, hj, hv, centre, edge, tuple(float(v) for v in seed), 0, 0.0, panda_masses(chain),
                "the Robotics Toolbox Panda's link masses at its link frames' origins (the model states no "
                "centre of mass); link 7 with joint 7 at 0", (0.06,) * 6,
                Box((0.10, 0.0, 0.70), (0.10, 0.10, 0.04)))


# -- the tables -----------------------------------------------------------------------------------------

@dataclass
class KTable:
    """A float k-joint table on the cube's regular lattice: w (N, 3) m, theta (N, k), A (N, k, 3)."""

    origin: np.ndarray
    edge: float
    shape: tuple
    w: np.ndarray
    theta: np.ndarray
    A: np.ndarray
    blocked: np.ndarray | None = None     # per neuron: :func:`fixedpoint_som.redundancy.blocked_neurons` (float64)
    fixed: object = None           # the same table stored in fixed point (a FixedTable, its ``blocked`` flag), or None
    held: tuple | None = None      # (joint indices, values): a three-joint table read as k-joint postures

    def winners(self, x) -> np.ndarray:
        """The nearest neuron of each x (M, 3) (regular lattice: the cell holding it; the faces clamp)."""
        h = self.edge / np.array(self.shape)
        ijk = np.clip(np.floor((x - self.origin) / h).astype(np.int64), 0, np.array(self.shape) - 1)
        return (ijk[:, 0] * self.shape[1] + ijk[:, 1]) * self.shape[2] + ijk[:, 2]

    def answer(self, x, win=None) -> np.ndarray:
        """(4.1) Theta_c + A_c (x - w_c) (M, k) at each target's nearest neuron: in float64, or by the fixed-point
        lookup (``fixed``; the integer winner and (4.1) in integers, decoded; ``win`` unused then)."""
        if self.fixed is not None:
            q, status = lookup(self.fixed, x)
            self.status = status
            if self.held is not None:
                for j, v in sorted(zip(*self.held)):
                    q = np.insert(q, j, v, axis=1)
            return q
        win = self.winners(x) if win is None else win
        return self.theta[win] + np.einsum("mka,ma->mk", self.A[win], x - self.w[win])

    def answer_refused(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(answers (M, k), refused (M,) bool): (4.1) at each target's nearest neuron and whether that neuron is
        blocked -- stored in fixed point, the lookup's own STATUS_BLOCKED (the table's ``blocked`` flag)."""
        if self.fixed is not None:
            q = self.answer(x)
            return q, (self.status & STATUS_BLOCKED) != 0
        win = self.winners(x)
        return self.answer(x, win), (np.zeros(len(x), bool) if self.blocked is None else self.blocked[win])

    def neuron_of(self, x) -> np.ndarray:
        """The winner of each target: the fixed-point lookup's own (2.1) when stored in fixed point."""
        return winners(self.fixed, x) if self.fixed is not None else self.winners(x)


def k_workspace(case) -> Workspace:
    """The workspace a k-joint table of the case is stored on: the arm with its k table joints and the held arm's
    three (``ArmModel.with_table_joints(joints, held=...)``: every joint of the chain but the held one), on the
    case's cube and the held arm's branch (``Case.stored_workspace``)."""
    return case.stored_workspace


def stored(case, tb: KTable, bits) -> KTable:
    """``tb`` stored at ``bits`` = (r_w, r_theta, r_A) (``quantise_table``: the entries' own k-joint formats), its
    blocked neurons (if any) in the table's ``blocked`` flag (:func:`fixedpoint_som.table.blocked_record`)."""
    from fixedpoint_som.table import blocked_record
    ft = FloatTable(k_workspace(case), tuple(tb.shape), tb.w, tb.theta, tb.A)
    meta = None if tb.blocked is None else \
        {"blocked": blocked_record(tb.blocked, [obstacle_dict(case.box)], np.broadcast_to(case.radii, (case.chain.k,)))}
    return KTable(tb.origin, tb.edge, tb.shape, tb.w, tb.theta, tb.A, tb.blocked, quantise_resolved(ft, *bits, meta=meta))


def held_table(case, n, bits=None) -> KTable:
    """Today's converged table of the held arm, as k-joint postures (the held joint at its value)."""
    ft = build_converged(case.workspace, n)
    A = np.zeros((ft.N, case.chain.k, 3))
    A[:, list(case.answered)] = ft.A
    ws = case.workspace
    fixed = None if bits is None else build_table(ws, n, *bits)
    return KTable(np.asarray(ws.origin), ws.edge, ft.shape, np.asarray(ft.w), case.held_posture(ft.theta), A,
                  fixed=fixed, held=(case.held_joints, case.held_values))


LIMIT_MARGIN = math.radians(3.0)
"""The criterion's tables keep their postures this far (rad) inside every joint limit, so that (4.1)'s answers
across a cell stay inside the limits (counted: ``outside_limits``)."""


def inner_chain(chain, margin: float = LIMIT_MARGIN) -> KChain:
    """The chain with every joint's limits shrunk by ``margin`` (rad or m) on both sides."""
    import copy
    c = copy.copy(chain)
    c.limits = chain.limits + np.array([margin, -margin])
    return c


def resolved_table(case, n, crit, gain: str = "pinv", **options):
    """(KTable, Resolution): Theta_c minimising ``crit`` on every neuron's self-motion within the limits shrunk by
    :data:`LIMIT_MARGIN`, A_c the k-joint table's gain ``gain`` (:func:`fixedpoint_som.redundancy.table.gain_matrices`:
    ``pinv`` J^+, or ``derivative`` d q*/d x).  (4.1) is linear over a neuron's cell (a box), so its joint range
    there is Theta_c -+ |A_c| h / 2 exactly; a neuron whose range would leave a joint's limits is solved again
    (from its posture) within limits shrunk by that much more (at most 3 times)."""
    ws = case.workspace
    shape = (n,) * 3
    h = ws.edge / np.array(shape)
    w = lattice_centres(ws, shape)
    c = criterion(crit, case.chain)
    res = resolve_lattice(inner_chain(case.chain), w, shape, case.seed, c, **options)
    q, _, _ = keep_cells_within_limits(case.chain, w, res.q, gain_matrices(case.chain, w, res.q, c, "pinv", float(h[0])),
                                       c, "pinv", h, options, solve_margin=LIMIT_MARGIN)
    res.q = q
    A = gain_matrices(inner_chain(case.chain) if gain == "derivative" else case.chain, w, q, c, gain, float(h[0]),
                      options)
    return KTable(np.asarray(ws.origin), ws.edge, shape, w, q, A), res


def targets(case, M, seed) -> np.ndarray:
    ws = case.workspace
    return np.asarray(ws.origin) + ws.edge * np.random.default_rng(seed).random((M, 3))


def margins_deg(chain, q) -> np.ndarray:
    """Each posture's smallest distance to a joint limit (deg)."""
    lim = chain.limits
    return np.degrees(np.minimum(q - lim[:, 0], lim[:, 1] - q).min(axis=1))


def errors(case, q, x) -> np.ndarray:
    return np.linalg.norm(case.chain.fk(q) - x, axis=1)


def block_cells(case, tb: KTable, margin: float = 0.0) -> np.ndarray:
    """Blocked neurons (N,) bool of the case's box: the table builder's rule,
    :func:`fixedpoint_som.redundancy.blocked_neurons` (a link capsule within ``margin`` m of it for some target of
    the neuron's cell, answered by (4.1); decided over every position of the cell)."""
    return blocked_neurons(case.chain, tb.w, tb.theta, tb.A, (case.box,), case.radii, origin=tb.origin,
                           edge=tb.edge, shape=tb.shape, margin=margin)


def free_posture(case, x, seeds, box, steps: int = 37, iterations: int = 40) -> np.ndarray:
    """Whether a posture within the limits reaches each target x (M, 3) with no link capsule meeting ``box``
    (M,) bool, searched on the self-motion: the held joint set to ``steps`` values across its range, the other
    joints solved by damped Newton from each of ``seeds`` (a list of (M, k) postures: their branches).  A search,
    not a proof: False means none was found on those branches."""
    ch = case.chain
    lim = ch.limits
    if len(case.held_joints) != 1:
        raise ValueError("the free-posture search steps one held joint: a case of k = 4 joints")
    hj = case.held_joints[0]
    act = np.ones(ch.k, bool)
    act[hj] = False
    found = np.zeros(len(x), bool)
    for v in np.linspace(lim[hj, 0], lim[hj, 1], steps):
        for s in seeds:
            todo = np.flatnonzero(~found)
            if not len(todo):
                return found
            q = s[todo].copy()
            q[:, hj] = v
            xt = x[todo]
            for _ in range(iterations):
                p, o, z, _ = ch.kinematics(q)
                J = ch.point_jacobian(p, ch.k - 1, o, z) * act[None, None, :]
                JJt = J @ np.transpose(J, (0, 2, 1)) + 1e-8 * np.eye(3)
                dq = np.einsum("nka,na->nk", np.transpose(J, (0, 2, 1)), np.linalg.solve(JJt, (xt - p)[..., None])[..., 0])
                n = np.abs(dq).max(axis=1, keepdims=True)
                q = np.clip(q + dq * np.minimum(1.0, 0.3 / np.maximum(n, 1e-300)), lim[:, 0], lim[:, 1])
            ok = np.linalg.norm(ch.fk(q) - xt, axis=1) < 1e-6
            ok &= min_clearance(ch, q, (box,), case.radii) >= 0
            found[todo[ok]] = True
    return found


def _stats(e):
    return {"e_max_mm": float(e.max() * 1e3), "e_mean_mm": float(e.mean() * 1e3)}


LIMIT_TOL = 1e-12
"""rad: a joint beyond its limit by no more than this is at it (a saturated answer decodes to the format's end, which
is the limit to float rounding, ~1e-16 rad)."""


def outside_limits(chain, q) -> int:
    """How many postures (N, k) have a joint beyond its limits (by more than :data:`LIMIT_TOL`)."""
    lim = chain.limits
    return int(((q < lim[:, 0] - LIMIT_TOL) | (q > lim[:, 1] + LIMIT_TOL)).any(axis=1).sum())


def limit_excess_deg(chain, q) -> float:
    """How far (deg) the postures (N, k) go beyond a joint's limits at the most (0 when every one is inside)."""
    lim = chain.limits
    if not len(q):
        return 0.0
    over = np.maximum(lim[:, 0] - q, q - lim[:, 1])
    return float(np.degrees(np.where(over > LIMIT_TOL, over, 0.0).max()))


def limiting_joints(chain, q) -> dict:
    """joint name -> how many postures have it nearest its limit."""
    lim = chain.limits
    c = np.bincount(np.argmin(np.minimum(q - lim[:, 0], lim[:, 1] - q), axis=1), minlength=chain.k)
    return {chain.names[i]: int(v) for i, v in enumerate(c) if v}


CLAIMS = ("expected", "limits", "energy", "obstacle", "post")
"""The claims :func:`measure` and :func:`measure_learned` know (``post``: the obstacle inside the cube, if the case has one)."""


def claim_box(case, claim) -> Box:
    """The box of an obstacle claim: the case's ``box`` (``obstacle``) or its box inside the cube (``post``)."""
    return case.post if claim == "post" else case.box


def claim_criterion(case, claim):
    """The criterion object of a claim's tables (the converged and the learned table of the claim use this one):
    ``expected`` the posture criterion with the case's expected joint (the others free), ``limits`` the margin,
    ``energy`` the potential energy of the case's masses, ``obstacle`` / ``post`` the clearance of its box."""
    ch = case.chain
    if claim == "expected":
        exp = [np.nan] * ch.k
        exp[case.expected_joint] = case.expected_value
        return criterion("posture", ch, expected=exp)
    if claim == "limits":
        return criterion("margin", ch)
    if claim == "energy":
        return criterion("energy", ch, masses=case.masses)
    if claim in ("obstacle", "post"):
        return criterion("clearance", ch, obstacles=(claim_box(case, claim),), radii=case.radii,
                         influence=case.influence)
    raise ValueError(f"unknown claim {claim!r}; choose {', '.join(CLAIMS)}")


def deviation_figures(case, q) -> dict:
    """The expected angle's mean and max |q_j - q*_j| (deg) over the answers q (M, k)."""
    d = np.degrees(np.abs(q[:, case.expected_joint] - case.expected_value))
    return {"mean_deg": float(d.mean()), "max_deg": float(d.max())}


def margin_figures(chain, q) -> dict:
    """The smallest and the mean smallest margin to a joint limit (deg) over the answers q, and the limiting joints."""
    m = margins_deg(chain, q)
    return {"min_margin_deg": float(m.min()), "mean_margin_deg": float(m.mean()), "limiting": limiting_joints(chain, q)}


def energy_figures(crit, chain, q) -> dict:
    """The mean and max potential energy (J) of the answers q under the energy criterion ``crit``."""
    u = crit.evaluate(chain, q)[0]
    return {"mean_J": float(u.mean()), "max_J": float(u.max())}


def obstacle_figures(case, box, x, q, refused) -> dict:
    """A table's figures against ``box`` at the targets x: how many it refuses, how many answered targets' links meet
    the box (must be 0) and the smallest clearance of the answered ones, how many refused answers would have met it,
    and the answered targets' errors and joint-limit count."""
    cl = min_clearance(case.chain, q, (box,), case.radii)
    ok = ~refused
    e = errors(case, q[ok], x[ok])
    return {"refused": int(refused.sum()), "refused_fraction": float(refused.mean()),
            "answered_meets": int((cl[ok] < 0).sum()),
            "answered_min_clearance_mm": float(cl[ok].min() * 1e3) if ok.any() else math.nan,
            "refused_would_meet": int((cl[refused] < 0).sum())} \
        | (_stats(e) if len(e) else {}) | {"outside_limits": outside_limits(case.chain, q[ok]),
                                           "outside_limits_max_deg": limit_excess_deg(case.chain, q[ok])}


def claim_figures(case, claim, crit, x, q, refused) -> dict:
    """The figures of a claim (:func:`deviation_figures`, :func:`margin_figures`, :func:`energy_figures`,
    :func:`obstacle_figures`) of a table's answers q (M, k) at the targets x, ``refused`` (M,) those it refuses;
    the errors and the joint-limit count of the answered ones."""
    if claim in ("obstacle", "post"):
        return obstacle_figures(case, claim_box(case, claim), x, q, refused)
    ch = case.chain
    fig = {"expected": lambda: deviation_figures(case, q), "limits": lambda: margin_figures(ch, q),
           "energy": lambda: energy_figures(crit, ch, q)}[claim]()
    return fig | _stats(errors(case, q, x)) | {"outside_limits": outside_limits(ch, q),
                                               "outside_limits_max_deg": limit_excess_deg(ch, q)}


def measure(case, n=8, M=100_000, seed=5, claims=CLAIMS, progress=None, bits=None):
    """Every claim of the case: a dict per claim with the held and the resolved table's figures (module docstring).
    ``bits`` = (r_w, r_theta, r_A): both tables stored in fixed point at those bits and answered by the integer
    lookup (its status counted: ``flagged``); None: float64."""
    tick = progress or (lambda *_: None)
    ch = case.chain
    tables = {}
    x = targets(case, M, seed)
    out = {"arm": case.name, "n": n, "targets": M, "seed": seed, "centre": case.centre, "edge": case.edge,
           "held": case.held_text()}
    t0 = time.perf_counter()
    ht = held_table(case, n, bits)
    qh = ht.answer(x)
    fix = (lambda tb: stored(case, tb, bits)) if bits is not None else (lambda tb: tb)

    def flagged(tb):
        return int(np.count_nonzero(getattr(tb, "status", np.zeros(1)))) if bits is not None else 0

    def held(fig):
        return {f"held_{k}": v for k, v in fig.items()}
    out["bits"] = None if bits is None else list(bits)
    eh = errors(case, qh, x)
    out["held_table"] = _stats(eh) | {"seconds": time.perf_counter() - t0, "outside_limits": outside_limits(ch, qh),
                                      "flagged": flagged(ht)}
    tick()
    none = np.zeros(M, bool)
    if "expected" in claims:
        j, v = case.expected_joint, case.expected_value
        prefer = claim_criterion(case, "expected")
        t0 = time.perf_counter()
        tb, res = resolved_table(case, n, prefer)
        tb = fix(tb)
        q = tb.answer(x)
        tables["expected"] = tb
        t1 = fix(KTable(tb.origin, tb.edge, tb.shape, tb.w, tb.theta,
                        gain_matrices(inner_chain(ch), tb.w, tb.theta, prefer, "derivative", tb.edge / tb.shape[0])))
        q1 = t1.answer(x)
        drift1 = claim_figures(case, "expected", prefer, x, q1, none)
        out["expected"] = {"joint": ch.names[j], "expected_rad": v} \
            | held(deviation_figures(case, qh)) | claim_figures(case, "expected", prefer, x, q, none) \
            | {"unsolved_neurons": int((~res.solved).sum()), "neighbour_step_deg": float(np.degrees(res.neighbour_step)),
               "derivative_gain": {k: drift1[k] for k in ("mean_deg", "max_deg", "outside_limits", "e_max_mm",
                                                          "e_mean_mm")},
               "flagged": flagged(tb), "seconds": time.perf_counter() - t0}
        tick()
    for claim in ("limits", "energy"):
        if claim not in claims:
            continue
        c = claim_criterion(case, claim)
        t0 = time.perf_counter()
        tb, res = resolved_table(case, n, c)
        tb = fix(tb)
        q = tb.answer(x)
        tables[claim] = tb
        out[claim] = held({k: v for k, v in claim_figures(case, claim, c, x, qh, none).items()
                           if k not in ("e_max_mm", "e_mean_mm", "outside_limits")}) \
            | claim_figures(case, claim, c, x, q, none) \
            | {"unsolved_neurons": int((~res.solved).sum()), "flagged": flagged(tb), "seconds": time.perf_counter() - t0}
        if claim == "energy":
            out[claim] |= {"masses_kg": float(sum(case.masses.mass)), "note": case.mass_note}
        tick()
    for claim in ("obstacle", "post"):
        if claim not in claims or (claim == "post" and case.post is None):
            continue
        box = claim_box(case, claim)
        pc = dataclasses.replace(case, box=box)
        t0 = time.perf_counter()
        ch_held = min_clearance(ch, qh, (box,), case.radii)
        tb, res = resolved_table(pc, n, claim_criterion(case, claim))
        tb.blocked = block_cells(pc, tb)
        tb = stored(pc, tb, bits) if bits is not None else tb
        q, refused = tb.answer_refused(x)       # stored: the lookup's STATUS_BLOCKED, from the table's flag
        out[claim] = {"box_centre": box.centre, "box_half": box.half, "radii_m": case.radii,
                      "held_meets": int((ch_held < 0).sum()), "held_min_clearance_mm": float(ch_held.min() * 1e3),
                      "blocked_neurons": int(tb.blocked.sum()), "neurons": len(tb.w)} \
            | obstacle_figures(case, box, x, q, refused) | {"unsolved_neurons": int((~res.solved).sum())}
        if claim == "post":
            # the refused targets: is there a posture that reaches them without meeting the box after all?
            ri = np.flatnonzero(refused)
            sub = ri[np.random.default_rng(seed).permutation(len(ri))[:2000]]
            free = free_posture(pc, x[sub], [q[sub], qh[sub]], box)
            out[claim] |= {"refused_checked": len(sub), "refused_free_found": int(free.sum()),
                           "unreachable_fraction_estimate": float(refused.mean() * (1 - free.mean())) if len(sub)
                           else 0.0}
        out[claim]["seconds"] = time.perf_counter() - t0
        tables[claim] = tb
        tick()
    tables["held"] = ht
    out["_tables"] = tables
    return out


# -- the learned tables: the changed (2.4) ---------------------------------------------------------------

LEARNING_STEPS_PER_NEURON = 500
"""Today's learning of the held table: 500 learning steps per neuron (docs/learning.md)."""

RATIO_GOAL = 1.2
"""A learned table's claim holds when its figure is within this factor of the converged table's (module docstring)."""


LEARN_STARTS = ("seed", "optimum")
"""Where a learned table's neurons start (:func:`learned_start`): the case's seed posture (the converged continuation's),
or the criterion's own posture at the cube centre reached from it."""


def learned_start(case, crit, start: str = "optimum") -> np.ndarray:
    """The posture (k,) every neuron of a learned table starts from: ``optimum`` (the learner's own default,
    :func:`fixedpoint_som.redundancy.criterion_start`) the criterion's posture at the cube centre resolved from the
    case's seed posture within the converged tables' limits (:func:`inner_chain`), the side of the self-motion the
    converged table takes; ``seed`` the case's seed posture itself (the converged continuation's start), where the
    Panda's is a stationary point of the energy and of the obstacle's clearance (the learned neurons split both
    ways round)."""
    if start == "seed":
        return np.asarray(case.seed, dtype=np.float64)
    if start == "optimum":
        from .learned import criterion_start
        return criterion_start(k_workspace(case), crit, seed=case.seed, chain=inner_chain(case.chain))
    raise ValueError(f"unknown start {start!r}; choose {', '.join(LEARN_STARTS)}")


def learned_table(case, n, crit, bits, mode: str = "int", seed: int = 0, steps: int | None = None,
                  start: str = "optimum", **config):
    """(KTable, LearnResult): the k-joint table learned with the robot in the loop and the criterion ``crit``
    (:func:`fixedpoint_som.redundancy.learn_resolved`, the changed (2.4)) on :func:`k_workspace`, every neuron started
    from :func:`learned_start` (default the criterion's posture at the cube centre), n^3 neurons, ``steps`` learning steps (default
    today's :data:`LEARNING_STEPS_PER_NEURON` per neuron), stored at ``bits`` = (r_w, r_theta, r_A) in ``mode`` (int or
    float) with learning seed ``seed``; ``config``: other LearnConfig fields (e.g. ``explore``).  The KTable answers by the integer lookup of the stored table (its ``blocked``
    flag set by ``learn_resolved`` when the criterion has obstacles)."""
    from fixedpoint_som.learning import LearnConfig
    from .learned import learn_resolved
    q0 = learned_start(case, crit, start)
    ws = k_workspace(case)
    shape = (n,) * 3
    steps = LEARNING_STEPS_PER_NEURON * n ** 3 if steps is None else int(steps)
    cfg = LearnConfig(shape=shape, steps=steps, mode=mode, r_w=bits[0], r_theta=bits[1], r_A=bits[2], seed=seed,
                      **config)
    lr = learn_resolved(ws, cfg, crit, seed=q0)
    tb = KTable(np.asarray(ws.origin), ws.edge, shape, lr.w, lr.theta, lr.A, lr.table.blocked, lr.table)
    return tb, lr


def prototype_offset(case, crit, w, theta) -> dict:
    """How far (deg) a learned Theta_c (N, k) lies from the criterion's own posture at its prototype w_c (N, 3):
    :func:`fixedpoint_som.redundancy.resolve_points` from Theta_c within the converged tables' limits
    (:func:`inner_chain`); max and mean over the neurons of the largest joint's difference, and how many it did
    not solve."""
    r = resolve_points(inner_chain(case.chain), w, theta, crit)
    d = np.degrees(np.abs(theta - r.q)).max(axis=1)
    return {"offset_max_deg": float(d.max()), "offset_mean_deg": float(d.mean()),
            "offset_unsolved": int((~r.converged).sum())}


def gain_null_part(case, theta, A) -> dict:
    """How far a learned table's gains are from J^+ along the self-motion: per neuron the largest |n . A_c[:, j]|
    (rad/m) over the columns, n the unit self-motion of the arm's own Jacobian at Theta_c (N, k) (the converged
    ``pinv`` table's is 0); its median and max over the neurons, and the median and max of |J A_c - I|."""
    J = case.chain.jacobian(theta)
    n = np.linalg.svd(J)[2][:, -1, :]
    part = np.abs(np.einsum("na,naj->nj", n, A)).max(axis=1)
    inv = np.abs(np.einsum("nbk,nkj->nbj", J, A) - np.eye(3)).max(axis=(1, 2))
    return {"gain_null_median": float(np.median(part)), "gain_null_max": float(part.max()),
            "gain_inverse_median": float(np.median(inv)), "gain_inverse_max": float(inv.max())}


def learned_ratio(claim, learned, converged, M) -> dict:
    """The learned table's figure of a claim against the converged table's, the way that is meaningful for it
    (``ratios``), and what is not within :data:`RATIO_GOAL` (``why``, empty when it is): ``expected`` mean and max deviation learned / converged (<= 1.2);
    ``limits`` converged / learned smallest margin (a margin is better when larger; <= 1.2, and a learned margin
    > 0); ``energy`` the reduction of the mean energy from the held table's, (held - learned) / (held - converged)
    (the energy's zero is arbitrary, so a ratio of the raw means says nothing; >= 1/1.2); ``obstacle`` / ``post``
    no answered target's links meet the box over >= 10^5 targets, and the refused fraction learned / converged
    (<= 1.2; where the converged table refuses none, the learned table must refuse none)."""
    lf, cf = learned, converged
    if claim == "expected":
        r = {"mean": lf["mean_deg"] / cf["mean_deg"], "max": lf["max_deg"] / cf["max_deg"]}
        return {"ratios": r, "why": [f"{k} deviation {v:.2f}x" for k, v in r.items() if not v <= RATIO_GOAL],
                "how": "learned / converged deviation, mean and max (goal <= 1.2)"}
    if claim == "limits":
        r = cf["min_margin_deg"] / lf["min_margin_deg"] if lf["min_margin_deg"] > 0 else math.inf
        return {"ratios": {"margin": r}, "why": [] if r <= RATIO_GOAL else [f"margin {r:.2f}x smaller"],
                "how": "converged / learned smallest margin (a margin is better when larger; goal <= 1.2)"}
    if claim == "energy":
        r = (cf["held_mean_J"] - lf["mean_J"]) / (cf["held_mean_J"] - cf["mean_J"])
        return {"ratios": {"reduction": r}, "why": [] if r >= 1 / RATIO_GOAL else [f"reduction {r:.2f} of the converged"],
                "how": "(held - learned) / (held - converged) mean energy: the reduction's share (the energy's zero "
                       f"is arbitrary; goal >= 1/1.2 = {1 / RATIO_GOAL:.3f})"}
    if claim in ("obstacle", "post"):
        if cf["refused"]:
            r = lf["refused_fraction"] / cf["refused_fraction"]
        else:
            r = 1.0 if not lf["refused"] else math.inf
        why = [w for w, bad in (("answered targets' links meet the box", lf["answered_meets"] > 0),
                                ("fewer than 10^5 targets", M < 100_000), ("refuses more", r > RATIO_GOAL)) if bad]
        return {"ratios": {"refused": r}, "why": why,
                "how": "no answered target's links meet the box (over >= 10^5 targets) and learned / converged refused "
                       "fraction <= 1.2 (1 when both refuse none)"}
    raise ValueError(f"unknown claim {claim!r}; choose {', '.join(CLAIMS)}")


def measure_learned(case, n=8, M=100_000, seed=5, bits=(16, 16, 16), claims=CLAIMS, mode: str = "int",
                    learn_seed: int = 0, steps: int | None = None, converged=None, progress=None, start: str = "optimum",
                    **config):
    """The learned counterpart of every claim: per claim the table :func:`learned_table` learns with the claim's
    criterion (:func:`claim_criterion`, the converged table's), answered by the integer lookup at the same targets
    (:func:`targets`, ``M``, ``seed``) and bits as the converged table of :func:`measure` (``converged``: its result
    at the same n, M, seed and bits; measured here if None), with the same figures (:func:`claim_figures`), the
    ratio to the converged table's (:func:`learned_ratio`), the learned Theta_c's distance to the criterion's
    posture at its own prototype (:func:`prototype_offset`), the gains' null part and |J A_c - I|
    (:func:`gain_null_part`), ``holds``: the ratio within the goal (``ratio_holds``)
    and no answer outside a joint's limits (the converged tables keep theirs inside; ``why`` says what fails), the lookup's status flags other than BLOCKED
    (``flagged``) and for an obstacle the blocked neurons (``learn_resolved``'s flag, refused through the lookup's
    STATUS_BLOCKED).  ``steps`` against today's learning of the held table (:data:`LEARNING_STEPS_PER_NEURON` per
    neuron); ``start``: where the neurons start (:func:`learned_start`); ``config``: other LearnConfig fields of the learning (:func:`learned_table`; default none: the learner's
    own defaults)."""
    if bits is None:
        raise ValueError("a learned table is stored in fixed point: give bits = (r_w, r_theta, r_A)")
    tick = progress or (lambda *_: None)
    conv = converged if converged is not None else measure(case, n, M, seed, claims, bits=bits)
    if (conv["n"], conv["targets"], conv["seed"], conv["bits"]) != (n, M, seed, list(bits)):
        raise ValueError("the converged claims were measured at another n, number of targets, seed or bits")
    x = targets(case, M, seed)
    today = LEARNING_STEPS_PER_NEURON * n ** 3
    T = today if steps is None else int(steps)
    out = {"arm": case.name, "n": n, "targets": M, "seed": seed, "bits": list(bits), "mode": mode,
           "learn_seed": learn_seed, "steps": T, "held_steps": today, "steps_ratio": T / today,
           "rest_moves": 2 * case.chain.k, "config": dict(config), "start": start, "converged": conv}
    for claim in claims:
        if claim not in conv:
            continue
        crit = claim_criterion(case, claim)
        t0 = time.perf_counter()
        tb, lr = learned_table(case, n, crit, bits, mode, learn_seed, T, start, **config)
        q, refused = tb.answer_refused(x)
        fig = (claim_figures(case, claim, crit, x, q, refused) | prototype_offset(case, crit, lr.w, lr.theta)
               | gain_null_part(case, lr.theta, lr.A))
        fig["flagged"] = int(np.count_nonzero(tb.status & (0xFF ^ STATUS_BLOCKED)))
        if claim in ("obstacle", "post"):
            fig |= {"blocked_neurons": int(tb.blocked.sum()) if tb.blocked is not None else 0, "neurons": len(tb.w),
                    "refused_by_status": int(np.count_nonzero(tb.status & STATUS_BLOCKED))}
        fig["seconds"] = time.perf_counter() - t0
        c = learned_ratio(claim, fig, conv[claim], M)
        c["ratio_holds"] = not c["why"]
        if fig["outside_limits"]:     # a converged table's answers never leave a joint's limits
            c["why"] = c["why"] + [f"{fig['outside_limits']} answers outside the joint limits, by up to "
                                   f"{fig['outside_limits_max_deg']:.2f} deg"]
        out[claim] = {"learned": fig, "holds": not c["why"]} | c
        tick()
    return out
