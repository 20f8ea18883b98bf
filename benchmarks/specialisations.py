"""How many numba specialisations a command compiles, and its CPU time, on an empty kernel cache.

    python benchmarks/specialisations.py [--cache DIR] [--list] [--warm] -- ARGS...

runs ``python ARGS...`` (e.g. ``-m cli.main reproduce --quick -o /tmp/r`` or
``-m pytest -q -n 0 tests/lookup``) with ``NUMBA_CACHE_DIR`` set to a fresh directory (or ``--cache
DIR``: a second run on the same directory is the warm run), then counts the compiled signatures of
every kernel in that directory's cache indexes (``*.nbi``): one entry per specialisation, whichever
process compiled it (CLI subprocesses and test workers included).  The count does not depend on the
host's load; the CPU time (user + system of every child process) barely does; the wall time does,
and is printed with the load average beside it.  ``--list`` prints every signature of the kernels
compiled more than once (the candidates for a type fixed at the public API); ``--warm`` runs the
command again on the cache it filled and prints the compile share (cold CPU less warm CPU).
"""
from __future__ import annotations

import argparse
import os
import pickle
import re
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cached_signatures(cache: str) -> dict[str, list]:
    """Kernel name -> its signatures, from every numba cache index under ``cache``."""
    out: dict[str, list] = {}
    for base, _, files in os.walk(cache):
        for name in files:
            if not name.endswith(".nbi"):
                continue
            with open(os.path.join(base, name), "rb") as f:
                pickle.load(f)                      # numba version
                _, overloads = pickle.loads(f.read())
            kernel = re.sub(r"-\d+\.py\d+\.nbi$", "", name)          # module.function
            pkg = re.sub(r"_[0-9a-f]{40}$", "", os.path.basename(base))  # package directory (hash dropped)
            key = f"{pkg}.{kernel}"
            out.setdefault(key, []).extend(k[0] for k in overloads)
    return out


def run(args: list[str], cache: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    env["PYTHONPATH"] = os.pathsep.join([ROOT, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    load0 = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, *args], env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"code": p.returncode, "wall_s": wall, "load": (load0, os.getloadavg()[0]),
            "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)}


def _parts(sig) -> list[str]:
    """The argument types of a signature, each a string (a named tuple's fields spelt out)."""
    out = []
    for t in sig:
        fields = getattr(t, "types", None)
        if fields is not None and hasattr(t, "instance_class"):
            out += [f"{t.instance_class.__name__}.{f}: {ft}" for f, ft in zip(t.fields, fields)]
        else:
            out.append(str(t))
    return out


def differences(sigs: list) -> list[str]:
    """Each signature shortened to the arguments in which the signatures differ (numbered from 0)."""
    parts = [_parts(s) for s in sigs]
    if len({len(p) for p in parts}) != 1:
        return [", ".join(p) for p in parts]
    keep = [i for i in range(len(parts[0])) if len({p[i] for p in parts}) > 1]
    return ["; ".join(f"[{i}] {p[i]}" for i in keep) for p in parts]


def report(sigs: dict[str, list], show_all: bool) -> None:
    total = sum(len(v) for v in sigs.values())
    print(f"{len(sigs)} kernels compiled, {total} specialisations")
    for name, s in sorted(sigs.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        if len(s) > 1:
            print(f"  {len(s):3d}  {name}")
            if show_all:
                for sig in differences(s):
                    print(f"         {sig}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", help="numba cache directory (default: a fresh temporary one)")
    ap.add_argument("--list", action="store_true", help="print the signatures of kernels compiled more than once")
    ap.add_argument("--warm", action="store_true", help="then run it again on the cache it filled (the warm run)")
    ap.add_argument("args", nargs="+", help="python arguments (after --)")
    a = ap.parse_args()
    sys.path.insert(0, ROOT)
    from benchmarks._common import machine
    print(machine())
    with tempfile.TemporaryDirectory(prefix="fpsom-numba-cache-") as tmp:
        cache = a.cache or tmp
        before = sum(len(v) for v in cached_signatures(cache).values()) if os.path.isdir(cache) else 0
        r = run(a.args, cache)
        show("first" if before else "cold", a.args, r, before)
        report(cached_signatures(cache), a.list)
        if a.warm:
            w = run(a.args, cache)
            show("warm", a.args, w, sum(len(v) for v in cached_signatures(cache).values()))
            print(f"compiling: {r['cpu_s'] - w['cpu_s']:.1f} s CPU of the cold run's {r['cpu_s']:.1f} s "
                  f"({100 * (r['cpu_s'] - w['cpu_s']) / max(r['cpu_s'], 1e-9):.0f} %)")
    sys.exit(r["code"])


def show(name: str, args: list[str], r: dict, before: int) -> None:
    print(f"{name}: python {' '.join(args)}: exit {r['code']}; {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU "
          f"(user + system); load average {r['load'][0]:.1f} -> {r['load'][1]:.1f}; "
          f"{before} specialisations cached before")


if __name__ == "__main__":
    main()
