"""A newcomer's first run: ``fpsom reproduce --quick`` on a cold numba cache, then warm.

    python benchmarks/first_run.py [--warm-runs 1] [--top 15] [--list] [--cache DIR] [-- EXTRA FPSOM ARGS]

Cold: a fresh ``NUMBA_CACHE_DIR`` (nothing compiled).  Warm: the same directory again, every kernel
cached.  Each run is a new process, ``fpsom reproduce --quick -o <temporary directory>``, timed by wall
clock and CPU (user + system of the child).  Inside the child every top-level numba compilation is
timed (numba's ``numba:compile`` event; nested compilations count once, in their caller), which gives
the compile share of each run (of this process only: with ``--workers`` > 1, the default, the
sections' workers compile too, so read the cold CPU less the warm CPU, printed last); ``--top N`` lists the N kernels whose compilation took longest in the
cold run, with their number of compiled signatures (the candidates for fewer specialisations).  After the cold run the cache's index lists every
compiled specialisation (``benchmarks/specialisations.py``; ``--list`` the signatures of kernels
compiled more than once).  The specialisation count and the CPU times hardly depend on the host's
load; the wall times do: the load average before and after each run is printed beside them.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from benchmarks._common import machine  # noqa: E402
from benchmarks.specialisations import cached_signatures, report  # noqa: E402

# run in the child: count top-level compile time, then the CLI in-process
CHILD = r"""
import json, sys, time
from numba.core import event

class Compiles(event.Listener):
    def __init__(self):
        self.depth, self.t0, self.c0, self.seconds, self.cpu, self.count = 0, 0.0, 0.0, 0.0, 0.0, 0
        self.kernels = {}           # qualified name -> [seconds, signatures] of top-level compilations
    def on_start(self, ev):
        if self.depth == 0:
            self.t0, self.c0 = time.perf_counter(), time.process_time()
        self.depth += 1
    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            dt = time.perf_counter() - self.t0
            self.seconds += dt
            self.cpu += time.process_time() - self.c0
            self.count += 1
            d = (ev.data or {}).get("dispatcher")
            py = getattr(d, "py_func", None)
            name = f"{py.__module__}.{py.__qualname__}" if py is not None else "?"
            k = self.kernels.setdefault(name, [0.0, 0])
            k[0] += dt
            k[1] += 1

rec = Compiles()
event.register("numba:compile", rec)
from cli.main import main
code = 0
try:
    main(sys.argv[2:])
except SystemExit as e:
    code = e.code or 0
with open(sys.argv[1], "w") as f:
    json.dump({"compile_s": rec.seconds, "compile_cpu_s": rec.cpu, "compiles": rec.count, "code": code, "kernels": rec.kernels}, f)
sys.exit(code)
"""


def run_once(cache: str, args: list[str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="fpsom-first-run-") as tmp:
        stats = os.path.join(tmp, "stats.json")
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=ROOT)
        load0 = os.getloadavg()[0]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", CHILD, stats, "reproduce", "--quick", "-o",
                            os.path.join(tmp, "out"), *args], env=env, cwd=tmp, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if p.returncode != 0:
            sys.exit(f"fpsom reproduce --quick failed ({p.returncode}): {p.stderr.strip()[-500:]}")
        with open(stats) as f:
            s = json.load(f)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return {"wall_s": wall, "cpu_s": cpu, "load": (load0, os.getloadavg()[0]), **s}


def show(name: str, r: dict) -> None:
    print(f"{name:>5}: {r['wall_s']:7.1f} s wall, {r['cpu_s']:7.1f} s CPU; numba compiling {r['compile_s']:6.1f} s wall, "
          f"{r['compile_cpu_s']:6.1f} s CPU ({r['compiles']} top-level compilations) = "
          f"{100 * r['compile_cpu_s'] / max(r['cpu_s'], 1e-9):4.1f} % of the CPU time; "
          f"load average {r['load'][0]:.1f} -> {r['load'][1]:.1f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--warm-runs", type=int, default=1, help="warm runs after the cold one")
    ap.add_argument("--top", type=int, default=0, help="list the N kernels that took longest to compile (cold)")
    ap.add_argument("--list", action="store_true", help="the signatures of every kernel compiled more than once")
    ap.add_argument("--cache", help="numba cache directory to fill (kept; default: a temporary one)")
    ap.add_argument("extra", nargs="*", help="more fpsom reproduce arguments (after --)")
    a = ap.parse_args()
    print(machine())
    with tempfile.TemporaryDirectory(prefix="fpsom-numba-cache-") as tmp:
        cache = a.cache or tmp
        if os.path.isdir(cache) and os.listdir(cache):
            sys.exit(f"{cache} is not empty: the cold run needs an empty numba cache")
        cold = run_once(cache, a.extra)
        show("cold", cold)
        for name, (sec, sigs) in sorted(cold["kernels"].items(), key=lambda kv: -kv[1][0])[:a.top]:
            print(f"       {sec:6.1f} s  {sigs:2d} signature(s)  {name}")
        report(cached_signatures(cache), a.list)
        for _ in range(a.warm_runs):
            warm = run_once(cache, a.extra)
            show("warm", warm)
            print(f"cold CPU - warm CPU: {cold['cpu_s'] - warm['cpu_s']:.1f} s = "
                  f"{100 * (cold['cpu_s'] - warm['cpu_s']) / max(cold['cpu_s'], 1e-9):.0f} % of the cold run "
                  f"(the compile share also with --workers > 1, whose workers' compilations the events above miss)")


if __name__ == "__main__":
    main()
