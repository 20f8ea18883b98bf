"""Two test workers share numba's on-disk cache: with the suite's lock no index entry is lost."""
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

WRITER = r"""
import sys
from numba.core import caching
if sys.argv[3] == "lock":
    import conftest
    conftest._lock_numba_cache()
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
