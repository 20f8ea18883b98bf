"""Choosing the table kind: the per-kind models propose, measurements decide (fixedpoint_som.optimum.kinds)."""
import pytest

from fixedpoint_som.optimum.kinds import (
    cheapest_meeting,
    choose_kind,
    fit_kind_model,
    kinds_pareto,
)
from fixedpoint_som.kinds import build_kind_table, get_kind, kind_of, parse_kinds


def test_kind_model_fit_is_second_and_third_order(ws):
    tri = fit_kind_model(ws, get_kind("trilinear"), n_random=2000)
    cur = fit_kind_model(ws, get_kind("curvature"), n_random=2000)
    assert -2.3 < tri.b < -1.7          # trilinear: O(h^2)
    assert cur.b < -2.5                 # the curvature correction: O(h^3)
    assert tri.K_theta > 0 and cur.K_A > 0


@pytest.mark.slow
def test_choose_kind_budget_and_tolerance(ws):
    res = choose_kind(ws, parse_kinds("trilinear,curvature"), budget_bytes=2500, n_random=2000)
    rows = {r["kind"]: r for r in res["rows"]}
    for r in rows.values():
        assert r["image_bytes"] <= 2500
        tb = build_kind_table(ws, r["kind"], r["n"], r["r_w"], r["r_theta"], r["r_A"] or 2)
        assert kind_of(tb).evaluate(tb, n_random=2000)["e_max_mm"] == pytest.approx(r["e_max_mm"], rel=1e-12)
    assert res["chosen"] is min(res["rows"], key=lambda r: r["e_max_mm"]) is res["rows"][0]
    assert res["rows"][0]["note"].startswith("CHOSEN") and res["rows"][1]["note"].startswith("runner-up")
    assert all(r["e_bound_mm"] >= r["e_max_mm"] for r in rows.values())     # the budget's choice, certified
    res = choose_kind(ws, parse_kinds("trilinear"), tolerance_mm=0.05, n_random=2000)   # beyond 16-bit codes
    assert res["rows"][0]["met"] is False and res["chosen"] is None


def test_pareto_rows_and_cheapest(ws):
    rows = kinds_pareto(ws, parse_kinds("trilinear"), n_random=1000, quick=True)
    assert {r["kind"] for r in rows} == {"trilinear"} and any(r["pareto"] for r in rows)
    c = cheapest_meeting(rows, "trilinear", 2.0)
    assert c["e_max_mm"] <= 2.0
    assert all(r["image_bytes"] >= c["image_bytes"] for r in rows if r["e_max_mm"] <= 2.0)
