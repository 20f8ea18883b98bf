"""Relearning after a worn joint or a changed link (issue 16, point 5; the paper's "worn-out joints").

The robot-in-the-loop learner (:class:`fixedpoint_som.learning.Learner` with ``start=`` the
nominal table and ``arm=`` the changed arm) continues from a converged table.  Two things
differ from learning from scratch (docs/learning.md, "Relearning"):

* the prototypes w stay where they are (the cube did not change): gamma of (2.2) is
  :data:`FROZEN_GAMMA_W`, whose integer rate code is 0;
* (2.4) as written pulls every neighbour towards the *winner's* estimate Theta*_c, which
  for a converged table differs from the neighbour's own Theta_k by whole cells; relearning
  uses the target ``correction`` instead (:data:`fixedpoint_som.learning.TARGETS`): each
  neighbour moves by the winner's correction Theta*_c - Theta_c (and A*_c - A_c), which spreads
  a smooth change of the arm (an offset zero, a longer link) over the window;
* the joint storage ranges of a converged table end 1 % beyond the cube's joint ranges
  (``THETA_PAD``): a worn joint's zero offset moves the needed values outside and the
  lookup saturates.  :func:`with_headroom` stores the nominal table with ``margin``
  more range per joint (same bits, a slightly coarser LSB), as a table meant for a
  robot that wears should be built.
"""
from __future__ import annotations

import numpy as np

from fixedpoint_som.formats import FixedFormat, quantise
from fixedpoint_som.table import FixedTable, TableFormat

FROZEN_GAMMA_W = "const:1e-9"
"""gamma of (2.2) while relearning: w stays (integer rate code floor(1e-9 h 2^24 + 1/2) = 0)."""

RELEARN_GAMMA_O = "const:0.5"
RELEARN_SIGMA_O = "exp:3:0.3:{quarter}"
RELEARN_MOVES = 20
RELEARN_ROUNDING = "nearest"
RELEARN_HEADROOM = 0.1745
RELEARN_REACH = 2
HOLD_A_GUARD = 1e3
"""The relearning recipe's defaults (docs/learning.md, "Relearning"): one move per step, Theta by (4.2)
towards the winner's correction with A held (the divisor guard of (4.2) at ``HOLD_A_GUARD`` m, longer
than any move, so no column of A*_c is estimated), gamma' 0.5 throughout, sigma' 3 -> 0.3 over the first
quarter ({quarter} = T/4), integer rounding to nearest, 20 moves per neuron; then A from the lattice
gradient of the correction over +-``RELEARN_REACH`` cells (:func:`correction_gradient`); a nominal table
stored with 10 degrees (0.1745 rad) of joint headroom."""


def with_headroom(table: FixedTable, margin: float) -> FixedTable:
    """The table re-stored with every joint's range widened by ``margin`` (rad, m for prismatic) on
    each side: same r_theta, values re-quantised to the nearest code of the wider format."""
    f = table.fmt
    joints = tuple(FixedFormat.spanning(j.value_min - margin, j.value_max + margin, f.r_theta) for j in f.joints)
    # same gain shifts: the gain LSB 2^-s scale_theta / scale_x grows with scale_theta, so every A code
    # shrinks and still fits
    nf = TableFormat(f.r_w, f.r_theta, f.r_A, f.positions, joints, f.gain_shift)
    th = np.stack([f.joints[i].dequantise(table.theta[:, i].astype(np.int64)) for i in range(3)], axis=1)
    thq = np.stack([quantise(th[:, i], joints[i]) for i in range(3)], axis=1).astype(nf.theta_dtype)
    A = np.stack([table.A[:, i, :].astype(np.float64) * f.gain_scale(i) for i in range(3)], axis=1)
    Aq = np.stack([quantise(A[:, i, :], nf.gain_format[i]) for i in range(3)], axis=1).astype(nf.A_dtype)
    meta = dict(table.meta)
    meta["headroom"] = float(margin)
    return FixedTable(table.workspace, table.shape, nf, table.w.copy(), np.ascontiguousarray(thq),
                      np.ascontiguousarray(Aq), meta)


def relearn_config(shape, edge: float, moves_per_neuron: int = RELEARN_MOVES, mode: str = "int", r_w: int = 16,
                   r_theta: int = 16, r_A: int = 16, rounding: str = RELEARN_ROUNDING, seed: int = 0,
                   gamma_o: str = RELEARN_GAMMA_O, sigma_o: str = RELEARN_SIGMA_O):
    """The :class:`LearnConfig` of the relearning recipe's first phase for a cube of ``edge`` m:
    moves_per_neuron x N steps of one move each, w frozen, Theta*_c of (4.2) with A held (``HOLD_A_GUARD``),
    (2.4) towards the winner's correction with gamma' ``gamma_o`` over the output neighbourhood ``sigma_o``.

    A is held while Theta is relearned because the secants of the moves corrupt it (measured, PUMA 560
    joint 3 +7.5 deg, n = 20: the two-step secants left A 81 gain codes rms from the changed arm's
    A, against 0.4 before; docs/learning.md); :func:`correction_gradient` then learns A."""
    import math

    from fixedpoint_som.learning.motor import config_from_options
    from fixedpoint_som.table import parse_shape
    shp = parse_shape(shape)
    if int(moves_per_neuron) < 1:
        raise ValueError(f"moves per neuron must be >= 1, got {moves_per_neuron!r}")
    steps = int(moves_per_neuron) * math.prod(shp)
    return config_from_options(shp, steps, "paper", mode, r_w, r_theta, r_A, rounding, seed,
                               gamma_w=FROZEN_GAMMA_W, gamma_o=gamma_o.format(**_marks(steps)),
                               sigma_o=sigma_o.format(**_marks(steps)), target="correction",
                               guard_abs=HOLD_A_GUARD)


def correction_gradient(table: FixedTable, start: FixedTable, reach: int = RELEARN_REACH) -> FixedTable:
    """A learned from the relearned Theta: A_k += d(Theta - Theta_start)/dx at neuron k, in integer arithmetic.

    The relearning's second phase (docs/learning.md).  The correction D_k = Theta_k - Theta_start,k (joint
    codes) is differenced along each lattice axis a between the neurons ``reach`` cells before and after
    k (clipped at the faces: one-sided there), over the distance of their prototypes (position codes):
    dA_ia = round(2^s_i (D_i(k+) - D_i(k-)) / (w_a(k+) - w_a(k-))) gain codes (s_i the gain shift, round
    half up), added to A_k and saturated to r_A bits.  Only integer operations on the stored codes (the
    device keeps the start table, e.g. in flash, beside the relearned one in RAM).  For a smooth change of
    the arm this is the change of the inverse Jacobian; for an offset zero D is uniform and dA ~ 0.
    """
    if tuple(table.shape) != tuple(start.shape) or table.fmt != start.fmt:
        raise ValueError("correction_gradient needs the relearned table and its start in one format and lattice")
    if not (isinstance(reach, (int, np.integer)) and reach >= 1):
        raise ValueError(f"reach must be a positive number of cells, got {reach!r}")
    f = table.fmt
    shp = tuple(table.shape)
    d = (table.theta.astype(np.int64) - start.theta.astype(np.int64)).reshape(shp + (3,))
    w = table.w.astype(np.int64).reshape(shp + (3,))
    A = table.A.astype(np.int64).reshape(shp + (3, 3)).copy()
    s = np.array(f.gain_shift, dtype=np.int64)
    for a in range(3):
        k = np.arange(shp[a])
        lo, hi = np.clip(k - reach, 0, shp[a] - 1), np.clip(k + reach, 0, shp[a] - 1)
        num = (np.take(d, hi, axis=a) - np.take(d, lo, axis=a)) << s
        den = (np.take(w, hi, axis=a) - np.take(w, lo, axis=a))[..., a:a + 1]
        if np.any(den <= 0):
            raise ValueError("correction_gradient needs prototypes ordered along each lattice axis (w frozen)")
        A[..., :, a] += np.floor_divide(2 * num + den, 2 * den)
    amin, amax = -(1 << (f.r_A - 1)), (1 << (f.r_A - 1)) - 1
    A = np.clip(A, amin, amax).reshape(-1, 3, 3).astype(f.A_dtype)
    return FixedTable(table.workspace, table.shape, f, table.w.copy(), table.theta.copy(), np.ascontiguousarray(A),
                      dict(table.meta))


def _marks(steps: int) -> dict:
    """The placeholders of the recipe's schedule texts: {half} = T/2, {quarter} = T/4 (at least 1)."""
    return {"half": max(1, steps // 2), "quarter": max(1, steps // 4)}


def changed_workspace(ws, arm):
    """The cube of ``ws`` as a workspace of the changed ``arm`` (an :class:`ArmModel`): the same centre,
    edge and margins, the branch seeded by the nominal branch's joint values at the centre (the commanded
    coordinates of a worn arm stay near the nominal ones).  Raises :class:`WorkspaceError` when the cube
    fails the changed arm's checks (reach, joint limits, singularity margin)."""
    from fixedpoint_som.robot import Workspace
    posture = ws.posture if ws.posture is not None else tuple(float(v) for v in ws.ik(np.array([ws.centre]))[0])
    return Workspace(centre=ws.centre, edge=ws.edge, arm=arm, posture=posture, kappa_max=ws.kappa_max,
                     limit_margin=ws.limit_margin, prismatic_margin=ws.prismatic_margin, check_grid=ws.check_grid)


def relearn(start: FixedTable, arm, moves_per_neuron: int = RELEARN_MOVES, mode: str = "int",
            rounding: str = RELEARN_ROUNDING, seed: int = 0, headroom: float = RELEARN_HEADROOM,
            reach: int = RELEARN_REACH, chunk: int = 20_000, progress=None) -> FixedTable:
    """Relearn a table for a changed arm with the robot in the loop (the whole recipe, docs/learning.md).

    ``start``: the nominal table (converged or learned; its cube, lattice and bits are kept); ``arm``: the
    changed :class:`fixedpoint_som.robot.ArmModel` (e.g. ``with_offset``, ``with_link_scale``) moved by
    the learner; ``headroom`` (rad, m for prismatic; 0 keeps the start's joint ranges): the start is
    re-stored with that much more joint range (:func:`with_headroom`) unless it already carries
    headroom.  Phase 1: ``moves_per_neuron`` x N moves of :func:`relearn_config` (float or integer
    arithmetic, ``rounding`` in integer mode, ``seed``); phase 2: :func:`correction_gradient`.  The
    result's workspace is the changed arm's (:func:`changed_workspace`), so the table file records the
    changed arm and is evaluated with it; meta ``learning.relearn`` records the recipe.
    """
    import math

    from fixedpoint_som.learning.motor import Learner
    if not isinstance(start, FixedTable):
        raise ValueError("relearning starts from a lookup table (FixedTable)")
    h = float(headroom)
    if not (math.isfinite(h) and 0 <= h <= math.pi):
        raise ValueError(f"headroom must be between 0 and pi rad, got {headroom!r}")
    ws = start.workspace
    ws.require_arm("relearning")
    target_ws = changed_workspace(ws, arm)
    base = start if "headroom" in start.meta else with_headroom(start, h)
    f = base.fmt
    cfg = relearn_config(base.shape, ws.edge, moves_per_neuron, mode, f.r_w, f.r_theta, f.r_A, rounding, seed)
    lr = Learner(ws, cfg, start=base, arm=arm)
    done = 0
    while done < cfg.steps:
        k = min(int(chunk), cfg.steps - done)
        lr.run(k)
        done += k
        if progress:
            progress(k)
    learned = correction_gradient(lr.table(), base, reach)
    meta = dict(learned.meta)
    meta["headroom"] = float(base.meta.get("headroom", h))
    meta["learning"] = {**meta["learning"], "relearn": {
        "start_arm": ws.arm.name, "start_source": start.meta.get("source"), "moves_per_neuron": int(moves_per_neuron),
        "reach": int(reach), "phase2": "correction_gradient"}}
    return FixedTable(target_ws, learned.shape, f, learned.w, learned.theta, learned.A, meta)
