"""Issue 15's fuzz test for issue 13's vertex kinds: checksum-valid hostile vertex-table files.

Every metadata leaf and array of a valid trilinear and blend table is mutated
(tests/naive/hostile.py), the checksum recomputed, and the file given to ``lookup --raw``,
``lookup``, ``evaluate``, ``ranges`` and ``export-c`` in-process: exit status 0 or 2 only, an
error is one line, and an accepted table's ``lookup --raw`` answers what the Fraction
reference of its kind (tests/naive/kinds.py) computes from the loaded table.
"""
from __future__ import annotations

import numpy as np
import pytest

from fixedpoint_som.table import TableFileError, load_table
from naive.cli import run
from naive.hostile import edited, leaves, mutations, parts, set_at
from naive.kinds import vertex_lookup_ref

POINTS = [(0, 0, 0), (4095, 4095, 4095), (-5, 4098, 7), (1365, 2047, 1), (2 ** 40, -2 ** 40, 0)]


def _cases(tb):
    meta, arrays = parts(tb)
    cases = []
    for path, value in leaves({k: v for k, v in meta.items() if k != "checksum"}):
        for m in mutations(value)[::2]:
            cases.append((f"{'.'.join(map(str, path))}={m!r}"[:80], lambda md, path=path, m=m: set_at(md, path, m), None))
    for name in ("theta", "A"):
        if arrays[name].size == 0:
            continue
        info = np.iinfo(arrays[name].dtype)
        for label, v in (("max", info.max), ("min", info.min)):
            def put(a, name=name, v=v):
                a[name] = a[name].copy()
                a[name].flat[a[name].size // 2] = v
            cases.append((f"{name}:{label}", None, put))
        cases.append((f"{name}:int64", None, lambda a, name=name: a.__setitem__(name, a[name].astype(np.int64))))
        cases.append((f"{name}:drop-row", None, lambda a, name=name: a.__setitem__(name, a[name][:-1].copy())))
    return cases


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["trilinear", "blend"])
def test_fuzz_hostile_vertex_tables(ws, kind, tmp_path, capsys, monkeypatch):
    from fixedpoint_som.kinds import build_kind_table
    tb = build_kind_table(ws, kind, (3, 3, 3), 12, 10, 8)
    stdin = "x0,x1,x2\n" + "".join(f"{a},{b},{c}\n" for a, b, c in POINTS)
    tally = {"accepted": 0, "refused": 0}
    for i, (label, edit, aedit) in enumerate(_cases(tb)):
        p = edited(tb, tmp_path / f"h{i}.npz", edit, aedit)
        try:
            loaded = load_table(p)
            tally["accepted"] += 1
        except TableFileError as exc:
            assert "\n" not in str(exc)
            loaded = None
            tally["refused"] += 1
        code, out, err = run(["lookup", p, "--raw", "--format", "csv"], capsys, stdin=stdin, monkeypatch=monkeypatch)
        assert code in (0, 2), (label, err)
        if code == 2:
            assert err.count("\n") == 1 and err.startswith("fpsom: error:"), (label, err)
            continue
        assert loaded is not None, label
        lines = [ln for ln in out.strip().splitlines() if ln and not ln.startswith("#")][1:]
        assert len(lines) == len(POINTS), label
        f = loaded.fmt
        G = loaded.A.tolist() if loaded.kind != "trilinear" else None
        for line, x in zip(lines, POINTS):
            got = [int(v) for v in line.split(",")]
            want, status = vertex_lookup_ref(loaded.kind, loaded.shape, f.r_w, f.r_theta, f.frac_bits,
                                             loaded.theta.tolist(), G, f.grad_shift, x)
            assert got[3:6] == list(want) and got[6] == status, (label, x, got, want, status)
        # the certificate (evaluate's default --bound) on the array edits; a metadata edit that is accepted
        # leaves the arrays, whose certificate the valid table's tests cover, as they are
        bound = "--bound" if aedit is not None else "--no-bound"
        for argv in (["lookup", p], ["evaluate", p, "--random", "20", bound], ["ranges", p],
                     ["export-c", p, "-o", str(tmp_path / f"c{i}"), "--golden", "4", "--layout", "native"]):
            code, out, err = run(argv, capsys, stdin="0,-0.55,0.65\n", monkeypatch=monkeypatch)
            assert code in (0, 2), (label, argv[0], err)
            assert code == 0 or (err.count("\n") == 1 and err.startswith("fpsom: error:")), (label, argv[0], err)
    assert tally["refused"] > 20 and tally["accepted"] >= 1, tally
