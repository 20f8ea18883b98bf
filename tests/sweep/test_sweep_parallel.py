"""Parallel sweeps: local worker processes and a Dask LocalCluster give the serial run's bytes."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from cli.schema import provenance

from cli.output import render
from fixedpoint_som.sweep import ResultsStore
from fixedpoint_som.sweep import ROW_FIELDS, configurations, group_by_n, run_sweep
from fixedpoint_som.sweep import plan_chunks, run_into_store
from fixedpoint_som.robot import Workspace

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARGS = ["sweep", "--sizes", "4:6", "--rw", "8,12", "--rth", "8,12", "--rA", "10", "--random", "800", "--format", "csv"]
CONFIGS = configurations([4, 5, 6], [8, 12], [8, 12], [10])


@pytest.fixture(scope="module")
def serial_csv():
    rows = list(run_sweep(Workspace(), CONFIGS, 800, 0))
    return render(rows, "csv", ROW_FIELDS, provenance=provenance(ws=Workspace(), seed=0, n_random=800))


def _cli(*args):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "cli.main", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=600)


def test_plan_chunks_cover_each_configuration_once():
    cfgs = configurations([4, 5, 9], [6, 8, 10], [8, 9], [8, 12, 16])
    for workers in (1, 2, 3, 8):
        for max_chunk in (None, 1, 5, 1000):
            chunks = plan_chunks(cfgs, workers, max_chunk)
            flat = [(n, *t) for n, ts in chunks for t in ts]
            assert flat == cfgs
            if max_chunk:
                assert all(len(ts) <= max_chunk for _, ts in chunks)
    assert len(plan_chunks(cfgs, 1)) == 3
    assert [n for n, _ in group_by_n([(4, 8, 8, 8), (5, 8, 8, 8), (4, 9, 9, 9)])] == [4, 5, 4]


def test_local_workers_byte_identical(tmp_path, serial_csv):
    out = tmp_path / "w2.csv"
    r = _cli(*ARGS, "--workers", "2", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_text() == serial_csv
    with ResultsStore(str(out) + ".sqlite") as st:
        assert st.count() == len(CONFIGS) and st.integrity_check() == "ok"


@pytest.mark.slow
def test_local_pool_small_chunks_progress_counts(tmp_path, serial_csv):
    ws = Workspace()
    counted = []
    with ResultsStore(tmp_path / "s.sqlite") as st:
        info = run_into_store(st, ws, CONFIGS, 800, 0, workers=2, threads=1, max_chunk=1,
                              progress=counted.append)
        assert info["computed"] == len(CONFIGS) and sum(counted) == len(CONFIGS)
        assert render(list(st.rows(info["ctx_key"], CONFIGS)), "csv", ROW_FIELDS,
                      provenance=provenance(ws=ws, seed=0, n_random=800)) == serial_csv


@pytest.mark.slow
def test_dask_localcluster_byte_identical(tmp_path, serial_csv):
    distributed = pytest.importorskip("distributed")
    os.environ.setdefault("PYTHONPATH", ROOT)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
                                  dashboard_address="127.0.0.1:0", silence_logs=40) as cluster:
        addr = cluster.scheduler_address
        assert addr.startswith("tcp://127.0.0.1:")
        out = tmp_path / "dask.csv"
        r = _cli(*ARGS, "--executor", "dask", "--scheduler", addr, "-o", str(out))
        assert r.returncode == 0, r.stderr
        assert out.read_text() == serial_csv
        # half the rows already there: the cluster computes only the rest, same bytes
        with ResultsStore(str(out) + ".sqlite") as st:
            key = next(iter(st.contexts()))
            st._db.execute("DELETE FROM rows WHERE r_theta = 12")
            assert st.count(key) == len(CONFIGS) // 2
        r = _cli(*ARGS, "--executor", "dask", "--scheduler", addr, "-o", str(out), "--resume")
        assert r.returncode == 0, r.stderr
        assert f"{len(CONFIGS) // 2} of {len(CONFIGS)} configurations already finished" in r.stderr
        assert out.read_text() == serial_csv


def test_dask_unreachable_scheduler_clear_error(tmp_path):
    pytest.importorskip("distributed")
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with ResultsStore(tmp_path / "s.sqlite") as st:
        with pytest.raises(ValueError, match="cannot reach the Dask scheduler"):
            run_into_store(st, Workspace(), CONFIGS[:1], 10, 0, executor="dask",
                           scheduler=f"tcp://127.0.0.1:{port}", dask_timeout=1.0)
