"""--arm on the commands, fpsom arms, and one-line refusals for bad arm files (issue 16)."""
import csv
import io
import json
import os

import numpy as np
import pytest

from naive.cli import run, said


@pytest.fixture(scope="module")
def dh_file(tmp_path_factory):
    from fixedpoint_som.robot import builtin, dh_text
    p = tmp_path_factory.mktemp("arm") / "bent.dh"
    p.write_text(dh_text(builtin("nonortho75")).replace("name: nonortho75", "name: bent"))
    return p


@pytest.fixture(scope="module")
def arm_table(dh_file, tmp_path_factory):
    import pytest as _pytest
    from cli.main import main
    p = tmp_path_factory.mktemp("t") / "bent.npz"
    with _pytest.raises(SystemExit) as e:
        main(["build", "--arm", str(dh_file), "-n", "6", "--rw", "14", "--rth", "14", "--rA", "12", "-o", str(p)])
    assert e.value.code == 0
    return p


def test_arms_lists_builtins_with_sources(capsys):
    code, out, err = run(["arms", "--format", "json"], capsys)
    rows = json.loads(out)["rows"]
    assert code == 0 and len(rows) >= 5
    names = {r["name"] for r in rows}
    assert {"puma560", "stanford", "irb140", "kr5", "leg3", "nonortho75"} <= names
    assert all(r["source"] for r in rows)
    code, out, err = run(["arms", "stanford", "--format", "csv"], capsys)
    joints = list(csv.DictReader(line for line in io.StringIO(out) if not line.startswith("#")))
    assert code == 0 and joints[2]["kind"] == "prismatic" and joints[2]["unit"] == "m"


def test_arms_shows_which_arms_are_redundant_for_the_point(capsys):
    code, out, err = run(["arms", "--format", "json"], capsys)
    doc = json.loads(out)
    rows = {r["name"]: r for r in doc["rows"]}
    assert code == 0 and doc["columns"]["redundant"] == "1"
    assert rows["puma560"]["redundant"] == 0 and rows["px150"]["redundant"] == 1     # the PUMA's joint 4 spins the wrist
    assert all(isinstance(r["redundant"], int) for r in rows.values())
    panda = os.path.join(os.path.dirname(__file__), "..", "..", "fixedpoint_som", "robot", "arms", "panda4.dh")
    code, out, err = run(["arms", panda, "--format", "json"], capsys)
    assert code == 0 and [r["moves_point"] for r in json.loads(out)["rows"]] == [True] * 4
    code, out, err = run(["arms", "puma560", "--format", "json"], capsys)
    assert [r["moves_point"] for r in json.loads(out)["rows"]] == [True, True, True, False]


def test_dh_file_round_trip_through_the_cli(capsys, tmp_path):
    code, out, err = run(["arms", "leg3", "--dh"], capsys)
    assert code == 0 and out.startswith("# fixedpoint_som DH arm file")
    f = tmp_path / "leg.dh"
    f.write_text(out)
    code, out2, err = run(["arms", str(f), "--format", "json"], capsys)
    assert code == 0 and len(json.loads(out2)["rows"]) == 3


@pytest.mark.slow
def test_workspace_for_a_dh_file(dh_file, capsys):
    code, out, err = run(["workspace", "--arm", str(dh_file), "--format", "json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["provenance"]["arm"] == "bent"
    rows = {r["constraint"]: r for r in doc["rows"]}
    assert rows["condition number"]["value"] <= rows["condition number"]["limit"]
    assert rows["largest edge at this centre"]["value"] >= 0.25
    code, out, err = run(["workspace", "--arm", str(dh_file), "--edge", "0.9"], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and "refused" in err and "largest cube" in err


def test_build_evaluate_lookup_export_with_the_tables_arm(arm_table, dh_file, capsys, monkeypatch, tmp_path):
    from fixedpoint_som.robot import load_dh
    from fixedpoint_som.table import load_table
    tb = load_table(arm_table)
    assert tb.workspace.arm == load_dh(dh_file) and not tb.workspace.fast
    code, out, err = run(["evaluate", str(arm_table), "--random", "2000", "--format", "json"], capsys)
    assert code == 0
    doc = json.loads(out)
    row = doc["rows"][0]
    assert doc["provenance"]["arm"] == "bent"
    assert 0 < row["e_mean_mm"] < row["e_max_mm"] < 10
    code, out, err = run(["evaluate", str(arm_table), "--arm", str(dh_file), "--random", "500"], capsys)
    assert code == 0
    code, out, err = run(["evaluate", str(arm_table), "--arm", "puma560"], capsys)
    assert code == 2 and "was built for the arm 'bent'" in err and err.count("\n") == 1
    c = tb.workspace.centre
    code, out, err = run(["lookup", str(arm_table), "--arm", str(dh_file), "--format", "csv"], capsys,
                         f"{c[0]},{c[1]},{c[2]}\n", monkeypatch)
    r = next(csv.DictReader(line for line in io.StringIO(out) if not line.startswith("#")))
    th = [float(r[f"theta{i}_rad"]) for i in (1, 2, 3)]
    assert code == 0 and np.linalg.norm(tb.workspace.arm.fk(th) - c) * 1000 <= row["e_max_mm"] + 1e-9
    code, out, err = run(["export-c", str(arm_table), "-o", str(tmp_path / "c"), "--name", "bent",
                          "--arm", str(dh_file)], capsys)
    assert code == 0 and (tmp_path / "c" / "bent.c").exists()
    code, out, err = run(["export-c", str(arm_table), "-o", str(tmp_path / "d"), "--arm", "leg3"], capsys)
    assert code == 2 and not (tmp_path / "d").exists()


def test_sweep_and_train_take_the_arm(capsys, tmp_path):
    code, out, err = run(["sweep", "--arm", "nonortho75", "--n", "4", "--rw", "12", "--rth", "12", "--rA", "12",
                          "--random", "500", "--format", "json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    rows = doc["rows"] if isinstance(doc, dict) else doc
    assert rows[0]["e_max_mm"] > 0
    o = tmp_path / "l.npz"
    code, out, err = run(["train", "--arm", "nonortho75", "-n", "4", "--steps", "2000", "-o", str(o)], capsys)
    assert code == 0, err
    from fixedpoint_som.table import load_table
    assert load_table(o).workspace.arm.name == "nonortho75"


@pytest.mark.parametrize("args, needle", [
    (["workspace", "--arm", "r2d2"], "unknown arm 'r2d2'"),
    (["workspace", "--arm", "nonortho75", "--config", "right-up"], "--config names the PUMA 560's"),
    (["workspace", "--arm", "nonortho75", "--posture", "1,2"], "--posture is 3 comma-separated numbers"),
    (["workspace", "--arm", "puma560", "--tip", "3"], "--tip applies to a DH or URDF file"),
    (["workspace", "--arm", "leg3", "--kappa-max", "0.5"], "kappa_max"),
])
def test_bad_arm_options_are_one_line(args, needle, capsys):
    code, out, err = run(args, capsys)
    assert code == 2 and needle in err and err.count("\n") == 1 and out == ""


def test_malformed_dh_file_is_one_line_with_the_line_number(tmp_path, capsys):
    f = tmp_path / "bad.dh"
    f.write_text("convention: standard\nunits: m deg\njoint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1\n"
                 "joint b revolute a=0 alpha=0 d=0 theta=0 min=0\njoint c revolute a=1\n")
    code, out, err = run(["workspace", "--arm", str(f)], capsys)
    assert code == 2 and f"{f} line 4: joint b lacks max" in err and err.count("\n") == 1


@pytest.mark.slow
def test_urdf_arm_through_the_cli(tmp_path, capsys):
    pytest.importorskip("yourdfpy")
    from fixedpoint_som.robot import builtin
    from fixedpoint_som.robot.urdf import urdf_text
    f = tmp_path / "bent.urdf"
    f.write_text(urdf_text(builtin("nonortho75"), "bent"))
    code, out, err = run(["workspace", "--arm", str(f), "--tip", "tip", "--posture", "-1.2,0.9,-3.1",
                          "--centre", "0,-0.5,0.55", "--edge", "0.25", "--format", "json"], capsys)
    assert code == 0, err
    code, out, err = run(["workspace", "--arm", str(f), "--tip", "nolink"], capsys)
    assert code == 2 and "no link 'nolink'" in err
    code, out, err = run(["workspace", "--arm", str(f), "--tip", "tip", "--hold", "waist=1"], capsys)
    assert code == 2 and "cannot be held" in err


def test_hold_option(tmp_path, capsys):
    pytest.importorskip("yourdfpy")
    from fixedpoint_som.robot import builtin
    from fixedpoint_som.robot.urdf import urdf_text
    f = tmp_path / "p.urdf"
    f.write_text(urdf_text(builtin("puma560"), "p"))
    code, out, err = run(["arms", str(f), "--tip", "tip", "--hold", "wrist_1=0.5", "--format", "json"], capsys)
    assert code == 0 and json.loads(out)["rows"][3]["role"] == "held at 28.6479"
    for bad, needle in ((["--hold", "wrist_1"], "NAME=VALUE"), (["--hold", "x=1"], "not among")):
        code, out, err = run(["arms", str(f), "--tip", "tip", *bad], capsys)
        assert code == 2 and needle in err
    code, out, err = run(["arms", "puma560", "--hold", "a=1"], capsys)
    assert code == 2 and "--hold applies to a URDF file" in err


def test_evaluate_certifies_a_prismatic_arm(tmp_path, capsys, monkeypatch):
    """A prismatic-joint arm (stanford) is certified (docs/certify.md section 3): e_bound_mm beside e_max_mm,
    no note.  A table the certificate cannot cover still evaluates on the sampled points, said in one line."""
    p = str(tmp_path / "s.npz")
    code, _, err = run(["build", "--arm", "stanford", "-n", "4", "--rw", "10", "--rth", "10", "--rA", "10", "-o", p],
                       capsys)
    assert code == 0, err
    code, out, err = run(["evaluate", p, "--random", "200", "--format", "json"], capsys)
    assert code == 0, err
    row = json.loads(out)["rows"][0]
    assert row["e_bound_mm"] >= row["e_max_mm"] > 0 and "no certified bound" not in err
    import fixedpoint_som.certify as C
    monkeypatch.setattr(C, "uncertifiable_reason", lambda tb: "its chain is not rigid")
    code, out, err = run(["evaluate", p, "--random", "200", "--format", "json"], capsys)
    assert code == 0, err
    row = json.loads(out)["rows"][0]
    assert row["e_max_mm"] > 0 and "e_bound_mm" not in row
    assert len(said(err)) == 1 and "no certified bound" in err and "sampled points" in err
    code, _, err = run(["evaluate", p, "--random", "200", "--bound"], capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("fpsom: error: --bound:"), err
