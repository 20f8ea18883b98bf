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


class _FakeKind:
    """A stand-in TableKind whose optimiser returns a canned best row (choose_kind's ranking alone)."""

    def __init__(self, name, image_bytes, e_max, met=True, prune=False):
        self.prune = prune
        self.name, self.row, self.met = name, {"kind": name, "n": 4, "r_w": 16, "r_theta": 12, "r_A": None,
                                               "storage_bits": image_bytes * 8, "image_bytes": image_bytes,
                                               "e_max_mm": e_max, "e_bound_mm": e_max * 1.05}, met

    def optimise(self, ws, budget_bytes=None, tolerance_mm=None, n_random=0, seed=0, model=None, quick_model=False,
                 progress=None, max_bytes=None):
        self.max_bytes = max_bytes
        if max_bytes is not None and self.prune and self.row["image_bytes"] > max_bytes:
            return {"kind": self.name, "model": None, "best": None, "met": False, "rows": []}
        return {"kind": self.name, "model": None, "best": dict(self.row), "met": self.met, "rows": [dict(self.row)]}

    def tolerance_floor(self, ws, tolerance_mm, n_random=0, seed=0, model=None, quick_model=False):
        return None, self.row["image_bytes"]

    def build(self, ws, n, r_w, r_theta, r_A):
        return self.name


def test_choose_kind_ranks_every_kind_and_names_the_runners_up():
    kinds = [_FakeKind("a", 4000, 0.4), _FakeKind("b", 1000, 0.45), _FakeKind("c", 500, 0.9, met=False)]
    res = choose_kind(None, kinds, tolerance_mm=0.5)
    assert [r["kind"] for r in res["rows"]] == ["b", "a", "c"] and res["chosen"]["kind"] == "b"
    notes = [r["note"] for r in res["rows"]]
    assert notes[0].startswith("CHOSEN") and notes[1] == "runner-up: 4x the chosen's bytes"
    assert notes[2] == "runner-up: does not meet it"
    res = choose_kind(None, kinds, budget_bytes=5000)       # a budget: the smallest e_max wins
    assert res["chosen"]["kind"] == "a" and res["rows"][1]["note"] == "runner-up: 1.12x the chosen's e_max"


def test_choose_kind_tries_the_cheapest_proposal_first_and_bounds_the_others_by_it():
    kinds = [_FakeKind("a", 4000, 0.4, prune=True), _FakeKind("b", 1000, 0.45, prune=True),
             _FakeKind("c", 900, 0.9, met=False, prune=True), _FakeKind("d", 1000, 0.3, prune=True)]
    res = choose_kind(None, kinds, tolerance_mm=0.5)
    # c (900 B) first: it meets nothing, so b (1000 B) runs unbounded; d and a then search within b's 1000 bytes
    assert [k.max_bytes for k in kinds] == [1000, None, None, 1000]
    assert res["chosen"]["kind"] == "d"                    # equal bytes, smaller e_max: still found
    assert [r["kind"] for r in res["rows"]] == ["d", "b", "a", "c"]
    assert res["rows"][2]["note"].startswith("not chosen: searched only up to 1000 bytes")
    assert res["rows"][2]["note"].endswith("cheapest proposal has 4000 bytes")


def test_optimize_considers_every_registered_kind_and_records_the_choice(monkeypatch, capsys):
    import json

    from naive.cli import run

    import fixedpoint_som.optimum.kinds as OK
    from fixedpoint_som.kinds import KINDS
    seen = {}

    def fake_choose(ws, kinds, budget_bytes, tolerance_mm, *a, **kw):
        seen["kinds"] = [k.name for k in kinds]
        fakes = [_FakeKind(k.name, 1000 * (i + 1), 0.4) for i, k in enumerate(reversed(kinds))]
        return choose_kind(ws, fakes, budget_bytes, tolerance_mm)
    monkeypatch.setattr(OK, "choose_kind", fake_choose)
    code, out, err = run(["optimize", "--tolerance", "0.5mm", "--format", "json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    assert seen["kinds"] == list(KINDS)                       # every registered kind, by default
    assert d["provenance"]["kind"] == d["kinds"][0]["kind"] == list(KINDS)[-1]   # the chosen kind, not llm
    code, out, err = run(["optimize", "--tolerance", "0.5mm", "--kinds", "blend,trilinear", "--format", "json"],
                         capsys)
    assert code == 0 and seen["kinds"] == ["blend", "trilinear"]


def test_max_instructions_is_a_constraint_with_its_column():
    kinds = [_FakeKind("a", 4000, 0.4), _FakeKind("b", 1000, 0.45)]
    counts = {"a": (150, True), "b": (584, False)}
    res = choose_kind(None, kinds, tolerance_mm=0.5, max_instructions=250, worst_instructions=counts.get)
    assert res["chosen"]["kind"] == "a" and res["chosen"]["instructions"] == 150 and res["chosen"]["certified"]
    b = next(r for r in res["rows"] if r["kind"] == "b")
    assert b["met"] is False and b["note"] == "runner-up: 584 instructions per lookup (largest measured) > 250"
    res = choose_kind(None, kinds, tolerance_mm=0.5, max_instructions=100, worst_instructions=counts.get)
    assert res["chosen"] is None
