"""Relearning after a worn joint: the recipe's pieces and ``fpsom relearn`` (issue 16, point 5)."""
import math

import numpy as np
import pytest
from click.testing import CliRunner

from cli.main import cli
from fixedpoint_som.learning import Learner, correction_gradient, relearn, relearn_config, with_headroom
from fixedpoint_som.robot import Workspace, builtin
from fixedpoint_som.table import FixedTable, build_table, load_table

PUMA = builtin("puma560")


@pytest.fixture(scope="module")
def nominal():
    ws = Workspace()
    return ws, with_headroom(build_table(ws, (4, 5, 3), 16, 16, 16), math.radians(10))


def _with_theta(tb, theta):
    return FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w, np.ascontiguousarray(theta.astype(tb.fmt.theta_dtype)),
                      tb.A.copy(), dict(tb.meta))


def _naive_gradient(tb, start, reach):
    """dA_ia = round half up(2^s_i (D_i(k+) - D_i(k-)) / (w_a(k+) - w_a(k-))), neuron by neuron, in Python ints."""
    shp = tb.shape
    D = tb.theta.astype(np.int64) - start.theta.astype(np.int64)
    A = tb.A.astype(np.int64).copy()
    amin, amax = -(1 << (tb.fmt.r_A - 1)), (1 << (tb.fmt.r_A - 1)) - 1
    idx = lambda i, j, k: (i * shp[1] + j) * shp[2] + k   # noqa: E731  (i along x, the lattice order)
    for i in range(shp[0]):
        for j in range(shp[1]):
            for k in range(shp[2]):
                c = idx(i, j, k)
                for a in range(3):
                    lo, hi = [i, j, k], [i, j, k]
                    lo[a] = max(0, lo[a] - reach)
                    hi[a] = min(shp[a] - 1, hi[a] + reach)
                    p, m = idx(*hi), idx(*lo)
                    den = int(tb.w[p, a]) - int(tb.w[m, a])
                    for r in range(3):
                        num = (int(D[p, r]) - int(D[m, r])) * (1 << tb.fmt.gain_shift[r])
                        q = (2 * num + den) // (2 * den)
                        A[c, r, a] = min(amax, max(amin, int(A[c, r, a]) + q))
    return A


@pytest.mark.parametrize("reach", [1, 2])
def test_correction_gradient_matches_naive_reference(nominal, reach):
    ws, tb = nominal
    rng = np.random.default_rng(5)
    th = tb.theta.astype(np.int64) + rng.integers(-40, 40, size=tb.theta.shape)
    moved = _with_theta(tb, th)
    out = correction_gradient(moved, tb, reach)
    assert np.array_equal(out.A.astype(np.int64), _naive_gradient(moved, tb, reach))
    assert np.array_equal(out.theta, moved.theta) and np.array_equal(out.w, tb.w)


def test_correction_gradient_of_uniform_and_linear_corrections(nominal):
    ws, tb = nominal
    same = correction_gradient(_with_theta(tb, tb.theta.astype(np.int64) + 37), tb)   # an offset zero: D uniform
    assert np.array_equal(same.A, tb.A)
    # a correction linear in x: D_1 = g * x (joint-1 codes per position code) gives dA_1x = g 2^s_1
    g = 3
    th = tb.theta.astype(np.int64).copy()
    th[:, 0] += g * (tb.w[:, 0].astype(np.int64) - int(tb.w[:, 0].min())) // 64
    lin = correction_gradient(_with_theta(tb, th), tb)
    dA = lin.A.astype(np.int64) - tb.A.astype(np.int64)
    want = g * (1 << tb.fmt.gain_shift[0]) / 64
    assert np.all(np.abs(dA[:, 0, 0] - want) <= 1 + want * 0.02)
    assert np.all(dA[:, 1:, :] == 0) and np.all(dA[:, 0, 1:] == 0)
    with pytest.raises(ValueError, match="reach"):
        correction_gradient(tb, tb, 0)


def test_relearn_config_holds_A_in_phase_one(nominal):
    ws, tb = nominal
    worn = PUMA.with_offset(2, math.radians(3))
    cfg = relearn_config(tb.shape, ws.edge, 4, mode="int")
    assert cfg.steps == 4 * tb.N and cfg.rule == "paper" and cfg.target == "correction"
    lr = Learner(ws, cfg, start=tb, arm=worn)
    lr.run(cfg.steps)
    assert np.array_equal(lr.A, tb.A.astype(np.int64))            # A held, Theta moved
    assert not np.array_equal(lr.th, tb.theta.astype(np.int64))


def test_relearn_is_seeded_and_refuses_bad_input(nominal):
    ws, tb = nominal
    worn = PUMA.with_link_scale(2, 1.01)
    a, b = relearn(tb, worn, 3, seed=4), relearn(tb, worn, 3, seed=4)
    assert np.array_equal(a.theta, b.theta) and np.array_equal(a.A, b.A)
    assert a.meta["learning"]["relearn"]["moves_per_neuron"] == 3 and a.meta["headroom"] == tb.meta["headroom"]
    with pytest.raises(ValueError, match="moves"):
        relearn(tb, worn, 0)
    with pytest.raises(ValueError, match="headroom"):
        relearn(build_table(ws, 3, 16, 16, 16), worn, 2, headroom=-1)


# -- the CLI ---------------------------------------------------------------------------------------

def run(args):
    return CliRunner().invoke(cli, args)


@pytest.fixture(scope="module")
def table_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("relearn") / "nom.npz"
    r = run(["build", "-n", "4", "-o", str(p)])
    assert r.exit_code == 0, r.output
    return p


def test_cli_relearn_writes_a_table_of_the_changed_arm(table_file, tmp_path):
    out = tmp_path / "r.npz"
    r = run(["relearn", str(table_file), "--joint-offset", "2:3deg", "--link-scale", "3:1.01", "--moves", "6",
             "--mode", "int", "--seed", "2", "-o", str(out)])
    assert r.exit_code == 0, r.output
    tb = load_table(out)
    assert tb.workspace.arm == PUMA.with_offset(2, math.radians(3)).with_link_scale(3, 1.01)
    assert tb.meta["learning"]["relearn"]["start_arm"] == "puma560"
    r = run(["evaluate", str(out), "--no-bound", "--random", "200", "--format", "json"])
    assert r.exit_code == 0, r.output
    r = run(["export-c", str(out), "-o", str(tmp_path / "c")])
    assert r.exit_code == 0, r.output
    # a table built for the nominal arm is refused as that arm's table
    r = run(["evaluate", str(out), "--arm", "puma560", "--no-bound"])
    assert r.exit_code != 0
    # relearning a relearned table keeps its headroom: --headroom is refused then
    r = run(["relearn", str(out), "--joint-offset", "1:1deg", "--headroom", "5deg", "-o", str(tmp_path / "again.npz")])
    assert r.exit_code != 0 and "--headroom is not used" in r.output


@pytest.mark.parametrize("args, msg", [
    ([], "nothing to relearn"),
    (["--joint-offset", "2:3deg", "--mode", "float", "--rounding", "floor"], "--rounding is not used"),
    (["--joint-offset", "2:3deg", "--tip", "link3"], "--tip is used only with --arm"),
    (["--joint-offset", "4:3"], "J:VALUE"),
    (["--joint-offset", "2"], "J:VALUE"),
    (["--link-scale", "2:-1"], "positive factor"),
])
def test_cli_relearn_refusals_are_one_line(table_file, tmp_path, capsys, args, msg):
    from cli.main import main
    out = tmp_path / "x.npz"
    with pytest.raises(SystemExit) as ex:
        main(["relearn", str(table_file), *args, "-o", str(out)])
    err = capsys.readouterr().err
    assert ex.value.code == 2 and msg in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()
