"""The motor-map learner: Kohonen (2.1, 2.2) and output learning (2.4) with the estimates (4.2).

The robot is in the loop: the learner never calls inverse kinematics.  Each
step draws x from the input density, finds the winner c (2.1), moves the
prototypes of the input neighbourhood (2.2), commands Theta = Theta_c + A_c
(x - w_c) (4.1), lets the simulated robot move (forward kinematics) to x_F
and updates Theta and A over the output neighbourhood (2.4) towards the
estimates Theta*_c, A*_c.  The exact step, both estimate rules (``paper`` =
(4.2) as written with its divisor guard, ``two-step`` = Ritter, Martinetz and
Schulten's coarse + fine move with the Widrow-Hoff update of A) and the
integer arithmetic are documented once, in :mod:`fixedpoint_som.learning._kernels`.

Initial state (no analytic solution is used)
--------------------------------------------
* w: ``grid`` -- the lattice laid regularly over the cube (cell centres;
  needs only the cube), or ``random`` -- uniform in the cube.
* Theta: a rest pose (default: the centre of each joint's storage format
  range) plus uniform jitter of +-``theta_jitter`` rad per neuron and joint.
* A: every entry uniform in +-``a_init`` rad/m.

Modes
-----
``float``  float64 reference; the result is stored at (r_w, r_theta, r_A)
           by round-to-nearest (``quantise_table``) only at the end.
``int``    w, Theta and A are the table's integer codes during the whole
           learning, every update integer arithmetic with the chosen rounding.

Either way the result is a :class:`fixedpoint_som.table.FixedTable` with
meta ``source='learned'``, the seed and the schedules, accepted by every
command that takes a table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fixedpoint_som.learning import _kernels as LK
from fixedpoint_som.learning.densities import Density, Uniform
from fixedpoint_som.formats import Rounding, splitmix64
from fixedpoint_som.learning.lattice import Neighbourhood, Schedule
from fixedpoint_som.lookup import eval_float_exact, float_index, int_index
from fixedpoint_som.table import (FixedTable, FloatTable, TableFormat, cell_reach, lattice_centres, parse_shape,
                                  quantise_table)
from fixedpoint_som.robot import Workspace

RULES = {"paper": LK.RULE_PAPER, "two-step": LK.RULE_TWOSTEP}
MODES = ("float", "int")
ROUNDINGS = ("nearest", "floor", "stochastic")
TARGETS = ("estimate", "correction")
"""What (2.4) pulls the output window towards: the winner's estimate Theta*_c, A*_c (the paper), or
each neuron's own value plus the winner's correction (relearning: :mod:`fixedpoint_som.learning.relearn`)."""
LOG_CELL = 0.5
"""L of the log rule in lattice cells (edge / max(shape)): measured best of 0.25/0.35/0.5/1/2 (docs/learning.md)."""


NULL_GAINS = ("pinv", "derivative", "none")
"""What a criterion's run does to the gain's null part (its component along the self-motion): ``pinv`` (the
default) removes it from the winner's estimate A*_c on every step (``_kernels.gain_project``, in the joints' rad
metric), so that A_c tends to the converged table's ``pinv`` gain J^+: the exploring fine move's joint noise falls
along the self-motion too, and the fine move's estimate (2.4) takes it into A*_c's null part on every step (on the
Panda's 37.5 mm cells the null part left was 0.15-0.2 rad/m at the median and answered each cell with postures off
the criterion's; removed on every step, 0.02 rad/m); ``derivative`` steps it, from :data:`GAIN_START` of the run on,
towards the criterion's own derivative along x (:func:`null_gain_target`, the ``derivative`` gain's counterpart;
True); ``none`` leaves it to the fine move (False)."""


@dataclass(frozen=True)
class LearnConfig:
    """Everything that defines a learning run (all user-settable).

    ``gamma_w``/``nb_w`` drive (2.2), ``gamma_o``/``nb_o`` drive (2.4).
    ``guard_abs`` (m) and ``guard_rel`` guard the divisions of the estimates
    (see the kernel docstring); in integer mode guard_abs is converted to
    position LSBs (at least 1).
    """

    shape: tuple = (10, 10, 10)
    steps: int = 500_000
    rule: str = "two-step"
    mode: str = "float"
    r_w: int = 16
    r_theta: int = 16
    r_A: int = 16
    rounding: str = "stochastic"
    gamma_w: Schedule = None
    nb_w: Neighbourhood = None
    gamma_o: Schedule = None
    nb_o: Neighbourhood = None
    init_w: str = "grid"
    rest_pose: tuple | None = None
    theta_jitter: float = 0.01
    a_init: float = 0.2
    guard_abs: float = 1e-5
    guard_rel: float = 0.1
    seed: int = 0
    target: str = "estimate"
    guard_max: float = math.inf
    eta: float = 0.0
    explore: float | None = None
    null_cap: float = 0.05
    refresh: int = 0
    null_gain: bool | str = "pinv"

    def __post_init__(self):
        object.__setattr__(self, "shape", parse_shape(self.shape))
        T = int(self.steps)
        if T < 1:
            raise ValueError(f"steps must be >= 1, got {self.steps!r}")
        object.__setattr__(self, "steps", T)
        d = default_schedules(self.shape, T)
        for name in ("gamma_w", "nb_w", "gamma_o", "nb_o"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, d[name])
        if self.rule not in RULES:
            raise ValueError(f"unknown rule {self.rule!r}; choose paper or two-step")
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; choose float or int")
        if self.rounding not in ROUNDINGS:
            raise ValueError(f"unknown rounding {self.rounding!r}; choose nearest, floor or stochastic")
        if self.target not in TARGETS:
            raise ValueError(f"unknown (2.4) target {self.target!r}; choose estimate or correction")
        if self.init_w not in ("grid", "random"):
            raise ValueError(f"unknown init {self.init_w!r}; choose grid or random")
        for sch in (self.gamma_w, self.gamma_o):
            if sch.start > 1.0 or (sch.kind == "exponential" and sch.end > 1.0):
                raise ValueError("learning rates must not exceed 1 (gamma h (x - w) would overshoot)")
        if not float(self.guard_max) > 0:
            raise ValueError(f"guard_max must be a positive length (m) or inf, got {self.guard_max!r}")
        for name in ("theta_jitter", "a_init", "guard_abs", "guard_rel"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a non-negative number, got {v!r}")
        if self.rest_pose is not None:
            rp = tuple(float(v) for v in self.rest_pose)
            if len(rp) < 3 or not all(math.isfinite(v) for v in rp):
                raise ValueError(f"rest pose must be one finite value per table joint (rad), got {self.rest_pose!r}")
            object.__setattr__(self, "rest_pose", rp)
        for name in ("eta", "null_cap"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a non-negative number, got {v!r}")
        if self.explore is not None and not (math.isfinite(float(self.explore)) and float(self.explore) >= 0):
            raise ValueError(f"explore must be a non-negative joint amplitude (rad) or None, got {self.explore!r}")
        ng = {True: "derivative", False: "none"}.get(self.null_gain, self.null_gain) \
            if isinstance(self.null_gain, (bool, np.bool_)) else self.null_gain
        if ng not in NULL_GAINS:
            raise ValueError(f"unknown null_gain {self.null_gain!r}; choose {', '.join(NULL_GAINS)}")
        object.__setattr__(self, "null_gain", ng)
        if not isinstance(self.refresh, (int, np.integer)) or self.refresh < 0:
            raise ValueError(f"refresh must be a non-negative number of steps, got {self.refresh!r}")
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")

    def to_dict(self) -> dict:
        return {"shape": list(self.shape), "steps": self.steps, "rule": self.rule, "mode": self.mode,
                "rounding": self.rounding if self.mode == "int" else None,
                "gamma_w": self.gamma_w.to_dict(), "nb_w": self.nb_w.to_dict(),
                "gamma_o": self.gamma_o.to_dict(), "nb_o": self.nb_o.to_dict(),
                "init_w": self.init_w, "rest_pose": list(self.rest_pose) if self.rest_pose else None,
                "theta_jitter": self.theta_jitter, "a_init": self.a_init, "guard_abs": self.guard_abs,
                "guard_rel": self.guard_rel, "seed": int(self.seed), "target": self.target,
                "guard_max": None if math.isinf(self.guard_max) else self.guard_max,
                **({"eta": self.eta, "null_cap": self.null_cap, "refresh": int(self.refresh),
                                 "null_gain": self.null_gain} if self.eta else {}),
                **({"explore": self.explore} if self.explore is not None else {})}


def default_schedules(shape, steps: int) -> dict:
    """Default schedules (exponential, Ritter et al.) for a run of ``steps`` = T steps.

    (2.2) over the first T/5 steps: gamma 0.1 -> 1e-4, Gaussian sigma
    1.5 -> 0.3 (a grid start; use sigma_i ~ n/2 for a random start), then
    constant.  (2.4): gamma' 0.5 -> 0.02 over T, Gaussian sigma' 2.0 -> 0.3
    over T/2.  Cut-off 3 sigma.  Why (measured, README_learning.md):
    Theta_c is learned relative to w_c, so w must come to rest first -- a
    w still jittering by gamma (x - w) makes Theta chase it (with gamma_w
    ending at 2e-3 the n = 20 map's mean error is 1.6x that with 1e-4);
    and the output neighbourhood must end narrow, since (2.4) pulls every
    neighbour towards the *winner's* estimate.
    """
    T = int(steps)
    Tw = max(1, T // 5)
    return {"gamma_w": Schedule("exponential", 0.1, 1e-4, steps=Tw),
            "nb_w": Neighbourhood("gaussian", Schedule("exponential", 1.5, 0.3, steps=Tw), 3.0),
            "gamma_o": Schedule("exponential", 0.5, 0.02, steps=T),
            "nb_o": Neighbourhood("gaussian", Schedule("exponential", 2.0, 0.3, steps=max(1, T // 2)), 3.0)}


@dataclass
class LearnResult:
    table: FixedTable
    w: np.ndarray          # final state in float (m, rad, rad/m): learned floats or dequantised codes
    theta: np.ndarray
    A: np.ndarray
    curve: list = field(default_factory=list)
    admission: object = None   # learning from a log: its rows against the cube (learning.CubeAdmission)


def _sched_array(cfg: LearnConfig) -> np.ndarray:
    return np.ascontiguousarray(np.stack([cfg.gamma_w.params(), cfg.nb_w.width.params(),
                                          cfg.gamma_o.params(), cfg.nb_o.width.params()]))


def rest_posture(cfg: LearnConfig, fmt: TableFormat) -> np.ndarray:
    """The posture (k,) rad every neuron starts from: ``cfg.rest_pose``, else the centre of each joint's format."""
    rest = np.array(cfg.rest_pose if cfg.rest_pose is not None else
                    [0.5 * (j.value_min + j.value_max) for j in fmt.joints], dtype=np.float64)
    if len(rest) != len(fmt.joints):
        raise ValueError(f"the rest pose has {len(rest)} values for a table of {len(fmt.joints)} joints")
    return rest


def initial_state(ws: Workspace, cfg: LearnConfig, fmt: TableFormat):
    """Initial w (m), Theta (rad), A (rad/m) -- no inverse kinematics (module docstring)."""
    rng = np.random.default_rng([int(cfg.seed), 1])
    N = math.prod(cfg.shape)
    if cfg.init_w == "grid":
        w = lattice_centres(ws, cfg.shape)
    else:
        w = ws.origin + ws.edge * rng.random((N, 3))
    k = len(fmt.joints)
    rest = rest_posture(cfg, fmt)
    theta = rest + cfg.theta_jitter * (2 * rng.random((N, k)) - 1)
    A = cfg.a_init * (2 * rng.random((N, k, 3)) - 1)
    return np.ascontiguousarray(w), np.ascontiguousarray(theta), np.ascontiguousarray(A)


EXPLORE = 6e-3
"""The fine move's default exploration (rad, uniform +-) for a table of k > 3 joints (k = 3: none).  It makes the
learned A_c the pseudo-inverse, whose range is orthogonal to the self-motion, and it is what the forward Jacobian
J_c (:func:`fixedpoint_som.learning._kernels.forward_step`, Widrow-Hoff) learns the directions off A_c's range from:
along a direction the update converges at gamma_J (dTheta . d)^2 / |dTheta|^2 per win, and dTheta is the task
correction A_c (x - f) plus this noise.  With 2 mrad a neuron whose corrections are large (a corner of the
PincherX 150's cube) learned its self-motion's shoulder share as 0.01-0.03 against the true 0.2-0.37 for the
whole run, so the criterion's step could not hold its posture, which walked along the self-motion up to 50 deg from
the criterion's optimum once the output neighbourhood narrowed; with 6 mrad every learned J_c's null vector is
within ~1 deg of the true one and every run of ``benchmarks/learning_redundancy.py`` (n = 6 and 8, integer and
float) keeps its posture (docs/learning.md, "Where the self-motion's direction comes from")."""


def _mean_scale(fmt: TableFormat) -> float:
    """The joints' geometric-mean LSB (rad): integer exploration is this many rad per code, on every joint alike."""
    return float(np.exp(np.mean(np.log([j.scale for j in fmt.joints]))))


def null_bits(fmt: TableFormat) -> int:
    """Bits of the integer null vector (``_kernels.null_scale``): the most with m_a (n . U) inside int64,
    |m_a| < 2^B, |U_a| <= 2^r_theta (the gain's data: 2^r_A), k <= 8 terms: 2 B + max(r_theta, r_A) + 4 <= 62,
    at most 24."""
    return max(1, min(24, (58 - max(fmt.r_theta, fmt.r_A)) // 2))


K_GAIN_FACTOR = 2.0
"""A k-joint learned table's gain rows are bounded by this factor times the held arm's largest gain bound."""


def k_joint_format(ws: Workspace, r_w: int, r_theta: int, r_A: int) -> TableFormat:
    """The formats of a learned table of the workspace arm's k table joints, without an inverse: each joint spans
    its limits exactly (an answer past a limit saturates at its code and the lookup flags it; the fine move's
    exploration at a limit is clipped there, and the forward Jacobian learns from the step the robot made); every
    gain row is bounded by :data:`K_GAIN_FACTOR` times the
    largest gain bound of the held arm's workspace (``Workspace.gain_bounds``, the three-joint inverse, which
    today's learned tables use too).  A three-joint arm: the workspace's own formats."""
    arm = ws.require_arm("a k-joint learned table")
    if arm.k == 3:
        return TableFormat.for_workspace(ws, r_w, r_theta, r_A)
    lim = np.array([[j.lower, j.upper] for j in arm.table_joint_models], dtype=np.float64)
    g = K_GAIN_FACTOR * float(np.max(ws.gain_bounds()))
    return TableFormat.for_workspace(ws, r_w, r_theta, r_A, ranges=(lim, np.full(arm.k, g)), limits=lim)


GAIN_START = 0.5
"""The gain's correction begins at this share of the run's steps (the map and the postures settled first)."""
GAIN_CAP = 2.0
"""The gain's null part is kept within this many times its part off the self-motion (null_gain_target)."""
JF_BITS = 18
FORWARD_RATE = 0.2
"""The forward Jacobian's learning rate per win (the fine move's data are exact: no decay is needed)."""
"""Integer forward Jacobian entries stay below 2^JF_BITS (its 3 x 3 minors exact in int64)."""


def forward_shifts(fmt: TableFormat, reach: float) -> tuple:
    """Fraction bits F_a of the integer forward Jacobian's columns: |dx/dq_a| <= reach (m/rad, the arm's summed
    link lengths) in position LSBs per joint LSB, times 2^F_a, below 2^JF_BITS."""
    out = []
    for j in fmt.joints:
        g = max(reach, 1e-9) * j.scale / fmt.positions[0].scale
        out.append(int(math.floor(math.log2(((1 << JF_BITS) - 1) / g))))
    return tuple(out)


def null_basis(J) -> np.ndarray:
    """The self-motion's directions (N, k - 3, k) rad of each neuron: an orthonormal basis of the null space of its
    forward Jacobian J (N, 3, k) (m/rad).  k = 4: the null vector n_i = (-1)^i det(J without column i),
    normalised -- the direction the kernel's ``null_step`` takes, sign included; k > 4: the right singular vectors
    of J's k - 3 zero singular values (the kernel's directions span the same space).  A neuron whose J has
    rank < 3 (not learned yet) gets zeros."""
    J = np.asarray(J, dtype=np.float64)
    k = J.shape[2]
    if k == 4:
        n = np.stack([(-1) ** i * np.linalg.det(J[:, :, [r for r in range(4) if r != i]]) for i in range(4)], axis=1)
        nn = np.linalg.norm(n, axis=1, keepdims=True)
        return np.where(nn > 0, n / np.maximum(nn, 1e-300), 0.0)[:, None, :]
    _, sv, Vt = np.linalg.svd(J)
    full = sv[:, 2] > 1e-12 * np.maximum(sv[:, 0], 1e-300)
    return np.where(full[:, None, None], Vt[:, 3:, :], 0.0)


def null_curvature(prefer, theta, E, h: float = 1e-3) -> np.ndarray:
    """E^T (d^2 c / dq^2) E (N, d, d), the criterion's curvature within the self-motion's directions E (N, d, k)
    (:func:`null_basis`), by central differences of the gradient along each direction (h rad), symmetrised."""
    d = E.shape[1]
    H = np.empty((E.shape[0], d, d))
    for i in range(d):
        gp, gm = (_criterion(prefer, theta + s * h * E[:, i])[1] for s in (1.0, -1.0))
        for l in range(d):
            H[:, l, i] = np.einsum("na,na->n", E[:, l], gp - gm) / (2 * h)
    return (H + np.swapaxes(H, 1, 2)) / 2


def newton_directions(H, E, g, cap: float):
    """The self-motion's directions in which the criterion's curvature is diagonal, and that curvature raised so
    that a Newton step stays within ``cap`` rad: (V (N, d, k), Hd (N, d)).  ``H`` (N, d, d) from
    :func:`null_curvature` on ``E`` (N, d, k), ``g`` (N, k) the gradient.  V_i = sum_l Q_li E_l for the
    eigenvectors Q of H (one direction: E itself), Hd_i = max(lambda_i, |V_i . g| / cap): in these directions the
    Newton step -eta (V_i . g) / Hd_i is taken direction by direction (a concave or flat criterion takes the
    capped step)."""
    if E.shape[1] == 1:
        V, lam = E, H[:, :, 0]
    else:
        lam, Q = np.linalg.eigh(H)
        V = np.einsum("nli,nla->nia", Q, E)
    slope = np.stack([np.einsum("na,na->n", V[:, i], g) for i in range(V.shape[1])], axis=1)
    return V, np.maximum(lam, np.abs(slope) / cap)


def null_target(g, n, H, scale, eta: float, cap: float) -> np.ndarray:
    """The criterion's data for the changed (2.4): U (N, k) in the kernel's joint units.

    ``g`` (N, k) the criterion's gradient at each neuron's Theta, ``n`` (N, k) its unit self-motion direction
    (one of :func:`newton_directions`'), ``H`` (N,) the curvature of c along it, ``scale`` (k,) the joint units in rad
    (D).  With H raised so that the step stays within ``cap`` rad (a concave or flat criterion takes that
    step), U = -eta alpha D g, alpha = (n^T D^-2 n) / H, makes the kernel's ``null_step`` n (n . U) / (n . n)
    (joint units) the step -eta n (n . g) / H (rad): Newton's along the self-motion for eta = 1.
    """
    D = np.asarray(scale, dtype=np.float64)
    slope = np.abs(np.einsum("na,na->n", n, g))
    H = np.maximum(H, slope / cap)
    alpha = np.where(H > 0, ((n / D) ** 2).sum(1) / np.where(H > 0, H, 1.0), 0.0)
    return -float(eta) * alpha[:, None] * D[None, :] * g


def cell_limited_step(theta, A, n, step, limits, h) -> np.ndarray:
    """The criterion's step along the self-motion (N,) rad, ``step`` (the Newton step, :func:`null_target`'s),
    limited so that every answer (4.1) gives over the neuron's cell stays inside the joint limits: over a cell of
    edges ``h`` (3,) m joint a moves by at most r_a = sum_b |A_ab| h_b / 2 (:func:`fixedpoint_som.table.cell_reach`),
    so Theta + s n must lie in [lower + r, upper - r], an interval of s along the unit
    direction ``n`` (N, k); the step is clipped into it (a neuron already outside moves towards it).  Where the
    narrowed limits leave no interval (the cell spans more than a joint's range) the step is kept.  The learned
    counterpart of the converged table's solving again within narrower limits
    (:func:`fixedpoint_som.redundancy.keep_cells_within_limits`): a criterion whose optimum lies on a limit stops
    where its cells still answer inside it."""
    theta, A, n = (np.asarray(v, dtype=np.float64) for v in (theta, A, n))
    lim = np.asarray(limits, dtype=np.float64)
    r = cell_reach(A, h)
    lo, hi = lim[None, :, 0] + r - theta, lim[None, :, 1] - r - theta       # the displacement s n_a must lie in
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = lo / n, hi / n
    move = np.abs(n) > 1e-12
    s_lo = np.where(move, np.minimum(a, b), -np.inf).max(axis=1)
    s_hi = np.where(move, np.maximum(a, b), np.inf).min(axis=1)
    fixed_ok = np.where(move, True, (lo <= 0) & (hi >= 0)).all(axis=1)      # joints the self-motion does not move
    ok = (s_lo <= s_hi) & fixed_ok
    return np.where(ok, np.clip(step, s_lo, s_hi), step)


GAIN_WEIGHT_BITS = 16
"""Integer weights of the gain projection's joint metric (``_kernels.gain_project``) carry this many bits."""


def gain_weights(fmt: TableFormat, mode: str) -> np.ndarray:
    """The joint metric of the gain's projection (``null_gain`` ``pinv``, ``_kernels.gain_project``): (2, k).

    Integer: W1_a = round(2^16 D_a^2 / max D^2) and W0_a = round(2^16 D_a^2 2^-(s_a - min s) / max D^2), D_a the
    joint LSBs (rad), s_a the gain shifts, so that sums over joint codes weighted by them are the rad metric's
    (to 2^-16 of the largest weight); float: ones (joints in rad)."""
    k = len(fmt.joints)
    if mode != "int":
        return np.ones((2, k))
    D2 = np.array([j.scale for j in fmt.joints]) ** 2
    s = np.array(fmt.gain_shift, dtype=np.int64) - min(fmt.gain_shift)
    one = float(1 << GAIN_WEIGHT_BITS)
    return np.array([np.rint(one * D2 * 2.0 ** -s / D2.max()), np.rint(one * D2 / D2.max())], dtype=np.int64)


def gain_bits(fmt: TableFormat) -> int:
    """Bits of the null vector in the gain's projection (``_kernels.gain_project``): the most, at most 12, with
    k 2^(2 B + r_A + GAIN_WEIGHT_BITS - 1) inside int64 (|m_a| <= 2^B, |A*| <= 2^(r_A - 1), weights <= 2^16)."""
    k = len(fmt.joints)
    b = min(12, (62 - fmt.r_A - GAIN_WEIGHT_BITS + 1 - math.ceil(math.log2(k))) // 2)
    if b < 4:
        raise ValueError(f"r_A={fmt.r_A}: the gain's projection (null_gain 'pinv') would overflow int64; lower r_A "
                         f"or learn with null_gain 'none'")
    return b


def null_gain_target(prefer, theta, A, V, H, scale, eta: float, cap: float, h: float = 1e-3) -> np.ndarray:
    """The criterion's data for the gain's correction: UA (N, k, 3) in the kernel's joint units per metre.

    The criterion's optimality along the self-motion, n . g(q*(x)) = 0 for each of its directions n = V_i
    (:func:`newton_directions`: the curvature H (N, d) is diagonal in them), differentiated along x gives the
    gain's null part: n^T (d^2c/dq^2) A_j = 0 for each column A_j, i.e. the Newton target
    t_ij = n . A_j - n^T (d^2c/dq^2) A_j / H_i (d^2c/dq^2 A_j by central differences of g along A_j, h rad).  It is
    clipped to +-``cap`` times the column's part off the self-motion (a criterion nearly flat along n asks for an
    unbounded gain), and the steps sigma_ij = eta (t_ij - n . A_j) are encoded as UA_j = sum_i sigma_ij D^-1 V_i,
    which the kernel's ``null_step`` projects back to sum_i V_i sigma_ij (rad/m) -- so the answers (4.1) inside
    a cell stay on the criterion's postures, not only the neuron's own."""
    D = np.asarray(scale, dtype=np.float64)
    out = np.empty(A.shape)
    d = V.shape[1]
    for j in range(3):
        a = A[:, :, j]
        s = np.linalg.norm(a, axis=1, keepdims=True)
        u = np.where(s > 0, a / np.maximum(s, 1e-300), 0.0)
        gp, gm = (_criterion(prefer, theta + sg * h * u)[1] for sg in (1.0, -1.0))
        HA = (gp - gm) / (2 * h) * s
        along = np.stack([np.einsum("na,na->n", V[:, i], a) for i in range(d)], axis=1)
        inside = V[:, 0] * along[:, 0, None]
        for i in range(1, d):
            inside = inside + V[:, i] * along[:, i, None]
        off = np.linalg.norm(a - inside, axis=1)
        for i in range(d):
            n, Hi = V[:, i], H[:, i]
            t = along[:, i] - np.where(Hi > 0, np.einsum("na,na->n", n, HA) / np.where(Hi > 0, Hi, 1.0), 0.0)
            t = np.clip(t, -cap * off, cap * off)
            sig = (float(eta) * (t - along[:, i]))[:, None] * n / D[None, :]
            out[:, :, j] = sig if i == 0 else out[:, :, j] + sig
    return out


def _criterion(prefer, q):
    c, g = prefer(q)
    c, g = np.asarray(c, dtype=np.float64).reshape(-1), np.asarray(g, dtype=np.float64)
    if g.shape != q.shape or c.shape != (len(q),) or not (np.isfinite(g).all() and np.isfinite(c).all()):
        raise ValueError(f"the criterion must give finite costs ({len(q)},) and gradients {q.shape}, "
                         f"got {c.shape}, {g.shape}")
    return c, g


def _int_bounds_ok(fmt: TableFormat, criterion: bool = False, fmax: int = 0) -> None:
    """Refuse formats whose learning intermediates could overflow int64 (worst-case bounds)."""
    if criterion and fmt.r_w + 2 + fmax + fmt.r_theta + 1 > 61:
        raise ValueError(f"r_w={fmt.r_w}, r_theta={fmt.r_theta}: the forward Jacobian's corrections would overflow "
                         f"int64 (the changed (2.4))")
    if min(fmt.gain_shift) < 0:
        raise ValueError("integer learning needs gain shifts s_i >= 0 (raise r_A)")
    v = 3 << fmt.r_w                     # |dv_j| with the extended sensor
    amax = 1 << (fmt.r_A - 1)
    err = (1 << (fmt.r_theta + max(fmt.gain_shift))) + 3 * amax * v
    worst = max(err * v, 3 * v * v, (1 << LK.RATE_BITS) * max(3 << fmt.r_w, 2 * amax, 1 << fmt.r_theta))
    if worst.bit_length() > 62:
        raise ValueError(f"r_w={fmt.r_w}, r_theta={fmt.r_theta}, r_A={fmt.r_A}: integer learning "
                         f"intermediates reach 2^{worst.bit_length()} and would overflow int64")


def _codes(fmt: TableFormat, w, theta, A):
    from fixedpoint_som.formats import FixedFormat, quantise
    wq = np.stack([quantise(w[:, a], fmt.positions[a]) for a in range(3)], axis=1).astype(np.int64)
    k = len(fmt.joints)
    thq = np.stack([quantise(theta[:, i], fmt.joints[i]) for i in range(k)], axis=1).astype(np.int64)
    Aq = np.stack([quantise(A[:, i, :], FixedFormat(fmt.r_A, True, fmt.gain_scale(i))) for i in range(k)],
                  axis=1).astype(np.int64)
    return np.ascontiguousarray(wq), np.ascontiguousarray(thq), np.ascontiguousarray(Aq)


def _decode(fmt: TableFormat, wq, thq, Aq):
    w = np.stack([fmt.positions[a].dequantise(wq[:, a]) for a in range(3)], axis=1)
    k = len(fmt.joints)
    th = np.stack([fmt.joints[i].dequantise(thq[:, i]) for i in range(k)], axis=1)
    A = np.stack([Aq[:, i, :].astype(np.float64) * fmt.gain_scale(i) for i in range(k)], axis=1)
    return w, th, A


def float_errors(ws: Workspace, w, theta, A, ts, arm=None) -> tuple[np.ndarray, np.ndarray]:
    """Per-point Cartesian (m) and joint (rad) errors of an unquantised off-grid table (4.1)
    (Cartesian through ``arm``'s FK when given, else the workspace's arm's)."""
    w = np.ascontiguousarray(w, dtype=np.float64)
    idx = float_index(w, ws.origin, [ws.edge] * 3)
    cart = np.empty(len(ts.points))
    joint = np.empty(len(ts.points))
    eval_float_exact(ts.points, ts.theta, (arm if arm is not None else ws.arm).kernel_view, w, idx, np.ascontiguousarray(theta),
                     np.ascontiguousarray(A), cart, joint)
    return cart, joint


class Learner:
    """Stateful learner: ``run(k)`` performs the next k steps (used by :func:`train`)."""

    def __init__(self, ws: Workspace, cfg: LearnConfig, density: Density | None = None, *, start=None,
                 arm=None, fmt: TableFormat | None = None, lscale: float | None = None, prefer=None):
        """``start``: a FixedTable of this cube and lattice to continue from (relearning; its format is
        used); ``arm``: the arm in the loop when it is not the workspace's (a worn or changed arm, an
        :class:`fixedpoint_som.robot.ArmModel`); ``fmt``: the table format when not the workspace's
        (learning from a log, :func:`fixedpoint_som.learning.log_format`; a format of k > 3 joints makes
        the arm's first k joints the table's); ``lscale``: L (m) of the log rule (default LOG_CELL
        lattice cells); ``prefer``: the criterion's gradient, a callable q (N, k) rad -> dc/dq (N, k)
        (e.g. ``redundancy.learning_gradient``), which with ``cfg.eta`` > 0 turns on the changed (2.4)
        (:meth:`refresh_null_target`)."""
        from fixedpoint_som.resources import BYTES_PER_LEARNED_NEURON, require_lattice
        require_lattice(math.prod(cfg.shape), f"learning the {'x'.join(map(str, cfg.shape))} table",
                        per_neuron=BYTES_PER_LEARNED_NEURON)
        self.ws = ws
        self.cfg = cfg
        self.arm = arm
        self.density = density or Uniform(tuple(float(v) for v in ws.origin), ws.edge)
        if start is not None:
            if tuple(start.shape) != tuple(cfg.shape):
                raise ValueError(f"the start table's lattice {start.shape} is not the run's {cfg.shape}")
            if (start.fmt.r_w, start.fmt.r_theta, start.fmt.r_A) != (cfg.r_w, cfg.r_theta, cfg.r_A):
                raise ValueError("the start table's resolutions differ from the run's r_w, r_theta, r_A")
            fmt = start.fmt
        self.fmt = fmt or TableFormat.for_workspace(ws, cfg.r_w, cfg.r_theta, cfg.r_A)
        if (1 << self.fmt.r_w) < max(cfg.shape):
            raise ValueError(f"r_w={cfg.r_w} gives fewer position codes than neurons per axis")
        self.rng = np.random.default_rng([int(cfg.seed), 2])
        self.t = 0
        if start is not None:
            w, th, A = _decode(self.fmt, start.w.astype(np.int64), start.theta.astype(np.int64),
                               start.A.astype(np.int64))
        else:
            w, th, A = initial_state(ws, cfg, self.fmt)
        k = len(self.fmt.joints)
        self.k = k
        if arm is None and ws.arm is None:       # a cube without an arm: log learning only (run_log)
            from fixedpoint_som.robot import PUMA560
            geom = kgeom = PUMA560.kernel_view    # a placeholder view, never moved: run_samples refuses
        else:
            the_arm = arm if arm is not None else ws.arm
            geom = the_arm.kernel_view
            if the_arm.k != k:
                raise ValueError(f"a table of {k} joints learns on an arm answering {k} joints "
                                 f"(ArmModel.with_table_joints); this arm answers {the_arm.k}")
            kgeom = the_arm.table_kernel_view
        self.prefer = prefer
        self._refreshed = False
        crit = cfg.eta > 0
        if crit and prefer is None:
            raise ValueError("eta > 0 needs a criterion (prefer=) whose gradient the changed (2.4) follows")
        if crit and cfg.rule != "two-step":
            raise ValueError("the changed (2.4) learns the self-motion from the two-step rule's fine move; "
                             "choose rule two-step")
        if crit and k == 3:
            raise ValueError("the changed (2.4) moves a table of k > 3 joints along its self-motion; this table "
                             "answers 3 joints (choose them with ArmModel.with_table_joints)")
        if k > 7:
            raise ValueError(f"the learner's rounding events hold tables of at most 7 joints; this table has {k}")
        explore = cfg.explore if cfg.explore is not None else (0.0 if k == 3 else EXPLORE)
        if arm is None and ws.arm is None:
            lims = np.array([[-np.inf, np.inf]] * k)
        else:
            lims = np.array([[j.lower, j.upper] for j in (arm if arm is not None else ws.arm).table_joint_models],
                            dtype=np.float64)
        self.refresh = int(cfg.refresh) or math.prod(cfg.shape)
        reach = float(np.linalg.norm(kgeom.pre[:, :, 3], axis=1).sum() + np.linalg.norm(kgeom.tip))
        jshift = forward_shifts(self.fmt, reach)
        sched = _sched_array(cfg)
        shape = np.array(cfg.shape, dtype=np.int64)
        N = math.prod(cfg.shape)
        etab = np.empty(max(cfg.shape) + 3)
        qbuf = np.empty(N, dtype=np.int64)
        f = self.fmt
        corr = np.int64(TARGETS.index(cfg.target))
        cell = float(lscale) if lscale else LOG_CELL * ws.edge / max(cfg.shape)    # L of the log rule
        grule = np.int64(LK.GAIN_PROJECT if cfg.null_gain == "pinv" else LK.GAIN_ADD)
        if cfg.mode == "int":
            _int_bounds_ok(f)
            if start is not None:
                self.w, self.th, self.A = (np.ascontiguousarray(a.astype(np.int64)) for a in (start.w, start.theta, start.A))
            else:
                self.w, self.th, self.A = _codes(f, w, th, A)
            self.idx = int_index(self.w, f.r_w)
            self.guard = np.int64(max(1, round(cfg.guard_abs / f.positions[0].scale)))
            seedkey = np.uint64(int(splitmix64(np.uint64(int(cfg.seed)))))
            self.view = LK.MotorView(
                self.w, self.idx, shape, sched, cfg.nb_w.params(), etab, qbuf, np.empty(N, dtype=np.int64),
                np.int64(int(Rounding.parse(cfg.rounding))), seedkey, self.th, self.A, cfg.nb_o.params(),
                geom, np.int64(RULES[cfg.rule]), self.guard, float(cfg.guard_rel),
                np.array([p.offset for p in f.positions]), float(f.positions[0].scale), np.int64(f.r_w),
                np.array(f.gain_shift, dtype=np.int64), np.array([j.code_max for j in f.joints], dtype=np.int64),
                np.int64(-(1 << (f.r_A - 1))), np.int64((1 << (f.r_A - 1)) - 1),
                np.array([j.offset for j in f.joints]), np.array([j.scale for j in f.joints]),
                np.int64(max(1, round(cell / f.positions[0].scale)) ** 2), corr,
                np.int64(min(1 << 62, math.floor(cfg.guard_max / f.positions[0].scale))) if math.isfinite(cfg.guard_max)
                else np.int64(1 << 62), kgeom, np.zeros(k), np.zeros((N, k), dtype=np.int64), np.int64(crit),
                np.int64(round(explore / _mean_scale(f))), np.int64(null_bits(f)),
                np.ascontiguousarray([[int(np.clip(np.rint((v - j.offset) / j.scale), 0, j.code_max)) for v in lim]
                                      for j, lim in zip(f.joints, lims)], dtype=np.int64),
                np.zeros((N, 3, k), dtype=np.int64), np.array(jshift, dtype=np.int64),
                np.zeros((N if crit and cfg.null_gain != "none" else 0, k, 3), dtype=np.int64),
                np.array(f.gain_shift, dtype=np.int64) - min(f.gain_shift), np.int64(max(jshift)),
                np.int64((1 << JF_BITS) - 1), np.int64(LK.rate_code(FORWARD_RATE, 1.0)), np.zeros(k, dtype=np.int64),
                gain_rule=grule, gain_weights=gain_weights(f, "int"),
                gain_bits=np.int64(gain_bits(f) if crit and cfg.null_gain == "pinv" else 12))
            if crit:
                _int_bounds_ok(f, criterion=True, fmax=max(jshift))
        else:
            self.w, self.th, self.A = np.ascontiguousarray(w), np.ascontiguousarray(th), np.ascontiguousarray(A)
            self.idx = float_index(self.w, ws.origin, [ws.edge] * 3)
            z3 = np.zeros(3)
            zk = np.zeros(k)
            zi = np.zeros(k, dtype=np.int64)
            # a k-joint table's joints stay inside its formats, as the integer codes do; three joints: unbounded
            jlo = np.array([j.value_min if k > 3 else -np.inf for j in f.joints])
            jhi = np.array([j.value_max if k > 3 else np.inf for j in f.joints])
            seedkey = np.uint64(int(splitmix64(np.uint64(int(cfg.seed))))) if explore else np.uint64(0)
            self.view = LK.MotorView(
                self.w, self.idx, shape, sched, cfg.nb_w.params(), etab, qbuf, np.empty(N), np.int64(0),
                seedkey, self.th, self.A, cfg.nb_o.params(), geom, np.int64(RULES[cfg.rule]),
                float(cfg.guard_abs), float(cfg.guard_rel), z3, 1.0, np.int64(0), zi, jhi, np.int64(0),
                np.int64(0), zk, zk, float(cell * cell), corr, float(cfg.guard_max), kgeom, np.zeros(k),
                np.zeros((N, k)), np.int64(crit), float(explore), np.int64(0), np.ascontiguousarray(lims),
                np.zeros((N, 3, k)), np.zeros(k, dtype=np.int64), np.zeros((N if crit and cfg.null_gain != "none" else 0, k, 3)),
                np.zeros(k, dtype=np.int64), np.int64(0), 0.0, FORWARD_RATE, jlo,
                gain_rule=grule, gain_weights=gain_weights(f, "float"))
        assert self.idx.coords is self.w       # the kernels move the prototypes of the index in place
        self.rest_moves = 0
        if crit and start is None:
            self.view.Jf[...] = self.rest_forward(explore if explore > 0 else EXPLORE)[None]
        # kept for the tests and the references
        self.sched, self.nb_w, self.nb_o, self.shape = sched, cfg.nb_w.params(), cfg.nb_o.params(), shape

    def run(self, k: int) -> None:
        """The next k steps with inputs drawn from the density."""
        k = int(k)
        if k <= 0:
            return
        self.run_samples(self.density.sample(self.rng, k))

    def run_samples(self, x) -> None:
        """The next len(x) steps on the given inputs x (M, 3) m (inside the cube)."""
        if self.arm is None:
            self.ws.require_arm("learning with the robot in the loop")
        x = np.ascontiguousarray(x, dtype=np.float64)
        run = LK.kernels(self.view).motor_steps
        for a, b in self._pieces(len(x)):
            run(x[a:b], np.int64(self.t), self.view)
            self.t += b - a

    def run_log(self, x, q) -> None:
        """The next len(x) steps on logged pairs: positions x (M, 3) m (inside the cube) and the joint
        values q (M, 3) (rad, m for prismatic) that reached them -- no robot move (the log rule,
        :func:`fixedpoint_som.learning._kernels.log_estimates`)."""
        if self.view.crit:
            raise ValueError("a robot's log has no fine moves to learn the self-motion from: the changed (2.4) "
                             "needs the robot in the loop")
        rows = np.ascontiguousarray(np.concatenate([np.asarray(x, dtype=np.float64).reshape(-1, 3),
                                                    np.asarray(q, dtype=np.float64).reshape(-1, self.k)], axis=1))
        run = LK.kernels(self.view).log_steps
        for a, b in self._pieces(len(rows)):
            run(rows[a:b], np.int64(self.t), self.view)
            self.t += b - a

    def _pieces(self, M: int):
        """Split the next M steps at the criterion's refresh steps (every ``refresh`` global steps, from step 0),
        refreshing :meth:`refresh_null_target` there: the result does not depend on the chunking."""
        if not self.view.crit:
            if M:
                yield 0, M
            return
        a, end = 0, self.t + M
        while self.t < end:          # the caller runs each piece (advancing self.t) before the next is made
            if self.t % self.refresh == 0 or not self._refreshed:
                self.refresh_null_target()
            b = a + min(end - self.t, self.refresh - self.t % self.refresh)
            yield a, b
            a = b

    def refresh_null_target(self) -> None:
        """The criterion's data U (N, k) of every neuron from the current table (integer: nearest, within
        +-2^r_theta): the step that :func:`fixedpoint_som.learning._kernels.null_step` projects onto each winner's
        self-motion.  The capped Newton step in each of :func:`newton_directions`' directions of the learned
        self-motion (:func:`null_basis`), each limited so that the neuron's cell answers inside the joint limits
        (:func:`cell_limited_step`, from where the previous directions' steps left the posture); one direction
        (k = 4): :func:`null_target`'s gradient form where the step is not limited, more: the step itself."""
        _, th, A = self.float_state()
        D = np.array([j.scale for j in self.fmt.joints]) if self.cfg.mode == "int" else np.ones(self.k)
        c, g = _criterion(self.prefer, th)
        E = null_basis(self.forward_rad())
        V, Hd = newton_directions(null_curvature(self.prefer, th, E), E, g, self.cfg.null_cap)
        lim = np.array([[j.value_min, j.value_max] for j in self.fmt.joints])
        cell = self.ws.edge / np.array(self.cfg.shape)
        d = V.shape[1]
        U = np.zeros(th.shape)
        at = th
        for i in range(d):
            n, H = V[:, i], Hd[:, i]
            # the Newton step along n (rad), limited so that the neuron's cell answers inside the limits
            step = np.where(H > 0, -float(self.cfg.eta) * np.einsum("na,na->n", n, g) / np.where(H > 0, H, 1.0), 0.0)
            limited = np.clip(cell_limited_step(at, A, n, step, lim, cell), -self.cfg.null_cap, self.cfg.null_cap)
            if d == 1:        # one direction: the gradient's form, which the kernel projects onto its own n
                U = null_target(g, n, H, D, self.cfg.eta, self.cfg.null_cap)
                moved = limited != step
                U[moved] = limited[moved, None] * n[moved] / D[None, :]
            else:             # more: the step itself, inside the self-motion the kernel projects onto
                U = U + limited[:, None] * n / D[None, :]
                at = at + limited[:, None] * n
        if self.cfg.null_gain == "derivative" and self.t >= GAIN_START * self.cfg.steps:
            UA = null_gain_target(self.prefer, th, A, V, Hd, D, self.cfg.eta, GAIN_CAP)
            if self.cfg.mode == "int":
                f = self.fmt
                UA = UA * (f.positions[0].scale * 2.0 ** min(f.gain_shift))
                lim = float(1 << f.r_A)
                UA = np.rint(np.clip(UA, -lim, lim)).astype(np.int64)
            self.view.null_gain[...] = UA
        if self.cfg.mode == "int":
            lim = float(1 << self.fmt.r_theta)
            U = np.rint(np.clip(U, -lim, lim)).astype(np.int64)
        self.view.null_target[...] = U
        self._refreshed = True

    def rest_forward(self, delta: float) -> np.ndarray:
        """The forward Jacobian (3, k) at the rest pose (:func:`rest_posture`), in the kernel's units, from 2 k robot
        moves there: each joint a moved by -d_a and +d_a alone (d_a = ``delta`` rad, integer: its nearest joint
        codes, at least one), column a = (x(+d_a) - x(-d_a)) / (2 d_a) as the robot's sensor reads it (integer:
        the extended sensor's codes, brought to position LSB per joint LSB times 2^F_a, nearest, within +-jmax).

        Every neuron starts at the rest pose, so this is every neuron's J_c at step 0: the self-motion's direction
        is known from the first step, and the criterion's step follows the branch the rest pose names instead of a
        direction the first few fine moves happen to leave unexplored (with J_c = 0 at the start the postures
        drift along the self-motion by A_c's unlearned null part during the first ~10^3 steps, and a run ended
        on either branch).  The moves are counted in :attr:`rest_moves` (2 k); they learn nothing else."""
        from fixedpoint_som.robot import fk_vec
        f, k, geom = self.fmt, self.k, self.view.kgeom
        rest = rest_posture(self.cfg, f)
        J = np.zeros((3, k), dtype=np.int64 if self.cfg.mode == "int" else np.float64)
        if self.cfg.mode == "int":
            from fixedpoint_som.formats import position_code
            codes = [int(np.clip(np.rint((v - j.offset) / j.scale), 0, j.code_max)) for v, j in zip(rest, f.joints)]
            rw = f.r_w
            lo, hi = -(1 << rw), (2 << rw) - 1

            def read(c):
                q = np.array([j.offset + j.scale * v for v, j in zip(c, f.joints)])
                x = fk_vec(geom, q)
                return [int(position_code(x[b], f.positions[b].offset, f.positions[b].scale, hi, lo)[0])
                        for b in range(3)]

            jmax = int(self.view.jmax)
            for a, j in enumerate(f.joints):
                d = max(1, int(round(delta / j.scale)))
                cp, cm = list(codes), list(codes)
                cp[a], cm[a] = min(codes[a] + d, j.code_max), max(codes[a] - d, 0)
                xp, xm = read(cp), read(cm)
                den = cp[a] - cm[a]
                for b in range(3):
                    num = (xp[b] - xm[b]) << int(self.view.jshift[a])       # nearest, ties up (exact integers)
                    J[b, a] = max(-jmax, min(jmax, (2 * num + den) // (2 * den)))
        else:
            lo, hi = self.view.tmin, self.view.tmax
            for a in range(k):
                qp, qm = rest.copy(), rest.copy()
                qp[a], qm[a] = min(rest[a] + delta, hi[a]), max(rest[a] - delta, lo[a])
                J[:, a] = (np.array(fk_vec(geom, qp)) - np.array(fk_vec(geom, qm))) / (qp[a] - qm[a])
        self.rest_moves = 2 * k
        return J

    def forward_rad(self) -> np.ndarray:
        """The learned forward Jacobian (N, 3, k) in m/rad (integer: decoded codes)."""
        if self.cfg.mode != "int":
            return self.view.Jf.copy()
        f = self.fmt
        col = np.array([2.0 ** -s * f.positions[0].scale / j.scale for s, j in zip(self.view.jshift, f.joints)])
        return self.view.Jf * col[None, None, :]

    def _encode_forward(self, J):
        if self.cfg.mode != "int":
            return J
        f = self.fmt
        col = np.array([2.0 ** -s * f.positions[0].scale / j.scale for s, j in zip(self.view.jshift, f.joints)])
        return np.rint(J / col[None, None, :]).astype(np.int64)

    def theta_rad(self) -> np.ndarray:
        """The current Theta (N, k) in rad (integer mode: decoded codes)."""
        if self.cfg.mode == "int":
            return np.stack([j.dequantise(self.th[:, i]) for i, j in enumerate(self.fmt.joints)], axis=1)
        return self.th.copy()

    def float_state(self):
        if self.cfg.mode == "int":
            return _decode(self.fmt, self.w, self.th, self.A)
        return self.w.copy(), self.th.copy(), self.A.copy()

    def table(self, extra_meta: dict | None = None) -> FixedTable:
        cfg = self.cfg
        meta = {"source": "learned", "seed": int(cfg.seed), "learning": cfg.to_dict(),
                "schedule": {k: v for k, v in cfg.to_dict().items() if k in ("gamma_w", "nb_w", "gamma_o", "nb_o")},
                "density": self.density.to_dict(), "steps_done": int(self.t)}
        if self.view.crit:
            meta["redundancy"] = {"criterion": getattr(self.prefer, "name", "user"), "learned": "changed (2.4)",
                                  "joints": list((self.arm or self.ws.arm).table_joint_indices)}
        meta.update(extra_meta or {})
        f = self.fmt
        if cfg.mode == "int":
            return FixedTable(self.ws, cfg.shape, f, np.ascontiguousarray(self.w.astype(f.w_dtype)),
                              np.ascontiguousarray(self.th.astype(f.theta_dtype)),
                              np.ascontiguousarray(self.A.astype(f.A_dtype)), meta)
        ft = FloatTable(self.ws, cfg.shape, self.w.copy(), self.th.copy(), self.A.copy())
        return quantise_table(ft, f.r_w, f.r_theta, f.r_A, fmt=f, meta=meta)

    def errors(self, ts) -> tuple[np.ndarray, np.ndarray]:
        """Errors of the current state on a test set: integer lookup (int mode) or float (4.1)."""
        if self.cfg.mode == "int":
            from fixedpoint_som.measure import errors_fixed
            if self.arm is not None:
                from fixedpoint_som.learning.logdata import arm_errors
                return arm_errors(self.table(), self.arm, ts.points, ts.theta)
            return errors_fixed(self.table(), ts, search="exact")
        return float_errors(self.ws, self.w, self.th, self.A, ts, self.arm)


def train(ws: Workspace, cfg: LearnConfig, density: Density | None = None, curve_every: int = 0,
          curve_set=None, chunk: int = 20_000, progress=None, fmt: TableFormat | None = None,
          prefer=None) -> LearnResult:
    """Learn a table by executing positioning movements (robot in the loop).

    Parameters
    ----------
    ws : the workspace cube.
    cfg : :class:`LearnConfig` (lattice, steps, rule, mode, bits, rounding, schedules, init, seed).
    density : input density p(x) (default uniform over the cube).
    curve_every : if > 0, evaluate every ``curve_every`` steps (and at 0 and the end) on
        ``curve_set`` (a :class:`fixedpoint_som.measure.TestSet`; default: the protocol's
        points with 5000 random points, seed 12345): Cartesian mean/max error in mm.
    chunk : steps per jitted call (the schedule depends on the global step only,
        so results do not depend on the chunking).
    progress : callable(k) told after every k steps.
    fmt, prefer : a k-joint table's format (:func:`k_joint_format`) and criterion (:class:`Learner`).
    """
    from fixedpoint_som.measure import summarise, test_points
    lr = Learner(ws, cfg, density, fmt=fmt, prefer=prefer)
    curve = []
    marks = set()
    if curve_every and curve_every > 0:
        curve_set = curve_set or test_points(ws, cfg.shape, 5000, 12345)
        marks = set(range(0, cfg.steps, int(curve_every))) | {cfg.steps}

    def record():
        st = summarise(*lr.errors(curve_set))
        curve.append({"steps": lr.t, "steps_per_neuron": lr.t / math.prod(cfg.shape),
                      "e_mean_mm": st["e_mean_mm"], "e_max_mm": st["e_max_mm"], "e_rms_mm": st["e_rms_mm"]})

    stops = sorted(set(range(0, cfg.steps, chunk)) | marks | {cfg.steps})
    for a, b in zip(stops[:-1], stops[1:]):
        if a in marks:
            record()
        lr.run(b - a)
        if progress:
            progress(b - a)
    if cfg.steps in marks:
        record()
    w, th, A = lr.float_state()
    return LearnResult(lr.table(), w, th, A, curve)


# -- a learning run from plain option values (what ``fpsom train`` passes through) ------------------

STEPS_PER_NEURON = 500
"""Default run length: 500 learning steps per neuron."""


class ScheduleOptionError(ValueError):
    """A schedule value of :func:`config_from_options` that cannot be used.

    ``parameter`` names the :class:`LearnConfig` schedule (``gamma_w``, ``sigma_w``,
    ``gamma_o`` or ``sigma_o``), ``text`` is the value given, ``reason`` why it fails.
    """

    def __init__(self, parameter: str, text, reason: str):
        super().__init__(f"{parameter}: {reason}")
        self.parameter, self.text, self.reason = parameter, text, reason


def config_from_options(shape, steps=None, rule: str = "two-step", mode: str = "float", r_w: int = 16,
                        r_theta: int = 16, r_A: int = 16, rounding: str = "stochastic", seed: int = 0,
                        gamma_w=None, sigma_w=None, gamma_o=None, sigma_o=None, nb_kind: str = "gaussian",
                        cutoff: float = 3.0, init_w: str = "grid", rest_pose=None, a_init: float = 0.2,
                        guard_abs: float = 1e-5, target: str = "estimate", guard_max: float = math.inf) -> LearnConfig:
    """A :class:`LearnConfig` from plain values: schedules as text, widths and kinds apart.

    ``steps`` None: :data:`STEPS_PER_NEURON` per neuron.  Each schedule text (see
    :func:`fixedpoint_som.learning.parse_schedule`) replaces the corresponding default of
    :func:`default_schedules`; ``sigma_w``/``sigma_o`` are the widths of the (2.2)/(2.4)
    neighbourhoods, both of kind ``nb_kind`` with cut-off ``cutoff``.  Raises
    :class:`ScheduleOptionError` for a schedule text that cannot be used.
    """
    from fixedpoint_som.learning.lattice import parse_schedule
    shp = parse_shape(shape)
    T = steps or STEPS_PER_NEURON * math.prod(shp)
    d = default_schedules(shp, T)

    def sched(name, text, default):
        if not text:
            return default
        try:
            return parse_schedule(text, T)
        except ValueError as exc:
            raise ScheduleOptionError(name, text, str(exc)) from None

    gw = sched("gamma_w", gamma_w, d["gamma_w"])
    go = sched("gamma_o", gamma_o, d["gamma_o"])
    sw = sched("sigma_w", sigma_w, d["nb_w"].width)
    so = sched("sigma_o", sigma_o, d["nb_o"].width)
    return LearnConfig(shape=shp, steps=T, rule=rule, mode=mode, r_w=r_w, r_theta=r_theta, r_A=r_A,
                       rounding=rounding, gamma_w=gw, nb_w=Neighbourhood(nb_kind, sw, cutoff), gamma_o=go,
                       nb_o=Neighbourhood(nb_kind, so, cutoff), init_w=init_w, rest_pose=rest_pose,
                       a_init=a_init, guard_abs=guard_abs, seed=seed, target=target,
                       guard_max=guard_max)
