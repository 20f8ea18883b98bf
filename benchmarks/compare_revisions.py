"""Benchmarks of two checkouts side by side in one run: medians and the ratio new / old.

Usage:
    python benchmarks/compare_revisions.py OLD NEW [--rounds 3] [--bench lookup,sweep,learning]
                                           [--scale 1] [--order abba]

OLD and NEW are two checkouts of the repository (e.g. the pre-change commit and the
branch), each with its own virtualenv in ``.venv`` (``--python-old/--python-new`` to
point elsewhere).  Every benchmark runs in each tree with that tree's interpreter and
that tree's own script (their imports may differ), alternately -- old, new, new, old,
... (``--order abba``, the default, cancels a linear drift of the shared host's
speed; ``ab`` is plain alternation) -- for ``--rounds`` rounds.  From each run the
figures the script prints are parsed; the report gives, per figure, the median of
each tree, the ratio new / old, which way is better, and the load average around
the runs.  Read the ratios, not the absolute figures: they come from one run.

Benchmarks (sizes are small by default, so one comparison takes a few minutes;
``--scale S`` multiplies every size, e.g. ``--scale 10`` for the scripts' defaults):

* ``lookup``: ``benchmarks/lookup_speed.py --queries 10^6 S --repeats 3 --no-c``:
  lookups/s per core of the grid API, the grid kernel and the walk kernel, and of
  the grid API on all cores;
* ``sweep``: ``benchmarks/sweep_throughput.py --configs 10 S --random 2 10^4 S``:
  the median seconds per configuration (n = 40);
* ``learning``: the learning step of each tree (``Learner(...).run(k)``, as
  ``benchmarks/learning_speed.py`` times it, which has no size options): steps/s
  of a 20^3 map in float and in int mode after a warm-up: 20000 S steps from
  t = 0 and 4 10^5 S from t = 0.5 T of the 500-steps-per-neuron schedule;
* ``search``: ``benchmarks/learning_search.py --queries 20000 S --repeats 3``:
  queries/s of the exact bucket winner search of an off-grid table;
* ``learning_speed`` (not in the default set; minutes per run):
  ``benchmarks/learning_speed.py --skip-train``, every steps/s it prints.

Before timing, the options passed to a script are checked against the ``--help``
of both trees' scripts, so both measure the same quantity at the same sizes.  One
untimed run per tree (``--warmup``) first fills numba's cache and the cached tables.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

LEARN_DRIVER = r"""
import sys, time
sys.path.insert(0, ".")
try:
    from fixedpoint_som.robot import Workspace
except ImportError:
    from fixedpoint_som.workspace import Workspace
from fixedpoint_som.learning import LearnConfig, Learner
ws = Workspace()
n, k = 20, int(sys.argv[1])
T = 500 * n ** 3
for mode in ("float", "int"):
    lr = Learner(ws, LearnConfig(shape=(n, n, n), steps=T, mode=mode))
    lr.run(2000)                            # compile / warm-up
    for frac, steps in ((0.0, k), (0.5, 20 * k)):   # late steps are ~50x cheaper (small windows)
        lr.t = int(frac * T)
        t = time.perf_counter()
        lr.run(steps)
        print(f"RATE {mode} t={frac:.1f}T {steps / (time.perf_counter() - t):.3f}")
"""


class Bench:
    """One benchmark: the command in a tree and how to read its figures.

    ``figures(stdout)`` returns {name: value}; ``higher`` says whether a larger value is better.
    """

    def __init__(self, name, script, args, figures, higher, code=None):
        self.name, self.script, self.args, self.figures, self.higher, self.code = (
            name, script, args, figures, higher, code)

    def command(self, python):
        if self.code is not None:
            return [python, "-c", self.code, *self.args]
        return [python, self.script, *self.args]


def _lookup_figures(out):
    figs, section = {}, None
    for line in out.splitlines():
        m = re.match(r"^(\d+) threads?:", line)
        if m:
            section = int(m.group(1))
            continue
        m = re.match(r"^\s+(grid API|grid kernel|walk kernel)\s+([\d.]+) M lookups/s", line)
        if m and section is not None and (section == 1 or m.group(1) == "grid API"):
            label = f"{m.group(1)}, {'1 thread' if section == 1 else f'{section} threads'} (M lookups/s)"
            figs[label] = float(m.group(2))
    return figs


def _sweep_figures(out):
    m = re.search(r"median ([\d.]+) ms per configuration", out)
    return {"sweep, median per configuration (ms)": float(m.group(1))} if m else {}


def _learning_figures(out):
    return {f"learning 20^3 {m.group(1)} at {m.group(2)} (steps/s)": float(m.group(3))
            for m in re.finditer(r"^RATE (\w+) (\S+) ([\d.]+)$", out, re.MULTILINE)}


def _search_figures(out):
    m = re.search(r"^exact: .*?\((\d+) queries/s", out, re.MULTILINE)
    return {"exact winner search (queries/s)": float(m.group(1))} if m else {}


def _learning_speed_figures(out):
    figs = {}
    for line in out.splitlines():
        m = re.match(r"^(\d+\^3 \w+)\s+steps/s\s+(.*)$", line)
        if m:
            for t, v in re.findall(r"(t=[\d.]+T): ([\d,]+)", m.group(2)):
                figs[f"{m.group(1)} {t} (steps/s)"] = float(v.replace(",", ""))
        m = re.match(r"^(20\^3 \w+)\s+whole run .*= ([\d,]+) steps/s", line)
        if m:
            figs[f"{m.group(1)} whole run (steps/s)"] = float(m.group(2).replace(",", ""))
    return figs


def benches(scale):
    def s(v):
        return str(max(1, round(v * scale)))

    return {
        "lookup": Bench("lookup", "benchmarks/lookup_speed.py",
                        ["--queries", s(1_000_000), "--repeats", "3", "--brute-queries", s(1000), "--no-c"],
                        _lookup_figures, True),
        "sweep": Bench("sweep", "benchmarks/sweep_throughput.py", ["--configs", s(10), "--random", s(20_000)],
                       _sweep_figures, False),
        "learning": Bench("learning", None, [s(20_000)], _learning_figures, True, code=LEARN_DRIVER),
        "search": Bench("search", "benchmarks/learning_search.py", ["--queries", s(20_000), "--repeats", "3"],
                        _search_figures, True),
        "learning_speed": Bench("learning_speed", "benchmarks/learning_speed.py", ["--skip-train"],
                                _learning_speed_figures, True),
    }


def check_options(bench, trees):
    """Refuse a benchmark whose options one tree's script does not know (compare its --help)."""
    if bench.code is not None:
        return
    opts = [a for a in bench.args if a.startswith("--")]
    for label, (root, py) in trees.items():
        p = subprocess.run([py, bench.script, "--help"], cwd=root, capture_output=True, text=True, check=False)
        missing = [o for o in opts if o not in p.stdout]
        if p.returncode != 0 or missing:
            raise SystemExit(f"{bench.name}: {label} tree's {bench.script} lacks {missing or '--help'}:\n"
                             f"{p.stdout}{p.stderr}")


def run_once(bench, root, py, timeout):
    env = dict(os.environ, PYTHONPATH=str(root))
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    p = subprocess.run(bench.command(py), cwd=root, capture_output=True, text=True, env=env, timeout=timeout,
                       check=False)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{bench.name} failed in {root}:\n{p.stdout}\n{p.stderr}")
    figs = bench.figures(p.stdout)
    if not figs:
        raise SystemExit(f"{bench.name}: no figure found in the output of {root}:\n{p.stdout}")
    return figs, (load0 + os.getloadavg()[0]) / 2, wall


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old", type=Path, help="checkout of the old revision (with .venv)")
    ap.add_argument("new", type=Path, help="checkout of the new revision (with .venv)")
    ap.add_argument("--python-old", help="interpreter of the old tree (default OLD/.venv/bin/python)")
    ap.add_argument("--python-new", help="interpreter of the new tree (default NEW/.venv/bin/python)")
    ap.add_argument("--bench", default="lookup,sweep,learning,search",
                    help="comma-separated: lookup, sweep, learning, search, learning_speed")
    ap.add_argument("--rounds", type=int, default=3, help="runs per tree and benchmark (medians reported)")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every benchmark size")
    ap.add_argument("--order", choices=["abba", "ab"], default="abba",
                    help="abba: old new, new old, ... (cancels a linear drift); ab: old new, old new, ...")
    ap.add_argument("--warmup", type=int, default=1,
                    help="untimed runs per tree first (fill numba's and the tables' caches on disk)")
    ap.add_argument("--timeout", type=float, default=3600, help="seconds per run")
    a = ap.parse_args(argv)
    trees = {}
    for label, root, py in (("old", a.old, a.python_old), ("new", a.new, a.python_new)):
        root = root.resolve()
        py = py or str(root / ".venv" / "bin" / "python")
        if not os.path.exists(py):
            raise SystemExit(f"no interpreter {py} for the {label} tree")
        trees[label] = (root, py)
    table = benches(a.scale)
    chosen = [b.strip() for b in a.bench.split(",") if b.strip()]
    unknown = [b for b in chosen if b not in table]
    if unknown:
        raise SystemExit(f"unknown benchmark(s) {unknown}; choose from {sorted(table)}")
    print(f"old: {trees['old'][0]} ({_describe(trees['old'][0])})")
    print(f"new: {trees['new'][0]} ({_describe(trees['new'][0])})")
    print(f"{os.cpu_count()} logical cores; load average at start {os.getloadavg()[0]:.2f}; "
          f"{a.rounds} rounds, order {a.order}, scale {a.scale:g}")
    for name in chosen:
        bench = table[name]
        check_options(bench, trees)
        shown = bench.args if bench.code is None else [f"steps={bench.args[0]}"]
        print(f"\n== {name}: {bench.script or 'learning step driver'} {' '.join(shown)}", flush=True)
        vals = {"old": {}, "new": {}}
        loads = {"old": [], "new": []}
        for _ in range(a.warmup):
            for label in ("old", "new"):
                run_once(bench, *trees[label], a.timeout)
        for r in range(a.rounds):
            order = ("old", "new") if a.order == "ab" or r % 2 == 0 else ("new", "old")
            for label in order:
                figs, load, wall = run_once(bench, *trees[label], a.timeout)
                loads[label].append(load)
                for k, v in figs.items():
                    vals[label].setdefault(k, []).append(v)
                print(f"  round {r} {label}: {wall:6.1f} s, load {load:.2f}: "
                      + "; ".join(f"{k} {v:g}" for k, v in figs.items()), flush=True)
        print(f"  {'figure':52s} {'old':>12s} {'new':>12s} {'new/old':>8s}")
        for k in vals["old"]:
            if k not in vals["new"]:
                print(f"  {k:52s} only in the old tree's output")
                continue
            o, n = statistics.median(vals["old"][k]), statistics.median(vals["new"][k])
            better = "higher is better" if bench.higher else "lower is better"
            print(f"  {k:52s} {o:12.4g} {n:12.4g} {n / o:8.3f}  ({better})")
        print(f"  load average during the runs: old median {statistics.median(loads['old']):.2f}, "
              f"new median {statistics.median(loads['new']):.2f}")
    print(f"\nload average at end {os.getloadavg()[0]:.2f}")


def _describe(root):
    p = subprocess.run(["git", "-C", str(root), "log", "-1", "--format=%h %s"], capture_output=True, text=True,
                       check=False)
    return p.stdout.strip()[:70] or "not a git checkout"


if __name__ == "__main__":
    sys.exit(main())
