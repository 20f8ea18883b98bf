"""Wall time of ``fpsom --help`` and of every command's ``--help``, each in a fresh interpreter.

Usage: python benchmarks/help_speed.py [--repeats 5]

Each run starts the ``fpsom`` console script in a new process (what a user's shell does), so
the time includes the interpreter's start and every import the help needs.  Prints the median
and the worst of --repeats runs per command, the worst command, the load average before and
after, and whether numpy or numba were imported for the help (they must not be: they cost
more than the help may take).  Targets: ``fpsom --help`` <= 0.3 s, any command's --help <= 0.5 s.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time


def fpsom_command() -> list[str]:
    exe = shutil.which("fpsom", path=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    return [exe] if exe else [sys.executable, "-m", "cli.main"]


def timed(argv: list[str], repeats: int) -> list[float]:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        ts.append(time.perf_counter() - t0)
    return ts


def heavy_imports(args: list[str]) -> list[str]:
    """The heavy modules the help of ``fpsom ARGS --help`` imports (run in this interpreter's sandbox)."""
    code = ("import sys\nfrom cli.main import cli\ntry:\n    cli.main(args=%r, prog_name='fpsom', standalone_mode=False)\n"
            "except SystemExit:\n    pass\nprint(' '.join(m for m in ('numpy', 'numba') if m in sys.modules))" % (args,))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return out.split("\n")[-2].split() if out.strip() else []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    from cli.main import cli
    base = fpsom_command()
    print(f"load average before: {os.getloadavg()[0]:.2f}; {' '.join(base)}")
    results = []
    for name in [None] + sorted(cli.commands):
        args = ([name] if name else []) + ["--help"]
        ts = timed(base + args, a.repeats)
        heavy = heavy_imports(args)
        results.append((name or "(group)", statistics.median(ts), max(ts), heavy))
        print(f"fpsom {' '.join(args):28s} median {statistics.median(ts):.3f} s  worst {max(ts):.3f} s"
              + (f"  imports {', '.join(heavy)}" if heavy else ""), flush=True)
    cmds = [r for r in results if r[0] != "(group)"]
    worst = max(cmds, key=lambda r: r[2])
    print(f"fpsom --help: median {results[0][1]:.3f} s, worst {results[0][2]:.3f} s (target 0.3 s)")
    print(f"commands' --help: worst median {max(r[1] for r in cmds):.3f} s, worst run {worst[2]:.3f} s "
          f"(fpsom {worst[0]} --help; target 0.5 s)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
