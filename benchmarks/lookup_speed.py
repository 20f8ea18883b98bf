"""Lookups per second of the integer lookup on a regular n = 40 table, side by side in one run.

Usage: python benchmarks/lookup_speed.py [--n 40] [--bits 16] [--queries 10000000] [--no-c]

Per core (1 numba thread) and on all cores, on the same uniform random queries,
timed in rounds that run every variant once in turn (medians of --repeats rounds
after a warm-up round), so a drift of the shared host's speed hits all alike:

* ``grid API``: ``lookup_codes(table, xq, "grid")``, the public call, which
  allocates its outputs (bucket-table winner, blocks with prefetched records);
* ``grid kernel``: the same kernel writing into preallocated outputs;
* ``walk kernel``: the previous grid search (walk from x n / 2^r_w), preallocated;
* ``native C``: ``benchmarks/lookup_grid_ref.c``, the same algorithm as the grid
  kernel (its BLOCK and pipeline distance DIST passed from the kernel's constants),
  compiled here with gcc -O3 -march=native, and again allowed 512-bit
  vectors (-mprefer-vector-width=512; skipped without gcc), its outputs checked
  bit for bit against the kernel's;
* ``brute force``: the exact nearest-prototype search (2.1) over all N, on a subset;
* the effective clock of a core (``benchmarks/cpu_clock.c``: one dependent add per
  cycle), so a rate can be read as cycles per lookup on this (shared, virtual) CPU.

Every rate is printed with its nanoseconds per lookup (and, per core, cycles per
lookup), then the ratio grid kernel / native C.

The machine is shared and its speed drifts between runs: compare the ratios
printed in one run, not absolute figures from different runs.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from _common import machine, median_time  # noqa: E402
from fixedpoint_som.lookup import GRID_BLOCK, GRID_DIST, lookup_codes, lookup_codes_into  # noqa: E402
from fixedpoint_som.table import build_table, fixed_view  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402

HERE = Path(__file__).resolve().parent


class NativeC:
    """The native C reference, compiled with ``flags``, on the benchmark's table and queries."""

    def __init__(self, tb, xq, want, tmp, name, flags=()):
        self.exe = os.path.join(tmp, name)
        subprocess.run([shutil.which("gcc"), "-std=c99", "-O3", "-march=native", f"-DBLOCK={GRID_BLOCK}",
                        f"-DDIST={GRID_DIST}", *flags, "-o", self.exe,
                        str(HERE / "lookup_grid_ref.c")], check=True)
        v = tb.kernel_view
        W0, W1, W2, bshift, shifts, tmax = v.W0, v.W1, v.W2, v.bshift, v.shifts, v.tmax
        tabs = (v.base0, v.thr0, v.base1, v.thr1, v.base2, v.thr2)
        head = np.array([len(xq), tb.fmt.r_w, len(W0), len(W1), len(W2), *bshift, *(len(t) for t in tabs[::2]),
                         *shifts, *tmax], dtype="<i8")
        self.src, self.dst, self.m = os.path.join(tmp, "in.bin"), os.path.join(tmp, name + ".out"), len(xq)
        if not os.path.exists(self.src):
            with open(self.src, "wb") as fh:
                for a in (head, W0, W1, W2, *tabs):
                    fh.write(np.ascontiguousarray(a, dtype="<i8").tobytes())
                fh.write(np.ascontiguousarray(tb.records, dtype="<i4").tobytes())
                fh.write(np.ascontiguousarray(xq, dtype="<i8").tobytes())
        self.time()
        raw = np.fromfile(self.dst, dtype=np.uint8)
        out, status = raw[: 24 * self.m].view("<i8").reshape(-1, 3), raw[24 * self.m:]
        if not (np.array_equal(out, want[0]) and np.array_equal(status, want[1])):
            raise SystemExit(f"native C reference ({name}) disagrees with the numba kernel")

    def time(self) -> float:
        """Seconds of one warm run (the program times it itself, after an untimed warm-up)."""
        p = subprocess.run([self.exe, self.src, self.dst, "1"], capture_output=True, text=True, check=True)
        return float(p.stdout.split()[0])


def effective_ghz(tmp):
    """Cycles per second this core delivers (median of 5 runs of benchmarks/cpu_clock.c), or None."""
    gcc = shutil.which("gcc")
    if gcc is None or os.uname().machine not in ("x86_64", "AMD64"):
        return None
    exe = os.path.join(tmp, "cpu_clock")
    subprocess.run([gcc, "-O2", "-o", exe, str(HERE / "cpu_clock.c")], check=True)
    return float(subprocess.run([exe], capture_output=True, text=True, check=True).stdout.split()[0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--queries", type=int, default=10_000_000)
    ap.add_argument("--brute-queries", type=int, default=20_000)
    ap.add_argument("--bits", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=7, help="timed rounds (median reported)")
    ap.add_argument("--no-c", action="store_true", help="skip the native C reference")
    a = ap.parse_args()
    ws = Workspace()
    tb = build_table(ws, a.n, a.bits, a.bits, a.bits)
    rng = np.random.default_rng(0)
    xq = rng.integers(0, 1 << a.bits, (a.queries, 3), dtype=np.int64)
    walk = fixed_view(tb.fmt, tb.w, tb.theta, tb.A, tb.axes, tb.records, buckets=False)   # the grid winner by the walk
    out = np.empty((a.queries, 3), np.int64)   # preallocated outputs of the two kernels
    st = np.empty(a.queries, np.uint8)
    print(f"machine: {machine()}")
    print(f"table: n={a.n} (N={tb.N}), r_w=r_theta=r_A={a.bits}, records {tb.records.dtype}; "
          f"{a.queries} uniform random queries; medians of {a.repeats} rounds")
    all_threads = numba.config.NUMBA_NUM_THREADS
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        natives = {}
        if not a.no_c and shutil.which("gcc"):
            want = lookup_codes(tb, xq, "grid")
            natives["native C (gcc -O3 -march=native)"] = NativeC(tb, xq, want, tmp, "c256")
            natives["native C, 512-bit vectors"] = NativeC(tb, xq, want, tmp, "c512", ["-mprefer-vector-width=512"])
        ghz = effective_ghz(tmp) if natives else None
        for threads in sorted({1, all_threads}):
            numba.set_num_threads(threads)
            variants = {
                "grid API": lambda: lookup_codes(tb, xq, "grid"),
                "grid kernel": lambda: lookup_codes_into(tb, xq, out, st, "grid"),
                "walk kernel": lambda: lookup_codes_into(walk, xq, out, st, "grid"),
            }
            # one round = every variant once, in turn, so a drift of the host's speed hits all alike
            ts = {k: [] for k in [*variants, *(natives if threads == 1 else ())]}
            for _ in range(a.repeats + 1):
                for k, fn in variants.items():
                    t0 = time.perf_counter()
                    fn()
                    ts[k].append(time.perf_counter() - t0)
                if threads == 1:
                    for k, nc in natives.items():
                        ts[k].append(nc.time())
            r = {k: a.queries / statistics.median(v[1:]) for k, v in ts.items()}   # round 0 is a warm-up
            sub = xq[: a.brute_queries]
            r["brute force"] = a.brute_queries / median_time(lambda: lookup_codes(tb, sub, "brute"), repeats=3)
            rates[threads] = r
    numba.set_num_threads(all_threads)
    for threads, r in rates.items():
        print(f"\n{threads} thread{'s' if threads > 1 else ''}:")
        for k, v in r.items():
            cyc = f" {ghz * 1e9 / v * threads:8.1f} cycles" if ghz is not None and k != "brute force" else ""
            print(f"  {k:34s} {v / 1e6:9.3f} M lookups/s {1e9 / v:9.2f} ns/lookup{cyc}")
    r1 = rates[1]
    print(f"\nper core: grid API {r1['grid API'] / 1e6:.1f} M lookups/s (goal >= 50); "
          f"grid kernel / walk kernel {r1['grid kernel'] / r1['walk kernel']:.2f}x; "
          f"grid API / brute force {r1['grid API'] / r1['brute force']:.0f}x")
    c = r1.get("native C (gcc -O3 -march=native)")
    if c is not None:
        print(f"grid kernel / native C of the same algorithm (BLOCK {GRID_BLOCK}, DIST {GRID_DIST}): "
              f"{r1['grid kernel'] / c:.2f}x ({1e9 / r1['grid kernel']:.2f} vs {1e9 / c:.2f} ns per lookup)")
    if ghz is not None:
        cyc = {k: ghz * 1e9 / v for k, v in r1.items() if k != "brute force"}
        print(f"effective clock of one core: {ghz:.2f} GHz; cycles per lookup: "
              + ", ".join(f"{k} {v:.0f}" for k, v in cyc.items())
              + f"; 50 M lookups/s would need {ghz * 1e9 / 50e6:.0f}")


if __name__ == "__main__":
    main()
