"""The results store: keys, verification, skipping finished rows, output from the store."""
from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys

import pytest

from cli.schema import provenance

from cli.output import render
from fixedpoint_som.sweep import ResultsStore, StoreError, context_key, sweep_context
from fixedpoint_som.sweep import ROW_FIELDS, configurations, run_sweep
from fixedpoint_som.sweep import run_into_store, sweep_rows
from fixedpoint_som.robot import Workspace

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SMALL = configurations([4, 5], [8, 12], [8], [8, 12])
R = 500
PROV = provenance(ws=Workspace(), seed=0, n_random=R)   # what `fpsom sweep` writes with the rows


@pytest.fixture(scope="module")
def reference(ws):
    return list(run_sweep(ws, SMALL, R, 0))


class _Result:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture
def fpsom(capsys, monkeypatch):
    """Run the CLI in this process (no interpreter start-up): returncode, stdout, stderr."""
    from cli.main import main

    def run(*args, cwd=None):
        if cwd:
            monkeypatch.chdir(cwd)
        capsys.readouterr()
        try:
            main(list(args))
            code = 0
        except SystemExit as exc:
            code = exc.code
        out, err = capsys.readouterr()
        return _Result(code, out, err)
    return run


def test_cli_subprocess_smoke(tmp_path, reference):
    """One real ``python -m cli.main sweep`` process, as a user runs it."""
    env = dict(os.environ, PYTHONPATH=ROOT)
    r = subprocess.run([sys.executable, "-m", "cli.main", "sweep", "--sizes", "4,5", "--rw", "8,12", "--rth", "8",
                        "--rA", "8,12", "--random", str(R), "--format", "csv", "-o", str(tmp_path / "s.csv")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "s.csv").read_text() == render(reference, "csv", ROW_FIELDS, provenance=PROV)


def test_put_get_roundtrip_and_order(tmp_path, ws, reference):
    with ResultsStore(tmp_path / "s.sqlite") as st:
        key = st.register(sweep_context(ws, R, 0))
        for row in reversed(reference):           # arrival order does not matter
            assert st.put(key, row) is True
        assert st.count(key) == len(SMALL)
        assert list(st.rows(key, SMALL)) == reference
        assert st.all_rows(key) == reference      # SMALL is in sorted order
        assert st.integrity_check() == "ok"


def test_duplicate_put_is_idempotent_and_conflict_refused(tmp_path, ws, reference):
    with ResultsStore(tmp_path / "s.sqlite") as st:
        key = st.register(sweep_context(ws, R, 0))
        assert st.put(key, reference[0]) is True
        assert st.put(key, dict(reference[0])) is False
        assert st.count(key) == 1
        bad = dict(reference[0], e_max_mm=reference[0]["e_max_mm"] + 1e-9)
        with pytest.raises(StoreError, match="different numbers"):
            st.put(key, bad)
        assert st.get(key, SMALL[0]) == reference[0]


def test_context_separates_everything_that_changes_numbers(ws):
    base = sweep_context(ws, R, 0)
    assert context_key(base) == context_key(sweep_context(Workspace(), R, 0))
    others = [sweep_context(ws, R, 1), sweep_context(ws, R + 1, 0),
              sweep_context(Workspace(edge=0.3), R, 0),
              dict(base, protocol_version=base["protocol_version"] + 1),
              dict(base, package_version="9.9.9")]
    keys = {context_key(c) for c in others}
    assert context_key(base) not in keys and len(keys) == len(others)


def test_rows_of_other_contexts_are_not_used(tmp_path, ws, reference):
    with ResultsStore(tmp_path / "s.sqlite") as st:
        other = st.register(sweep_context(ws, R, 1))
        for row in reference:
            st.put(other, row)
        calls = []
        info = run_into_store(st, ws, SMALL[:2], R, 0, progress=calls.append)
        assert info["skipped"] == 0 and info["computed"] == 2 and sum(calls) == 2
        assert st.count() == len(SMALL) + 2


def test_tampered_row_is_detected(tmp_path, ws, reference):
    p = tmp_path / "s.sqlite"
    with ResultsStore(p) as st:
        key = st.register(sweep_context(ws, R, 0))
        st.put(key, reference[0])
    db = sqlite3.connect(p)
    payload = db.execute("SELECT row_json FROM rows").fetchone()[0]
    row = json.loads(payload)
    row["e_max_mm"] = 0.0
    db.execute("UPDATE rows SET row_json=?", (json.dumps(row, sort_keys=True, separators=(",", ":")),))
    db.commit()
    db.close()
    with ResultsStore(p) as st:
        with pytest.raises(StoreError, match="checksum"):
            st.get(key, SMALL[0])


def test_foreign_and_garbage_files_refused(tmp_path):
    g = tmp_path / "garbage.sqlite"
    g.write_bytes(b"this is not a database" * 100)
    with pytest.raises(StoreError):
        ResultsStore(g)
    f = tmp_path / "foreign.sqlite"
    db = sqlite3.connect(f)
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    db.execute("INSERT INTO meta VALUES ('application', 'something-else')")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="not a fixedpoint_som results store"):
        ResultsStore(f)
    with pytest.raises(StoreError, match="no such"):
        ResultsStore(tmp_path / "absent.sqlite", create=False)


def test_sweep_rows_rerun_skips_and_equals_in_memory_run(tmp_path, ws, reference):
    out = str(tmp_path / "r.csv")
    notes = []
    rows = sweep_rows(ws, SMALL, R, 0, out=out, note=notes.append)
    assert rows == reference
    assert os.path.exists(out + ".sqlite")
    assert "0 of 8 configurations already finished, 8 computed" in notes[-1]
    counted = []
    rows2 = sweep_rows(ws, SMALL, R, 0, out=out, resume=True, progress=counted.append, note=notes.append)
    assert rows2 == reference and sum(counted) == len(SMALL)
    assert "8 of 8 configurations already finished, 0 computed" in notes[-1]
    # a larger sweep over the same store computes only the new configurations
    bigger = configurations([4, 5], [8, 12], [8, 12], [8, 12])
    rows3 = sweep_rows(ws, bigger, R, 0, out=out, note=notes.append)
    assert "8 of 16 configurations already finished, 8 computed" in notes[-1]
    assert rows3 == list(run_sweep(ws, bigger, R, 0))


def test_cli_store_output_formats_and_resume(tmp_path, ws, reference, fpsom):
    store = tmp_path / "sub" / "explicit.sqlite"
    os.makedirs(store.parent)
    args = ["sweep", "--sizes", "4,5", "--rw", "8,12", "--rth", "8", "--rA", "8,12", "--random", str(R)]
    for fmt in ("csv", "json", "table"):
        r = fpsom(*args, "--format", fmt, "--store", str(store), "-o", str(tmp_path / f"o.{fmt}"))
        assert r.returncode == 0, r.stderr
        assert (tmp_path / f"o.{fmt}").read_text() == render(reference, fmt, ROW_FIELDS, provenance=PROV)
    assert "8 of 8 configurations already finished" in r.stderr
    assert not (tmp_path / "o.csv.sqlite").exists()          # --store given: no default store
    # default store beside -o; stdout output uses a throwaway store
    r = fpsom(*args, "--format", "csv", "-o", str(tmp_path / "d.csv"))
    assert r.returncode == 0 and (tmp_path / "d.csv.sqlite").exists()
    r = fpsom(*args, "--format", "csv", cwd=str(tmp_path))
    assert r.returncode == 0 and r.stdout == render(reference, "csv", ROW_FIELDS, provenance=PROV)
    assert not list(tmp_path.glob("*.sqlite-wal"))


@pytest.mark.parametrize("extra, msg", [
    (["--resume"], "--resume needs a store"),
    (["--resume", "--store", "/nonexistent-dir/x.sqlite"], "no results store at"),
    (["--store", "/nonexistent-dir/x.sqlite"], "does not exist"),
    (["--executor", "dask"], "needs --scheduler"),
    (["--workers", "-1"], "--workers"),
    (["--store", "same.csv", "-o", "same.csv"], "name the same file"),
])
def test_cli_errors_are_one_line(extra, msg, fpsom):
    r = fpsom("sweep", "--n", "4", "--rw", "8", "--rth", "8", "--rA", "8", "--random", "10", *extra)
    assert r.returncode == 2
    assert msg in r.stderr
    assert "Traceback" not in r.stderr
    assert len([ln for ln in r.stderr.splitlines() if ln.startswith("fpsom: error")]) == 1


def test_cli_garbage_store_is_one_line_error(tmp_path, fpsom):
    g = tmp_path / "g.sqlite"
    g.write_bytes(os.urandom(4096))
    r = fpsom("sweep", "--n", "4", "--rw", "8", "--rth", "8", "--rA", "8", "--random", "10", "--store", str(g))
    assert r.returncode == 2 and "not a usable results store" in r.stderr and "Traceback" not in r.stderr
