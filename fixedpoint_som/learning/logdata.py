"""Learning from a robot's logged data (issue 16, point 4) and the measures that need no arm model.

A log is a CSV file with a header line and the columns q1,q2,q3,x,y,z: the joint values the robot
was at (in the arm file's units when an arm is given, :meth:`ArmModel.from_file_units`; radians,
metres for a prismatic joint, without one) and the measured position of the table's point (metres).
Every row must be six finite numbers; a malformed row is refused with its line number
(:class:`fixedpoint_som.fileio.PointsError`).  A position outside the cube by at most the sensor
tolerance (:data:`SENSOR_TOLERANCE`, 0.1 mm, or as given) is used on the cube's face, one farther out
is skipped; both are counted and reported in one line (:func:`admit_to_cube`), never silently.

A learning step costs no robot move here, so the run length is the optimiser's choice, not the log's:
:func:`log_learning_steps` presents a short log again, in shuffled epochs (:func:`epoch_indices`),
until the run is as long as robot-in-the-loop learning's default (its schedules need about that many
steps per neuron), and a long log once, every row used; then :func:`log_rest_steps` more with w at rest
(the prototypes frozen while Theta and A average the rows).  A log too long to hold in memory:
:func:`train_from_log_stream`, chunk by chunk in the log's order.

The log rule (:func:`fixedpoint_som.learning._kernels.log_estimates`) replaces the robot's move of
the robot-in-the-loop step by the logged pair (q, x): with dv = x - w_c and the table's prediction
e = q - (Theta_c + A_c dv) (4.1), the estimates are the normalised-LMS step on the regressor (1, dv/L),
L one lattice cell:  Theta*_c = Theta_c + e L^2/(L^2 + |dv|^2),  A*_c = A_c + e dv^T/(L^2 + |dv|^2),
which (2.4) then spreads over the output neighbourhood as in robot learning.  No forward or inverse
kinematics is used: the table's joint storage ranges and gain shifts come from the log itself
(:func:`log_format`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.fileio import PointsError, read_points
from fixedpoint_som.formats import FixedFormat
from fixedpoint_som.table import GAIN_MARGIN, THETA_PAD, TableFormat

LOG_COLUMNS = ("q1", "q2", "q3", "x", "y", "z")


def read_log(source, arm=None) -> tuple[np.ndarray, np.ndarray]:
    """(x (M, 3) m, q (M, 3) model units) of a log file (module docstring).

    ``arm``: the :class:`fixedpoint_som.robot.ArmModel` whose file units the joint columns are in
    (None: radians / metres as given).  Raises :class:`PointsError` with the line number.
    """
    rows = read_points(source, columns=6)
    q = rows[:, :3]
    if arm is not None:
        q = np.asarray(arm.from_file_units(q), dtype=np.float64)
    return np.ascontiguousarray(rows[:, 3:]), np.ascontiguousarray(q)


SENSOR_TOLERANCE = 1e-4
"""Default sensor tolerance (m): a logged position at most this far outside the cube (Chebyshev distance
to the cube, 0.1 mm) is taken as the sensor's error at the face and used there; one farther out is skipped."""


@dataclass(frozen=True)
class CubeAdmission:
    """How a log's positions met the cube [origin, origin + edge]^3 (:func:`admit_to_cube`).

    ``inside`` rows lie in the cube, ``clamped`` rows lie outside by at most ``tolerance`` m (used on the
    cube's face), ``skipped`` rows lie farther out (not used); ``first_skipped`` is the first skipped data
    row (1-based; None if none) and ``farthest_m`` the largest distance outside of any row (m).
    """

    inside: int
    clamped: int
    skipped: int
    tolerance: float
    first_skipped: int | None = None
    farthest_m: float = 0.0

    @property
    def used(self) -> int:
        return self.inside + self.clamped

    def line(self) -> str:
        """The one line that reports it (every row accounted for)."""
        s = (f"log rows: {self.inside} inside the cube, {self.clamped} outside by at most the sensor tolerance "
             f"{self.tolerance * 1e3:g} mm (used on the cube's face), {self.skipped} farther out (skipped)")
        if self.skipped:
            s += f", the first at data row {self.first_skipped}, the farthest {self.farthest_m * 1e3:.3g} mm out"
        return s

    def to_dict(self) -> dict:
        return {"inside": self.inside, "clamped": self.clamped, "skipped": self.skipped,
                "sensor_tolerance_m": self.tolerance}


def admit_to_cube(x, origin, edge, tolerance: float = SENSOR_TOLERANCE):
    """The logged positions x (M, 3) m against the cube [origin, origin + edge]^3, within a sensor tolerance.

    A row outside the cube by at most ``tolerance`` m (its largest per-axis distance to the cube) is
    moved onto the cube's face (the nearest point of the cube) and used; a row farther out is skipped.
    Returns (x_used (K, 3), keep (M,) bool: the rows used, in order, :class:`CubeAdmission`).
    Raises :class:`PointsError` when no row is left.
    """
    used, keep, adm = _admission(x, origin, edge, tolerance)
    if not keep.any():
        raise PointsError(f"no logged position lies in the cube (origin {tuple(round(float(v), 6) for v in origin)} m, "
                          f"edge {float(edge):g} m) or within the sensor tolerance {adm.tolerance * 1e3:g} mm of it")
    return used, keep, adm


def _admission(x, origin, edge, tolerance):
    """:func:`admit_to_cube` without the refusal of a log with no row left (a chunk of a streamed log)."""
    tol = float(tolerance)
    if not (math.isfinite(tol) and tol >= 0):
        raise PointsError(f"the sensor tolerance must be a non-negative length (m), got {tolerance!r}")
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    lo = np.asarray(origin, dtype=np.float64)
    hi = lo + float(edge)
    out = np.maximum(np.maximum(lo - x, x - hi), 0.0).max(axis=1)     # Chebyshev distance to the cube
    keep = out <= tol
    clamped = int(np.count_nonzero(keep & (out > 0)))
    skipped = int(np.count_nonzero(~keep))
    adm = CubeAdmission(int(np.count_nonzero(out == 0)), clamped, skipped, tol,
                        int(np.argmin(keep)) + 1 if skipped else None, float(out.max()) if len(out) else 0.0)
    return np.ascontiguousarray(np.clip(x[keep], lo, hi)), keep, adm


def log_learning_steps(rows: int, shape) -> int:
    """Learning steps of a log of ``rows`` usable rows for a lattice ``shape``: max(rows, STEPS_PER_NEURON N).

    Rows are the information, steps the optimiser's budget: a learning step costs no robot move here,
    so a short log is presented again (in shuffled epochs, :func:`train_from_log`) until the run is as
    long as robot-in-the-loop learning's default, whose schedules (2.2, 2.4) need about that many
    steps per neuron to converge (docs/learning.md); a longer log is presented once, every row used.
    """
    from fixedpoint_som.learning.motor import STEPS_PER_NEURON
    from fixedpoint_som.table import parse_shape
    return max(int(rows), STEPS_PER_NEURON * math.prod(parse_shape(shape)))


LOG_REST = 500
"""Steps per neuron of log learning's last phase, w at rest (:func:`log_rest_steps`)."""
LOG_REST_TAU = 100
"""Time constant (steps per neuron) of the harmonic decay of (2.4)'s rate while w is at rest."""
LOG_REST_STAIRS = 10
"""The rest's harmonic decay in equal stairs of constant rate (set by step counts, so chunking never matters)."""


def log_rest_steps(shape) -> int:
    """Steps of log learning's last phase for a lattice ``shape``: LOG_REST per neuron.

    After the schedules' ``cfg.steps`` steps, (2.2) is frozen (w at rest, gamma FROZEN_GAMMA_W, integer rate
    code 0), (2.4) keeps its final width, and its rate decays harmonically from its final value g,
    g tau / (tau + s) at s steps into the rest (tau = LOG_REST_TAU per neuron, in LOG_REST_STAIRS stairs,
    :func:`rest_rates`): Theta and A average the log's rows against prototypes that no longer move.  The
    default schedules hold (2.2)'s rate at 1e-4 after their first fifth, so w keeps moving by 1e-4 (x - w)
    per win, and (2.4) at its final rate 0.02 follows it ~50 wins behind: with a log of 0.1 mm noise at
    n = 40 that cost 1.43x the robot-in-the-loop mean (0.0319 against 0.0224 mm; 0.0231 mm with a
    noiseless log).  Lowering (2.4)'s final rate with w still moving made it worse (0.0418 mm); with w at
    rest, a constant rate gave 0.0270 mm and the harmonic decay 0.0259 mm (docs/learning.md).
    """
    from fixedpoint_som.table import parse_shape
    return LOG_REST * math.prod(parse_shape(shape))


def rest_rates(shape) -> list[tuple[int, float]]:
    """The rest's stairs: (first step into the rest, factor of (2.4)'s final rate) for each, the factor
    tau / (tau + s) at the stair's middle s (:func:`log_rest_steps`)."""
    from fixedpoint_som.table import parse_shape
    N = math.prod(parse_shape(shape))
    T, tau = LOG_REST * N, LOG_REST_TAU * N
    starts = [T * j // LOG_REST_STAIRS for j in range(LOG_REST_STAIRS)]
    ends = starts[1:] + [T]
    return [(a, tau / (tau + 0.5 * (a + b))) for a, b in zip(starts, ends)]


def _come_to_rest(lr, factor: float) -> None:
    """From the learner's current step on: (2.2) frozen, (2.4)'s width held at its value at ``cfg.steps``, its
    rate at ``factor`` times its value there."""
    from fixedpoint_som.learning.lattice import Schedule, parse_schedule
    from fixedpoint_som.learning.relearn import FROZEN_GAMMA_W
    cfg, t = lr.cfg, float(lr.cfg.steps)
    lr.sched[0][:] = parse_schedule(FROZEN_GAMMA_W, 1).params()
    lr.sched[2][:] = Schedule("constant", factor * float(cfg.gamma_o.value(t)[0])).params()
    lr.sched[3][:] = Schedule("constant", float(cfg.nb_o.width.value(t)[0])).params()


def epoch_indices(rows: int, steps: int, seed: int, chunk: int):
    """The row indices of ``steps`` steps over a log of ``rows`` rows, in chunks of at most ``chunk``.

    Shuffled epochs: each epoch is a permutation of all rows (seeded by ``seed``), so every row is used
    floor(steps / rows) or ceil(steps / rows) times -- never left out by chance as with draws with
    replacement (which miss a fraction 1/e of the rows in one pass).
    """
    rng = np.random.default_rng([int(seed), 3])
    left = int(steps)
    perm, at = rng.permutation(rows), 0
    while left > 0:
        if at == rows:
            perm, at = rng.permutation(rows), 0
        k = min(chunk, left, rows - at)
        yield perm[at:at + k]
        at += k
        left -= k


def local_gains(x, q, k: int = 16, probes: int = 500, pool: int = 20000, seed: int = 0) -> np.ndarray:
    """Estimated largest |dq_i/dx_j| per joint row i (3,) (rad/m) from local affine fits to the log.

    ``probes`` rows, each fitted by least squares over its ``k`` nearest neighbours (in x) among
    ``pool`` rows (the whole log when smaller); seeded.
    """
    rng = np.random.default_rng(seed)
    M = len(x)
    pi = rng.choice(M, size=min(pool, M), replace=False)
    px, pq = x[pi], q[pi]
    g = np.zeros(3)
    for r in rng.choice(len(px), size=min(probes, len(px)), replace=False):
        d = np.sum((px - px[r]) ** 2, axis=1)
        nb = np.argpartition(d, min(k, len(px) - 1))[:k + 1]
        X = np.concatenate([np.ones((len(nb), 1)), px[nb] - px[r]], axis=1)
        if np.linalg.matrix_rank(X) < 4:
            continue
        coef, *_ = np.linalg.lstsq(X, pq[nb], rcond=None)
        g = np.maximum(g, np.abs(coef[1:].T).max(axis=1))
    if not np.all(g > 0):
        raise PointsError("the log's positions do not span three dimensions near any probe: cannot estimate A")
    return g


def log_format(origin, edge, x, q, r_w: int, r_theta: int, r_A: int) -> TableFormat:
    """The table format of a table learned from a log, with no arm model.

    Positions: the cube, as :meth:`TableFormat.for_workspace`.  Joints: the logged range of each
    joint widened by THETA_PAD on each side.  Gain shifts: from :func:`local_gains` times
    GAIN_MARGIN, as the workspace's format does from the Jacobian.
    """
    scale_x = float(edge) / ((1 << r_w) - 1)
    pos = tuple(FixedFormat(r_w, False, scale_x, float(o)) for o in origin)
    joints = []
    for i in range(3):
        lo, hi = float(q[:, i].min()), float(q[:, i].max())
        if not hi > lo:
            raise PointsError(f"joint q{i + 1} takes one value only in the log: no range to store")
        pad = THETA_PAD * (hi - lo)
        joints.append(FixedFormat.spanning(lo - pad, hi + pad, r_theta))
    gmax_code = (1 << (r_A - 1)) - 1
    gains = local_gains(x, q)
    shifts = tuple(int(math.floor(math.log2(gmax_code / (gains[i] * GAIN_MARGIN * scale_x / joints[i].scale))))
                   for i in range(3))
    return TableFormat(r_w, r_theta, r_A, pos, tuple(joints), shifts)


def _gains(table) -> np.ndarray:
    """The table's A (N, 3, 3) in rad/m."""
    f = table.fmt
    return np.stack([table.A[:, i, :].astype(np.float64) * f.gain_scale(i) for i in range(3)], axis=1)


def heldout_errors(table, x, q, search: str = "auto") -> dict:
    """Errors of a table on held-out logged rows, with no arm model.

    Joint error: max_i |Theta_i(x) - q_i| (rad).  Locally linearised Cartesian error: the winner's
    own A_c (= an estimate of dq/dx) inverted, |A_c^{-1} (Theta(x) - q)| (m), i.e. how far the
    arm would land from x to first order.  Returns per-row arrays ``joint``, ``cart_lin`` and the
    count of rows whose A_c is singular (``singular``; their cart_lin is NaN).
    """
    from fixedpoint_som.lookup import decode_joints, lookup_given_winners, winners
    win = winners(table, x, search)
    codes, _ = lookup_given_winners(table, x, win)
    th = decode_joints(table, codes)
    d = th - q
    joint = np.abs(d).max(axis=1)
    A = _gains(table)[win]
    cart = np.full(len(x), np.nan)
    ok = np.abs(np.linalg.det(A)) > 1e-300
    cart[ok] = np.linalg.norm(np.linalg.solve(A[ok], d[ok][:, :, None])[:, :, 0], axis=1)
    return {"joint": joint, "cart_lin": cart, "singular": int((~ok).sum())}


def arm_errors(table, arm, points, true_theta=None) -> tuple[np.ndarray, np.ndarray]:
    """Cartesian error |FK_arm(Theta(x)) - x| (m) of a table's integer lookup through ``arm`` (any
    :class:`ArmModel`, e.g. a worn one), and the joint error max_i |Theta_i - true_i| (rad; NaN without
    ``true_theta``)."""
    from fixedpoint_som.lookup import lookup
    x = np.ascontiguousarray(points, dtype=np.float64)
    th, _ = lookup(table, x, search="exact")
    cart = np.linalg.norm(np.asarray(arm.fk(th)) - x, axis=1)
    joint = (np.abs(th - true_theta).max(axis=1) if true_theta is not None else np.full(len(x), np.nan))
    return cart, joint


def train_from_log(ws, cfg, x, q, fmt: TableFormat | None = None, arm=None, lscale: float | None = None,
                   chunk: int = 20_000, progress=None, source: str | None = None,
                   tolerance: float = SENSOR_TOLERANCE, rest: int | None = None):
    """Learn a table from logged pairs (x (M, 3) m, q (M, 3)) with no arm model.

    The positions are admitted to the cube first (:func:`admit_to_cube` with the sensor ``tolerance``:
    rows just outside are used on the face, rows farther out skipped; the counts are recorded in
    ``meta["log"]["admission"]``).  ``cfg.steps`` steps, presented in shuffled epochs over the used rows
    (seed ``cfg.seed``, :func:`epoch_indices`); :func:`log_learning_steps` is the default run length the
    command line uses.  Then ``rest`` steps more (default :func:`log_rest_steps`; 0: none), the epochs
    continued, with w at rest and (2.4) at its final width and a decaying rate.  The format is :func:`log_format` of the log unless ``fmt`` is given.  ``arm`` is
    only recorded (the robot is never moved).  Returns a :class:`fixedpoint_som.learning.LearnResult`
    (no curve).  A log too long to hold in memory: :func:`train_from_log_stream`.
    """
    q = np.ascontiguousarray(q, dtype=np.float64)
    x, keep, adm = admit_to_cube(x, ws.origin, ws.edge, tolerance)
    q = np.ascontiguousarray(q[keep])
    fmt = fmt or log_format(ws.origin, ws.edge, x, q, cfg.r_w, cfg.r_theta, cfg.r_A)
    rest = log_rest_steps(cfg.shape) if rest is None else int(rest)
    if rest < 0:
        raise ValueError(f"rest must be a non-negative number of steps, got {rest!r}")
    pairs = ((x[i], q[i]) for i in epoch_indices(len(x), cfg.steps + rest, cfg.seed, chunk))
    return _log_result(_learn_pairs(ws, cfg, fmt, arm, lscale, pairs, progress), source, len(keep), lscale, arm, adm,
                       "shuffled epochs")


def train_from_log_stream(ws, cfg, chunks, fmt: TableFormat, arm=None, lscale: float | None = None, progress=None,
                          source: str | None = None, tolerance: float = SENSOR_TOLERANCE):
    """Learn a table from a log presented once, chunk by chunk, in its own order (a log too long to hold in memory).

    ``chunks``: an iterable of (x (k, 3) m, q (k, 3)) pairs, the log in order.  Each chunk is admitted to
    the cube as in :func:`train_from_log` (the counts summed over the log, data rows numbered over the
    whole log) and its used rows are learned in order, one step each: the log's order is the order of
    the steps (a log of independent samples is in random order already; a trajectory log should be
    shuffled by the caller).  The schedules run over ``cfg.steps`` steps; the rows beyond it are learned
    with w at rest and (2.4) at its final width and a decaying rate, as :func:`train_from_log`'s last
    :func:`log_rest_steps` (so ``cfg.steps`` = the rows less :func:`log_rest_steps` for the same phases),
    and ``meta["steps_done"]`` records how many steps ran.  ``fmt`` is required, e.g. :func:`log_format` of
    the log's first million rows; a joint value outside its joint range is refused
    (:class:`PointsError` with the data row), never saturated silently.
    """
    lo_q = np.array([j.value_min for j in fmt.joints])
    hi_q = np.array([j.value_max for j in fmt.joints])
    totals = {"inside": 0, "clamped": 0, "skipped": 0, "first": None, "far": 0.0, "rows": 0}

    def admitted():
        for x, q in chunks:
            q = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 3)
            if len(q) != len(np.asarray(x).reshape(-1, 3)):
                raise ValueError(f"a chunk of the log has {len(np.asarray(x).reshape(-1, 3))} positions but {len(q)} joint rows")
            xu, keep, a = _admission(x, ws.origin, ws.edge, tolerance)
            qu = q[keep]
            bad = np.flatnonzero(np.any((qu < lo_q) | (qu > hi_q), axis=1))
            if len(bad):
                row = totals["rows"] + int(np.flatnonzero(keep)[bad[0]]) + 1
                raise PointsError(f"data row {row}: joint values {qu[bad[0]].tolist()} outside the table format's "
                                  f"joint ranges; give a format spanning the whole log")
            if a.skipped and totals["first"] is None:
                totals["first"] = totals["rows"] + a.first_skipped
            for k in ("inside", "clamped", "skipped"):
                totals[k] += getattr(a, k)
            totals["far"] = max(totals["far"], a.farthest_m)
            totals["rows"] += len(q)
            if len(xu):
                yield xu, qu

    lr = _learn_pairs(ws, cfg, fmt, arm, lscale, admitted(), progress)
    adm = CubeAdmission(totals["inside"], totals["clamped"], totals["skipped"], float(tolerance), totals["first"],
                        totals["far"])
    if adm.used == 0:
        raise PointsError(f"no logged position lies in the cube or within the sensor tolerance "
                          f"{float(tolerance) * 1e3:g} mm of it")
    return _log_result(lr, source, totals["rows"], lscale, arm, adm, "log order, once")


def _learn_pairs(ws, cfg, fmt, arm, lscale, pairs, progress):
    """A :class:`Learner` of ``fmt`` run on the (x, q) pairs in order (the loop of both log learners); from step
    ``cfg.steps`` on, w at rest (:func:`log_rest_steps`, the stairs of :func:`rest_rates`)."""
    from fixedpoint_som.learning.motor import Learner
    lr = Learner(ws, cfg, fmt=fmt, arm=arm, lscale=lscale)
    stairs = [(cfg.steps + a, f) for a, f in rest_rates(cfg.shape)]
    for x, q in pairs:
        done = 0
        while done < len(x):
            while stairs and stairs[0][0] <= lr.t:           # a stair begins here
                _come_to_rest(lr, stairs.pop(0)[1])
            k = len(x) - done if not stairs else min(len(x) - done, stairs[0][0] - lr.t)
            lr.run_log(x[done:done + k], q[done:done + k])
            done += k
        if progress:
            progress(len(x))
    return lr


def _log_result(lr, source, rows, lscale, arm, adm, order):
    from fixedpoint_som.learning.motor import LearnResult
    w, th, A = lr.float_state()
    tb = lr.table({"log": {
        "file": source, "rows": int(rows), "rule": "log-nlms", "lscale_m": lscale,
        "arm": arm.name if arm is not None else None, "admission": adm.to_dict(),
        "order": order, "rest_steps": max(0, lr.t - lr.cfg.steps)}})
    return LearnResult(tb, w, th, A, [], adm)


def simulate_log(ws, rows: int, sigma: float = 0.0, seed: int = 0, arm=None) -> tuple[np.ndarray, np.ndarray]:
    """A simulated robot log: (x (rows, 3) m measured, q (rows, 3) model units).

    Targets uniform in the cube, joint values on the workspace's branch (``ws.ik``), the position
    the arm (``arm``, default the workspace's) reaches measured with Gaussian noise of ``sigma`` m
    per axis, clipped to the cube (a sensor of the cube's range); seeded.
    """
    rng = np.random.default_rng([int(seed), 7])
    t = ws.origin + ws.edge * rng.random((int(rows), 3))
    q = np.asarray(ws.ik(t), dtype=np.float64)
    x = np.asarray((arm if arm is not None else ws.arm).fk(q), dtype=np.float64)
    x = x + sigma * rng.standard_normal(x.shape)
    return np.clip(x, ws.origin, ws.origin + ws.edge), q


def log_text(x, q, arm=None) -> str:
    """The CSV text of a log (header q1,q2,q3,x,y,z; joints in ``arm``'s file units, else as given)."""
    qf = np.asarray(arm.to_file_units(q)) if arm is not None else np.asarray(q)
    lines = [",".join(LOG_COLUMNS)]
    lines += [",".join(repr(float(v)) for v in row) for row in np.concatenate([qf, x], axis=1)]
    return "\n".join(lines) + "\n"
