"""Host nanoseconds per lookup: the generated C (gcc -O2) against the numba emulator and the core kernel.

    python benchmarks/firmware_host.py [--n 10] [--bits 16,16,16] [--count 1000000] [--repeat 5]

All three run on the same inputs in one process run, single-threaded
(NUMBA_NUM_THREADS=1 for the core kernel, which is parallel); medians of
--repeat runs and their ratios are printed.  The machine is shared: read the
ratios, not the absolute numbers.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from firmware_model import toolchain as tc  # noqa: E402
from firmware_model.codegen import Export  # noqa: E402
from firmware_model.vectors import in_range_inputs  # noqa: E402
from fixedpoint_som.lookup import lookup_codes  # noqa: E402
from fixedpoint_som.table import build_table  # noqa: E402
from fixedpoint_som.robot import Workspace  # noqa: E402

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "@NAME@.h"
int main(int argc, char **argv)
{
    long m, count = atol(argv[1]);
    int32_t (*x)[3] = malloc((size_t)count * sizeof *x), t[3];
    long long sink = 0;
    struct timespec a, b;
    for (m = 0; m < count; m++)
        if (scanf("%d %d %d", &x[m][0], &x[m][1], &x[m][2]) != 3) return 2;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (m = 0; m < count; m++) { sink += @NAME@_lookup(x[m], t); sink += t[0] + t[1] + t[2]; }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.3f %lld\n", ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)count, sink);
    return 0;
}
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--bits", default="16,16,16")
    ap.add_argument("--count", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    rw, rth, ra = (int(v) for v in a.bits.split(","))
    tb = build_table(Workspace(), a.n, rw, rth, ra)
    x = in_range_inputs(tb, a.count, seed=1)
    text = "\n".join(f"{p} {q} {r}" for p, q, r in x.tolist()) + "\n"
    print(f"table n={a.n} (N={tb.N}) r_w={rw} r_theta={rth} r_A={ra}; {a.count} in-range lookups, "
          f"median of {a.repeat}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        for layout in ("native", "bitpacked"):
            name = f"h_{layout}"
            ex = Export(tb, name, layout=layout, search="grid", golden=8)
            ex.write(tmp)
            src = os.path.join(tmp, f"{name}_bench.c")
            with open(src, "w") as fh:
                fh.write(BENCH_C.replace("@NAME@", name))
            exe = os.path.join(tmp, f"{name}_bench")
            subprocess.run([tc.need("gcc"), "-std=c99", "-O2", "-o", exe, src, os.path.join(tmp, f"{name}.c")],
                           check=True)
            c_ns, emu_ns, core_ns = [], [], []
            ex.ctl.lookup(x[:10])
            lookup_codes(tb, x[:10], "grid")
            for _ in range(a.repeat):
                p = subprocess.run([exe, str(a.count)], input=text, capture_output=True, text=True, check=True)
                c_ns.append(float(p.stdout.split()[0]))
                t0 = time.perf_counter()
                got, _ = ex.ctl.lookup(x)
                emu_ns.append((time.perf_counter() - t0) * 1e9 / a.count)
                t0 = time.perf_counter()
                want, _ = lookup_codes(tb, x, "grid")
                core_ns.append((time.perf_counter() - t0) * 1e9 / a.count)
            assert np.array_equal(got, want)
            c, e, k = (float(np.median(v)) for v in (c_ns, emu_ns, core_ns))
            print(f"{layout:>10}: generated C {c:7.1f} ns/lookup | numba emulator {e:7.1f} ns ({e / c:.1f}x C) "
                  f"| core kernel {k:7.1f} ns ({k / c:.1f}x C)")


if __name__ == "__main__":
    main()
