"""Issue 15, point 2: -o never destroys what the user did not ask to replace (D5-D8, build -o -).

Through the CLI in-process (cli.main.main): each command runs in an outputs transaction
(fixedpoint_som.fileio.OutputsTransaction) that checks every output and writes them all
at the end.
"""
from __future__ import annotations

import os
import stat

import pytest

from fixedpoint_som.fileio import OutputError, OutputsTransaction, atomic_write, register_input
from naive.cli import run, said

SMALL = ["--random", "20"]


@pytest.fixture
def table(saved_table, tmp_path):
    p = tmp_path / "T.npz"
    p.write_bytes(saved_table(3, 8, 8, 8).read_bytes())
    return p


def one_error(code, err, needle):
    """One error line (after any progress stage line of the work done before the output was written)."""
    assert code == 2 and len(said(err)) == 1 and said(err)[0].startswith("fpsom: error:") and needle in err, err


# -- D5: symlinks are written through; devices are written into, never replaced ----------------------

def test_d5_symlink_is_written_through(table, tmp_path, capsys):
    target = tmp_path / "result.txt"
    target.write_text("old\n")
    link = tmp_path / "LINK"
    link.symlink_to(target.name)
    code, out, err = run(["evaluate", str(table), *SMALL, "-o", str(link)], capsys)
    assert code == 0
    assert link.is_symlink() and os.readlink(link) == "result.txt"       # the link stays a link
    assert target.read_text().startswith("    n") or "e_max_mm" in target.read_text()


def test_d5_dangling_symlink_creates_its_target(table, tmp_path, capsys):
    link = tmp_path / "LINK"
    link.symlink_to("new.txt")
    code, out, err = run(["evaluate", str(table), *SMALL, "-o", str(link), "--format", "csv"], capsys)
    assert code == 0 and link.is_symlink() and "e_max_mm" in (tmp_path / "new.txt").read_text()


def test_d5_device_node_is_written_into_not_replaced(table, capsys):
    before = os.stat("/dev/null")
    code, out, err = run(["evaluate", str(table), *SMALL, "-o", "/dev/null"], capsys)
    after = os.stat("/dev/null")
    assert code == 0 and stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_d5_fifo_is_written_into(tmp_path):
    import threading
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    t = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    t.start()
    atomic_write(fifo, b"through the pipe")
    t.join(10)
    assert got == [b"through the pipe"] and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_d5_directory_refused(table, tmp_path, capsys):
    d = tmp_path / "adir"
    d.mkdir()
    code, out, err = run(["build", "-n", "3", "--rw", "8", "-o", str(d)], capsys)
    one_error(code, err, "is a directory")
    assert d.is_dir() and not list(d.iterdir())


# -- D6: an output that is an input is refused (same inode, through links too) ------------------------

def test_d6_evaluate_onto_its_table(table, capsys):
    before = table.read_bytes()
    code, out, err = run(["evaluate", str(table), *SMALL, "-o", str(table)], capsys)
    one_error(code, err, "same file as the input")
    assert table.read_bytes() == before


def test_d6_lookup_onto_its_points(table, tmp_path, capsys):
    pts = tmp_path / "P.csv"
    pts.write_text("x,y,z\n0.0,-0.55,0.65\n")
    code, out, err = run(["lookup", str(table), str(pts), "-o", str(pts)], capsys)
    one_error(code, err, "same file as the input")
    assert pts.read_text() == "x,y,z\n0.0,-0.55,0.65\n"


def test_d6_through_a_hard_link_and_a_symlink(table, tmp_path, capsys):
    before = table.read_bytes()
    hard = tmp_path / "hard.npz"
    os.link(table, hard)
    soft = tmp_path / "soft.npz"
    soft.symlink_to(table)
    for out_path in (hard, soft):
        code, out, err = run(["evaluate", str(table), *SMALL, "-o", str(out_path)], capsys)
        one_error(code, err, "same file as the input")
    code, out, err = run(["evaluate", str(soft), *SMALL, "-o", str(table)], capsys)
    one_error(code, err, "same file as the input")
    assert table.read_bytes() == before


def test_d6_train_table_and_curve_onto_one_file(tmp_path, capsys):
    x = tmp_path / "X.npz"
    code, out, err = run(["train", "-n", "3", "--steps", "200", "-o", str(x), "--curve", str(x)], capsys)
    one_error(code, err, "name the same file")
    assert not x.exists()


def test_d6_outputs_transaction_refuses_an_input(tmp_path):
    src = tmp_path / "in.txt"
    src.write_text("data")
    tx = OutputsTransaction()
    with tx.active():
        register_input(src)
        tx.declare(src)
        with pytest.raises(OutputError, match="same file as the input"):
            atomic_write(src, "overwritten")
    assert src.read_text() == "data"


# -- D7: a failing command writes none of its outputs ---------------------------------------------

def test_d7_train_with_an_unwritable_curve_writes_no_table(tmp_path, capsys):
    t = tmp_path / "t.npz"
    code, out, err = run(["train", "-n", "3", "--steps", "200", "-o", str(t), "--curve",
                          "/nonexistent/c.csv"], capsys)
    one_error(code, err, "does not exist")
    assert not t.exists()


def test_d7_commit_failure_writes_nothing(tmp_path):
    """The commit writes every temporary file first: one failing output leaves all targets as they were."""
    a, b = tmp_path / "a.txt", tmp_path / "sub" / "b.txt"
    (tmp_path / "sub").mkdir()
    a.write_text("old a")
    tx = OutputsTransaction()
    with tx.active():
        tx.declare(a)
        tx.declare(b)
        atomic_write(a, "new a")
        atomic_write(b, "new b")
        atomic_write(tmp_path / "scratch.c", "undeclared: written at once")
    assert (tmp_path / "scratch.c").read_text() == "undeclared: written at once" and a.read_text() == "old a"
    (tmp_path / "sub").rmdir()                  # b's directory vanishes before the commit
    with pytest.raises(OSError):
        tx.commit()
    assert a.read_text() == "old a" and not [p for p in os.listdir(tmp_path) if p.startswith(".tmp-")]


def test_d7_optimize_with_an_unwritable_output_writes_no_table(tmp_path, capsys, monkeypatch):
    """optimize --write-table t.npz -o /nonexist/o.txt: the -o is refused, t.npz never appears."""
    import cli.optimize_commands as oc
    import fixedpoint_som.optimum as om
    t = tmp_path / "t.npz"

    class Opt:
        rows, COLUMNS, best = [{"n": 3}], ["n"], (3, 8, 8, 8)

        def title(self):
            return "t"

        def to_json(self):
            return "{}"
    monkeypatch.setattr(om, "fit_model", lambda *a, **k: None)
    monkeypatch.setattr(om, "find_optimum", lambda *a, **k: Opt())
    assert oc is not None
    code, out, err = run(["optimize", "--kinds", "llm", "--budget", "1MB", "--write-table", str(t), "-o", "/nonexistent/o.txt"],
                         capsys)
    one_error(code, err, "does not exist")
    assert not t.exists()
    code, out, err = run(["optimize", "--kinds", "llm", "--budget", "1MB", "--write-table", str(t), "-o", str(t)], capsys)
    one_error(code, err, "same file")
    assert not t.exists()


# -- D8: an existing file keeps its mode ----------------------------------------------------------

def test_d8_existing_mode_kept(table, tmp_path, capsys):
    out_file = tmp_path / "r.txt"
    out_file.write_text("secret")
    os.chmod(out_file, 0o600)
    code, out, err = run(["evaluate", str(table), *SMALL, "-o", str(out_file)], capsys)
    assert code == 0 and stat.S_IMODE(os.stat(out_file).st_mode) == 0o600 and "e_max_mm" in out_file.read_text()
    t = tmp_path / "t.npz"
    t.write_bytes(b"")
    os.chmod(t, 0o640)
    code, out, err = run(["build", "-n", "3", "--rw", "8", "-o", str(t)], capsys)
    assert code == 0 and stat.S_IMODE(os.stat(t).st_mode) == 0o640


def test_new_file_gets_the_umask_mode(table, tmp_path, capsys):
    old = os.umask(0o027)
    try:
        code, out, err = run(["evaluate", str(table), *SMALL, "-o", str(tmp_path / "n.txt")], capsys)
    finally:
        os.umask(old)
    assert code == 0 and stat.S_IMODE(os.stat(tmp_path / "n.txt").st_mode) == 0o640


# -- minor: build -o - writes the table to stdout, not a file named '-' ----------------------------

def test_build_to_stdout(tmp_path, capsysbinary, monkeypatch):
    import sys
    from cli.main import main
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(["build", "-n", "3", "--rw", "8", "-o", "-"])
    out, err = capsysbinary.readouterr()
    assert e.value.code == 0 and out[:2] == b"PK" and not (tmp_path / "-").exists()
    assert sys.stdout is not None
