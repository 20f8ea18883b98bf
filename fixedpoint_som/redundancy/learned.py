"""A redundant arm's table learned with the robot in the loop and a criterion: the changed (2.4).

The learner (:mod:`fixedpoint_som.learning`) sits below this stage and knows no criterion; it takes the
criterion as a callable q (N, k) -> (c (N,), dc/dq (N, k)) (:func:`learning_criterion`), evaluated on its
current Theta every ``LearnConfig.refresh`` steps, and follows the criterion's step projected onto each
winner's self-motion (docs/learning.md, "The changed (2.4)").  :func:`learn_resolved` is the one call:
the k-joint formats (:func:`fixedpoint_som.learning.k_joint_format`), the criterion from the registry, the
learning, and the table's ``redundancy`` record.
"""
from __future__ import annotations

import math

import numpy as np

from .criteria import criterion as make_criterion


def learning_criterion(crit, chain, **arguments):
    """The criterion (a registry name with ``arguments``, a criterion object or a callable) of the chain as the
    learner's callable q (N, k) rad -> (c (N,), dc/dq (N, k)); its ``name`` the criterion's."""
    c = make_criterion(crit, chain, **arguments)

    def prefer(q):
        return c.evaluate(chain, np.ascontiguousarray(q, dtype=np.float64))

    prefer.name = getattr(c, "name", "user")
    return prefer


NB_W_SHARE = 1 / 20
"""The share of the steps over which a criterion's (2.2) neighbourhood would shrink from :data:`NB_W_START` to 0.3
(today's default neighbourhood: sigma 1.5 -> 0.3 over the first fifth).  With the default start, 0.3, there is
nothing to shrink."""

NB_W_START = 0.3
"""The (2.2) neighbourhood's starting sigma (lattice steps) of a criterion's run: 0.3, cut-off 3 sigma = 0.9 lattice
steps, is the winner alone from the first step.  The learner starts every prototype at its lattice centre (the map
is ordered from the start), so the (2.2) neighbourhood has nothing to order, and a wide one only pulls the outer
layers in: with today's schedule (sigma 1.5 -> 0.3) the outer prototypes of an n = 8 map end 0.27-0.47 cells inside
their lattice centres, (4.1) answers the cube's faces and corners from that much farther away, and the wrist-up
maximum deviation was 1.5-1.7x the converged table's; with the winner alone they end within 0.005 cells of them
(docs/learning.md, "The prototypes' placement"; ``benchmarks/learning_redundancy.py --nbw-start 1.5`` runs the
former start).  The winner alone keeps the posture on its branch only with the fine move's exploration
:data:`fixedpoint_som.learning.EXPLORE` at 6 mrad: at 2 mrad some neurons of 8 of the 36 runs at n = 8 walked off
the criterion's posture by 20-100 deg."""


def resolved_neighbourhood(steps: int, share: float = NB_W_SHARE, start: float = NB_W_START):
    """The (2.2) neighbourhood of a criterion's run of ``steps`` steps: Gaussian, sigma ``start`` (default
    :data:`NB_W_START`) -> 0.3 over ``share`` of them (default :data:`NB_W_SHARE`; 0.2 is today's default
    neighbourhood), cut-off 3."""
    from fixedpoint_som.learning import Neighbourhood, Schedule
    if not 0 < share <= 1:
        raise ValueError(f"the (2.2) neighbourhood's share of the steps must be in (0, 1], got {share!r}")
    if not (math.isfinite(start) and start >= 0.3):
        raise ValueError(f"the (2.2) neighbourhood's starting sigma must be a number >= 0.3 (its end), got {start!r}")
    return Neighbourhood("gaussian", Schedule("exponential", float(start), 0.3, steps=max(1, int(steps * share))),
                         3.0)


def criterion_start(ws, crit, seed=None, chain=None, arguments=None) -> np.ndarray:
    """The posture (k,) every neuron of a learned table starts from by default: the criterion's posture at the cube
    centre, resolved along the self-motion (:func:`fixedpoint_som.redundancy.resolve_points`) from ``seed`` (default
    :func:`fixedpoint_som.redundancy.table.default_seed`, the held table's posture there, which the converged
    continuation starts from) within the limits of ``chain`` (default the arm's table chain).  The learning's
    criterion step is local (Newton's along each neuron's self-motion): started from a posture where the criterion
    is stationary but not least -- the Panda's held posture, the elbow in the vertical plane, for the energy and an
    obstacle above the elbow -- the neurons split both ways round and the learned table ends on neither side
    (energy reduction 0.14-0.16 of the converged table's; started here, 1.02).  Raises ValueError where the
    criterion's posture is not reached."""
    from .selfmotion import resolve_points
    from .table import default_seed
    arm = ws.require_arm("learning a redundant table")
    ch = arm.table_chain if chain is None else chain
    q0 = default_seed(ws) if seed is None else np.asarray(seed, dtype=np.float64).reshape(arm.k)
    r = resolve_points(ch, np.array([ws.centre], dtype=np.float64), np.array([q0]),
                       make_criterion(crit, ch, **(arguments or {})))
    if not r.solved.all():
        raise ValueError(f"the criterion's posture at the cube centre is not reached from the seed posture "
                         f"{np.round(q0, 4).tolist()}; give the learning a seed posture")
    return r.q[0]


def learn_resolved(ws, cfg, crit, arguments=None, density=None, seed=None, a_init: float = 0.0,
                   nb_w_share: float = NB_W_SHARE, nb_w_start: float = NB_W_START, **train_options):
    """Learn the table of the workspace arm's k table joints (``ArmModel.with_table_joints``, k = 4) with the robot
    in the loop and the criterion ``crit`` (:func:`learning_criterion`): :func:`fixedpoint_som.learning.train`
    with the changed (2.4) (``cfg.eta`` 0 is taken as 1, a Newton step along the self-motion).  ``seed``: the
    posture (k,) every neuron starts from (``cfg.rest_pose`` if given, else :func:`criterion_start`, the
    criterion's posture at the cube centre resolved from the held table's posture there, where
    :func:`build_resolved` starts its continuation): it names the branch, as far as the learning keeps it (the
    benchmark reports the branch it ends on).  ``a_init``: the
    gains' initial spread (rad/m; replaces ``cfg.a_init``): 0 by default, so that A_c is learned from the
    exploring fine move alone.  The (2.2) neighbourhood: :func:`resolved_neighbourhood` (from ``nb_w_start``, over
    ``nb_w_share`` of the steps) when ``cfg`` has today's default one (a neighbourhood the caller chose is kept).  A criterion with
    obstacles (a clearance term) keeps the links clear as the learning goes, and the learned table's neurons whose
    answers may bring a link within an obstacle are then flagged (its ``blocked`` record,
    :func:`fixedpoint_som.redundancy.table_blocked` over every position each neuron wins by the nearest-prototype
    search): the lookup refuses their targets.  Returns its
    :class:`fixedpoint_som.learning.LearnResult`."""
    import dataclasses

    from fixedpoint_som.learning import k_joint_format, train
    arm = ws.require_arm("learning a redundant table")
    if arm.k == 3:
        raise ValueError(f"arm {arm.name!r}: its table answers three joints (no self-motion to choose in); choose "
                         f"the table's joints with ArmModel.with_table_joints")
    from fixedpoint_som.learning import default_schedules
    cfg = dataclasses.replace(cfg, eta=cfg.eta or 1.0, a_init=float(a_init))
    if cfg.nb_w == default_schedules(cfg.shape, cfg.steps)["nb_w"]:
        cfg = dataclasses.replace(cfg, nb_w=resolved_neighbourhood(cfg.steps, nb_w_share, nb_w_start))
    if seed is not None or cfg.rest_pose is None:
        q0 = criterion_start(ws, crit, arguments=arguments) if seed is None \
            else np.asarray(seed, dtype=np.float64).reshape(arm.k)
        cfg = dataclasses.replace(cfg, rest_pose=tuple(float(v) for v in q0))
    from .table import criterion_obstacles, table_blocked
    made = make_criterion(crit, arm.table_chain, **(arguments or {}))
    prefer = learning_criterion(made, arm.table_chain)
    fmt = k_joint_format(ws, cfg.r_w, cfg.r_theta, cfg.r_A)
    res = train(ws, cfg, density, fmt=fmt, prefer=prefer, **train_options)
    if not criterion_obstacles(made):
        return res
    from fixedpoint_som.table import FixedTable
    tb = res.table
    rec = table_blocked(arm.table_chain, tb, made)
    return dataclasses.replace(res, table=FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w, tb.theta, tb.A,
                                                     {**tb.meta, "blocked": rec}))
