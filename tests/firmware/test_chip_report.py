"""The chip beside the microcontroller: ``fpsom sweep --chip`` columns and the reproduce section's measurements."""
import json

import pytest

from naive.cli import run


def test_sweep_chip_columns(capsys):
    args = ["sweep", "--n", "4", "--rw", "8,12", "--rth", "10", "--rA", "10", "--random", "300", "--format", "json"]
    code, plain, err = run(args, capsys)
    assert code == 0, err
    code, out, err = run(args + ["--chip", "nm500"], capsys)
    assert code == 0, err
    rows, base = json.loads(out)["rows"], json.loads(plain)["rows"]
    for r, b in zip(rows, base):
        assert {k: r[k] for k in b} == b                       # the sweep's own columns unchanged
        assert r["chips"] == 1 and r["chip_cycles_per_lookup"] > 3 + 3 + 37
        assert r["chip_e_max_mm"] > 0 and r["chip_e_mean_mm"] > 0
    # r_w = 8: the 8-bit components hold the whole code, and L1 on a product lattice picks the per-axis
    # nearest prototype -- the integer lookup's winner -- except at ties: the errors agree closely
    assert rows[0]["chip_e_mean_mm"] == pytest.approx(rows[0]["e_mean_mm"], rel=0.02)
    code, out, err = run(args + ["--chip", "cm1k", "--chip-distance", "l2"], capsys)
    assert code == 2 and "L1 or L-sup" in err and out == ""


def test_error_cost_rows(fixed_table):
    from firmware_model.chip import error_cost
    from fixedpoint_som.measure import evaluate, test_points
    tb = fixed_table(5, 12, 12, 12)
    ts = test_points(tb.workspace, tb.shape, 500, 1)
    rows = error_cost(tb, ts)
    assert [(r["chip"], r["distance"]) for r in rows][0] == ("ideal", "l2")
    assert rows[0]["e_max_mm"] == evaluate(tb, ts)["e_max_mm"]     # the ideal l2 chip is the table: evaluate's
    assert rows[0]["e_mean_vs_l2"] == 1.0
    assert [r["component_bits"] for r in rows] == [12, 12, 12, 8, 8]


@pytest.mark.toolchain
@pytest.mark.slow
def test_lookup_time_vs_n(ws):
    from firmware_model.chip import lookup_time_vs_n
    from firmware_model.toolchain import ToolMissing
    try:
        res = lookup_time_vs_n(ws, ns=(4, 6, 40), r=12, grid_measured=(4,), exact_measured=(3, 4),
                               steps_per_neuron=20, count=4, exact_count=2)
    except ToolMissing as exc:
        pytest.skip(str(exc))
    rows = res["rows"]
    assert [r["mcu_exact_source"] for r in rows] == ["measured", "modelled (a + b N)", "modelled (a + b N)"]
    assert rows[0]["mcu_exact_instructions"] == res["exact_measured"][64]
    assert rows[2]["mcu_exact_instructions"] > 100 * rows[0]["mcu_exact_instructions"]   # grows with N
    assert rows[0]["mcu_grid_instructions"] == rows[2]["mcu_grid_instructions"]         # flat
    assert rows[0]["nm500_cycles"] == rows[2]["nm500_cycles"]                         # flat
    assert rows[2]["nm500_chips"] == 112 and rows[2]["nm500_us"] > rows[0]["nm500_us"]  # 18 MHz when chained
