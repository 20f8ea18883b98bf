"""fpsom train --joints / --prefer: a redundant arm's k-joint table learned with the changed (2.4); info on it; every
--obstacle flags the neurons that may meet it; every combination the learner cannot honour (a log, --prefer without
--joints) one line on stderr, exit 2."""
import json
import os

import numpy as np
import pytest

from naive.cli import run, said

PX150 = os.path.join(os.path.dirname(__file__), "..", "redundancy", "px150.dh")
BASE = ["train", "--arm", PX150, "-n", "3", "--steps", "2000", "--rw", "12", "--rth", "12", "--rA", "12"]


@pytest.fixture(scope="module")
def learned_k4(tmp_path_factory):
    from cli.main import main
    p = tmp_path_factory.mktemp("k4") / "k4.npz"
    with pytest.raises(SystemExit) as e:
        main(BASE + ["--joints", "1,2,3,4", "--prefer", "posture:shoulder=0", "-o", str(p)])
    assert e.value.code == 0
    return p


def test_train_writes_the_learned_k_joint_table(learned_k4):
    """The file is learn_resolved's table of the parsed criterion (same bytes), k = 4, its record the criterion."""
    from fixedpoint_som.learning import config_from_options
    from fixedpoint_som.redundancy import criterion, learn_resolved
    from fixedpoint_som.robot import Workspace, load_arm
    from fixedpoint_som.table import load_table, table_bytes
    tb = load_table(learned_k4)
    arm = load_arm(PX150).with_table_joints((0, 1, 2, 3))
    cfg = config_from_options((3, 3, 3), 2000, "two-step", "int", 12, 12, 12, "stochastic", 0)
    want = learn_resolved(Workspace.for_arm(arm), cfg,
                          criterion("posture", arm.table_chain, expected=[np.nan, 0.0, np.nan, np.nan])).table
    assert tb.k == 4 and tb.meta["redundancy"]["criterion"] == "posture"
    assert tb.meta["redundancy"]["learned"] == "changed (2.4)" and tb.meta["redundancy"]["joints"] == [0, 1, 2, 3]
    assert table_bytes(tb) == table_bytes(want)


def test_info_and_evaluate_on_the_learned_table(learned_k4, capsys):
    code, out, err = run(["info", str(learned_k4)], capsys)
    assert code == 0 and "the table answers joints 1,2,3,4" in out and "criterion posture" in out
    assert "changed (2.4)" in out and "theta4" in out
    code, out, err = run(["evaluate", str(learned_k4), "--random", "500", "--no-bound", "--format", "json"], capsys)
    row = json.loads(out)["rows"][0]
    assert code == 0 and row["bits_per_neuron"] == 36 + 48 + 144


def test_obstacle_flags_the_learned_neurons_and_every_answer_keeps_clear(tmp_path, capsys):
    """train --obstacle: the learned table's neurons whose answers may bring a link into the box are flagged
    (its ``blocked`` record), the lookup refuses their targets, and no answered target of 10^5 has a link capsule
    meeting the box (the table's own stored answers)."""
    from fixedpoint_som.lookup import STATUS_BLOCKED, lookup
    from fixedpoint_som.redundancy import load_obstacles, min_clearance
    from fixedpoint_som.table import load_table
    obs = tmp_path / "obs.json"
    obs.write_text(json.dumps({"obstacles": [{"kind": "box", "centre": [0.28, 0.03, 0.12], "half": [0.015, 0.015, 0.05]}],
                               "radii": 0.02}))
    out = tmp_path / "o.npz"
    code, _, err = run(BASE + ["--joints", "1,2,3,4", "--obstacle", str(obs), "--prefer", "limits", "-o", str(out)],
                       capsys)
    assert code == 0, err
    tb = load_table(out)
    assert tb.blocked is not None and 0 < tb.blocked.sum() < tb.N and not tb.grid
    rng = np.random.default_rng(3)
    ws = tb.workspace
    x = ws.origin + rng.random((100_000, 3)) * ws.edge
    q, st = lookup(tb, x)
    ok = st == 0
    assert ((st & STATUS_BLOCKED) > 0).any() and ok.sum() > 1000
    spec = load_obstacles(str(obs))
    assert min_clearance(ws.arm.table_chain, q[ok], spec["obstacles"], spec["radii"]).min() >= 0.0


@pytest.mark.parametrize("args, msg", [
    (["--prefer", "limits"], "--prefer is not used without --joints"),
    (["--joints", "1,2,3,4"], "needs a criterion"),
    (["--joints", "1,2,3,4", "--prefer", "nope"], "unknown criterion 'nope'"),
    (["--joints", "1,2,3,4", "--prefer", "limits", "--rule", "paper"], "choose rule two-step"),
    (["--joints", "1,2,3,4", "--prefer", "limits", "--rest-pose", "0,0,0"], "--rest-pose is 4 comma-separated"),
    (["--joints", "1,2,3,4", "--prefer", "limits", "--gain", "pinv"], "No such option '--gain'"),
])
def test_refusals(args, msg, capsys, tmp_path):
    code, out, err = run(BASE + args + ["-o", str(tmp_path / "x.npz")], capsys)
    lines = said(err)
    assert code == 2 and len(lines) == 1 and msg in lines[0], lines
    assert not (tmp_path / "x.npz").exists()


def test_log_refuses_the_criterion(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_text("q1,q2,q3,x,y,z\n0,0,0,0.25,0,0.15\n")
    code, out, err = run(["train", "-n", "3", "--samples", str(log), "--joints", "1,2,3,4", "--prefer", "limits",
                          "-o", str(tmp_path / "x.npz")], capsys)
    lines = said(err)
    assert code == 2 and len(lines) == 1 and "a log has no fine moves" in lines[0], lines
    assert not (tmp_path / "x.npz").exists()


def test_the_learned_record_is_checked(learned_k4):
    """A table file's learned redundancy record: the rule is one the learner has, no field of a converged record."""
    from fixedpoint_som.table import load_table
    from fixedpoint_som.table.fileformat import MetadataError, table_metadata, validate_redundancy
    meta = table_metadata(load_table(learned_k4))
    validate_redundancy(meta["redundancy"], meta)
    for bad in ({"learned": "(2.4) as written"}, {"gain": "pinv"}):
        with pytest.raises(MetadataError):
            validate_redundancy({**meta["redundancy"], **bad}, meta)


SWEEP = ["sweep", "--arm", PX150, "--sizes", "4", "--rw", "10:12:2", "--rth", "12", "--rA", "12", "--random", "1000",
         "--joints", "1,2,3,4"]


def test_sweep_rows_of_the_k_joint_table(capsys, tmp_path):
    """Each row is kind_rows' row of the criterion's k-joint kind, (5.1) over k joints; the provenance names the
    criterion; a second criterion in the same store is computed, never taken from the first's rows."""
    from fixedpoint_som.redundancy import ResolvedKind, criterion
    from fixedpoint_som.robot import Workspace, load_arm
    from fixedpoint_som.sweep.kinds import kind_rows
    out = tmp_path / "s.json"
    code, _, err = run(SWEEP + ["--prefer", "posture:shoulder=0", "--format", "json", "-o", str(out)], capsys)
    assert code == 0, err
    doc = json.loads(out.read_text())
    rows = doc["rows"]
    assert [r["bits_per_neuron"] for r in rows] == [3 * rw + 4 * 12 + 3 * 4 * 12 for rw in (10, 12)]
    assert doc["provenance"]["redundancy"] == {"joints": [1, 2, 3, 4], "criterion": "posture", "gain": "pinv"}
    arm = load_arm(PX150).with_table_joints((0, 1, 2, 3))
    want = list(kind_rows(Workspace.for_arm(arm), ResolvedKind(4, criterion(
        "posture", arm.table_chain, expected=[np.nan, 0.0, np.nan, np.nan])), [(4, 10, 12, 12), (4, 12, 12, 12)],
        1000, 0))
    assert [r["e_max_mm"] for r in rows] == [r["e_max_mm"] for r in want]
    code, _, err = run(SWEEP + ["--prefer", "limits", "--format", "json", "-o", str(out)], capsys)
    assert code == 0, err
    other = json.loads(out.read_text())["rows"]
    assert [r["e_max_mm"] for r in other] != [r["e_max_mm"] for r in rows]


@pytest.mark.parametrize("args, msg", [
    (["--prefer", "limits", "--layout", "bitpacked"], "--layout is not used with --joints"),
    (["--prefer", "limits", "--kind", "llm,blend"], "take one kind, the paper's table"),
    (["--prefer", "limits", "--kind", "blend"], "the paper's table (--kind llm)"),
])
def test_sweep_refusals(args, msg, capsys, tmp_path):
    code, out, err = run(SWEEP + args + ["-o", str(tmp_path / "x.csv")], capsys)
    lines = said(err)
    assert code == 2 and len(lines) == 1 and msg in lines[0], lines
    assert not (tmp_path / "x.csv").exists()
