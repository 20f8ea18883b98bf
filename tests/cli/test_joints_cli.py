"""fpsom build --joints / --prefer / --obstacle: a redundant arm's k-joint table, and info, evaluate, certify, lookup on
it; every malformed option one line on stderr with exit status 2."""
import csv
import io
import json
import os

import numpy as np
import pytest

from naive.cli import run, said

PX150 = os.path.join(os.path.dirname(__file__), "..", "redundancy", "px150.dh")
BASE = ["build", "--arm", PX150, "-n", "4", "--rw", "12", "--rth", "12", "--rA", "12"]


@pytest.fixture(scope="module")
def k4_file(tmp_path_factory):
    from cli.main import main
    p = tmp_path_factory.mktemp("k4") / "k4.npz"
    with pytest.raises(SystemExit) as e:
        main(BASE + ["--joints", "1,2,3,4", "--prefer", "posture:shoulder=0", "-o", str(p)])
    assert e.value.code == 0
    return p


def test_build_writes_the_resolved_table(k4_file):
    from fixedpoint_som.redundancy import build_resolved_table, criterion
    from fixedpoint_som.robot import Workspace, load_arm
    from fixedpoint_som.table import load_table, table_bytes
    tb = load_table(k4_file)
    arm = load_arm(PX150).with_table_joints((0, 1, 2, 3))
    want = build_resolved_table(Workspace.for_arm(arm), 4, 12, 12, 12,
                                criterion("posture", arm.table_chain, expected=[np.nan, 0.0, np.nan, np.nan]))
    assert tb.k == 4 and table_bytes(tb) == table_bytes(want)


def test_info_evaluate_certify_lookup_on_k4(k4_file, capsys):
    code, out, err = run(["info", str(k4_file)], capsys)
    assert code == 0 and "the table answers joints 1,2,3,4" in out and "criterion posture" in out and "theta4" in out
    code, out, err = run(["evaluate", str(k4_file), "--random", "2000", "--format", "json"], capsys)
    row = json.loads(out)["rows"][0]
    assert code == 0 and row["bits_per_neuron"] == 36 + 48 + 144 and row["e_max_mm"] <= row["e_bound_mm"]
    code, out, err = run(["certify", str(k4_file), "--format", "json"], capsys)
    assert code == 0
    code, out, err = run(["lookup", str(k4_file), "--format", "csv"], capsys, stdin="0.25,0,0.15\n",
                         monkeypatch=pytest.MonkeyPatch())
    rows = list(csv.DictReader(line for line in io.StringIO(out) if not line.startswith("#")))
    assert code == 0 and set(rows[0]) >= {"theta1_rad", "theta4_rad"}


@pytest.mark.parametrize("args, msg", [
    (["--prefer", "limits"], "--prefer is not used without --joints"),
    (["--joints", "1,2,4", "--prefer", "limits"], "--joints:"),
    (["--joints", "1,2,3,4"], "needs a criterion"),
    (["--joints", "1,2,3,4", "--prefer", "nope"], "unknown criterion 'nope'; choose posture"),
    (["--joints", "1,2,3,4", "--prefer", "posture:elbo=1"], "unknown argument 'elbo'"),
    (["--joints", "1,2,3,4", "--prefer", "margin:beta=fast"], "not a number"),
    (["--joints", "x", "--prefer", "limits"], "--joints is a list of joint numbers"),
    (["--joints", "1,2,3,4", "--prefer", "limits", "--kind", "blend"], "the paper's table"),
])
def test_refusals(args, msg, capsys, tmp_path):
    code, out, err = run(BASE + args + ["-o", str(tmp_path / "x.npz")], capsys)
    lines = said(err)
    assert code == 2 and len(lines) == 1 and msg in lines[0], lines
    assert not (tmp_path / "x.npz").exists()


def test_obstacle_file(capsys, tmp_path):
    obs = tmp_path / "obs.json"
    obs.write_text(json.dumps({"obstacles": [{"kind": "box", "centre": [0.25, 0.0, 0.3], "half": [0.03, 0.03, 0.02]}],
                               "radii": 0.015, "influence": 0.04}))
    code, out, err = run(BASE + ["--joints", "1,2,3,4", "--obstacle", str(obs), "-o", str(tmp_path / "o.npz")], capsys)
    assert code == 0 and "criterion clearance" in err
    bad = tmp_path / "bad.json"
    bad.write_text('[{"kind": "cone"}]')
    code, out, err = run(BASE + ["--joints", "1,2,3,4", "--obstacle", str(bad), "-o", str(tmp_path / "b.npz")], capsys)
    assert code == 2 and "unknown kind 'cone'" in said(err)[0]


PANDA4 = os.path.join(os.path.dirname(__file__), "..", "..", "fixedpoint_som", "robot", "arms", "panda4.dh")
PANDA = ["build", "--arm", PANDA4, "--centre", "0.45,0,0.45", "--edge", "0.3", "-n", "4", "--rw", "16", "--rth", "16",
         "--rA", "16", "--joints", "1,2,3,4"]


def test_held_names_the_held_arm(capsys, tmp_path):
    """The Panda's joints 1-3 cannot place its wrist centre: --held 1,2,4 builds the k-joint table on the arm of joints
    1, 2, 4 (joint 3 at 0); the file records it, info names it, and the library builds the same bytes."""
    from fixedpoint_som.redundancy import build_resolved_table, criterion
    from fixedpoint_som.robot import Workspace, load_arm
    from fixedpoint_som.table import load_table, table_bytes
    p = tmp_path / "panda.npz"
    code, out, err = run(PANDA + ["--held", "1,2,4", "--prefer", "posture:A1=0", "-o", str(p)], capsys)
    assert code == 0, err
    tb = load_table(p)
    assert tb.k == 4 and tb.workspace.arm.held_joint_indices == (0, 1, 3)
    arm = load_arm(PANDA4).with_table_joints((0, 1, 2, 3), held=(0, 1, 3))
    want = build_resolved_table(Workspace.for_arm(arm, centre=(0.45, 0, 0.45), edge=0.3), 4, 16, 16, 16,
                                criterion("posture", arm.table_chain, expected=[0.0, np.nan, np.nan, np.nan]))
    assert table_bytes(tb) == table_bytes(want)
    code, out, err = run(["info", str(p)], capsys)
    assert code == 0 and "held arm: joints 1,2,4 (joint 3 at 0)" in out
    code, out, err = run(["evaluate", str(p), "--random", "2000", "--format", "json"], capsys)
    row = json.loads(out)["rows"][0]
    assert code == 0 and row["e_max_mm"] <= row["e_bound_mm"]
    code, out, err = run(["export-c", str(p), "-o", str(tmp_path / "c"), "--name", "p4"], capsys)
    assert code == 0 and " * held arm:      joints 1, 2, 4 " in (tmp_path / "c" / "p4.h").read_text()


def test_without_held_the_panda_cube_is_refused(capsys, tmp_path):
    code, out, err = run(PANDA + ["--prefer", "posture:A1=0", "-o", str(tmp_path / "x.npz")], capsys)
    assert code == 2 and len(said(err)) == 1 and "refused" in said(err)[0]


@pytest.mark.parametrize("args, msg", [
    (["--held", "1,2,5"], "three of the table's joints 1, 2, 3, 4"),
    (["--held", "2,1,4"], "increasing order"),
    (["--held", "1,2"], "three of the table's joints"),
    (["--held", "a,b,c"], "--held is a list of joint numbers"),
])
def test_held_refusals(args, msg, capsys, tmp_path):
    code, out, err = run(PANDA + args + ["--prefer", "limits", "-o", str(tmp_path / "x.npz")], capsys)
    lines = said(err)
    assert code == 2 and len(lines) == 1 and msg in lines[0], lines
    assert not (tmp_path / "x.npz").exists()


def test_held_needs_more_joints(capsys, tmp_path):
    for extra in ([], ["--joints", "1,2,3"]):
        args = [a for a in PANDA if a not in ("--joints", "1,2,3,4")] + extra
        code, out, err = run(args + ["--held", "1,2,4", "-o", str(tmp_path / "x.npz")], capsys)
        lines = said(err)
        assert code == 2 and len(lines) == 1 and "--held names three of the joints --joints names" in lines[0], lines
