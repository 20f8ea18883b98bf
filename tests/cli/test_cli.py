"""The fpsom command: outputs, formats, and one-line errors with exit status 2."""
import csv
import io
import json
import subprocess
import sys

import numpy as np
import pytest

from cli.main import main


from naive.cli import run  # noqa: E402


@pytest.fixture(scope="module")
def table_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("t") / "t.npz"
    with pytest.raises(SystemExit) as e:
        main(["build", "-n", "6", "--rw", "12", "--rth", "14", "--rA", "12", "-o", str(p)])
    assert e.value.code == 0
    return p


def test_workspace_command(capsys):
    code, out, err = run(["workspace"], capsys)
    assert code == 0 and "shoulder" in out and "joint 3 range" in out and "largest edge" in out
    code, out, err = run(["workspace", "--edge", "0.717"], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and "refused" in err


def test_build_evaluate_lookup(table_file, capsys, monkeypatch, tmp_path):
    code, out, err = run(["evaluate", str(table_file), "--random", "2000", "--format", "json"], capsys)
    assert code == 0
    doc = json.loads(out)
    row = doc["rows"][0]
    assert doc["provenance"]["random_points"] == 2000 and doc["provenance"]["arm"] == "puma560"
    assert row["n"] == 6 and row["shape"] == [6, 6, 6] and doc["columns"]["e_max_mm"] == "mm"
    assert row["N"] == 216 and row["e_max_mm"] > row["e_mean_mm"] > 0
    pts = "x,y,z\n0.0,-0.55,0.65\n0.1,-0.5,0.7\n"
    code, out, err = run(["lookup", str(table_file), "--format", "csv"], capsys, pts, monkeypatch)
    assert code == 0
    rows = list(csv.DictReader(line for line in io.StringIO(out) if not line.startswith("#")))
    assert len(rows) == 2 and rows[0]["status"] == "0"
    from fixedpoint_som.robot import PUMA560
    th = [float(rows[0][f"theta{i}_rad"]) for i in (1, 2, 3)]
    assert np.linalg.norm(PUMA560.fk(th) - [0.0, -0.55, 0.65]) <= row["e_max_mm"] / 1000 + 1e-12
    f = tmp_path / "raw.csv"
    f.write_text("0 0 0\n4095 4095 4095\n-5 10 99999\n")
    code, out, err = run(["lookup", str(table_file), str(f), "--raw", "--format", "json"], capsys)
    assert code == 0
    raw = json.loads(out)["rows"]
    assert [r["status"] & 1 for r in raw] == [0, 0, 1]
    assert "1 of 3 points clamped onto the cube" in err


def test_sweep_outputs(capsys, tmp_path):
    args = ["sweep", "--sizes", "4,6", "--rw", "10", "--rth", "10:12:2", "--rA", "10", "--random", "1000"]
    code, out, err = run(args, capsys)
    assert code == 0 and "e_la_max_mm" in out.splitlines()[0]
    assert len(out.strip().splitlines()) == 2 + 4
    o = tmp_path / "s.csv"
    code, out, err = run(args + ["--format", "csv", "-o", str(o)], capsys)
    assert code == 0 and out == ""
    text = o.read_text()
    from fixedpoint_som.measure import PROTOCOL_VERSION   # 3 since issue 10
    assert f"# protocol_version: {PROTOCOL_VERSION}" in text and "# seed: 0" in text and "# random_points: 1000" in text
    rows = list(csv.DictReader(line for line in io.StringIO(text) if not line.startswith("#")))
    assert [int(r["n"]) for r in rows] == [4, 4, 6, 6]
    assert float(rows[0]["e_max_mm"]) >= float(rows[0]["e_la_max_mm"]) * 0.99


def test_storage_path_fitla(capsys):
    code, out, err = run(["storage", "--format", "json"], capsys)
    rows = json.loads(out)["rows"]
    assert code == 0 and rows[0]["packed_10bit_bytes"] == 20000 and rows[1]["paper_packed_12bit_bytes"] == 3.74e6
    code, out, err = run(["storage"], capsys)
    assert code == 0 and "20kB" in out and "3.74MB" in out     # the table shows the figures as printed
    code, out, err = run(["path", "-n", "10", "--format", "csv"], capsys)
    assert code == 0 and len(out.splitlines()) > 10
    code, out, err = run(["fit-la", "--sizes", "4,6,8", "--random", "500", "--format", "json"], capsys)
    assert code == 0
    fits = json.loads(out)["fits"]
    assert -3 < fits[0]["b"] < -1


@pytest.mark.parametrize("argv, needle", [
    (["sweep", "--rw", "0"], "between 2 and 32"),
    (["sweep", "--rth", "40"], "between 2 and 32"),
    (["sweep", "--n", "1"], "at least 2"),
    (["sweep", "--sizes", "10:x"], "malformed range"),
    (["sweep", "--edge", "0.717"], "refused"),
    (["sweep", "--centre", "1,2"], "3 comma-separated numbers x,y,z"),
    (["build", "--rA", "33", "-o", "x.npz"], "between 2 and 32"),
    (["evaluate", "/nonexistent/t.npz"], "no such file"),
    (["lookup", "/nonexistent/t.npz"], "no such file"),
    (["frobnicate"], "No such command"),
    (["sweep", "--bogus"], "No such option"),
])
def test_bad_input_one_line_exit_2(argv, needle, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2 and needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_nan_and_corrupt_inputs(table_file, capsys, monkeypatch, tmp_path):
    code, out, err = run(["lookup", str(table_file)], capsys, "0.1,nan,0.6\n", monkeypatch)
    assert code == 2 and "NaN" in err and err.count("\n") == 1
    bad = tmp_path / "bad.npz"
    data = bytearray(table_file.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    code, out, err = run(["evaluate", str(bad)], capsys)
    assert code == 2 and err.count("\n") == 1
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(table_file.read_bytes()[:300])
    code, out, err = run(["lookup", str(trunc)], capsys, "0,0,0\n", monkeypatch)
    assert code == 2 and err.count("\n") == 1


def test_build_rectangular_lattice(capsys, tmp_path):
    t = tmp_path / "r.npz"
    code, _, err = run(["build", "-n", "3x4x5", "--rw", "10", "-o", str(t)], capsys)
    assert code == 0 and "N=60" in err
    from fixedpoint_som.table import load_table
    assert load_table(t).shape == (3, 4, 5)
    code, _, err = run(["build", "-n", "3x4", "-o", str(t)], capsys)
    assert code == 2 and "n1xn2xn3" in err


def test_failed_command_writes_no_output_file(capsys, tmp_path):
    o = tmp_path / "out.csv"
    code, _, _ = run(["sweep", "--n", "4", "--rw", "10", "--rth", "10", "--rA", "1", "-o", str(o)], capsys)
    assert code == 2 and not o.exists()
    t = tmp_path / "t.npz"
    code, _, _ = run(["build", "-n", "40", "--rw", "4", "-o", str(t)], capsys)
    assert code == 2 and not t.exists() and list(tmp_path.iterdir()) == []


def test_console_script_help_is_fast_and_clean():
    r = subprocess.run([sys.executable, "-m", "cli.main", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "sweep" in r.stdout
    r = subprocess.run([sys.executable, "-m", "cli.main", "sweep", "--rw", "0"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
