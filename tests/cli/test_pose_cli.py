"""The --pose modes: lookup (a pose CSV in, six joints and a status out), evaluate, certify and export-c."""
import csv
import io
import os

import numpy as np
import pytest

from fixedpoint_som.pose import pose_lookup, pose_table, quaternion_from_matrix, matrix_from_quaternion
from fixedpoint_som.robot import Workspace
from fixedpoint_som.table import build_table, load_table, save_table

from naive.cli import run, said


@pytest.fixture(scope="module")
def table_file(tmp_path_factory):
    p = str(tmp_path_factory.mktemp("pose_cli") / "t.npz")
    save_table(build_table(Workspace(), 4, 12, 12, 10), p)
    return p


def _rows(text):
    return list(csv.DictReader(io.StringIO("\n".join(ln for ln in text.splitlines() if not ln.startswith("#")))))


def _poses(n=20, seed=3):
    rng = np.random.default_rng(seed)
    p = np.array([0.0, -0.55, 0.65]) + rng.uniform(-0.15, 0.15, (n, 3))
    q = rng.standard_normal((n, 4)) * [0.05, 1.0, 0.05, 0.05] + [0, 1, 0, 0]
    return p, q / np.linalg.norm(q, axis=1, keepdims=True)


def test_lookup_pose_csv_is_the_library_and_one_table(table_file, tmp_path, capsys):
    p, q = _poses()
    src = tmp_path / "poses.csv"
    src.write_text("x_m,y_m,z_m,qw,qx,qy,qz\n" + "\n".join(",".join(repr(float(v)) for v in (*a, *b))
                                                            for a, b in zip(p, q)) + "\n")
    code, out, err = run(["lookup", table_file, str(src), "--pose", "--format", "csv"], capsys)
    assert code == 0, err
    rows = _rows(out)
    assert list(rows[0]) == ["x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"] + [f"theta{i}_rad" for i in range(1, 7)] + \
        ["status"]
    q6, st = pose_lookup(pose_table(load_table(table_file)), p, q)
    got = np.array([[float(r[f"theta{i}_rad"]) for i in range(1, 7)] for r in rows])
    np.testing.assert_array_equal(got, q6)
    np.testing.assert_array_equal([int(r["status"]) for r in rows], st)
    # the rotation-matrix form answers the same
    R = matrix_from_quaternion(q)
    head = "x_m,y_m,z_m," + ",".join(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
    src2 = tmp_path / "poses_r.csv"
    src2.write_text(head + "\n" + "\n".join(",".join(repr(float(v)) for v in (*a, *m.ravel()))
                                            for a, m in zip(p, R)) + "\n")
    code, out2, err = run(["lookup", table_file, str(src2), "--pose", "--format", "csv"], capsys)
    assert code == 0, err
    q2, _ = pose_lookup(pose_table(load_table(table_file)), p, quaternion_from_matrix(R))
    got2 = np.array([[float(r[f"theta{i}_rad"]) for i in range(1, 7)] for r in _rows(out2)])
    np.testing.assert_array_equal(got2, q2)


def test_unreachable_pose_is_flagged_never_success(table_file, capsys, monkeypatch):
    code, out, err = run(["lookup", table_file, "--pose", "--format", "csv"], capsys,
                         stdin="x_m,y_m,z_m,qw,qx,qy,qz\n5,5,5,1,0,0,0\n", monkeypatch=monkeypatch)
    assert code == 0
    assert int(_rows(out)[0]["status"]) & 1
    assert "1 of 1 poses flagged" in err


@pytest.mark.parametrize("argv, stdin, words", [
    (["--pose"], "x_m,y_m,z_m,qw,qx,qy,qz\n0,-0.55,0.65,2,0,0,0\n", "norm 2"),
    (["--pose"], "x_m,y_m,z_m\n0,-0.55,0.65\n", "qw,qx,qy,qz or r11"),
    (["--pose"], "x_m,y_m,z_m,qw,qx,qy,qz\n0,-0.55,oops,1,0,0,0\n", "line 2"),
    (["--pose"], "x_m,y_m,z_m," + ",".join(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
     + "\n0,-0.55,0.65,1,0,0,0,1,0,0,0,-1\n", "not a rotation matrix"),
    (["--pose", "--raw"], "", "--raw is not used with --pose"),
    (["--rR", "12"], "", "--rR is used only with --pose"),
    (["--pose", "--rR", "40"], "", "--rR"),
    (["--pose", "--singular-band", "5parsecs"], "", "--singular-band"),
])
def test_bad_pose_input_is_one_line_and_exit_2(table_file, capsys, monkeypatch, argv, stdin, words):
    code, out, err = run(["lookup", table_file, *argv], capsys, stdin=stdin, monkeypatch=monkeypatch)
    lines = said(err)
    assert code == 2 and len(lines) == 1 and words in lines[0] and out == "", err


def test_evaluate_and_certify_pose(table_file, capsys):
    code, out, err = run(["evaluate", table_file, "--pose", "--poses", "2000", "--format", "csv"], capsys)
    assert code == 0, err
    r = _rows(out)[0]
    assert int(r["poses"]) == 2000 and int(r["poses_ok"]) > 1500
    assert float(r["e_tool_worst_mm"]) <= float(r["e_tool_bound_mm"])
    assert float(r["e_orient_worst_deg"]) <= float(r["e_orient_bound_deg"])
    # one set of names: sweep --pose and optimize --pose write their pose columns under evaluate's names
    from fixedpoint_som.pose import POSE_BOUND_COLUMNS, POSE_ROW_COLUMNS
    assert set(POSE_ROW_COLUMNS + POSE_BOUND_COLUMNS) <= set(r)
    code, out2, err = run(["certify", table_file, "--pose", "--format", "csv"], capsys)
    assert code == 0, err
    c = _rows(out2)[0]
    assert c["e_tool_bound_mm"] == r["e_tool_bound_mm"] and c["e_orient_bound_deg"] == r["e_orient_bound_deg"]
    for argv, words in ((["evaluate", table_file, "--pose", "--orientations", "all", "--cone", "10deg"],
                         "--cone is not used with --orientations all"),
                        (["evaluate", table_file, "--poses", "10"], "--poses is used only with --pose"),
                        (["certify", table_file, "--pose", "--cells"], "--cells is not used with --pose")):
        code, _, err = run(argv, capsys)
        assert code == 2 and words in said(err)[0], err


def test_export_c_pose_writes_the_pose_entries(table_file, tmp_path, capsys):
    d = str(tmp_path / "c")
    code, out, err = run(["export-c", table_file, "-o", d, "--pose", "--name", "arm6", "--no-accuracy",
                          "--golden", "32"], capsys)
    assert code == 0, err
    assert "arm6_pose_lookup" in out
    h = open(os.path.join(d, "arm6.h")).read()
    assert "int arm6_pose_lookup(const int32_t p_raw[3], const int32_t quat_raw[4], int32_t q_raw[6]);" in h
    assert os.path.exists(os.path.join(d, "arm6_pose_main.h"))
    code, out, err = run(["export-c", table_file, "-o", str(tmp_path / "c2"), "--no-accuracy", "--golden", "32"],
                         capsys)
    assert code == 0 and "pose" not in open(os.path.join(str(tmp_path / "c2"), "fpsom_table.h")).read()


@pytest.mark.toolchain
def test_export_c_pose_wcet_writes_the_pose_macros(table_file, tmp_path, capsys):
    """--pose --wcet: the pose entry's instruction count beside the position entries' (firmware_model.wcet)."""
    from firmware_model import targets
    if targets.get("cortex-m3").available():
        pytest.skip(targets.get("cortex-m3").available())
    d = str(tmp_path / "w")
    code, out, err = run(["export-c", table_file, "-o", d, "--pose", "--name", "arm6", "--no-accuracy",
                          "--golden", "32", "--wcet", "cortex-m3"], capsys)
    assert code == 0, err
    assert "instructions per pose lookup, cortex-m3:" in out
    h = open(os.path.join(d, "arm6.h")).read()
    assert "ARM6_POSE_MEDIAN_INSTR_CORTEX_M3" in h and "ARM6_POSE_WCET_INSTR_CORTEX_M3" in h


# sweep --pose and optimize --pose: the pose columns of each configuration, and the optimum under the pose's bounds

SWEEP = ["sweep", "--sizes", "4", "--rw", "12", "--rth", "12", "--rA", "10", "--random", "500"]


def test_sweep_pose_columns_are_the_library_and_one_table(capsys):
    import pandas as pd
    from fixedpoint_som.kinds import get_kind
    from fixedpoint_som.pose import pose_figures
    code, out, err = run(SWEEP + ["--pose", "--poses", "300", "--bound", "--format", "csv"], capsys)
    assert code == 0, err
    df = pd.read_csv(io.StringIO(out), comment="#")
    assert len(df) == 1
    assert list(df.columns)[-5:] == ["e_bound_mm", "e_tool_worst_mm", "e_orient_worst_deg", "e_tool_bound_mm",
                                     "e_orient_bound_deg"]
    tb = get_kind("llm").build(Workspace(), 4, 12, 12, 10)
    want = pose_figures(tb, n_random=300, seed=0, bound=True)
    for k, v in want.items():
        assert df[k][0] == pytest.approx(v, rel=1e-12)
    # certified >= sampled, and the tool point's bound holds the position table's certificate
    assert df["e_tool_bound_mm"][0] >= df["e_tool_worst_mm"][0]
    assert df["e_orient_bound_deg"][0] >= df["e_orient_worst_deg"][0]
    assert df["e_tool_bound_mm"][0] >= df["e_bound_mm"][0]
    # without --pose the rows carry no pose column; without --bound no certified one
    code, out, err = run(SWEEP + ["--format", "csv"], capsys)
    assert code == 0 and "e_tool_" not in out and "e_orient_" not in out
    code, out, err = run(SWEEP + ["--pose", "--poses", "300", "--format", "json"], capsys)
    assert code == 0, err
    import json
    doc = json.loads(out)
    row = doc["rows"][0] if isinstance(doc, dict) and "rows" in doc else doc[0] if isinstance(doc, list) else None
    assert row is not None, doc
    assert isinstance(row["e_tool_worst_mm"], float) and isinstance(row["e_orient_worst_deg"], float)
    assert "e_tool_bound_mm" not in row and row["e_tool_worst_mm"] == pytest.approx(want["e_tool_worst_mm"])


@pytest.mark.parametrize("args, said_", [
    (SWEEP + ["--rR", "12"], "--rR is used only with --pose"),
    (SWEEP + ["--poses", "10"], "--poses is used only with --pose"),
    (SWEEP + ["--pose", "--orientations", "all", "--cone", "10deg"], "--cone is not used with --orientations all"),
    (SWEEP + ["--pose", "--cone", "10mm"], "--cone"),
    (["optimize", "--budget", "1MB", "--pose", "--orientation-tolerance", "0.05deg"],
     "--orientation-tolerance is used only with --pose --tolerance"),
    (["optimize", "--tolerance", "1mm", "--orientation-tolerance", "0.05deg"],
     "--orientation-tolerance is used only with --pose --tolerance"),
    (["optimize", "--tolerance", "1mm", "--pose", "--orientation-tolerance", "3mm"], "--orientation-tolerance"),
    (["optimize", "--tolerance", "1mm", "--pose", "--max-instructions", "100"], "--max-instructions is not used with --pose"),
])
def test_sweep_optimize_pose_refusals(args, said_, capsys):
    code, out, err = run(args, capsys)
    assert code == 2 and out == ""
    lines = said(err)
    assert len(lines) == 1 and said_ in lines[0], err


def test_optimize_pose_tolerance_is_certified_on_the_chosen_table(tmp_path, capsys):
    import json
    from fixedpoint_som.kinds import get_kind
    from fixedpoint_som.pose import pose_figures
    t = tmp_path / "t.npz"
    code, out, err = run(["optimize", "--pose", "--tolerance", "4mm", "--orientation-tolerance", "0.05deg",
                          "--kinds", "llm", "--quick-model", "--random", "300", "--poses", "300", "--format", "json",
                          "--write-table", str(t)], capsys)
    assert code == 0, err
    doc = json.loads(out)
    c = doc["kinds"][0] if isinstance(doc["kinds"], list) else doc["kinds"]["rows"][0]
    assert c["note"].startswith("CHOSEN")
    assert c["e_tool_bound_mm"] <= 4.0 and c["e_orient_bound_deg"] <= 0.05
    assert c["e_tool_worst_mm"] <= c["e_tool_bound_mm"]
    tb = get_kind("llm").build(Workspace(), c["n"], c["r_w"], c["r_theta"], c["r_A"])
    got = pose_figures(tb, n_random=300, seed=0, bound=True)
    assert got["e_tool_bound_mm"] == pytest.approx(c["e_tool_bound_mm"], rel=1e-9)
    assert got["e_orient_bound_deg"] == pytest.approx(c["e_orient_bound_deg"], rel=1e-9)
    assert load_table(str(t)).shape == (c["n"],) * 3
    # an orientation the quaternion's bits cannot reach: refused, one line, exit 2, no table
    t2 = tmp_path / "t2.npz"
    code, out, err = run(["optimize", "--pose", "--tolerance", "4mm", "--orientation-tolerance", "0.001deg",
                          "--rR", "8", "--kinds", "llm", "--quick-model", "--random", "300", "--poses", "300",
                          "--write-table", str(t2)], capsys)
    assert code == 2 and not t2.exists()
    assert len(said(err)) == 1 and "the certified orientation error" in said(err)[0], err


def test_optimize_pose_budget_shows_the_chosen_tables_pose_in_one_csv_table(capsys):
    import pandas as pd
    code, out, err = run(["optimize", "--pose", "--budget", "8kB", "--kinds", "llm,trilinear", "--quick-model",
                          "--random", "2000", "--poses", "300", "--format", "csv"], capsys)
    assert code == 0, err
    df = pd.read_csv(io.StringIO(out), comment="#")
    assert (df["image_bytes"] <= 8000).all()
    chosen = df[df["note"].str.startswith("CHOSEN")]
    assert len(chosen) == 1
    c = chosen.iloc[0]
    assert c["e_tool_worst_mm"] <= c["e_tool_bound_mm"] and c["e_orient_worst_deg"] <= c["e_orient_bound_deg"]
    assert c["e_tool_bound_mm"] >= c["e_bound_mm"]
    assert df[~df["note"].str.startswith("CHOSEN")]["e_tool_bound_mm"].isna().all()
