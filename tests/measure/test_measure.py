"""The error protocol, the linear path, the e^LA fit, storage (5.1) and the sweep."""
import math

import numpy as np
import pytest

from fixedpoint_som.lookup import decode_joints, lookup
from fixedpoint_som.measure import (errors_fixed, errors_float, evaluate, fit_power_law, path_errors,
                                    test_points as make_test_points)
from fixedpoint_som.table import storage_bits, storage_elements, table_5a
from fixedpoint_som.sweep import ROW_FIELDS, configurations, parse_range, run_sweep
from fixedpoint_som.table import build_converged, quantise_table
from fixedpoint_som.robot import Workspace

WS = Workspace()


def test_protocol_points():
    ts = make_test_points(WS, (3, 4, 5), n_random=1000, seed=3)
    assert ts.n_corners == 4 * 5 * 6 and ts.n_centres == 60 and len(ts.points) == 120 + 60 + 1000
    assert WS.contains(ts.points).all()
    corners = ts.points[: ts.n_corners]
    assert np.allclose(np.unique(corners[:, 2]), WS.origin[2] + np.arange(6) * WS.edge / 5)
    assert np.array_equal(make_test_points(WS, 4, 500, 9).points, make_test_points(WS, 4, 500, 9).points)
    assert np.allclose(WS.arm.fk(ts.theta), ts.points, atol=1e-12)


def test_float_errors_match_a_numpy_reference():
    ft = build_converged(WS, 5)
    ts = make_test_points(WS, 5, 2000)
    cart, joint = errors_float(ft, ts)
    # reference: nearest centre by brute force in float, then (4.1)
    d2 = ((ts.points[:, None, :] - ft.w[None, :, :]) ** 2).sum(-1)
    c = np.argmin(d2, axis=1)  # ties to the lowest index, as the kernel
    th = ft.theta[c] + np.einsum("mij,mj->mi", ft.A[c], ts.points - ft.w[c])
    # at exact ties both winners are valid; compare where the nearest is unique
    srt = np.sort(d2, axis=1)
    uniq = srt[:, 1] - srt[:, 0] > 1e-12
    want = np.linalg.norm(WS.arm.fk(th) - ts.points, axis=1)
    assert np.allclose(cart[uniq], want[uniq], rtol=1e-9, atol=1e-15)
    assert np.allclose(joint[uniq], np.abs(th - ts.theta).max(axis=1)[uniq], atol=1e-12)


def test_fixed_errors_match_lookup_then_fk():
    tb = quantise_table(build_converged(WS, 6), 12, 12, 10)
    ts = make_test_points(WS, 6, 3000)
    cart, joint = errors_fixed(tb, ts)
    th, _ = lookup(tb, ts.points)
    assert np.allclose(cart, np.linalg.norm(WS.arm.fk(th) - ts.points, axis=1), rtol=1e-12, atol=1e-15)
    assert np.allclose(joint, np.abs(th - ts.theta).max(axis=1), atol=1e-15)
    assert np.array_equal(cart, errors_fixed(tb, ts, "brute")[0])


def test_error_falls_with_n_and_bits():
    la = [evaluate(build_converged(WS, n), n_random=5000)["e_la_max_mm"] for n in (4, 8, 16)]
    assert la[0] > la[1] > la[2]
    # doubling n divides e^LA by roughly 4 (second-order remainder)
    assert 2.5 < la[0] / la[1] < 6 and 2.5 < la[1] / la[2] < 6
    ft = build_converged(WS, 8)
    e = [evaluate(quantise_table(ft, r, r, r), n_random=5000)["e_max_mm"] for r in (8, 12, 20)]
    assert e[0] > e[1] > e[2] >= la[1] * 0.999


def test_path_visits_adjacent_cells_and_matches_direct_errors():
    rows = path_errors(WS, 10, samples_per_cell=9)
    assert rows[0]["t_from"] == 0.0 and rows[-1]["t_to"] == 1.0
    for a, b in zip(rows, rows[1:]):
        assert a["t_to"] == b["t_from"]
        assert sum(abs(a[k] - b[k]) for k in "ijk") == 1   # face neighbours (generic path)
    # the piece's max error equals the direct computation on the same samples
    ft = build_converged(WS, 10)
    p0 = WS.origin + WS.edge * np.array([0.031, 0.107, 0.053])
    p1 = WS.origin + WS.edge * np.array([0.967, 0.883, 0.941])
    r = rows[len(rows) // 2]
    t = np.linspace(r["t_from"], r["t_to"], 9)
    pts = p0 + t[:, None] * (p1 - p0)
    c = r["neuron"]
    th = ft.theta[c] + (ft.A[c] @ (pts - ft.w[c]).T).T
    assert math.isclose(r["e_max_mm"], 1000 * np.linalg.norm(WS.arm.fk(th) - pts, axis=1).max(), rel_tol=1e-9)


def test_path_at_n_1000_builds_only_visited_neurons():
    rows = path_errors(WS, 1000, samples_per_cell=5)
    assert 2000 < len(rows) < 3000
    q = path_errors(WS, 10, quantise=(10, 10, 10))
    f = path_errors(WS, 10)
    assert max(r["e_max_mm"] for r in q) >= max(r["e_max_mm"] for r in f) * 0.99
    with pytest.raises(ValueError, match="inside"):
        path_errors(WS, 10, start=[0, 0, 0], end=[1, 1, 1])


def test_power_law_fit_recovers_parameters():
    n = np.array([4, 8, 16, 32, 64])
    fit = fit_power_law(n, 3.0 * n ** -2.0)
    assert abs(fit["b"] + 2) < 1e-12 and abs(fit["C"] - 3.0) < 1e-9 and fit["b_se"] < 1e-9
    noisy = 3.0 * n ** -2.0 * np.array([1.05, 0.97, 1.02, 0.99, 1.01])
    f2 = fit_power_law(n, noisy)
    assert abs(f2["b"] + 2) < 3 * f2["b_se"] + 0.05 and f2["b_se"] > 0


def test_storage_formula_and_table_5a():
    assert storage_bits(10, 10, 10, 10) == 1000 * 150
    assert storage_bits((2, 3, 4), 8, 9, 10) == 24 * (24 + 27 + 90)
    assert storage_elements(50) == 1_875_000
    rows = {r["n"]: r for r in table_5a()}
    assert rows[10]["bytes_10bit_3per32"] == 20_000 and rows[10]["bytes_12bit_2per32"] == 30_000
    assert rows[1000]["bytes_10bit_3per32"] == 20 * 10 ** 9
    assert rows[10]["disagreement"] == "none" and rows[100]["disagreement"] == "none"
    assert "SE" in rows[50]["disagreement"] and "2SE=4byte" in rows[50]["disagreement"]


def test_ranges_and_sweep_rows():
    assert parse_range("10:40:10", "n") == [10, 20, 30, 40]
    assert parse_range("12,8,12", "r") == [8, 12]
    assert parse_range("7", "r") == [7]
    for bad in ("", "1:", "a", "5:1", "1:5:0", "1:2:3:4"):
        with pytest.raises(ValueError):
            parse_range(bad, "r")
    with pytest.raises(ValueError):
        configurations([1], [8], [8], [8])
    with pytest.raises(ValueError):
        configurations([4], [40], [8], [8])
    rows = list(run_sweep(WS, configurations([4, 6], [10], [10, 14], [10]), n_random=2000))
    assert [tuple(r[k] for k in ("n", "r_theta")) for r in rows] == [(4, 10), (4, 14), (6, 10), (6, 14)]
    assert all(set(ROW_FIELDS) == set(r) for r in rows)
    r = rows[0]
    assert r["storage_bits"] == 64 * (30 + 30 + 90) and r["storage_bytes"] == (r["storage_bits"] + 7) // 8
    assert r["e_max_mm"] >= r["e_p99_mm"] and r["e_rms_mm"] >= r["e_mean_mm"]
    again = list(run_sweep(WS, configurations([4, 6], [10], [10, 14], [10]), n_random=2000))
    assert again == rows


@pytest.mark.parametrize("res", [(12, 14, 10), (8, 8, 6), (30, 30, 30)])
def test_quantised_path_is_the_integer_lookup(res):
    """path --quantise: each piece's error is the integer lookup's, bit for bit, with the piece's cell as winner.

    Where the lookup's own winner of every sample is the piece's cell, that is the lookup itself.
    """
    from fixedpoint_som.lookup import lookup_given_winners, winners
    n, samples = 10, 9
    rows = path_errors(WS, n, samples_per_cell=samples, quantise=res)
    tb = quantise_table(build_converged(WS, n), *res)
    p0 = WS.origin + WS.edge * np.array([0.031, 0.107, 0.053])
    p1 = WS.origin + WS.edge * np.array([0.967, 0.883, 0.941])
    u = np.linspace(0.0, 1.0, samples)
    checked = 0
    for r in rows:
        t = r["t_from"] + (r["t_to"] - r["t_from"]) * u
        pts = p0 + t[:, None] * (p1 - p0)
        codes, _ = lookup_given_winners(tb, pts, np.full(samples, r["neuron"]))
        th = decode_joints(tb, codes)
        assert r["e_max_mm"] == float((np.linalg.norm(WS.arm.fk(th) - pts, axis=-1) * 1000.0).max())
        if np.all(winners(tb, pts) == r["neuron"]):   # else a face sample goes to the neighbour
            assert np.array_equal(th, lookup(tb, pts)[0])
            checked += 1
    assert checked >= 3


def test_evaluation_by_bucket_tables_and_by_the_walk_agree(monkeypatch):
    from fixedpoint_som.table import FixedTable, core as T
    tb = quantise_table(build_converged(WS, (5, 6, 4)), 12, 12, 10)
    ts = make_test_points(WS, tb.shape, 3000)
    a = errors_fixed(tb, ts, "grid")
    monkeypatch.setattr(T, "MAX_BUCKETS", 0)
    t2 = FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w, tb.theta, tb.A)
    assert not t2.kernel_view.buckets
    b = errors_fixed(t2, ts, "grid")
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
