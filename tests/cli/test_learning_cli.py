"""fpsom train / magnification through the CLI (CliRunner and main())."""
import csv

import pytest
from click.testing import CliRunner

from cli.main import cli, main
from fixedpoint_som.table import load_table


def run(args):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


def test_train_writes_table_and_curve(tmp_path):
    out, curve = tmp_path / "t.npz", tmp_path / "c.csv"
    r = run(["train", "-n", "3", "--steps", "3000", "--rw", "12", "--rth", "12", "--rA", "12",
             "-o", str(out), "--curve", str(curve), "--curve-every", "1000", "--curve-random", "200"])
    assert r.exit_code == 0, r.output
    tb = load_table(out)
    assert tb.meta["source"] == "learned" and tb.meta["learning"]["steps"] == 3000
    lines = open(curve).read().splitlines()
    prov = [line[2:].split(":")[0] for line in lines if line.startswith("# ")]
    assert {"tool_version", "protocol_version", "seed", "random_points", "arm", "workspace", "kind"} <= set(prov)
    rows = list(csv.DictReader(line for line in lines if not line.startswith("#")))
    assert [int(r["steps"]) for r in rows] == [0, 1000, 2000, 3000]
    from cli.schema import unregistered
    assert unregistered(rows[0]) == []
    r = run(["evaluate", str(out), "--random", "100", "--format", "json"])
    assert r.exit_code == 0 and "e_mean_mm" in r.output


def test_train_hotspot_and_schedules(tmp_path):
    out = tmp_path / "h.npz"
    r = run(["train", "-n", "3", "--steps", "2000", "--mode", "float", "--density", "hotspot",
             "--hot-sigma", "0.05", "--gamma-o", "harm:0.5:500", "--sigma-o", "exp:1.5:0.3",
             "--nb", "step", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert load_table(out).meta["density"]["density"] == "hotspot"


@pytest.mark.parametrize("args,msg", [
    (["--gamma-w", "exp:2:1"], "exceed 1"),
    (["--gamma-w", "weird:1"], "--gamma-w"),
    (["--density", "samples"], "needs a CSV"),
    (["--density", "samples", "--samples", "/nonexistent.csv"], "cannot read"),
    (["--hot-centre", "9,9,9", "--density", "hotspot"], "inside the workspace"),
    (["--shape", "4,4"], "--shape"),
])
def test_train_bad_input_is_one_line_exit_2(tmp_path, capsys, args, msg):
    out = tmp_path / "x.npz"
    with pytest.raises(SystemExit) as e:
        main(["train", "-n", "3", "--steps", "100", "-o", str(out), *args])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_samples_outside_cube_refused(tmp_path, capsys):
    f = tmp_path / "s.csv"
    f.write_text("x,y,z\n0,-0.55,0.65\n5,5,5\n")
    with pytest.raises(SystemExit) as e:
        main(["train", "-n", "3", "--steps", "100", "--density", "samples", "--samples", str(f),
              "-o", str(tmp_path / "x.npz")])
    assert e.value.code == 2 and "outside the workspace cube" in capsys.readouterr().err


def test_magnification_1d_cli():
    r = run(["magnification", "--dim", "1", "-n", "20", "--steps", "20000", "--seeds", "0,1", "--format", "csv"])
    assert r.exit_code == 0, r.output
    header = [line for line in r.output.splitlines() if not line.startswith("#")][0]
    assert "alpha" in header


def test_magnification_3d_uniform_refused(capsys):
    with pytest.raises(SystemExit) as e:
        main(["magnification", "--dim", "3"])
    assert e.value.code == 2 and "uniform" in capsys.readouterr().err


def test_magnification_n_is_a_lattice_shape():
    r = run(["magnification", "--dim", "3", "-n", "3x3x4", "--steps", "1000", "--seeds", "0", "--density", "hotspot",
             "--bins", "2", "--format", "csv"])
    assert r.exit_code == 0, r.output
    rows = [line for line in r.output.splitlines() if not line.startswith("#")]
    assert rows[1].split(",")[rows[0].split(",").index("n")] == "3x3x4"


def test_magnification_1d_n_is_one_integer(capsys):
    with pytest.raises(SystemExit) as e:
        main(["magnification", "--dim", "1", "-n", "4x4x4"])
    assert e.value.code == 2 and "number of units" in capsys.readouterr().err
