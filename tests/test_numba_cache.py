"""Processes share numba's on-disk cache (test workers, sweep workers, two commands): with the library's lock
(fixedpoint_som.fileio.lock_numba_cache) no index entry is lost."""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

WRITER = r"""
import sys
from numba.core import caching
if sys.argv[3] == "lock":
    import fixedpoint_som.formats   # installs fixedpoint_som.fileio.lock_numba_cache
f = caching.IndexDataCacheFile(sys.argv[1], "kernel", ("stamp", 1))
for i in range(int(sys.argv[4])):
    f.save((sys.argv[2], i), b"x" * 2000)
"""


def _race(tmp_path, mode, n=60):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([HERE, os.path.dirname(HERE)]))
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path), who, mode, str(n)], env=env)
             for who in ("gw0", "gw1")]
    assert all(p.wait(timeout=120) == 0 for p in procs)
    from numba.core import caching
    f = caching.IndexDataCacheFile(str(tmp_path), "kernel", ("stamp", 1))
    index = f._load_index()
    # every key is in the index, and each data file is named by exactly one key
    return len(index), len(set(index.values()))


def test_locked_cache_keeps_every_entry_of_two_concurrent_writers(tmp_path):
    assert _race(tmp_path, "lock") == (120, 120)


def test_every_process_that_loads_a_kernel_holds_the_lock():
    """Importing any stage with kernels installs the lock (a sweep's worker process, reproduce, a second command)."""
    code = ("import fixedpoint_som.lookup; from numba.core import caching; "
            "print(getattr(caching.IndexDataCacheFile, '_fpsom_locked', False))")
    env = dict(os.environ, PYTHONPATH=os.path.dirname(HERE))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "True", out.stderr
