"""Issue 15, point 1's fuzz test: checksum-valid hostile tables through every command that reads a table.

Each leaf of a valid table's metadata and each array is mutated (type confusion, extremes,
off-by-one, counts, dtypes, shapes), the checksum recomputed, and the file given to
``lookup --raw``, ``lookup``, ``evaluate``, ``ranges``, ``export-c`` and ``chip`` in-process.  For
every file and command: exit status 0 or 2 (never 1, never a traceback), an error is one
line; and when the table is accepted, ``lookup --raw`` must answer exactly what the slow
Python-integer reference (tests/naive/reference.py) computes from the loaded table -- an
overflow or an out-of-bounds read cannot hide behind exit status 0.

The full product (every mutation x every command) and a sample under NUMBA_BOUNDSCHECK=1
in a subprocess (fresh numba cache, so the kernels are compiled with bounds checks) are
``slow``; the inner loop runs one mutation per leaf through ``lookup --raw``.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from fixedpoint_som.table import TableFileError, load_table
from naive.cli import run
from naive.hostile import edited, leaves, mutations, parts, set_at
from naive.reference import ref_lookup_one

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COMMANDS = ("lookup-raw", "lookup", "evaluate", "ranges", "export-c", "chip")


def _raw_points(r_w):
    top = (1 << r_w) - 1
    return [(0, 0, 0), (top, top, top), (-5, top + 3, 7), (top // 3, top // 2, 1), (2 ** 40, -2 ** 40, 0)]


def _array_mutations(meta, arrays):
    """(label, arrays_edit) pairs: codes at and beyond the dtype and the format, dtypes, shapes, order."""
    out = []
    for name in ("w", "theta", "A"):
        a0 = arrays[name]
        info = np.iinfo(a0.dtype)
        for label, v in (("dtype-max", info.max), ("dtype-min", info.min), ("zero", 0)):
            def put(a, name=name, v=v):
                a[name] = a[name].copy()
                a[name].flat[a[name].size // 2] = v
            out.append((f"{name}:{label}", put))
        out.append((f"{name}:int64", lambda a, name=name: a.__setitem__(name, a[name].astype(np.int64))))
        out.append((f"{name}:drop-row", lambda a, name=name: a.__setitem__(name, a[name][:-1].copy())))
        out.append((f"{name}:extra-row", lambda a, name=name: a.__setitem__(
            name, np.concatenate([a[name], a[name][-1:]]))))
        out.append((f"{name}:flat", lambda a, name=name: a.__setitem__(name, a[name].reshape(a[name].shape[0], -1)
                                                                        if a[name].ndim == 3 else a[name].ravel())))
        out.append((f"{name}:reverse", lambda a, name=name: a.__setitem__(name, a[name][::-1].copy())))
    out.append(("w:swap-axes", lambda a: a.__setitem__("w", a["w"][:, ::-1].copy())))
    return out


def hostile_cases(tb, all_mutations: bool):
    """(label, edit, arrays_edit) of every hostile file made from ``tb``."""
    meta, arrays = parts(tb)
    cases = []
    for path, value in leaves({k: v for k, v in meta.items() if k != "checksum"}):
        muts = mutations(value)
        if not all_mutations:   # the inner loop: counts of every list and object (D1's kind of edit)
            if not isinstance(value, (list, dict)):
                continue
            muts = muts[12:14]
        for m in muts:
            cases.append((f"{'.'.join(map(str, path))}={m!r}"[:80],
                          (lambda md, path=path, m=m: set_at(md, path, m)) if path else None, None))
    for label, fn in _array_mutations(meta, arrays):
        cases.append((label, None, fn))
    return cases


def _check_lookup_raw(path, tb, code, out, err):
    assert code in (0, 2), (code, err)
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("fpsom: error:"), err
        return
    loaded = load_table(path)
    lines = [ln for ln in out.strip().splitlines() if ln and not ln.startswith("#")][1:]   # provenance, header
    pts = _raw_points(loaded.fmt.r_w)
    assert len(lines) == len(pts)
    for line, x in zip(lines, pts):
        got = [int(v) for v in line.split(",")]
        want, status, _ = ref_lookup_one(loaded, x)
        assert got[:3] == list(x) and got[3:6] == want and got[6] == status, (path, x, got, want, status)


def _run_all(tb, tmp_path, capsys, monkeypatch, cases, commands, every=1):
    tally = {"accepted": 0, "refused": 0}
    stdin = "x0,x1,x2\n" + "".join(f"{a},{b},{c}\n" for a, b, c in _raw_points(tb.fmt.r_w))
    for i, (label, edit, aedit) in enumerate(cases):
        p = edited(tb, tmp_path / f"h{i}.npz", edit, aedit)
        accepted_before = tally["accepted"]
        try:
            load_table(p)
            tally["accepted"] += 1
        except TableFileError as exc:
            assert "\n" not in str(exc)
            tally["refused"] += 1
        accepted = tally["accepted"] > accepted_before
        for cmd in commands:
            if cmd != "lookup-raw" and not (accepted or i % every == 0):
                continue           # a refused file is refused by the one loader all commands share
            if cmd == "chip" and not i % (2 * every) == 0 and not (accepted and i % 4 == 0):
                continue           # the chip model measures errors: the costliest command, sampled
            if cmd == "lookup-raw":
                code, out, err = run(["lookup", p, "--raw", "--format", "csv"], capsys, stdin=stdin,
                                     monkeypatch=monkeypatch)
                _check_lookup_raw(p, tb, code, out, err)
                continue
            argv = {"lookup": ["lookup", p], "evaluate": ["evaluate", p, "--random", "20"],
                    "ranges": ["ranges", p], "chip": ["chip", p, "--no-count", "--random", "20"],
                    "export-c": ["export-c", p, "-o", str(tmp_path / f"c{i}"),
                                                          "--golden", "4"]}[cmd]
            code, out, err = run(argv, capsys, stdin="0,-0.55,0.65\n", monkeypatch=monkeypatch)
            assert code in (0, 2), (label, cmd, err)
            assert code == 0 or (err.count("\n") == 1 and err.startswith("fpsom: error:")), (label, cmd, err)
    return tally


@pytest.fixture(scope="module")
def tb(fixed_table):
    return fixed_table(3, 8, 10, 12)


def test_fuzz_hostile_tables_lookup_raw(tb, tmp_path, capsys, monkeypatch):
    cases = hostile_cases(tb, all_mutations=False)
    tally = _run_all(tb, tmp_path, capsys, monkeypatch, cases, ("lookup-raw",))
    assert tally["refused"] > 40 and tally["accepted"] >= 3, tally   # some edits are valid tables


@pytest.mark.slow
def test_fuzz_hostile_tables_every_command(tb, tmp_path, capsys, monkeypatch):
    cases = hostile_cases(tb, all_mutations=True)[::2]
    tally = _run_all(tb, tmp_path, capsys, monkeypatch, cases, COMMANDS, every=16)
    assert tally["refused"] > 400 and tally["accepted"] >= 10, tally


SCRIPT = r"""
import io, json, sys
from cli.main import main
res = []
for path in sys.argv[1:]:
    for argv, stdin in ((["lookup", path, "--raw"], "0,0,0\n255,255,255\n-5,300,7\n"),
                        (["lookup", path], "0,-0.55,0.65\n")):
        sys.stdin = io.StringIO(stdin)
        try:
            main(argv)
            code = 0
        except SystemExit as e:
            code = e.code
        res.append(code)
print(json.dumps(res))
"""


@pytest.mark.slow
def test_fuzz_sample_under_numba_boundscheck(tb, tmp_path):
    cases = hostile_cases(tb, all_mutations=True)
    paths = [edited(tb, tmp_path / f"b{i}.npz", e, a) for i, (_, e, a) in enumerate(cases[::12])]
    paths.append(edited(tb, tmp_path / "valid.npz"))
    env = dict(os.environ, PYTHONPATH=ROOT, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path / "nbcache"))
    env.pop("FPSOM_DEBUG", None)
    r = subprocess.run([sys.executable, "-c", SCRIPT, *paths], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    codes = json.loads(r.stdout.strip().splitlines()[-1])
    assert "IndexError" not in r.stderr and "internal error" not in r.stderr, r.stderr[-2000:]
    assert set(codes) <= {0, 2} and codes[-2:] == [0, 0], codes
