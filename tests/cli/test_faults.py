"""Faults: SIGKILL a running sweep again and again; kill ``build`` and writers mid-write.

Every kill is SIGKILL to the whole process group (no handler runs, workers
die too), at a moment drawn from a seeded generator.  After every kill the
store must be a sound SQLite file whose rows all verify and equal the
uninterrupted run's rows, with no committed row lost; the output file must
be absent or complete.  The final resumed output must equal the
uninterrupted run's output byte for byte.
"""
from __future__ import annotations

import hashlib
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from fixedpoint_som.sweep import ResultsStore

pytestmark = pytest.mark.slow

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SWEEP = ["sweep", "--sizes", "4:8", "--rw", "8:14:2", "--rth", "8,12", "--rA", "8,12", "--random", "2000",
         "--format", "csv"]
TOTAL = 5 * 4 * 2 * 2
KILLS = 12           # kills in all (start-up, computing, committing, writing the output)
MID_COMMIT = 3       # of them, kills of a run that had committed rows and not yet the last one
MAX_ATTEMPTS = 6 * KILLS


def _env():
    return dict(os.environ, PYTHONPATH=ROOT)


def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "cli.main", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)


def _kill(p):
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    p.wait(timeout=60)


def _store_rows(path):
    """Committed row count of the store, read with a plain sqlite3 connection (0 if absent)."""
    if not os.path.exists(path):
        return 0
    db = sqlite3.connect(path, timeout=30)
    try:
        return db.execute("SELECT COUNT(*) FROM rows").fetchone()[0]
    except sqlite3.OperationalError:  # schema not created yet
        return 0
    finally:
        db.close()


def _wait_for_rows(p, path, target, limit=60.0):
    t0 = time.monotonic()
    while p.poll() is None and time.monotonic() - t0 < limit:
        if _store_rows(path) >= target:
            return
        time.sleep(0.01)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The whole sweep's output and rows, and its timeline: (wall, first row, last row) in seconds.

    The first run may compile numba kernels: the second, warm run is timed, with the
    store's row count polled while it runs, so that the kill moments below are drawn
    from this machine's present speed (start-up, then the commits), not from constants.
    """
    for _ in range(2):
        d = tmp_path_factory.mktemp("whole")
        out = d / "whole.csv"
        store = str(out) + ".sqlite"
        t0 = time.monotonic()
        p = subprocess.Popen([sys.executable, "-m", "cli.main", *SWEEP, "-o", str(out)], cwd=str(d), env=_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        first = last = None
        while p.poll() is None:
            n = _store_rows(store)
            now = time.monotonic() - t0
            if n and first is None:
                first = now
            if n >= TOTAL and last is None:
                last = now
            time.sleep(0.005)
        wall = time.monotonic() - t0
        assert p.wait(timeout=600) == 0, p.stderr.read().decode()
        p.stderr.close()
    first = wall if first is None else first
    last = wall if last is None else last
    with ResultsStore(store) as st:
        (key,) = st.contexts()
        rows = {tuple(r[k] for k in ("n", "r_w", "r_theta", "r_A")): r for r in st.all_rows(key)}
    return out.read_bytes(), rows, (wall, first, last)


def _check_store(store, whole_rows, seen):
    """Sound file, every row verifies and equals the uninterrupted run, none lost; returns the count."""
    with ResultsStore(store) as st:
        assert st.integrity_check() == "ok"
        keys = list(st.contexts())
        assert len(keys) <= 1
        rows = st.all_rows(keys[0]) if keys else []
        n_rows = st.count()
    assert len(rows) == n_rows >= seen, "a committed row was lost"
    for r in rows:
        cfg = tuple(r[k] for k in ("n", "r_w", "r_theta", "r_A"))
        assert r == whole_rows[cfg], f"row {cfg} differs from the uninterrupted run"
    return n_rows


def test_sigkill_sweep_repeatedly_then_resume(tmp_path, uninterrupted):
    """At least KILLS kills, MID_COMMIT of them while rows were being committed; then resume.

    Kill moments come from the timeline of a warm run measured in the fixture; on a
    loaded or cold machine a kill may land before the first row or after the last one,
    so attempts go on (at most MAX_ATTEMPTS) until enough kills landed mid-sweep.  Every
    kill is checked the same way, wherever it landed: a sound store, no committed row
    lost, every row equal to the uninterrupted run's, the output absent or complete.
    """
    whole_csv, whole_rows, (wall, first, last) = uninterrupted
    assert len(whole_rows) == TOTAL
    rng = random.Random(20261213)
    rounds = 0

    def new_round():
        nonlocal rounds
        rounds += 1
        out = tmp_path / f"round{rounds}.csv"
        return out, str(out) + ".sqlite", 0

    out, store, seen = new_round()
    kills = partial = mid_commit = attempt = 0
    while (kills < KILLS or mid_commit < MID_COMMIT) and attempt < MAX_ATTEMPTS:
        attempt += 1
        args = [*SWEEP, "-o", str(out)] + (["--resume"] if os.path.exists(store) else [])
        if attempt in (4, 9):
            args += ["--workers", "2"]          # a kill of a parallel sweep (pool and workers die too)
        p = _start(args, str(tmp_path))
        if attempt % 2 and kills < KILLS:
            # a moment in wall-clock time: start-up, computing, committing or writing the output
            time.sleep(rng.uniform(0.05 * first, last + 0.5 * (wall - last)))
        else:
            # a moment while rows are being committed: after a few new rows (never the last one)
            _wait_for_rows(p, store, min(TOTAL - 1, seen + rng.randint(1, 12)))
            time.sleep(rng.uniform(0.0, 0.02))
        if p.poll() is not None:
            # it finished before the kill: check this round's result and start another one
            assert p.returncode == 0, p.stderr.read().decode()
            p.stderr.close()
            assert out.read_bytes() == whole_csv
            _check_store(store, whole_rows, seen)
            out, store, seen = new_round()
            continue
        _kill(p)
        p.stderr.close()
        kills += 1
        n_rows = _check_store(store, whole_rows, seen)
        if 0 < n_rows < TOTAL:
            partial += 1
            if n_rows > seen:
                mid_commit += 1                 # this run committed rows and was killed before the end
        seen = n_rows
        # the output is written only at the end: absent, or complete
        if out.exists():
            assert out.read_bytes() == whole_csv
    print(f"{kills} kills in {attempt} attempts over {rounds} round(s), {partial} with a partial store, "
          f"{mid_commit} while committing; warm run {wall:.2f} s, rows from {first:.2f} s to {last:.2f} s")
    assert kills >= KILLS, f"only {kills} kills landed in {attempt} attempts"
    assert mid_commit >= MID_COMMIT, f"only {mid_commit} kills landed while rows were being committed"
    r = subprocess.run([sys.executable, "-m", "cli.main", *SWEEP, "-o", str(out)]
                       + (["--resume"] if os.path.exists(store) else []),
                       cwd=str(tmp_path), env=_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == whole_csv
    assert _check_store(store, whole_rows, seen) == TOTAL


# -- atomic writes ------------------------------------------------------------------

_WRITER = r"""
import hashlib, os, sys
from fixedpoint_som.fileio import atomic_write
path = sys.argv[1]
k = 0
while True:
    body = (str(k).encode() + b"|") * ((1 << 22) // 8)
    body = body + os.urandom(1 << 20)
    atomic_write(path, hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    k += 1
"""


def _valid_payload(data: bytes) -> bool:
    head, _, body = data.partition(b"\n")
    return hashlib.sha256(body).hexdigest().encode() == head


def test_atomic_write_killed_at_random_moments(tmp_path):
    rng = random.Random(7)
    path = tmp_path / "payload.bin"
    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    for i in range(10):
        p = subprocess.Popen([sys.executable, str(script), str(path)], cwd=ROOT, env=_env(),
                             start_new_session=True)
        time.sleep(rng.uniform(0.0, 0.6))
        _kill(p)
        if path.exists():
            assert _valid_payload(path.read_bytes()), f"kill {i}: partial file under the final name"


def test_build_killed_mid_write_never_leaves_partial_table(tmp_path):
    from fixedpoint_som.table import TableFileError, load_table, table_bytes
    args = ["build", "-n", "40", "--rw", "32", "--rth", "32", "--rA", "32"]
    ref = tmp_path / "ref.npz"
    for _ in range(2):   # the first run may compile numba kernels; time the warm second run
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "cli.main", *args, "-o", str(ref)], cwd=ROOT, env=_env(),
                           capture_output=True, timeout=300)
        wall = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    want = ref.read_bytes()
    rng = random.Random(11)
    landed = 0
    for i in range(8):
        out = tmp_path / f"t{i}.npz"
        p = subprocess.Popen([sys.executable, "-m", "cli.main", *args, "-o", str(out)], cwd=ROOT, env=_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        # mostly late moments (most of build's time is start-up and the table, the write is at the end),
        # some early ones so that a kill lands even when the host's load changes between runs
        time.sleep(rng.uniform(0.5, 1.1) * wall if i % 2 else rng.uniform(0.1, 0.6) * wall)
        finished = p.poll() is not None
        _kill(p)
        if out.exists():
            data = out.read_bytes()
            assert data == want, f"kill {i}: {out.name} exists but is not the complete table"
            try:
                tb = load_table(out)
            except TableFileError as exc:
                pytest.fail(f"kill {i}: final file does not load: {exc}")
            assert table_bytes(tb) == want
        elif not finished:
            landed += 1
    assert landed >= 1, "no kill landed before the table was in place"


def _snapshot(d):
    return {f: (d / f).read_bytes() for f in sorted(os.listdir(d)) if not f.startswith(".tmp")}


@pytest.mark.parametrize("name, make_args, kills", [
    ("train", lambda out, tb: ["train", "-n", "5", "--steps", "40000", "-o", str(out / "t.npz")], 6),
    ("export-c", lambda out, tb: ["export-c", str(tb), "-o", str(out), "--name", "tbl", "--layout", "bitpacked"], 6),
    pytest.param("reproduce", lambda out, tb: ["reproduce", "--quick", "-o", str(out)], 3,
                 marks=pytest.mark.toolchain),
])
def test_commands_killed_mid_run_leave_no_partial_file(tmp_path, name, make_args, kills):
    """train, export-c and reproduce killed at random moments: every file is absent or complete."""
    tb = tmp_path / "src.npz"
    r = subprocess.run([sys.executable, "-m", "cli.main", "build", "-n", "5", "--rw", "12", "--rth", "12",
                        "--rA", "12", "-o", str(tb)], cwd=ROOT, env=_env(), capture_output=True, timeout=300)
    assert r.returncode == 0, r.stderr
    ref = tmp_path / "ref"
    ref.mkdir()
    for _ in range(2):   # the first run may compile numba kernels; time the warm second run
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "cli.main", *make_args(ref, tb)], cwd=ROOT, env=_env(),
                           capture_output=True, timeout=600)
        wall = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    want = _snapshot(ref)
    assert want
    rng = random.Random(len(name))   # seeded (str hash is randomised per process)
    for i in range(kills):
        out = tmp_path / f"k{i}"
        out.mkdir()
        p = subprocess.Popen([sys.executable, "-m", "cli.main", *make_args(out, tb)], cwd=ROOT, env=_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(rng.uniform(0.3, 1.05) * wall)
        _kill(p)
        if name == "reproduce":     # all or nothing: the directory holds no file or every file of the run
            have = _snapshot(out)
            assert not have or set(have) == set(want), f"reproduce kill {i}: {sorted(have)} of {sorted(want)}"
        for f, data in _snapshot(out).items():
            if f.endswith(".png") or f == "REPORT.md" or f.endswith(".json"):
                # reproduce: a file present must be complete -- identical to the uninterrupted run
                assert data == want.get(f), f"{name} kill {i}: {f} is partial or differs"
            else:
                assert data == want[f], f"{name} kill {i}: {f} is partial"
