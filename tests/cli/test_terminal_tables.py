"""Aligned tables fit the terminal (COLUMNS or the tty's width): long text columns are shortened, numbers
never cut; ``--wide`` keeps every column whole; booleans read yes/no, aligned left (cli/output.py)."""
from __future__ import annotations

from naive.cli import run


def _table_lines(out):
    return [ln for ln in out.splitlines() if ln.strip()]


def test_arms_fits_the_terminal_and_wide_keeps_it_whole(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    code, out, err = run(["arms"], capsys)
    assert code == 0, err
    lines = _table_lines(out)
    assert lines and max(len(ln) for ln in lines) <= 100, max(len(ln) for ln in lines)
    assert "…" in out                                      # something long was shortened, not wrapped away
    code, wide, err = run(["arms", "--wide"], capsys)
    assert code == 0, err
    assert max(len(ln) for ln in _table_lines(wide)) > 100 and "…" not in wide


def test_booleans_are_yes_no_left_aligned(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")
    code, out, err = run(["optimize", "--kinds", "llm", "--tolerance", "5mm", "--quick-model", "--random", "300",
                          "--max-n", "8"], capsys)
    assert code == 0, err
    lines = _table_lines(out)
    head = next(i for i, ln in enumerate(lines) if ln.startswith("ID "))
    header, rule, rows = lines[head], lines[head + 1], [ln for ln in lines[head + 2:] if ln[:3].strip().isdigit()]
    for name in ("feasible", "pareto"):
        col = header.index(name)
        assert set(rule[col:col + len(name)]) == {"-"}
        cells = [r[col:col + len(name)] for r in rows]
        assert cells and all(c.rstrip() in ("yes", "no") for c in cells), (name, cells)
        assert all(c[0] in "yn" for c in cells), (name, "booleans start at the column's left edge")
