"""Error model, optimal information distribution and `fpsom optimize`."""
import math

import numpy as np
import pytest

from fixedpoint_som.optimum import ErrorModel, fit_error_model, integer_winners
from fixedpoint_som.optimum import (candidate_table, continuous_optimum, equal_resolution_optimum,
                                     integer_candidates, optimise_budget, optimise_tolerance, pareto_front,
                                     parse_bytes, parse_length_mm, storage_bits)
from fixedpoint_som.lookup import encode_positions
from fixedpoint_som.table import build_table
from fixedpoint_som.robot import Workspace

from naive.reference import ref_lookup_one
from naive.cli import run, said

WS = Workspace()
MODEL = ErrorModel(C=160.0, b=-1.95, k_w=590.0, k_theta=1300.0, k_A=2100.0)


def test_integer_winners_match_the_kernel():
    tb = build_table(WS, 5, 9, 10, 10)
    x = WS.origin + WS.edge * np.random.default_rng(0).random((300, 3))
    c = integer_winners(tb, x)
    xq, _ = encode_positions(tb, x)
    assert [ref_lookup_one(tb, q)[2] for q in xq] == c.tolist()


def test_fitted_model_has_the_derived_form():
    model, rows = fit_error_model(WS, ns=(6, 12), bits=(8, 12), la_ns=(4, 6, 8, 12), n_random=2000)
    assert -2.3 < model.b < -1.7
    # each source: the measured error falls by ~16x from 8 to 12 bits (one octave per bit)
    for src in ("w", "theta", "A"):
        e = {(r["n"], r["r"]): r["e_res_mm"] for r in rows if r["source"] == src}
        for n in (6, 12):
            assert 8 < e[(n, 8)] / e[(n, 12)] < 32
    assert all(v < 3 for v in model.spread.values())


def test_continuous_optimum_satisfies_equal_marginals():
    B = 1.9e6 * 8
    o = continuous_optimum(MODEL, B)
    assert math.isclose(storage_bits(o["n"], o["r_w"], o["r_theta"], o["r_A"]), B, rel_tol=1e-9)
    # equal marginal error per bit: d e / d r_v divided by d s / d r_v is the same for all v
    n = o["n"]
    mw = MODEL.k_w * 2 ** -o["r_w"] / (3 * n ** 3)
    mt = MODEL.k_theta * 2 ** -o["r_theta"] / (3 * n ** 3)
    ma = MODEL.k_A * 2 ** -o["r_A"] / n / (9 * n ** 3)
    assert math.isclose(mw, mt, rel_tol=1e-9) and math.isclose(mw, ma, rel_tol=1e-9)
    eq = equal_resolution_optimum(MODEL, B)
    assert eq["e_max_mm"] >= o["e_max_mm"]
    # no neighbouring continuous allocation with the same storage does better
    for dn in (0.97, 1.03):
        n2 = n * dn
        from fixedpoint_som.optimum import optimal_resolutions
        assert MODEL.e_max(n2, *optimal_resolutions(MODEL, n2, B)) >= o["e_max_mm"] - 1e-12


def test_optimiser_on_a_small_budget():
    res = optimise_budget(WS, MODEL, 20_000, n_random=3000)
    best = res["best"]
    assert storage_bits(*best) <= 20_000 * 8
    m = res["measured"]
    rnd = res["rounded"]
    if storage_bits(*rnd) <= 20_000 * 8:
        assert m[best]["e_max_mm"] <= m[rnd]["e_max_mm"]
    rows = candidate_table(MODEL, res["candidates"], m, budget_bits=20_000 * 8)
    assert all(r["predicted_e_max_mm"] > 0 and r["measured_e_max_mm"] > 0 for r in rows)
    assert any(r["pareto"] is True for r in rows)
    assert {(r["n"], r["r_w"], r["r_theta"], r["r_A"]) for r in rows} >= set(integer_candidates(MODEL, 20_000 * 8))


def test_tolerance_search_and_cap():
    res = optimise_tolerance(WS, MODEL, 3.0, n_random=2000)
    assert res["measured"][res["best"]]["e_max_mm"] <= res["measured"][res["best"]]["e_bound_mm"] <= 3.0
    smaller = [c for c in res["candidates"] if c != res["best"]]   # chosen by the certified bound (issue 10)
    assert all(res["measured"][c].get("e_bound_mm", res["measured"][c]["e_max_mm"]) > 3.0 for c in smaller)
    with pytest.raises(ValueError, match="no configuration up to n = 6"):
        optimise_tolerance(WS, MODEL, 0.001, n_random=500, n_cap=6)


def test_pareto_front():
    assert pareto_front([(1, 5), (2, 4), (3, 4), (2, 6), (4, 1)]) == {0, 1, 4}


def test_units():
    assert parse_bytes("1.9MB") == 1.9e6 and parse_bytes("2MiB") == 2 * 1024 ** 2 and parse_bytes("800") == 800
    assert parse_length_mm("0.2mm") == 0.2 and parse_length_mm("200um") == pytest.approx(0.2)
    for bad in ("-1MB", "0", "abc", "3 parsecs", "1.9XB", ""):
        with pytest.raises(ValueError):
            parse_bytes(bad)
    for bad in ("-0.2mm", "0mm", "x", "3furlong"):
        with pytest.raises(ValueError):
            parse_length_mm(bad)


@pytest.mark.parametrize("argv, needle", [
    (["optimize", "--budget", "-1MB"], "must be positive"),
    (["optimize", "--budget", "0"], "positive"),
    (["optimize", "--budget", "1.9XB"], "unit"),
    (["optimize", "--tolerance", "0mm"], "positive"),
    (["optimize", "--tolerance", "fast"], "tolerance"),
    (["optimize"], "exactly one"),
    (["optimize", "--budget", "1MB", "--tolerance", "1mm"], "exactly one"),
    (["optimize", "--kinds", "llm", "--tolerance", "0.001mm", "--max-n", "5", "--quick-model", "--random", "500"],
     "no configuration up to n = 5"),
])
def test_optimize_bad_input(argv, needle, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2 and needle in err and len(said(err)) == 1 and said(err)[0].startswith("fpsom: error:")


@pytest.mark.slow
def test_optimize_command_writes_the_chosen_table(capsys, tmp_path):
    t = tmp_path / "best.npz"
    code, out, err = run(["optimize", "--kinds", "llm", "--budget", "12kB", "--quick-model", "--random", "1000",
                          "--format", "json", "--write-table", str(t)], capsys)
    assert code == 0
    import json
    doc = json.loads(out)
    from fixedpoint_som.table import load_table
    tb = load_table(t)
    f = tb.fmt
    assert [tb.shape[0], f.r_w, f.r_theta, f.r_A] == doc["chosen"]
    assert tb.storage_bits <= 12_000 * 8


def test_storage_5_1_is_one_formula_for_integers_reals_and_lattices():
    from fixedpoint_som.optimum import storage_bits as opt_storage_bits
    from fixedpoint_som.table import bits_per_neuron, storage_bits as table_storage_bits
    assert opt_storage_bits is table_storage_bits
    assert bits_per_neuron(12, 14, 10) == 3 * 12 + 3 * 14 + 9 * 10
    assert storage_bits(10, 12, 14, 10) == 1000 * bits_per_neuron(12, 14, 10)
    assert isinstance(storage_bits(10, 12, 14, 10), int)
    assert storage_bits((3, 4, 5), 8, 9, 10) == 60 * bits_per_neuron(8, 9, 10)
    n, r = 7.3, 11.6                       # continuous arguments (the optimiser's)
    assert storage_bits(n, r, r, r) == n ** 3 * (15 * r)
    assert build_table(WS, 5, 9, 10, 11).storage_bits == storage_bits(5, 9, 10, 11)


def _optimum():
    from fixedpoint_som.optimum import Optimum
    measured = {(4, 10, 10, 10): {"e_max_mm": 3.0}, (5, 9, 9, 9): {"e_max_mm": 2.5}}
    rows = candidate_table(MODEL, list(measured), measured, budget_bits=40_000)
    for r in rows:
        r["note"] = "CHOSEN" if (r["n"], r["r_w"]) == (5, 9) else ""
    return Optimum(MODEL, (5, 9, 9, 9), rows, "budget 5000 bytes: test summary")


def test_optimum_renders_its_summary():
    opt = _optimum()
    assert opt.model_line() == ("model: e = 160 n^-1.950 + 590 2^-r_w + 1300 2^-r_theta + 2100 2^-r_A / n  (mm)")
    assert opt.title() == "budget 5000 bytes: test summary\n" + opt.model_line()
    d = opt.to_dict()
    assert d["chosen"] == [5, 9, 9, 9] and d["summary"] == opt.summary and d["model"]["C"] == 160.0
    import json
    assert json.loads(opt.to_json()) == json.loads(json.dumps(d)) and opt.to_json().endswith("}\n")
    assert opt.COLUMNS[0] == "ID" and opt.COLUMNS[-1] == "note"
    assert set(opt.COLUMNS) == set(opt.rows[0])
    assert [r["note"] for r in opt.rows if r["note"]] == ["CHOSEN"]


def test_find_optimum_budget_matches_the_parts():
    from fixedpoint_som.optimum import find_optimum
    opt = find_optimum(WS, MODEL, budget_bytes=20_000, n_random=1000)
    res = optimise_budget(WS, MODEL, 20_000, n_random=1000)
    assert opt.best == res["best"]
    assert opt.summary.startswith("budget 20000 bytes: continuous optimum n=")
    assert "equal resolution" in opt.summary
    chosen = [r for r in opt.rows if "CHOSEN" in r["note"]]
    assert len(chosen) == 1 and (chosen[0]["n"], chosen[0]["r_w"], chosen[0]["r_theta"], chosen[0]["r_A"]) == opt.best
    assert any(r["note"].startswith("rounded continuous optimum") for r in opt.rows)
    with pytest.raises(ValueError, match="exactly one"):
        find_optimum(WS, MODEL)


def test_model_read_back_from_the_cache_has_the_fitted_key_order(tmp_path, monkeypatch):
    """A model read back from the cache (JSON written with sorted keys) renders the same bytes as the fitted one."""
    import json

    from fixedpoint_som.optimum.cache import load_model, store_model
    from fixedpoint_som.optimum.model import ErrorModel
    monkeypatch.setenv("FPSOM_CACHE_DIR", str(tmp_path))
    fitted = ErrorModel(C=1.0, b=-2.0, k_w=3.0, k_theta=4.0, k_A=5.0, b_se=0.1,
                        spread={"w": 1.1, "theta": 1.2, "A": 1.3})
    key = {"test": 1}
    assert store_model(key, fitted) is not None
    back = load_model(key)
    assert back == fitted
    assert json.dumps(back.to_dict()) == json.dumps(fitted.to_dict())
    assert list(back.spread) == ["w", "theta", "A"]
