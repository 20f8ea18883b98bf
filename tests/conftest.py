"""Shared fixtures and the marker rules of the suite.

Markers (registered in pyproject.toml, ``--strict-markers``):

* ``slow`` -- subprocess kill tests (tests/cli/test_faults.py), ``reproduce``, the longest
  end-to-end runs, and every hypothesis test (marked here, by
  :func:`pytest_collection_modifyitems`, so a new property test needs no decorator).
  ``python -m pytest -q -n 2 --dist loadfile -m "not slow and not toolchain"`` is the inner loop;
  without ``-m`` it runs all (README, "Running the tests").
* ``toolchain`` -- needs gcc, arm-none-eabi-gcc or qemu-system-arm (the test skips with the
  tool's name when it is absent).  ``-m "not toolchain"`` leaves them out.

Tables (session-scoped, built once per run, shared read-only: do not modify one in a test;
copy it first).  All on the default workspace:

* ``ws`` -- ``Workspace()``.
* ``float_table(shape)`` -- the converged float table of section 4 (``build_converged``).
* ``fixed_table(shape, r_w, r_theta, r_A)`` -- the converged table quantised (``build_table``).
* ``saved_table(shape, r_w, r_theta, r_A)`` -- that table saved to a file; returns its path.

``shape`` is an int n (n^3 neurons) or a triple, as in the library.  The firmware tests'
tables with saturating entries and scattered prototypes are in :mod:`naive.firmware_tables`.

Two workers (``-n 2``, pytest-xdist, the README's test command) share numba's on-disk cache: an
index's read-modify-write is not atomic, so the library serialises each kernel's index and data
accesses across processes with an advisory file lock beside its index
(``fixedpoint_som.fileio.lock_numba_cache``, installed when a stage with kernels is imported).
"""
from __future__ import annotations

import functools
import os

import pytest


def _lock_numba_cache():
    """The library's lock (``fixedpoint_som.fileio.lock_numba_cache``, installed by every import of a stage
    with kernels); called here too so a worker holds it before anything is imported."""
    from fixedpoint_som.fileio import lock_numba_cache
    lock_numba_cache()


def pytest_configure(config):
    if os.environ.get("PYTEST_XDIST_WORKER"):
        _lock_numba_cache()


def pytest_collection_modifyitems(config, items):
    slow = pytest.mark.slow
    for item in items:
        fn = getattr(item, "obj", None)
        if getattr(fn, "is_hypothesis_test", False) and "slow" not in item.keywords:
            item.add_marker(slow)


def _key(shape):
    return shape if isinstance(shape, int) else tuple(int(v) for v in shape)


@functools.lru_cache(maxsize=None)
def _workspace():
    from fixedpoint_som.robot import Workspace
    return Workspace()


@functools.lru_cache(maxsize=None)
def _float_table(shape):
    from fixedpoint_som.table import build_converged
    return build_converged(_workspace(), shape)


@functools.lru_cache(maxsize=None)
def _fixed_table(shape, r_w, r_theta, r_A):
    from fixedpoint_som.table import quantise_table
    return quantise_table(_float_table(shape), r_w, r_theta, r_A)


@pytest.fixture(scope="session")
def ws():
    """The default workspace (the validated cube of the README)."""
    return _workspace()


@pytest.fixture(scope="session")
def float_table():
    """Factory: ``float_table(shape)`` -> the converged FloatTable (cached for the session)."""
    return lambda shape: _float_table(_key(shape))


@pytest.fixture(scope="session")
def fixed_table():
    """Factory: ``fixed_table(shape, r_w, r_theta, r_A)`` -> FixedTable (cached for the session)."""
    return lambda shape, r_w, r_theta, r_A: _fixed_table(_key(shape), int(r_w), int(r_theta), int(r_A))


@pytest.fixture(scope="session")
def saved_table(tmp_path_factory):
    """Factory: ``saved_table(shape, r_w, r_theta, r_A)`` -> path of that table saved (once per session)."""
    from fixedpoint_som.table import save_table
    root = tmp_path_factory.mktemp("tables")
    made = {}

    def make(shape, r_w, r_theta, r_A):
        key = (_key(shape), int(r_w), int(r_theta), int(r_A))
        if key not in made:
            name = "x".join(map(str, key[0])) if isinstance(key[0], tuple) else str(key[0])
            path = root / f"t{name}_{key[1]}_{key[2]}_{key[3]}.npz"
            save_table(_fixed_table(*key), path)
            made[key] = path
        return made[key]
    return make

# the optimiser's on-disk error-model cache (fixedpoint_som.optimum.cache): a fresh directory per run
import os as _os  # noqa: E402
import tempfile as _tempfile  # noqa: E402
_os.environ.setdefault("FPSOM_CACHE_DIR", _tempfile.mkdtemp(prefix="fpsom-test-cache-"))
