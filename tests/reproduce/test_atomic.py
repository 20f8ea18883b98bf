"""``reproduce`` writes all of its files at the end or none: sections build in a hidden sibling directory."""
import os

import pytest

from reproduce.report import reproduce


def _writes(name):
    def section(ctx):
        ctx.save_text(name, "data\n")
        return f"## {name}\n"
    return section


def _fails(ctx):
    raise RuntimeError("a section failed")


def test_success_moves_every_file_into_place_and_leaves_no_work_directory(tmp_path, ws):
    out = tmp_path / "rep"
    files = reproduce(str(out), ws, sections=[("a", _writes("a.csv")), ("b", _writes("b.csv"))])
    assert sorted(files) == ["REPORT.md", "a.csv", "b.csv"]
    assert sorted(os.listdir(out)) == ["REPORT.md", "a.csv", "b.csv"]
    assert "## a.csv" in (out / "REPORT.md").read_text()
    assert sorted(os.listdir(tmp_path)) == ["rep"]


def test_a_failing_run_writes_nothing(tmp_path, ws):
    out = tmp_path / "rep"
    with pytest.raises(RuntimeError):
        reproduce(str(out), ws, sections=[("a", _writes("a.csv")), ("boom", _fails)])
    assert os.listdir(tmp_path) == []           # no out directory, no partial work directory
    out.mkdir()
    (out / "old.txt").write_text("kept")
    with pytest.raises(RuntimeError):
        reproduce(str(out), ws, sections=[("a", _writes("a.csv")), ("boom", _fails)])
    assert os.listdir(out) == ["old.txt"] and sorted(os.listdir(tmp_path)) == ["rep"]


def test_while_running_the_files_are_only_in_the_hidden_work_directory(tmp_path, ws):
    out = tmp_path / "rep"
    seen = {}

    def look(ctx):
        seen["out"] = os.path.exists(out) and os.listdir(out)
        seen["work"] = os.path.basename(ctx.out)
        seen["has_a"] = os.path.exists(os.path.join(ctx.out, "a.csv"))
        return ""
    reproduce(str(out), ws, sections=[("a", _writes("a.csv")), ("look", look)])
    assert not seen["out"] and seen["work"].startswith(".rep.partial-") and seen["has_a"]
