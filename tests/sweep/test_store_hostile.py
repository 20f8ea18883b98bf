"""Issue 15, point 4: the store is a store (D13, D14, one line per error) and workers die with their parent (D15)."""
from __future__ import annotations

import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from fixedpoint_som.sweep import ResultsStore, StoreError
from naive.cli import run, said

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SWEEP = ["sweep", "--n", "3", "--rw", "8,9", "--rth", "8", "--rA", "8", "--random", "50"]


def _digest(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


@pytest.fixture
def store(tmp_path, capsys):
    out = tmp_path / "s.csv"
    code, _, err = run([*SWEEP, "-o", str(out)], capsys)
    assert code == 0, err
    return out, tmp_path / "s.csv.sqlite"


# -- D14: a foreign database is refused untouched -------------------------------------------------

@pytest.mark.parametrize("schema", [
    "CREATE TABLE people (name TEXT)",
    "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL); "
    "INSERT INTO meta VALUES ('application', 'another.tool')",
    "CREATE TABLE meta (k INTEGER)",
])
def test_d14_foreign_database_refused_untouched(tmp_path, capsys, schema):
    f = tmp_path / "foreign.db"
    db = sqlite3.connect(f)
    db.executescript(schema)
    db.commit()
    db.close()
    before = _digest(f)
    code, out, err = run([*SWEEP, "--store", str(f)], capsys)
    assert code == 2 and err.count("\n") == 1 and "not a fixedpoint_som results store" in err, err
    assert "--resume" not in err
    assert _digest(f) == before and sorted(os.listdir(tmp_path)) == ["foreign.db"]


def test_d14_text_file_refused_untouched(tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("my notes\n" * 200)
    with pytest.raises(StoreError, match="not a usable results store"):
        ResultsStore(f)
    assert f.read_text() == "my notes\n" * 200


# -- D13: a damaged row is one line, exit 2, naming the row -----------------------------------------

@pytest.mark.parametrize("column", ["row_json", "digest"])
def test_d13_random_bytes_in_a_row(store, capsys, column):
    out, path = store
    db = sqlite3.connect(path)
    expr = ("substr(row_json, 1, 10) || CAST(X'{}' AS TEXT) || substr(row_json, 27)" if column == "row_json"
            else "CAST(X'{}' AS TEXT)").format("ff" * 8 + "c3" + "28a0" * 3 + "e2" + "82")
    db.execute(f"UPDATE rows SET {column} = {expr} WHERE r_w = 9")
    db.commit()
    db.close()
    code, stdout, err = run([*SWEEP, "-o", str(out)], capsys)
    assert code == 2 and len(said(err)) == 1 and said(err)[0].startswith("fpsom: error:"), err   # after its stage line
    assert "row (3, 9, 8, 8) fails its checksum" in err and "\\x" not in err and "internal" not in err


def test_d13_row_with_another_configuration(store, capsys):
    out, path = store
    db = sqlite3.connect(path)
    ctx, row_json = db.execute("SELECT ctx_key, row_json FROM rows WHERE r_w = 9").fetchone()
    forged = row_json.replace('"r_w":9', '"r_w":"nine"')
    dig = hashlib.sha256(f"{ctx}\n{forged}".encode()).hexdigest()
    db.execute("UPDATE rows SET row_json = ?, digest = ? WHERE r_w = 9", (forged, dig))
    db.commit()
    db.close()
    code, stdout, err = run([*SWEEP, "-o", str(out)], capsys)
    assert code == 2 and len(said(err)) == 1 and "row (3, 9, 8, 8) holds another configuration" in err, err


def test_store_note_is_printed_only_on_success(store, capsys):
    out, path = store
    code, stdout, err = run([*SWEEP, "-o", str(out)], capsys)
    assert code == 0 and len(said(err)) == 1 and "2 of 2 configurations already finished" in err


def test_config_spelling_is_one_context(store, capsys):
    """Minor note: --config RIGHT-UP is never a second context of right-up: the CLI takes the names as
    written (one line, exit 2), and the library's Workspace normalises the spelling."""
    out, path = store
    code, stdout, err = run([*SWEEP, "--config", "RIGHT-UP", "-o", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1, err
    from fixedpoint_som.robot import Workspace
    assert Workspace(config="RIGHT-UP").to_dict() == Workspace(config="right-up").to_dict()


# -- D15: workers exit when their parent dies ------------------------------------------------------

def _children(pid):
    kids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
                if int(fields[1]) == pid:
                    kids.append(int(d))
            except (OSError, IndexError, ValueError):
                pass
    return kids


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
def test_d15_workers_exit_when_the_parent_is_killed(tmp_path):
    env = dict(os.environ, PYTHONPATH=ROOT)
    p = subprocess.Popen([sys.executable, "-m", "cli.main", "sweep", "--sizes", "16:24:2", "--rw", "8:16",
                          "--rth", "12", "--rA", "12", "--workers", "2", "-o", str(tmp_path / "s.csv")],
                         cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        workers = []
        while time.time() < deadline and len(workers) < 2:
            time.sleep(0.5)
            workers = [k for k in _children(p.pid) if "spawn_main" in open(f"/proc/{k}/cmdline").read()
                       or "multiprocessing" in open(f"/proc/{k}/cmdline").read()]
        assert len(workers) >= 2, "the sweep did not start its workers"
        time.sleep(2)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(10)
        deadline = time.time() + 15
        while time.time() < deadline and any(_alive(k) for k in workers):
            time.sleep(0.2)
        left = [k for k in workers if _alive(k)]
        for k in left:
            os.kill(k, signal.SIGKILL)
        assert not left, f"workers {left} outlived their parent"
    finally:
        if p.poll() is None:
            p.kill()
