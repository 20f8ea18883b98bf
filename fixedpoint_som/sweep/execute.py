"""Running a sweep into a results store: serially, on local worker processes, or on Dask.

The unit of work is a *chunk*: one n and a list of resolution triples
(:func:`fixedpoint_som.sweep.iter_group`), so the float table, test set and
e^LA of each n are computed once per chunk.  A row depends only on its
configuration and the sweep context (never on the chunking, the executor or
the number of threads), so every executor fills the store with the same
rows, and the output rendered from the store is the same bytes.

Executors
---------
``serial`` (``workers=1``)
    in this process; each row is committed the moment it is computed.
``local`` (``workers >= 2``)
    :class:`concurrent.futures.ProcessPoolExecutor` with the *spawn* start
    method (no fork of a process that runs numba's threads); each worker sets
    numba to ``threads`` threads (default: cores // workers).  A chunk's rows
    are committed as the chunk finishes.
``dask``
    ``distributed.Client(scheduler)``; chunks are submitted as tasks and
    committed as they complete.  The package must be importable on the
    workers (same version: the package version is part of the row key, and
    each chunk checks it).

Only this (the client) process writes to the store.
"""
from __future__ import annotations

import math
import os
import re
import signal

from fixedpoint_som.sweep.store import ResultsStore, sweep_context
from fixedpoint_som.sweep.grid import group_by_n, iter_group

EXECUTORS = ("local", "dask")


def compute_chunk(ws, n: int, triples, n_random: int, seed: int, numba_threads: int | None = None,
                  expect_version: str | None = None) -> list[dict]:
    """Rows of one chunk (one n, several (r_w, r_theta, r_A)); runs on a worker.

    ``expect_version`` guards against a cluster running another package
    version than the client (its rows would be stored under the wrong key).
    """
    from fixedpoint_som import __version__
    if expect_version is not None and expect_version != __version__:
        raise RuntimeError(f"worker runs fixedpoint_som {__version__}, the client {expect_version}")
    if numba_threads:
        import numba
        numba.set_num_threads(max(1, min(int(numba_threads), numba.config.NUMBA_NUM_THREADS)))
    return list(iter_group(ws, n, [tuple(t) for t in triples], n_random, seed))


def plan_chunks(configs, workers: int, max_chunk: int | None = None) -> list[tuple[int, list]]:
    """Split configurations into chunks of one n each, in sweep order.

    With one worker each n is one chunk.  With several, a group is split
    into pieces of at most ``max_chunk`` triples (default: enough pieces for
    about four tasks per worker, at least 4 triples each) so the workers stay
    busy when there are few values of n.
    """
    groups = group_by_n(configs)
    total = sum(len(t) for _, t in groups)
    if max_chunk is None:
        max_chunk = total if workers <= 1 else max(4, math.ceil(total / (4 * workers)))
    max_chunk = max(1, int(max_chunk))
    out = []
    for n, triples in groups:
        for i in range(0, len(triples), max_chunk):
            out.append((n, triples[i:i + max_chunk]))
    return out


def _default_threads(workers: int) -> int:
    return max(1, (os.cpu_count() or 1) // max(1, workers))


def run_into_store(store: ResultsStore, ws, configs, n_random: int, seed: int, executor: str = "local",
                   workers: int = 1, scheduler: str | None = None, threads: int | None = None,
                   max_chunk: int | None = None, progress=None, dask_timeout: float = 20.0) -> dict:
    """Compute every configuration not yet in ``store`` and commit each row as it arrives.

    Parameters
    ----------
    store : ResultsStore
    ws : Workspace
    configs : list of (n, r_w, r_theta, r_A)
    n_random, seed : int
        The error protocol's random points and their seed.
    executor : {'local', 'dask'}
        ``local`` runs serially when ``workers`` is 1, else on a process pool.
    workers : int
        Local worker processes (0: one per core).  Ignored for dask.
    scheduler : str
        Dask scheduler address (``tcp://host:8786``); required for dask.
    threads : int, optional
        numba threads per worker process (default cores // workers locally,
        the workers' own setting on Dask).
    max_chunk : int, optional
        Most triples per task; see :func:`plan_chunks`.
    progress : callable(int), optional
        Called with the number of configurations finished (first with the
        number already in the store).
    dask_timeout : float
        Seconds to wait for the Dask scheduler.

    Returns
    -------
    dict with ``ctx_key``, ``total``, ``skipped`` (already in the store) and ``computed``.
    """
    from fixedpoint_som import __version__
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; choose {', '.join(EXECUTORS)}")
    configs = [tuple(int(v) for v in c) for c in configs]
    key = store.register(sweep_context(ws, n_random, seed))
    done = store.finished(key)
    pending = [c for c in configs if c not in done]
    skipped = len(configs) - len(pending)
    if progress and skipped:
        progress(skipped)
    info = {"ctx_key": key, "total": len(configs), "skipped": skipped, "computed": 0}

    def commit(rows):
        for row in rows:
            store.put(key, row)
            info["computed"] += 1
            if progress:
                progress(1)

    if not pending:
        return info
    if executor == "dask":
        if not scheduler:
            raise SchedulerMissing()
        _run_dask(commit, ws, pending, max_chunk, n_random, seed, scheduler, threads, __version__,
                  dask_timeout)
        return info
    workers = int(workers)
    if workers < 0:
        raise WorkerCountError(workers)
    if workers == 0:
        workers = os.cpu_count() or 1
    if workers == 1:
        for n, triples in group_by_n(pending):
            for row in iter_group(ws, n, triples, n_random, seed):
                commit([row])
        return info
    run_local(commit, ws, plan_chunks(pending, workers, max_chunk), n_random, seed, workers,
               threads or _default_threads(workers))
    return info


PARENT_POLL_S = 0.5


def watch_parent(parent_pid: int) -> None:
    """Make this worker process exit when the sweep process ``parent_pid`` dies (even by SIGKILL).

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, so the kernel kills the worker with its
    parent.  Everywhere (and as a second line): a daemon thread that polls the parent id
    every :data:`PARENT_POLL_S` seconds and kills the process (SIGKILL) once it has changed
    (the worker was re-parented); it runs whenever the worker's computation lets the GIL go,
    between kernel calls at the latest.
    """
    import threading
    if os.getppid() != parent_pid:
        os.kill(os.getpid(), signal.SIGKILL)
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)      # PR_SET_PDEATHSIG = 1
        if os.getppid() != parent_pid:                   # died between the check and the prctl
            os.kill(os.getpid(), signal.SIGKILL)
    except (OSError, AttributeError, ImportError):
        pass

    def poll():
        import time
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != parent_pid:
                os.kill(os.getpid(), signal.SIGKILL)
    threading.Thread(target=poll, name="fpsom-parent-watch", daemon=True).start()


def run_local(commit, ws, chunks, n_random, seed, workers, threads):
    """Compute ``chunks`` on ``workers`` spawned processes (``threads`` numba threads each); ``commit(rows)`` each."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool
    ctx = mp.get_context("spawn")
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=watch_parent,
                                 initargs=(os.getpid(),)) as pool:
            futs = {pool.submit(compute_chunk, ws, n, triples, n_random, seed, threads) for n, triples in chunks}
            try:
                while futs:
                    finished, futs = wait(futs, return_when=FIRST_COMPLETED)
                    for f in finished:
                        commit(f.result())
            except BaseException:
                for f in futs:
                    f.cancel()
                raise
    except BrokenProcessPool:
        raise WorkerDied() from None


SCHEDULER_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(?:[A-Za-z0-9._-]+|\[[0-9A-Fa-f:.]+\]):[0-9]{1,5}/?")


def _run_dask(commit, ws, pending, max_chunk, n_random, seed, scheduler, threads, version, timeout):
    if not SCHEDULER_ADDRESS.fullmatch(str(scheduler)):
        raise SchedulerAddressError(scheduler)
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise DaskMissing() from None
    try:
        client = Client(scheduler, timeout=f"{float(timeout)}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnreachable(scheduler, f"{exc.__class__.__name__}: {exc}") from None
    try:
        slots = sum(client.nthreads().values()) or 1
        chunks = plan_chunks(pending, slots, max_chunk)
        wsf = client.scatter(ws, broadcast=True)
        futs = [client.submit(compute_chunk, wsf, n, triples, n_random, seed, threads, version, pure=False)
                for n, triples in chunks]
        try:
            for fut in as_completed(futs, loop=client.loop):
                commit(fut.result())
                fut.release()
        except BaseException:
            client.cancel(futs)
            raise
    finally:
        client.close()


def render_from_store(store: ResultsStore, ctx_key: str, configs) -> list[dict]:
    """The rows of ``configs`` from the store, verified, in configuration order."""
    return list(store.rows(ctx_key, configs))


class SweepError(ValueError):
    """A sweep that cannot run or continue (bad store, lost worker, unreachable cluster).

    The subclasses below carry the facts (paths, values); their messages speak of the
    sweep, not of command-line flags (the CLI words them as flags, cli/errors.py).
    """


class SchedulerMissing(SweepError):
    """The Dask executor was chosen without a scheduler address."""

    def __init__(self):
        super().__init__("the dask executor needs a scheduler address (e.g. tcp://127.0.0.1:8786)")


class SchedulerAddressError(SweepError):
    """A Dask scheduler ``address`` that is not of the form [PROTOCOL://]HOST:PORT."""

    def __init__(self, address):
        text = repr(str(address))
        super().__init__(f"a Dask scheduler address is [tcp://]HOST:PORT, got {text[:60]}")
        self.address = address


class SchedulerUnreachable(SweepError):
    """No Dask scheduler answers at ``address`` (``reason``: the connection error)."""

    def __init__(self, address, reason: str):
        super().__init__(f"cannot reach the Dask scheduler at {address} ({reason})")
        self.address, self.reason = address, reason


class DaskMissing(SweepError):
    """The Dask executor was chosen but dask.distributed is not installed."""

    def __init__(self):
        super().__init__("the dask executor needs dask.distributed: pip install 'fixedpoint_som[dask]'")


class WorkerCountError(SweepError):
    """A negative number of local worker processes (``workers``)."""

    def __init__(self, workers):
        super().__init__(f"the number of worker processes must be >= 0, got {workers}")
        self.workers = workers


class WorkerDied(SweepError):
    """A local worker process died; the rows finished before are in the store."""

    def __init__(self):
        super().__init__("a sweep worker process died; the finished rows are in the store")


class StoreIsOutput(SweepError):
    """The results store and the output file are the same ``path``."""

    def __init__(self, path):
        super().__init__(f"the results store and the output are the same file {path}")
        self.path = path


class NoStoreToResume(SweepError):
    """Resuming was asked for a sweep with no store (``path`` None: none named; else: absent)."""

    def __init__(self, path=None):
        super().__init__("resuming needs a results store" if path is None else
                         f"no results store at {path} to resume")
        self.path = path


class SweepStopped(SweepError):
    """A worker's or the cluster's failure (``cause``: its class name and first line); rows so far kept."""

    def __init__(self, cause: str):
        super().__init__(f"sweep stopped ({cause}); the finished rows are in the store")
        self.cause = cause


def sweep_rows(ws, configs, n_random: int, seed: int, out: str | None = None, store_path: str | None = None,
               resume: bool = False, executor: str = "local", workers: int = 1, scheduler: str | None = None,
               progress=None, note=None, kind=None) -> list[dict]:
    """What ``fpsom sweep`` does: fill the store (skipping finished rows), return the rows in order.

    ``kind``: a table kind (:class:`fixedpoint_som.kinds.TableKind`) whose rows to compute, by its
    ``sweep_into_store`` (a vertex kind: :func:`fixedpoint_som.sweep.kinds.kind_into_store`, the
    same store under the kind's own context, computed in this process); None: the paper's table
    (:func:`run_into_store` on ``executor``).

    The store is ``store_path``, else ``<out>.sqlite`` next to the output
    file; with neither (output to stdout) a temporary store is used and
    removed afterwards.  ``resume`` insists that the store already exists
    (so a mistyped path does not silently start from scratch).  ``note`` is
    called with one-line messages for stderr.
    """
    import tempfile
    from fixedpoint_som.sweep.store import default_store_path
    path = store_path or default_store_path(out)
    if path and out and out != "-" and os.path.abspath(path) == os.path.abspath(out):
        raise StoreIsOutput(out)
    if resume and not path:
        raise NoStoreToResume()
    if resume and not os.path.exists(path):
        raise NoStoreToResume(path)
    tmpdir = None
    if path is None:
        tmpdir = tempfile.TemporaryDirectory(prefix="fpsom-sweep-")
        path = os.path.join(tmpdir.name, "sweep.sqlite")
    try:
        with ResultsStore(path) as store:
            def prog(k):
                if progress:
                    progress(k)
            into = run_into_store if kind is None else kind.sweep_into_store
            info = _guarded(into, store, ws, configs, n_random, seed, executor=executor, workers=workers,
                            scheduler=scheduler, progress=prog)
            rows = render_from_store(store, info["ctx_key"], configs)
            if note and tmpdir is None:   # only once every row is verified: an error stays one line
                label = kind.name + ": " if kind is not None and kind.kind_column else ""
                note(f"store {path}: {label}{info['skipped']} of {info['total']} "
                     f"configurations already "
                     f"finished, {info['computed']} computed")
            return rows
    finally:
        if tmpdir is not None:
            tmpdir.cleanup()


def _guarded(fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except (ValueError, OSError, ArithmeticError, KeyboardInterrupt):
        raise
    except Exception as exc:  # a worker's or the cluster's failure: one line, rows so far are kept
        msg = str(exc).splitlines()[0] if str(exc) else ""
        raise SweepStopped(f"{exc.__class__.__name__}: {msg}") from None
