"""Workspaces, converged tables and table files for arms without a closed form (issue 16, points 2, 3)."""
import dataclasses
import json
import math

import numpy as np
import pytest

from fixedpoint_som.robot import (PUMA560, Workspace, WorkspaceError, builtin, cube_passes, largest_edge,
                                  ray_edge)
from fixedpoint_som.robot.workspace import lattice_order
from fixedpoint_som.table import build_converged, load_table, quantise_table, save_table

ARM = builtin("nonortho75")
G = 13          # a coarse check grid keeps the tests quick


def ws_small(**kw):
    return Workspace.for_arm(ARM, check_grid=G, **kw)


def test_lattice_order_visits_parents_first():
    order, parent = lattice_order((4, 5, 3), (1, 2, 1))
    pos = np.empty(len(order), dtype=int)
    pos[order] = np.arange(len(order))
    assert sorted(order.tolist()) == list(range(60))
    for i, p in enumerate(parent):
        if p >= 0:
            a, b = np.unravel_index(i, (4, 5, 3)), np.unravel_index(p, (4, 5, 3))
            assert np.abs(np.subtract(a, b)).sum() == 1 and pos[p] < pos[i]
    assert (parent < 0).sum() == 1 and parent[np.ravel_multi_index((1, 2, 1), (4, 5, 3))] == -1


def test_default_cube_of_every_generic_builtin_passes():
    for name in ("stanford", "irb140", "kr5", "leg3", "nonortho75", "px150"):
        ws = Workspace.for_arm(builtin(name), check_grid=G)
        assert not ws.fast and all(c.ok for c in ws.checks()), name
        rows = ws.margins()
        assert [r["constraint"] for r in rows[:3]] == ["reach residual", "condition number", "smallest singular value"]


def test_generic_solution_is_one_branch_solved_to_tolerance():
    ws = ws_small()
    sol = ws.solution()
    assert sol.failed == -1 and sol.err.max() <= 1e-10
    assert np.abs(ARM.fk(sol.q) - sol.points).max() <= 1e-10
    # neighbouring grid nodes have nearby joint values: no jump of branch
    q = sol.q.reshape(G, G, G, 3)
    step = max(np.abs(np.diff(q, axis=a)).max() for a in range(3))
    assert step < 0.1
    # any point of the cube, seeded from the grid, lands on the same branch
    p = ws.origin + ws.edge * np.random.default_rng(0).random((500, 3))
    th = ws.ik(p)
    assert np.abs(ARM.fk(th) - p).max() <= 1e-10
    assert ARM.within_limits(th).all()


@pytest.mark.parametrize("kw, needle", [
    ({"centre": (0.0, -0.5, 0.55), "edge": 0.9}, "refused: (point .* out of reach|joint limit|singularity)"),
    ({"centre": (0.0, -0.5, 0.55), "edge": 0.25, "kappa_max": 1.5}, "refused: singularity: .* condition number"),
    ({"centre": (3.0, 0.0, 0.0), "edge": 0.1}, "cube centre .* is not reached"),
])
def test_generic_refusals_name_point_constraint_and_largest_edge(kw, needle):
    with pytest.raises(WorkspaceError, match=needle) as e:
        ws_small(**kw)
    msg = str(e.value)
    assert "\n" not in msg and ("largest cube that passes at this centre" in msg or "no cube passes" in msg)


def test_config_is_the_pumas_and_posture_is_required():
    with pytest.raises(WorkspaceError, match="names its branch by a posture"):
        Workspace.for_arm(ARM, config="right-up", check_grid=G)
    with pytest.raises(WorkspaceError, match="states no posture"):
        Workspace.for_arm(dataclasses.replace(ARM, posture=None), check_grid=G)


def test_largest_edge_generic_is_the_boundary_and_rays_bracket_it():
    m = {"check_grid": G}
    c = ARM.cube[0]
    e = largest_edge(c, None, ARM, m, tol=2e-3)
    assert cube_passes(c, e, None, ARM, **m) and not cube_passes(c, e + 4e-3, None, ARM, **m)
    assert ray_edge(c, ARM, m) >= e - 0.02


def test_puma_generic_path_agrees_with_closed_form_workspace():
    c = (0.0, -0.55, 0.65)
    q0 = tuple(PUMA560.ikine_a(np.array(c), "right-up"))
    fast = Workspace()
    gen = Workspace(arm=builtin("puma560"), posture=q0)
    assert fast.fast and not gen.fast
    p = fast.origin + fast.edge * np.random.default_rng(1).random((2000, 3))
    assert np.abs(gen.ik(p) - fast.ik(p)).max() < 1e-9
    chain = builtin("puma560").as_chain()
    gen2 = Workspace(arm=chain, posture=q0)
    assert np.abs(gen2.ik(p) - fast.ik(p)).max() < 1e-9
    # the converged tables agree too
    a, b = build_converged(fast, 6), build_converged(gen2, 6)
    assert np.abs(a.theta - b.theta).max() < 1e-9 and np.abs(a.A - b.A).max() < 1e-7


def test_converged_table_of_a_non_closed_form_arm(tmp_path):
    from fixedpoint_som.measure import evaluate, test_points
    ws = ws_small()
    ft = build_converged(ws, 8)
    assert np.abs(ARM.fk(ft.theta) - ft.w).max() <= 1e-10
    assert np.allclose(np.einsum("nij,njk->nik", ft.A, ARM.jacobian(ft.theta)), np.eye(3), atol=1e-9)
    ts = test_points(ws, 8, 2000)
    st = evaluate(ft, ts)
    assert 0 < st["e_la_max_mm"] < 5.0
    tb = quantise_table(ft, 14, 14, 14)
    path = tmp_path / "t.npz"
    save_table(tb, path)
    meta = json.loads(bytes(np.load(path)["meta"]).decode())
    assert meta["arm"] == ARM.to_dict() and meta["workspace"]["arm"] == ARM.to_dict()
    back = load_table(path)
    assert back.workspace == ws and back.workspace.arm == ARM
    assert np.array_equal(back.theta, tb.theta)


def test_build_refuses_with_the_failing_neuron(monkeypatch):
    ws = ws_small()
    from fixedpoint_som.robot import _kernels as KK
    real = KK.solve_lattice

    def failing(v, pts, order, parent, *a):
        out_err = a[-1]
        r = real(v, pts, order, parent, *a)
        if len(pts) == 6 ** 3:
            out_err[order[100]] = 1.0
            return int(order[100])
        return r
    monkeypatch.setattr(KK, "solve_lattice", failing)
    with pytest.raises(WorkspaceError, match=r"numerical inverse fails at neuron \(\d, \d, \d\), point"):
        build_converged(ws, 6)


def test_old_puma_table_dict_without_arm_record_is_a_puma_table():
    ws = Workspace()
    d = ws.to_dict()
    assert "arm" not in d and d["robot"]["model"] == "puma560"
    back = Workspace.from_dict(json.loads(json.dumps(d)))
    assert back == ws and back.fast and back.arm == builtin("puma560")


def test_worn_arm_workspace_and_pickle():
    import pickle
    worn = ARM.with_offset(2, math.radians(3))
    ws = Workspace.for_arm(worn, check_grid=G)
    ws.solution()
    back = pickle.loads(pickle.dumps(ws))
    assert back == ws and "_cache_solution" not in back.__dict__
