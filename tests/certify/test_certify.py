"""The certificate is sound: no input code of the cube has an error above its bound (issue 10).

Exhaustive enumeration of every position code on small tables (r_w = 7: 2^21 codes), per cell
and in all, for a converged grid table, a table with saturating outputs and full-range gains,
and scattered (off-grid, exact-search) prototypes with a duplicate; an adversarial search on
larger ones, and the Hessian bound (C.3) against finite differences (every other arm:
test_arms.py).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from naive.firmware_tables import scattered, wild

from fixedpoint_som.certify import (
    certify,
    code_errors,
    hessian_bounds,
    hill_climb,
)
from fixedpoint_som.lookup import lookup, winner_codes
from fixedpoint_som.measure import evaluate
from fixedpoint_som.measure import test_points as protocol_points


def all_codes(r_w):
    g = np.arange(1 << r_w)
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


def assert_sound_exhaustive(tb, cert):
    q = all_codes(tb.fmt.r_w)
    e = code_errors(tb, q)
    per = np.zeros(tb.N)
    np.maximum.at(per, winner_codes(tb, q), e)
    assert e.max() <= cert.bound
    assert np.all(per <= cert.cell_bound), np.max(per - cert.cell_bound)
    assert cert.found <= e.max() + 1e-15          # the search's lower bound is a real code's error
    return e.max()


def test_hessian_bound_holds(ws):
    """(C.3) for the PUMA's closed form, at any angles (revolute joints: the bound needs no limits)."""
    H = hessian_bounds(ws)
    h = 1e-4
    t = np.random.default_rng(1).uniform(-3, 3, (60, 3))
    E = np.eye(3) * h
    worst = 0.0
    for i in range(3):
        for j in range(3):
            d2 = (ws.arm.fk(t + E[i] + E[j]) - ws.arm.fk(t + E[i] - E[j]) - ws.arm.fk(t - E[i] + E[j])
                  + ws.arm.fk(t - E[i] - E[j])) / (4 * h * h)
            worst = max(worst, np.linalg.norm(d2, axis=1).max() / H[i, j])
    assert worst <= 1.0 + 1e-4


def test_code_errors_are_the_farthest_sensor_position(fixed_table):
    tb = fixed_table(6, 8, 8, 8)
    q = np.array([[0, 0, 0], [17, 200, 255], [128, 3, 77]])
    e = code_errors(tb, q)
    v = tb.kernel_view
    s = float(v.pos_scale)
    rng = np.random.default_rng(0)
    for qq, ee in zip(q, e):
        x = v.pos_offset + s * (qq + rng.uniform(-0.5, 0.5, (20000, 3)))
        x = np.clip(x, v.pos_offset, v.pos_offset + s * float(v.code_max))
        th, _ = lookup(tb, x)
        err = np.linalg.norm(tb.workspace.arm.fk(th) - x, axis=1)
        assert err.max() <= ee + 1e-15 and err.max() > 0.9 * ee


@pytest.mark.parametrize("shape,bits", [(6, (7, 7, 7)), ((4, 5, 6), (7, 9, 8))])
def test_exhaustive_grid(fixed_table, shape, bits):
    tb = fixed_table(shape, *bits)
    cert = certify(tb)
    emax = assert_sound_exhaustive(tb, cert)
    assert cert.bound <= 1.25 * emax


@pytest.mark.slow
def test_exhaustive_saturating_and_scattered():
    for tb in (wild(7, 8, 9, (4, 5, 6)), scattered(7, 8, 8, n=40)):
        cert = certify(tb)
        assert_sound_exhaustive(tb, cert)


@pytest.mark.slow
def test_adversarial_larger(fixed_table):
    for shape, bits in ((10, (10, 10, 10)), (20, (12, 12, 12))):
        tb = fixed_table(shape, *bits)
        cert = certify(tb)
        rng = np.random.default_rng(3)
        starts = rng.integers(0, 1 << bits[0], (300, 3))
        _, err = hill_climb(tb, np.concatenate([starts, cert.found_code[None]]))
        assert err.max() <= cert.bound
        ts = protocol_points(tb.workspace, tb.shape, 20000, 0)
        st = evaluate(tb, ts)
        assert st["e_max_mm"] <= cert.bound * 1e3
        assert np.degrees(cert.joint_bound) >= st["e_joint_max_deg"]


def test_refuses_a_float_table(float_table):
    with pytest.raises(TypeError):
        certify(float_table(4))


def test_cli_certify(saved_table, tmp_path):
    from click.testing import CliRunner

    from cli.main import cli
    path = saved_table(4, 8, 8, 8)
    r = CliRunner().invoke(cli, ["certify", str(path), "--worst", "2", "--format", "json"])
    assert r.exit_code == 0, r.output
    import json
    doc = json.loads(r.stdout)
    assert doc["certificate"]["e_bound_mm"] >= doc["certificate"]["e_found_mm"] > 0
    assert len(doc["cells"]) == 2 and doc["cells"][0]["e_bound_mm"] == doc["certificate"]["e_bound_mm"]
    out = tmp_path / "c.csv"          # CSV: one table per file, the cells beside it
    r = CliRunner().invoke(cli, ["certify", str(path), "--cells", "--format", "csv", "-o", str(out)])
    assert r.exit_code == 0, r.output
    rows = lambda p: sum(not line.startswith("#") for line in p.read_text().splitlines())   # noqa: E731
    assert rows(out) == 1 + 1 and rows(tmp_path / "c.cells.csv") == 1 + 64


def test_evaluate_and_sweep_columns(saved_table):
    import json

    from click.testing import CliRunner

    from cli.main import cli
    r = CliRunner().invoke(cli, ["evaluate", str(saved_table(4, 8, 8, 8)), "--random", "500", "--format", "json"])
    assert r.exit_code == 0, r.output
    row = json.loads(r.stdout)["rows"][0]
    assert row["e_bound_mm"] >= row["e_max_mm"] > 0
    r = CliRunner().invoke(cli, ["sweep", "--n", "4", "--rw", "8", "--rth", "8:9:1", "--rA", "8", "--random", "500",
                                 "--bound", "--format", "json"])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)["rows"]
    assert len(rows) == 2 and all(x["e_bound_mm"] >= x["e_max_mm"] > 0 for x in rows)


def test_protocol_extra_points_never_exceed_the_bound(fixed_table):
    from fixedpoint_som.measure import PROTOCOL_VERSION
    assert PROTOCOL_VERSION == 3
    tb = fixed_table(6, 9, 9, 9)
    ts = protocol_points(tb.workspace, tb.shape, 2000, 0)
    st = evaluate(tb, ts, bound=True)
    from fixedpoint_som.measure import errors_fixed
    assert errors_fixed(tb, ts)[0].max() * 1e3 <= st["e_max_mm"] <= st["e_bound_mm"]


@pytest.mark.parametrize("prototypes", ["grid", "learned"])
def test_joint_bound_finite_on_coarse_tables(ws, fixed_table, prototypes):
    """(C.7) on tables of a few mm (the spectral norms, the half Taylor term and the joint pass of
    docs/certify.md section 6): finite, above the protocol's joint error, Cartesian bound unchanged by it."""
    from fixedpoint_som.learning import config_from_options, train
    tb = fixed_table(6, 12, 12, 10) if prototypes == "grid" else \
        train(ws, config_from_options((6, 6, 6), mode="int", r_w=12, r_theta=12, r_A=12)).table
    cert = certify(tb)
    st = evaluate(tb, protocol_points(tb.workspace, tb.shape, 20000, 0))
    assert st["e_max_mm"] > 3.0                         # a coarse table: the former bound was inf here
    assert math.isfinite(cert.joint_bound)
    assert st["e_joint_max_deg"] <= np.degrees(cert.joint_bound) <= 1.3 * st["e_joint_max_deg"]   # 1.5x, 3.0x
    assert st["e_max_mm"] <= cert.bound * 1e3


def test_joint_bound_finite_where_the_cartesian_error_is_large(ws):
    """(C.7b): a learned table of about 12 mm error, where (C.7) has no root (2 K^2 lambda e > 1), still gets a
    finite joint bound from the inverse at each box's centre, above every joint error the protocol finds and
    within 1.3x of the largest the protocol finds (1.10x: the joint refinement splits, worst first, every box above
    1.1x the largest joint error it measures at the centre codes of the worst boxes)."""
    from fixedpoint_som.learning import config_from_options, train
    tb = train(ws, config_from_options((6, 6, 6), mode="int", r_w=10, r_theta=10, r_A=10)).table
    cert = certify(tb)
    st = evaluate(tb, protocol_points(tb.workspace, tb.shape, 20000, 0))
    assert st["e_max_mm"] > 8.0                         # the Cartesian error is large
    assert math.isfinite(cert.joint_bound)
    assert st["e_joint_max_deg"] <= np.degrees(cert.joint_bound) <= 1.3 * st["e_joint_max_deg"]
    found = np.degrees(cert.stats["joint_found"])       # the refinement's exact joint errors: real ones
    assert 0 < found <= np.degrees(cert.joint_bound) <= 1.15 * max(found, st["e_joint_max_deg"])
