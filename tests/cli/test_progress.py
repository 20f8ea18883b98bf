"""Progress that tells the truth: every stage's updates add up to its total (cli/progress.py).

cli.progress.RECORD collects each finished stage (label, total, done).  A search that stops early (the
tolerance search, the certificate's refinement) says "at most" in its label and stops at or below its total.
"""
from __future__ import annotations

import pytest

import cli.progress as P
from naive.cli import run


@pytest.fixture
def stages(monkeypatch):
    rec = []
    monkeypatch.setattr(P, "RECORD", rec)
    return rec


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    from fixedpoint_som.robot import Workspace
    from fixedpoint_som.table import build_table, save_table
    p = tmp_path_factory.mktemp("progress") / "t.npz"
    save_table(build_table(Workspace(), 4, 10, 10, 10), p)
    return str(p)


def _check(stages, at_most=()):
    assert stages, "no stage reported"
    for s in stages:
        if any(k in s.label for k in at_most):
            assert "at most" in s.label and 1 <= s.done <= s.total, s
        else:
            assert s.done == s.total and s.total >= 1, s


def test_evaluate_counts_its_stages(table, stages, capsys):
    code, _, err = run(["evaluate", table, "--random", "100"], capsys)
    assert code == 0
    _check(stages)
    assert [s.total for s in stages] == [3]            # test points, ascent, certified bound
    assert err.count("fpsom: evaluate") == 1            # not a terminal: one plain line per stage


def test_quiet_silences_the_stage_lines(table, stages, capsys):
    code, out, err = run(["evaluate", table, "--random", "100", "--no-bound", "--quiet", "--format", "json"], capsys)
    assert code == 0 and err == "" and out.startswith("{")
    assert [s.total for s in stages] == [2] and stages[0].done == 2


def test_certify_stops_at_or_below_its_levels(table, stages, capsys):
    assert run(["certify", table, "--worst", "1"], capsys)[0] == 0
    _check(stages, at_most=("certify",))


def test_sweep_and_fit_la_totals(stages, capsys):
    assert run(["sweep", "-n", "4", "--rw", "10:12:2", "--rth", "10", "--rA", "10", "--random", "100"], capsys)[0] == 0
    assert run(["fit-la", "--sizes", "4,5,6", "--random", "100"], capsys)[0] == 0
    _check(stages)
    assert [s.total for s in stages] == [2, 3]


@pytest.mark.slow
def test_optimize_tolerance_and_budget_totals(stages, capsys):
    """Formerly 'measuring 21/20 ... 63/20': the total is the candidates the search may measure."""
    args = ["--kinds", "llm", "--quick-model", "--random", "300"]   # the paper's optimiser and its candidates
    assert run(["optimize", "--tolerance", "5mm", "--max-n", "8", *args], capsys)[0] == 0
    assert run(["optimize", "--budget", "3kB", *args], capsys)[0] == 0
    _check(stages, at_most=("measuring candidates (at most",))
    assert len(stages) == 4


@pytest.mark.slow
def test_optimize_kinds_counts_kinds(stages, capsys):
    """Formerly 'optimising each kind 110/2'."""
    code, _, err = run(["optimize", "--tolerance", "3mm", "--kinds", "trilinear,blend", "--random", "300"], capsys)
    assert code == 0, err
    _check(stages)
    assert [(s.total, s.done) for s in stages] == [(2, 2)]


def test_terminal_bar_shows_the_true_total(table, stages, capsys, monkeypatch):
    import sys
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    code, _, err = run(["evaluate", table, "--random", "100"], capsys)
    assert code == 0 and "3/3" in err and "fpsom: evaluate" not in err


def test_workspace_largest_counts_every_centre(stages, capsys):
    """The search over all centres reports each centre it judges and the winner's check: its total is
    largest_cube_steps(), reached exactly (also when the coarse grid finds no passing cube)."""
    from fixedpoint_som.robot import load_arm
    from fixedpoint_som.robot.workspace import largest_cube, largest_cube_steps

    class Stage:
        def __init__(self, total, label):
            self.total, self.done = total, 0

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            stages.append(P.Stage("largest", self.total, self.done))

        def update(self, k):
            self.done += k

    arm = load_arm("irb140")
    c, e = largest_cube(None, arm, None, steps=3, cached=False, stage=Stage)
    assert e > 0 and stages[-1].total == largest_cube_steps(3) == 82 and stages[-1].done == 82
    code, _, _ = run(["workspace", "--arm", "irb140", "--largest"], capsys)
    assert code == 0
    _check(stages)
