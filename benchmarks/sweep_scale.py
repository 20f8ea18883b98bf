"""Sweep scaling: 1 vs 2 workers (local processes, Dask LocalCluster) and the store's cost per row.

Usage::

    PYTHONPATH=. python benchmarks/sweep_scale.py [--repeats 3] [--random 100000] [--quick]

Everything is measured side by side in one run and reported as medians of
``--repeats`` runs.  Each timed sweep fills a fresh results store, so the
numbers include committing every row.

* ``serial``: in this process (numba at its default thread count).
* ``local-1`` / ``local-2``: ProcessPoolExecutor (spawn) with 1 or 2 workers,
  one numba thread each, the same chunks; the pool's start-up (spawn + imports + loading the
  numba cache) is included, as it is in every ``fpsom sweep --workers N``.
* ``dask-1`` / ``dask-2``: a LocalCluster on 127.0.0.1 with 1 or 2 worker
  processes (1 thread each, numba at 1 thread), started and warmed up before
  the clock starts (a standing cluster).
* ``store``: median time of one committed row (``ResultsStore.put``, one
  transaction, WAL, synchronous=FULL) next to the median compute time of a
  configuration; and an in-memory ``run_sweep`` against ``run_into_store``.

The machine's load average is printed before and after: on a shared machine
the ratios are only as good as the load was steady.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from fixedpoint_som.sweep import ResultsStore, sweep_context  # noqa: E402
from fixedpoint_som.sweep import configurations, run_sweep  # noqa: E402
from fixedpoint_som.sweep import run_into_store  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402


def _timed_store_run(ws, cfgs, n_random, **kw):
    with tempfile.TemporaryDirectory() as d:
        with ResultsStore(os.path.join(d, "s.sqlite")) as st:
            t = time.perf_counter()
            info = run_into_store(st, ws, cfgs, n_random, 0, **kw)
            dt = time.perf_counter() - t
            assert info["computed"] == len(cfgs)
            rows = list(st.rows(info["ctx_key"], cfgs))
    return dt, rows


def _warm(dask_worker=None):
    import numpy as np
    from fixedpoint_som.sweep import compute_chunk
    compute_chunk(Workspace(), 4, [(8, 8, 8)], 10, 0, 1)
    return int(np.int64(1))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--random", type=int, default=100000)
    ap.add_argument("--quick", action="store_true", help="a smaller grid (a smoke run)")
    ap.add_argument("--no-dask", action="store_true")
    a = ap.parse_args(argv)
    ws = Workspace()
    if a.quick:
        cfgs = configurations([6, 8], [10, 12], [10, 12], [12])
    else:
        cfgs = configurations([20, 24, 28, 32], [10, 12, 14, 16], [10, 12, 14, 16], [12])
    print(f"grid: {len(cfgs)} configurations, n in {sorted({c[0] for c in cfgs})}, --random {a.random}, "
          f"{a.repeats} repeats, {os.cpu_count()} cores")
    print(f"load average before: {os.getloadavg()}")
    list(run_sweep(ws, cfgs[:1], 10, 0))  # load numba's cache in this process
    ref = list(run_sweep(ws, cfgs, a.random, 0))
    times: dict[str, list[float]] = {}

    def record(name, dt, rows):
        assert rows == ref, f"{name}: rows differ from the serial run"
        times.setdefault(name, []).append(dt)

    clusters = {}
    if not a.no_dask:
        from distributed import Client, LocalCluster
        for k in (1, 2):
            c = LocalCluster(n_workers=k, threads_per_worker=1, host="127.0.0.1", processes=True,
                             dashboard_address="127.0.0.1:0", silence_logs=40)
            cl = Client(c, set_as_default=False)
            cl.run(_warm)
            clusters[k] = (c, cl)
    try:
        for _ in range(a.repeats):
            record("serial", *_timed_store_run(ws, cfgs, a.random, workers=1))
            record("local-1", *_pool1(ws, cfgs, a.random))
            record("local-2", *_timed_store_run(ws, cfgs, a.random, workers=2, threads=1))
            for k, (c, cl) in clusters.items():
                record(f"dask-{k}", *_timed_store_run(ws, cfgs, a.random, executor="dask",
                                                      scheduler=c.scheduler_address, threads=1))
    finally:
        for c, cl in clusters.values():
            cl.close()
            c.close()
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"\n{'executor':>10}  {'median s':>9}  {'s/config':>9}  runs")
    for k, v in med.items():
        print(f"{k:>10}  {v:9.3f}  {v / len(cfgs):9.4f}  " + ", ".join(f"{t:.3f}" for t in times[k]))
    print(f"\nspeed-up local 1 -> 2 workers: {med['local-1'] / med['local-2']:.2f}x")
    if "dask-1" in med:
        print(f"speed-up dask  1 -> 2 workers: {med['dask-1'] / med['dask-2']:.2f}x")
    print(f"local-2 vs serial: {med['serial'] / med['local-2']:.2f}x")
    starts = []
    for _ in range(a.repeats):
        t = time.perf_counter()
        _pool1(ws, cfgs[:1], 10, workers=2)
        starts.append(time.perf_counter() - t)
    print(f"local pool of 2: start-up + one tiny chunk {statistics.median(starts):.2f} s (median)")

    # the store's overhead per configuration
    put_t, mem_t, store_t = [], [], []
    with tempfile.TemporaryDirectory() as d:
        with ResultsStore(os.path.join(d, "s.sqlite")) as st:
            key = st.register(sweep_context(ws, a.random, 0))
            for row in ref:
                t = time.perf_counter()
                st.put(key, row)
                put_t.append(time.perf_counter() - t)
    for _ in range(a.repeats):
        t = time.perf_counter()
        list(run_sweep(ws, cfgs, a.random, 0))
        mem_t.append(time.perf_counter() - t)
        store_t.append(_timed_store_run(ws, cfgs, a.random, workers=1)[0])
    per_cfg = statistics.median(mem_t) / len(cfgs)
    print(f"\nstore: median commit of one row {statistics.median(put_t) * 1e3:.2f} ms "
          f"(WAL, synchronous=FULL, {len(put_t)} rows); median compute {per_cfg * 1e3:.1f} ms per configuration")
    print(f"store: in-memory run_sweep {statistics.median(mem_t):.3f} s, into the store "
          f"{statistics.median(store_t):.3f} s -> overhead "
          f"{(statistics.median(store_t) - statistics.median(mem_t)) / len(cfgs) * 1e3:.2f} ms per configuration")
    print(f"load average after: {os.getloadavg()}")


def _pool1(ws, cfgs, n_random, workers=1):
    """A pool of exactly one worker process (run_into_store treats workers=1 as serial).

    It gets the same chunks as the 2-worker pool, so only the number of workers differs.
    """
    from fixedpoint_som.sweep import execute as E
    with tempfile.TemporaryDirectory() as d:
        with ResultsStore(os.path.join(d, "s.sqlite")) as st:
            key = st.register(sweep_context(ws, n_random, 0))
            t = time.perf_counter()

            def commit(rows):
                for r in rows:
                    st.put(key, r)
            E.run_local(commit, ws, E.plan_chunks(cfgs, 2), n_random, 0, workers, 1)
            dt = time.perf_counter() - t
            rows = list(st.rows(key, cfgs))
    return dt, rows


if __name__ == "__main__":
    main()
