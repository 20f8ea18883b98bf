"""The converged table of a redundant arm: k joint outputs per neuron, the criterion's postures (R.2).

For an arm whose table answers k > 3 joints (:meth:`fixedpoint_som.robot.ArmModel.with_table_joints`),
:func:`build_resolved` places the neurons at the lattice centres w_c of the workspace cube (the cube of
the arm with its extra joints held, so a held and a k-joint table share it), resolves every w_c with
:func:`fixedpoint_som.redundancy.resolve_lattice` (the criterion, continuation from the seed posture:
one branch, neighbouring neurons choosing neighbouring postures) and stores

    Theta_c = q*(w_c),    A_c = the k x 3 gain at w_c                                      (R.2)

as a :class:`fixedpoint_som.table.FloatTable` of k joints, quantised by the usual
:func:`fixedpoint_som.table.quantise_table` (joint formats from the entries' own ranges).  Two gains:

``pinv``        A_c = J(q_c)^+ = J^T (J J^T)^-1 (rad/m), the least-norm joint motion for a Cartesian one;
``derivative``  A_c = d q* / d x at w_c, the derivative of the resolved solution along the lattice
                (central differences of the resolution at w_c +- h e_a, each solved from q_c; h = 1/20
                of the cell edge, :data:`DERIVATIVE_STEP`).

Both satisfy J A_c = I, so the first-order Cartesian error of (4.1) vanishes with either; the
second-order error is 1/2 d^T A^T H A d (H the FK's second derivatives, d = x - w_c), smallest for
the least-norm A: ``pinv`` gives the smaller Cartesian e_max (and the smaller gain range, hence the
finer gain LSB), ``derivative`` follows the criterion's posture across the cell (the joints the
criterion steers deviate less from q*(x) between neurons).  benchmarks/redundancy_table.py prints both.

Every lattice point must be resolved (task error <= tol m): one that is not raises
:class:`UnresolvedError` naming how many and the first, never stored; points whose criterion was still
descending when the iteration stopped reach their target and are counted in the build's record
(``unconverged``).
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.kinds import LLMKind
from fixedpoint_som.table import FloatTable, cell_reach, lattice_centres, parse_shape

from .selfmotion import Resolution, damped_pinv, resolve_lattice, resolve_points
from .blocked import blocked_neurons
from .criteria import OBSTACLE_KINDS, Clearance, Weighted, obstacles_from_dicts
from .criteria import criterion as make_criterion

GAINS = ("pinv", "derivative")
DERIVATIVE_STEP = 0.05       # the derivative gain's difference step, as a fraction of the cell edge


class UnresolvedError(ValueError):
    """Lattice points of a redundant table that the self-motion resolution did not reach (one line)."""


@dataclass
class ResolvedTable:
    """A redundant arm's converged float table (``table``, k joints) with its resolution (``resolution``: per
    neuron the task error, convergence, criterion value) and the record a table file keeps (``record``)."""

    table: FloatTable
    resolution: Resolution
    record: dict
    blocked: dict | None = None      # built with obstacles: the table's ``blocked`` metadata (blocked_record)

    @property
    def unconverged(self) -> int:
        """Neurons whose criterion was still descending when the iteration stopped (their target is reached)."""
        return int((~self.resolution.converged).sum())


def default_seed(ws) -> np.ndarray:
    """The seed posture (k,): the held arm's solution at the cube centre on the workspace's branch, each extra
    table joint at its ``hold`` value (the held table's posture there)."""
    arm = ws.require_arm("a redundant table")
    return arm.table_posture(ws.ik(np.array([ws.centre])))[0]


def build_resolved(ws, n, crit, seed=None, gain: str = "pinv", arguments=None, **options) -> ResolvedTable:
    """The converged k-joint table (R.2) of the workspace ``ws`` (its arm's table joints) on lattice ``n``.

    ``crit``: a criterion name of :data:`fixedpoint_som.redundancy.CRITERIA` (with ``arguments``), a criterion
    object or a callable (:func:`fixedpoint_som.redundancy.criterion`); ``seed`` the posture (k,) naming the
    branch (default :func:`default_seed`); ``gain`` one of :data:`GAINS` (module docstring); ``options``:
    :func:`fixedpoint_som.redundancy.resolve_point`'s tolerances.  Raises :class:`UnresolvedError` if a
    lattice point is not reached, ValueError for an arm whose table answers three joints.
    """
    from fixedpoint_som.resources import require_memory
    from fixedpoint_som.table import built_table_bytes
    arm = ws.require_arm("a redundant table")
    if arm.k == 3:
        raise ValueError(f"arm {arm.name!r}: its table answers three joints (nothing to resolve); choose the "
                         f"table's joints with ArmModel.with_table_joints")
    if gain not in GAINS:
        raise ValueError(f"unknown gain {gain!r}; choose {', '.join(GAINS)}")
    shape = parse_shape(n)
    require_memory(built_table_bytes(shape) * 4, f"resolving the {'x'.join(map(str, shape))} table")
    chain = arm.table_chain
    c = make_criterion(crit, chain, **(arguments or {}))
    q0 = default_seed(ws) if seed is None else np.asarray(seed, dtype=np.float64).reshape(chain.k)
    w = lattice_centres(ws, shape)
    res = resolve_lattice(chain, w, shape, q0, c, **options)
    bad = ~res.solved
    if bad.any():
        i = int(np.argmax(bad))
        ijk = tuple(int(v) for v in np.unravel_index(i, shape))
        raise UnresolvedError(f"{int(bad.sum())} of {len(w)} lattice points not reached by the self-motion "
                              f"resolution (first: neuron {ijk} at {', '.join(f'{v:.4f}' for v in w[i])} m, "
                              f"task error {res.error[i]:.3g} m); a smaller cube or another seed posture")
    h = float(ws.edge) / np.array(shape, dtype=np.float64)
    A = gain_matrices(chain, w, res.q, c, gain, float(h.max()), options)
    q, A, _ = keep_cells_within_limits(chain, w, res.q, A, c, gain, h, options)
    res.q = q
    ft = FloatTable(ws, shape, w, np.ascontiguousarray(q), np.ascontiguousarray(A))
    record = {"criterion": getattr(c, "name", "user"), "gain": gain, "joints": list(arm.table_joint_indices),
              "seed": [float(v) for v in q0], "unconverged": int((~res.converged).sum()),
              "neighbour_step_rad": float(res.neighbour_step)}
    return ResolvedTable(ft, res, record, table_blocked(chain, ft, c))


CELL_LIMIT_TRIES = 3
"""How many times :func:`keep_cells_within_limits` solves a neuron again within narrower limits."""


def keep_cells_within_limits(chain, w, q, A, crit, gain: str, h, options=None, margin: float = 0.0,
                             tries: int = CELL_LIMIT_TRIES, solve_margin: float = 0.0):
    """(q, A, past): postures and gains of a converged k-joint table whose (4.1) answers over every neuron's cell
    (edges ``h`` m; :func:`cell_reach`) stay ``margin`` rad inside every joint limit of the chain.  A criterion's
    optimum often lies on a limit (the PincherX 150's wrist-down shoulder posture puts the wrist on its lower
    limit), and then half the cell's answers would pass it; such neurons are solved again from their posture within
    limits narrowed by the largest overshoot (plus ``margin``, ``solve_margin`` and 1 mrad), at most ``tries`` times
    (a neuron whose solution fails keeps its posture), their gain
    (``gain``, :func:`gain_matrices`) computed again.  ``past``: the neurons still overshooting (their answers
    past a limit saturate in the stored table and are flagged, :func:`fixedpoint_som.table.entry_ranges`)."""
    import copy
    lim = chain.limits
    q, A = np.array(q, dtype=np.float64), np.array(A, dtype=np.float64)
    cell = float(np.max(h))
    for attempt in range(tries + 1):
        reach = cell_reach(A, h)
        over = np.maximum(lim[:, 0] + margin - (q - reach), (q + reach) - (lim[:, 1] - margin)).max(axis=1)
        bad = over > 0
        if not bad.any() or attempt == tries:
            break
        inner = copy.copy(chain)
        m = margin + solve_margin + float(over.max()) + 1e-3
        inner.limits = lim + np.array([m, -m])
        again = resolve_points(inner, w[bad], q[bad], crit, **(options or {}))
        ok = again.solved
        idx = np.flatnonzero(bad)[ok]
        q[idx] = again.q[ok]
        A[idx] = gain_matrices(chain, w[idx], q[idx], crit, gain, cell, options)
    return q, A, int(bad.sum())


def table_meta(rt: ResolvedTable) -> dict:
    """The metadata a stored k-joint table keeps of its build: ``redundancy`` (the record) and, built with
    obstacles, ``blocked`` (:func:`fixedpoint_som.table.blocked_record`)."""
    return {"redundancy": rt.record} | ({} if rt.blocked is None else {"blocked": rt.blocked})


def criterion_obstacles(c) -> tuple:
    """((obstacles, radii), ...) of every clearance term of the criterion ``c`` (a Clearance, or a Weighted sum's)."""
    if isinstance(c, Clearance):
        return ((tuple(c.obstacles), c.radii),)
    if isinstance(c, Weighted):
        return tuple(t for _, term in c.terms for t in criterion_obstacles(term))
    return ()


def obstacle_dict(o) -> dict:
    """An obstacle as the plain dict of the obstacle file (:func:`fixedpoint_som.redundancy.obstacles_from_dicts`)."""
    kind = next(k for k, cls in OBSTACLE_KINDS.items() if isinstance(o, cls))
    return {"kind": kind, **{f: (list(map(float, v)) if isinstance(v, (tuple, list, np.ndarray)) else float(v))
                             for f, v in ((f, getattr(o, f)) for f in o.__dataclass_fields__)}}


def table_blocked(chain, table, crit=None) -> dict | None:
    """The ``blocked`` metadata of the k-joint table ``table`` (a FloatTable, or a stored FixedTable: its own
    dequantised values, code steps and winner search) for the obstacles of criterion ``crit`` (default: those of
    the table's own ``blocked`` record): None without an obstacle; else every obstacle checked over every position
    each neuron answers (:func:`fixedpoint_som.redundancy.blocked.blocked_neurons`)."""
    from fixedpoint_som.lookup import winners
    from fixedpoint_som.table import FixedTable, blocked_record
    if crit is None:
        rec = table.meta.get("blocked") if isinstance(table, FixedTable) else None
        terms = () if rec is None else ((obstacles_from_dicts(rec["obstacles"]), rec["radii"]),)
    else:
        terms = criterion_obstacles(crit)
    if not terms:
        return None
    radii = np.broadcast_to(np.asarray(terms[0][1], dtype=np.float64), (chain.k,))
    if any(not np.array_equal(np.broadcast_to(np.asarray(r, dtype=np.float64), (chain.k,)), radii) for _, r in terms):
        raise ValueError("clearance terms with different link radii: give one obstacle file")
    ws = table.workspace
    if isinstance(table, FixedTable):
        ft, f = table.dequantised(), table.fmt
        opts = {"grid": bool(table.grid), "winner": lambda x: winners(table, x),
                "position_step": float(f.positions[0].scale), "joint_step": [j.scale for j in f.joints],
                "joint_range": [(j.value_min, j.value_max) for j in f.joints]}
    else:
        ft, opts = table, {}
    flag = np.zeros(table.N, bool)
    for obs, _ in terms:
        flag |= blocked_neurons(chain, ft.w, ft.theta, ft.A, obs, radii, origin=ws.origin, edge=ws.edge,
                                shape=table.shape, **opts)
    return blocked_record(flag, [obstacle_dict(o) for obs, _ in terms for o in obs], radii)


def quantise_resolved(ft, r_w: int, r_theta: int, r_A: int, meta=None):
    """:func:`fixedpoint_som.table.quantise_table` of a k-joint float table with its metadata; a table built with
    obstacles gets its ``blocked`` record decided again on its own stored values (:func:`table_blocked`): the
    stored answers, code steps and winner search are the ones the lookup uses."""
    from fixedpoint_som.table import quantise_table
    tb = quantise_table(ft, r_w, r_theta, r_A, meta=meta)
    if not (meta or {}).get("blocked"):
        return tb
    return quantise_table(ft, r_w, r_theta, r_A,
                          meta={**meta, "blocked": table_blocked(ft.workspace.arm.table_chain, tb)})


def build_resolved_table(ws, n, r_w: int, r_theta: int, r_A: int, crit, **kw):
    """:func:`build_resolved` stored at (r_w, r_theta, r_A) bits (:func:`fixedpoint_som.table.quantise_table`, the
    joint formats the entries' own), its record in the table's ``redundancy`` metadata: a FixedTable of k joints."""
    rt = build_resolved(ws, n, crit, **kw)
    return quantise_resolved(rt.table, r_w, r_theta, r_A, meta=table_meta(rt))


def gain_matrices(chain, w, q, crit, gain: str, cell: float, options=None) -> np.ndarray:
    """A_c (N, k, 3) rad/m at the resolved postures ``q`` (N, k) of the points ``w`` (N, 3): J^+ (``pinv``) or the
    resolved solution's derivative (``derivative``, step ``DERIVATIVE_STEP`` x ``cell`` m); module docstring."""
    if gain == "pinv":
        return damped_pinv(chain.jacobian(q), 0.0)
    h = DERIVATIVE_STEP * cell
    N, k = q.shape
    A = np.empty((N, k, 3))
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        hi = resolve_points(chain, w + e, q, crit, **(options or {}))
        lo = resolve_points(chain, w - e, q, crit, **(options or {}))
        bad = ~(hi.solved & lo.solved)
        if bad.any():
            i = int(np.argmax(bad))
            raise UnresolvedError(f"the derivative gain's step {h:.3g} m along axis {'xyz'[a]} from neuron {i} is "
                                  f"not reached by the resolution; use gain 'pinv'")
        A[:, :, a] = (hi.q - lo.q) / (2.0 * h)
    return A


def posture_deviation(chain, table, points, crit, **options) -> dict:
    """How far the table's k-joint answers at ``points`` (M, 3) m lie from the criterion's own postures there:
    max and mean |q_table - q*| per joint (rad), q* resolved from the table's answer (its nearest posture on the
    self-motion).  ``table`` a FloatTable or FixedTable of the chain's arm."""
    from fixedpoint_som.lookup import float_lookup, lookup
    from fixedpoint_som.table import FixedTable
    c = make_criterion(crit, chain)
    x = np.ascontiguousarray(points, dtype=np.float64)
    th = lookup(table, x)[0] if isinstance(table, FixedTable) else float_lookup(table, x)
    ref = resolve_points(chain, x, th, c, **options)
    d = np.abs(th - ref.q)[ref.solved]
    return {"max_rad": d.max(axis=0) if len(d) else np.full(chain.k, math.nan),
            "mean_rad": d.mean(axis=0) if len(d) else np.full(chain.k, math.nan),
            "unsolved": int((~ref.solved).sum())}


class ResolvedKind(LLMKind):
    """The paper's table (kind ``llm``) of a redundant arm's k joints, built by :func:`build_resolved` with one
    criterion: a :class:`fixedpoint_som.kinds.TableKind` whose ``build_float`` resolves the lattice, so every stage
    that takes a kind (``fixedpoint_som.sweep.kind_rows``, the protocol, the certificate) takes a k-joint table.

    ``k`` the table's joints; (5.1) counts 3 r_w + k r_theta + 3k r_A bits per neuron."""

    def __init__(self, k: int, crit, arguments=None, seed=None, gain: str = "pinv", **options):
        self.k = int(k)
        self.crit, self.arguments, self.seed, self.gain, self.options = crit, arguments, seed, gain, options
        self._records = weakref.WeakKeyDictionary()    # each built float table's resolution record

    def bits_per_entry(self, r_w, r_theta, r_A):
        from fixedpoint_som.table import bits_per_neuron
        return bits_per_neuron(r_w, r_theta, r_A, self.k)

    def storage_bits(self, n, r_w, r_theta, r_A):
        from fixedpoint_som.table import storage_bits
        return storage_bits(n, r_w, r_theta, r_A, self.k)

    def build_float(self, ws, n):
        """:func:`build_resolved`'s float table (its record kept for :meth:`quantise`)."""
        rt = build_resolved(ws, n, self.crit, self.seed, self.gain, self.arguments, **self.options)
        self._records[rt.table] = table_meta(rt)
        return rt.table

    def quantise(self, ft, r_w, r_theta, r_A):
        """:func:`fixedpoint_som.table.quantise_table`, the resolution's record in the table's ``redundancy`` field
        (and, built with obstacles, its blocked neurons in ``blocked``)."""
        return quantise_resolved(ft, r_w, r_theta, r_A, meta=self._records.get(ft))

    def store_context(self) -> dict:
        """The criterion (its fields), its arguments, the seed posture, the gain rule and the resolution's options:
        a results store never mixes the rows of two criteria (a user function's changes with each process)."""
        return {"redundancy": {"k": self.k, "criterion": repr(self.crit), "arguments": repr(self.arguments),
                               "seed": repr(self.seed), "gain": self.gain, "options": repr(sorted(self.options.items()))}}

    def sweep_into_store(self, store, ws, configs, n_random, seed, progress=None, **executor):
        """:func:`fixedpoint_som.sweep.kinds.kind_into_store`: each row the protocol of the k-joint table it builds
        (:func:`fixedpoint_som.sweep.kinds.kind_rows`), computed in this process (no executor)."""
        from fixedpoint_som.sweep.kinds import kind_into_store
        return kind_into_store(store, ws, self, configs, n_random, seed, progress=progress)

    def optimise(self, ws, budget_bytes=None, tolerance_mm=None, n_random=100_000, seed=0, model=None,
                 quick_model=False, progress=None, max_bytes=None):
        """The paper's optimiser (5.2)/(5.3) over this kind's own k-joint tables ((5.1) over k): the error model
        fitted on them, every candidate built, measured and certified as :meth:`build` makes it."""
        from fixedpoint_som.optimum.kinds import llm_choice
        return llm_choice(ws, self, budget_bytes, tolerance_mm, n_random, seed, quick_model, progress, model,
                          max_bytes, builds=True)

    def tolerance_floor(self, ws, tolerance_mm, n_random=100_000, seed=0, model=None, quick_model=False):
        from fixedpoint_som.optimum.optimise import fit_model, tolerance_ladder
        model = model or fit_model(ws, n_random, seed, quick_model, kind=self)
        return model, min((self.image_bytes(*c) for c in tolerance_ladder(model, tolerance_mm)), default=1 << 62)

    def describe_build(self, table, label) -> str:
        r = table.meta.get("redundancy") or {}
        b = table.meta.get("blocked")
        return (super().describe_build(table, label) + f"; {self.k} joints, criterion {r.get('criterion')}, gain "
                f"{r.get('gain')}, largest joint step between neighbours {math.degrees(r.get('neighbour_step_rad', 0)):.2f} "
                f"deg" + (f", {r['unconverged']} neurons still descending" if r.get("unconverged") else "")
                + ("" if b is None else f"; {b['neurons']} of {table.N} neurons blocked by the obstacles (their "
                   f"targets refused: status bit 3)"))
