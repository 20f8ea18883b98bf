"""The converged k-joint table of a redundant arm (R.2): the resolved postures stored, J A = I, the file round trip,
the measured e_max within the certified bound, unresolved points refused, the gains' e_max."""
import os

import numpy as np
import pytest

from fixedpoint_som.certify import certify, exhaustive_cell_errors
from fixedpoint_som.lookup import lookup
from fixedpoint_som.measure import evaluate, path_errors
from fixedpoint_som.redundancy import (UnresolvedError, build_resolved, build_resolved_table, criterion,
                                       gain_matrices, posture_deviation, resolve_lattice)
from fixedpoint_som.robot import Workspace, load_arm
from fixedpoint_som.table import (build_table, cell_reach, lattice_centres, load_table, quantise_table, save_table,
                                  table_bytes)
from fixedpoint_som.table.fileformat import TableFileError

PX150 = load_arm(os.path.join(os.path.dirname(__file__), "px150.dh"))
ARM4 = PX150.with_table_joints((0, 1, 2, 3))
WS4 = Workspace.for_arm(ARM4)
PREFER = {"expected": [np.nan, 0.0, np.nan, np.nan]}


@pytest.fixture(scope="module")
def resolved():
    return build_resolved(WS4, 5, "posture", arguments=PREFER)


def test_entries_are_the_resolved_postures(resolved):
    ft, res = resolved.table, resolved.resolution
    chain = ARM4.table_chain
    w = lattice_centres(WS4, 5)
    assert ft.k == 4 and np.array_equal(ft.w, w) and res.solved.all()
    # the same postures as resolve_lattice itself, from the same seed, but where a cell's answers would pass a limit
    crit = criterion("posture", chain, **PREFER)
    again = resolve_lattice(chain, w, (5, 5, 5), resolved.record["seed"], crit)
    h = np.full(3, WS4.edge / 5)
    lim = chain.limits
    reach0 = cell_reach(gain_matrices(chain, w, again.q, crit, "pinv", WS4.edge / 5), h)
    past0 = ((again.q - reach0 < lim[:, 0]) | (again.q + reach0 > lim[:, 1])).any(axis=1)
    moved = (ft.theta != again.q).any(axis=1)
    assert past0.any() and not (moved & ~past0).any()
    # there every answer over the cell is inside the limits now (keep_cells_within_limits)
    reach = cell_reach(ft.A, h)
    assert ((ft.theta - reach >= lim[:, 0]) & (ft.theta + reach <= lim[:, 1])).all()
    assert np.abs(ARM4.table_fk(ft.theta) - w).max() <= 1e-9
    # the gain is a right inverse of the Jacobian: the first-order Cartesian error of (4.1) vanishes
    JA = ARM4.table_jacobian(ft.theta) @ ft.A
    assert np.abs(JA - np.eye(3)).max() < 1e-9
    assert resolved.record["joints"] == [0, 1, 2, 3] and resolved.record["unconverged"] == resolved.unconverged


def test_derivative_gain_is_a_right_inverse_too():
    rt = build_resolved(WS4, 3, "limits", gain="derivative")
    JA = ARM4.table_jacobian(rt.table.theta) @ rt.table.A
    assert np.abs(JA - np.eye(3)).max() < 1e-3        # central differences of the resolution, h = cell / 20


def test_file_round_trip_and_bound(resolved, tmp_path):
    tb = quantise_table(resolved.table, 11, 12, 12, meta={"redundancy": resolved.record})
    p = tmp_path / "k4.npz"
    save_table(tb, p)
    back = load_table(p)
    assert back.k == 4 and table_bytes(back) == table_bytes(tb) and back.meta["redundancy"] == resolved.record
    st = evaluate(back, n_random=5000, bound=True)
    assert st["e_max_mm"] <= st["e_bound_mm"]
    assert np.isnan(st["e_joint_max_deg"]) and st["e_joint_bound_deg"] == np.inf   # no one exact posture
    # the exact maximum over every code of a small table is below the certificate
    small = quantise_table(resolved.table, 7, 10, 10)
    assert exhaustive_cell_errors(small).max() <= certify(small).bound


def test_redundancy_record_must_match_the_arm(resolved, tmp_path):
    bad = dict(resolved.record, joints=[0, 1, 2])
    tb = quantise_table(resolved.table, 11, 12, 12, meta={"redundancy": bad})
    p = tmp_path / "bad.npz"
    save_table(tb, p)
    with pytest.raises(TableFileError, match="redundancy"):
        load_table(p)


def test_unresolved_points_are_refused(monkeypatch):
    """A lattice point the resolution leaves with a task error above its tolerance is refused with its neuron."""
    import fixedpoint_som.redundancy.table as RT
    real = RT.resolve_lattice

    def one_missed(*a, **kw):
        res = real(*a, **kw)
        res.error[13] = 1e-3                              # neuron (1, 1, 1) of the 3 x 3 x 3 lattice
        return res
    monkeypatch.setattr(RT, "resolve_lattice", one_missed)
    with pytest.raises(UnresolvedError, match=r"1 of 27 lattice points not reached .*neuron \(1, 1, 1\)"):
        build_resolved(WS4, 3, "limits")


def test_three_joint_arm_is_refused():
    with pytest.raises(ValueError, match="three joints"):
        build_resolved(Workspace.for_arm(PX150), 3, "limits")


def test_resolved_table_beats_nothing_silently(resolved):
    """The k-joint table answers the criterion's postures: the shoulder nearer its expected 0 than the held
    table's, and the lookup's answers within the self-motion's reach of the criterion's own posture."""
    tb = build_resolved_table(WS4, 5, 12, 12, 12, "posture", arguments=PREFER)
    held = build_table(Workspace.for_arm(PX150), 5, 12, 12, 12)
    x = WS4.origin + WS4.edge * np.random.default_rng(4).random((400, 3))
    q4, _ = lookup(tb, x)
    q3, _ = lookup(held, x)
    assert np.abs(q4[:, 1]).mean() < np.abs(q3[:, 1]).mean()
    dev = posture_deviation(ARM4.table_chain, tb, x, criterion("posture", ARM4.table_chain, **PREFER))
    # a target whose preferred posture has two joints on their limits may not be re-solved from the table's
    # answer (the resolution's active set); those are counted, not averaged in
    assert dev["unsolved"] <= 0.01 * len(x) and dev["max_rad"][1] < np.abs(q3[:, 1]).max()


def test_path_of_a_k_joint_table(resolved):
    ft = resolved.table
    rows = path_errors(WS4, 5, entries=lambda w: (ft.theta[_index(w)], ft.A[_index(w)]))
    assert rows and max(r["e_max_mm"] for r in rows) <= evaluate(ft)["e_la_max_mm"] + 1e-9
    with pytest.raises(ValueError, match="entries"):
        path_errors(WS4, 5)
    # quantised in the table's own formats: the path's errors within the table's certified bound
    tb = quantise_table(ft, 12, 12, 12)
    rows = path_errors(WS4, 5, entries=lambda w: (ft.theta[_index(w)], ft.A[_index(w)]), quantise=(12, 12, 12),
                       fmt=tb.fmt)
    assert max(r["e_max_mm"] for r in rows) <= certify(tb).bound * 1000.0
    with pytest.raises(ValueError, match="formats"):
        path_errors(WS4, 5, entries=lambda w: (ft.theta[_index(w)], ft.A[_index(w)]), quantise=(12, 12, 12))


def _index(w):
    h = WS4.edge / 5
    ijk = np.floor((w - WS4.origin) / h).astype(int)
    return (ijk[:, 0] * 5 + ijk[:, 1]) * 5 + ijk[:, 2]


def test_sweep_takes_a_k_joint_kind():
    """``fixedpoint_som.sweep.kind_rows`` over the k-joint kind: each row the protocol of the table it builds."""
    from fixedpoint_som.redundancy import ResolvedKind
    from fixedpoint_som.sweep.kinds import kind_rows
    kind = ResolvedKind(4, "limits")
    rows = list(kind_rows(WS4, kind, [(4, 10, 11, 12), (4, 12, 12, 12)], 2000, 0))
    assert [r["bits_per_neuron"] for r in rows] == [30 + 44 + 144, 36 + 48 + 144]
    tb = build_resolved_table(WS4, 4, 12, 12, 12, "limits")
    assert rows[1]["e_max_mm"] == evaluate(tb, n_random=2000)["e_max_mm"]
    assert np.isnan(rows[1]["e_joint_max_deg"])
    with pytest.raises(ValueError, match="redundant"):
        from fixedpoint_som.table import build_converged
        build_converged(WS4, 4)
