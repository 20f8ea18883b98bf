"""fpsom optimize --joints / --prefer: the paper's optimiser (5.2)/(5.3) over a redundant arm's k-joint tables of one
criterion ((5.1) over k), the chosen table written certified; the options it cannot take refused in one line."""
import json
import os

import pytest

from naive.cli import run

PX150 = os.path.join(os.path.dirname(__file__), "..", "redundancy", "px150.dh")
BASE = ["optimize", "--arm", PX150, "--joints", "1,2,3,4", "--prefer", "posture:shoulder=0", "--quick-model",
        "--random", "4000"]


@pytest.fixture(scope="module")
def chosen(tmp_path_factory):
    """(the optimiser's JSON document, the written table) for a 2 mm tolerance."""
    from cli.main import main
    d = tmp_path_factory.mktemp("kopt")
    out, table = d / "opt.json", d / "t4.npz"
    with pytest.raises(SystemExit) as e:
        main(BASE + ["--tolerance", "2mm", "--format", "json", "-o", str(out), "--write-table", str(table)])
    assert e.value.code == 0
    return json.loads(out.read_text()), table


def test_the_chosen_k_joint_table_meets_the_tolerance_certified(chosen):
    from fixedpoint_som.table import bits_per_neuron, load_table
    doc, path = chosen
    row = doc["kinds"][0]
    tb = load_table(path)
    assert tb.k == 4 and tb.meta["redundancy"]["criterion"] == "posture"
    assert doc["provenance"]["redundancy"]["joints"] == [1, 2, 3, 4]
    assert (tb.shape[0], tb.fmt.r_w, tb.fmt.r_theta, tb.fmt.r_A) == (row["n"], row["r_w"], row["r_theta"], row["r_A"])
    # (5.1) over k = 4: 3 r_w + 4 r_theta + 12 r_A bits per neuron, in the row and in the table
    assert tb.fmt.bits_per_neuron == bits_per_neuron(row["r_w"], row["r_theta"], row["r_A"], 4)
    assert row["image_bytes"] == -(-tb.storage_bits // 32) * 4          # the bitpacked/32 image of (5.1)'s bits
    cert = tb.meta["certificate"]
    assert row["e_max_mm"] <= row["e_bound_mm"] <= 2.0
    assert abs(cert["e_bound_mm"] - row["e_bound_mm"]) < 1e-9


def test_the_model_counts_k_joints():
    """The error model fitted on k-joint tables carries k; its candidates are costed by (5.1) over k, and a
    three-joint model's continuous optimum is the paper's condition (module docstring of optimum.optimise)."""
    import math
    from fixedpoint_som.optimum.model import ErrorModel
    from fixedpoint_som.optimum.optimise import continuous_optimum, integer_candidates, optimal_resolutions
    from fixedpoint_som.table import storage_bits
    m3 = ErrorModel(C=30.0, b=-2.0, k_w=400.0, k_theta=900.0, k_A=5000.0)
    m4 = ErrorModel(C=30.0, b=-2.0, k_w=400.0, k_theta=900.0, k_A=5000.0, k=4)
    n, B = 10.0, 2e5
    rw, rth, ra = optimal_resolutions(m3, n, B)
    mu = m3.k_w * 2 ** -rw
    assert math.isclose(m3.k_theta * 2 ** -rth, mu) and math.isclose(m3.k_A * 2 ** -ra / n, 3 * mu)
    assert math.isclose(storage_bits(n, rw, rth, ra), B)
    rw, rth, ra = optimal_resolutions(m4, n, B)
    mu = m4.k_w * 2 ** -rw       # equal marginal error per stored bit: 3 r_w + 4 r_theta + 12 r_A bits
    assert math.isclose(m4.k_theta * 2 ** -rth, 4 / 3 * mu) and math.isclose(m4.k_A * 2 ** -ra / n, 4 * mu)
    assert math.isclose(storage_bits(n, rw, rth, ra, 4), B)
    assert continuous_optimum(m4, B)["n"] < continuous_optimum(m3, B)["n"]      # more bits per neuron
    assert all(storage_bits(*c, 4) <= B for c in integer_candidates(m4, B))
    assert "k" not in m3.to_dict() and m4.to_dict()["k"] == 4


@pytest.mark.parametrize("args, msg", [
    (["--tolerance", "1mm", "--kinds", "trilinear"], "the paper's table (--kinds llm)"),
    (["--tolerance", "1mm", "--layout", "native"], "--layout is not used with --joints"),
    (["--tolerance", "1mm", "--pose"], "--pose is not used with --joints"),
    (["--tolerance", "1mm", "--count-code", "--no-model-cache"], "--count-code, --no-model-cache are not used with "
                                                                  "--joints"),
    (["--tolerance", "1mm", "--kinds", "llm", "--max-n", "9"], "--max-n is not used with --joints"),
])
def test_refused_in_one_line(args, msg, capsys):
    code, out, err = run(BASE + args, capsys)
    assert code == 2 and msg in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
