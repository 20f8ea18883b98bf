"""Entries in physical units: no unreachable target reports success, in Python, on the host and on qemu.

NaN, +-inf, +-1e30, each face of the cube +-1 LSB and +-1/2 LSB (and the neighbours of the
rounding boundary) in metres and in µm; ``NAME_lookup_d`` bit for bit against ``fpsom lookup``
(the library function and the CLI), ``NAME_lookup_f`` and ``NAME_lookup_um`` bit for bit against
the emulator (:mod:`firmware_model.convert`).  Objects for M4F (single precision only), M0 and M3
(integer entries: no float helpers, no ``__aeabi_lmul``).
"""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from firmware_model import targets
from firmware_model import toolchain as tc
from firmware_model.codegen import Export
from firmware_model.controller import STATUS_CLAMPED, STATUS_OUTSIDE
from firmware_model.convert import codes_from_um, exact_code_of_um
from firmware_model.vectors import metre_targets, um_targets
from fixedpoint_som.lookup import api as L
from fixedpoint_som.table import save_table

from naive.firmware_tables import converged, learned_like

TABLES = {"conv": lambda: converged(13, 11, 17), "learn": lambda: learned_like()}


def _need(*tools):
    missing = [t for t in tools if not shutil.which(t)]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed")


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    tmp = str(tmp_path_factory.mktemp("units"))
    out = {}
    for key, make in TABLES.items():
        ex = Export(make(), key, layout="bitpacked", golden=64)
        d = os.path.join(tmp, key)
        ex.write(d)
        out[key] = (ex, d)
    return out


@pytest.fixture(scope="module")
def host_exes(exports):
    _need("gcc")
    return {k: tc.host_build(d, k) for k, (ex, d) in exports.items()}


def _unreachable_rows(x):
    """Rows of ``x`` (metres) with a non-finite coordinate or one far outside (|x| = 1e30)."""
    x = np.asarray(x, dtype=np.float64)
    return ~np.isfinite(x).all(axis=1) | (np.abs(x) > 1e20).any(axis=1)


@pytest.mark.parametrize("key", list(TABLES))
def test_emulator_double_is_fpsom_lookup(key, exports):
    ex, _ = exports[key]
    x = metre_targets(ex.table, np.float64, 3000, seed=1)
    th, st = ex.ctl.lookup_metres(x, "double")
    bad = _unreachable_rows(x)
    assert (st[bad] & STATUS_OUTSIDE).all() and (st[bad] & STATUS_CLAMPED).all()
    fin = np.isfinite(x).all(axis=1)
    want, wst = L.lookup(ex.table, x[fin])
    np.testing.assert_array_equal(th[fin], want)                       # bit for bit
    np.testing.assert_array_equal(st[fin] & 3, wst)
    np.testing.assert_array_equal((st[fin] & STATUS_OUTSIDE) != 0, (wst & STATUS_CLAMPED) != 0)
    # outside the cube (some coordinate rounds outside the code range) is never status 0
    assert (st[fin][(wst & STATUS_CLAMPED) != 0] != 0).all()


@pytest.mark.toolchain
@pytest.mark.parametrize("key", list(TABLES))
def test_host_entries_bit_exact(key, exports, host_exes):
    ex, _ = exports[key]
    exe = host_exes[key]
    for unit, prec, dt in (("d", "double", np.float64), ("f", "float", np.float32)):
        x = metre_targets(ex.table, dt, 3000, seed=2)
        got, gst = tc.host_lookup_units(exe, unit, x)
        want, wst = ex.ctl.lookup_metres(x, prec)
        np.testing.assert_array_equal(got.view(np.uint64 if unit == "d" else np.uint32),
                                      want.view(np.uint64 if unit == "d" else np.uint32))
        np.testing.assert_array_equal(gst, wst)
        assert (gst[_unreachable_rows(x)] & STATUS_OUTSIDE).all()
        if unit == "d":                                                  # C double == fpsom lookup
            fin = np.isfinite(x).all(axis=1)
            th, st = L.lookup(ex.table, x[fin])
            np.testing.assert_array_equal(got[fin], th)
            np.testing.assert_array_equal(gst[fin] & 3, st)
            np.testing.assert_array_equal((gst[fin] & STATUS_OUTSIDE) != 0, (st & STATUS_CLAMPED) != 0)
    xu = um_targets(ex.table, 3000, seed=3)
    got, gst = tc.host_lookup_units(exe, "um", xu)
    want, wst = ex.ctl.lookup_um(xu)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(gst, wst)
    f = ex.table.fmt
    for a, ax in enumerate(ex.um_axes):                                  # the thresholds are the faces
        for v, out in ((ax.LO - 1, True), (ax.LO, False), (ax.HI, False), (ax.HI + 1, True)):
            row = np.array([[(b.LO + b.HI) // 2 for b in ex.um_axes]])
            row[0, a] = v
            _, s = tc.host_lookup_units(exe, "um", row)
            assert bool(s[0] & STATUS_OUTSIDE) == out
            if not out:
                exact = exact_code_of_um(v, f.positions[a].offset, f.positions[a].scale, f.r_w)
                assert codes_from_um(row, ex.um_axes, f.r_w)[0][0, a] == exact


def test_um_rounding_matches_the_exact_nearest_code():
    """The integer µm conversion is the exact nearest code (ties up) except within 2^-31 of a tie."""
    tb = converged(16, 16, 16)
    ex = Export(tb, "u", golden=8)
    f = tb.fmt
    x = um_targets(tb, 4000, seed=5)
    q, st = codes_from_um(x, ex.um_axes, f.r_w)
    inside = st == 0
    mism = 0
    for row, qq in zip(x[inside][:1500], q[inside][:1500]):
        for a in range(3):
            mism += exact_code_of_um(int(row[a]), f.positions[a].offset, f.positions[a].scale, f.r_w) != qq[a]
    assert mism == 0


def test_cli_lookup_agrees_with_the_double_entry(tmp_path, exports):
    ex, _ = exports["conv"]
    p = str(tmp_path / "t.npz")
    save_table(ex.table, p)
    x = metre_targets(ex.table, np.float64, 60, seed=4)
    x = x[np.isfinite(x).all(axis=1)]
    csv = str(tmp_path / "p.csv")
    with open(csv, "w") as fh:
        fh.write("x,y,z\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in x) + "\n")
    r = subprocess.run([sys.executable, "-c", "from cli.main import main; main()", "lookup", p, csv,
                        "--format", "json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    rows = rows["rows"] if isinstance(rows, dict) else rows
    th, st = ex.ctl.lookup_metres(x, "double")
    got = np.array([[row["theta1_rad"], row["theta2_rad"], row["theta3_rad"]] for row in rows])
    np.testing.assert_array_equal(got, th)
    np.testing.assert_array_equal(np.array([row["status"] for row in rows]), st & 3)
    assert ((st & STATUS_OUTSIDE) != 0).sum() > 5


@pytest.mark.toolchain
@pytest.mark.parametrize("key", list(TABLES))
def test_qemu_entries_bit_exact(key, exports):
    _need("arm-none-eabi-gcc", "qemu-system-arm")
    ex, d = exports[key]
    out = targets.get(targets.DEFAULT).run(targets.get(targets.DEFAULT).golden_elf(d, key, double=True), timeout=60)
    assert out.strip().endswith(f"{ex.golden_total_with(double_entry=True)} passed, 0 failed")
    # the double entry on the target against fpsom lookup itself (finite targets) and OUTSIDE for the rest
    dl = np.array([ln.split()[1:] for ln in out.splitlines() if ln.startswith("d ")], dtype=np.int64)
    hi, lo = dl[:, 0:6:2] & 0xFFFFFFFF, dl[:, 1:6:2] & 0xFFFFFFFF
    th = ((hi.astype(np.uint64) << np.uint64(32)) | lo.astype(np.uint64)).view(np.float64)
    x = ex.golden_d_in
    fin = np.isfinite(x).all(axis=1)
    want, wst = L.lookup(ex.table, x[fin])
    np.testing.assert_array_equal(th[fin], want)
    np.testing.assert_array_equal(dl[fin, 6] & 3, wst)
    np.testing.assert_array_equal((dl[fin, 6] & STATUS_OUTSIDE) != 0, (wst & STATUS_CLAMPED) != 0)
    assert (dl[_unreachable_rows(x), 6] & STATUS_OUTSIDE).all()
    um = np.array([ln.split()[1:] for ln in out.splitlines() if ln.startswith("um ")], dtype=np.int64)
    np.testing.assert_array_equal(um[:, :3], ex.golden_um_out)
    np.testing.assert_array_equal(um[:, 3], ex.golden_um_status)
    fl = np.array([ln.split()[1:] for ln in out.splitlines() if ln.startswith("f ")], dtype=np.int64)
    np.testing.assert_array_equal((fl[:, :3] & 0xFFFFFFFF).astype(np.uint32), ex.golden_f_out.view(np.uint32))
    np.testing.assert_array_equal(fl[:, 3], ex.golden_f_status)
    bad = _unreachable_rows(ex.golden_f_in)
    assert bad.sum() >= 15 and (fl[bad, 3] & STATUS_OUTSIDE).all()


@pytest.mark.toolchain
@pytest.mark.parametrize("key", list(TABLES))
def test_objects_per_core(key, exports):
    """M4F: the float entry uses the FPU only (no __aeabi_d*/f*); M0 and M3: integer entries call no
    float helper and, with int32 rows and distances, no __aeabi_lmul."""
    _need("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size")
    ex, d = exports[key]
    m4 = targets.get("cortex-m4").object(d, key)
    assert f"{key}_lookup_f" in m4.symbols and m4.float_helpers == [], m4.undefined
    assert all(r.bits == 32 for r in ex.plan.rows) and ex.plan.wide == ()
    for core in ("cortex-m0", "cortex-m3"):
        rep = targets.get(core).object(d, key, (f"-D{key.upper()}_NO_FLOAT",))
        assert f"{key}_lookup_um" in rep.symbols and f"{key}_lookup_f" not in rep.symbols
        assert rep.float_helpers == [] and "__aeabi_lmul" not in rep.undefined, (core, rep.undefined)
    m3f = targets.get("cortex-m3").object(d, key)                             # soft float: single only
    assert not m3f.double_helpers, m3f.undefined
    placed = targets.get("cortex-m3").object(d, key, (f"-D{key.upper()}_NO_FLOAT", "-fno-data-sections",
                                                 f"-D{key.upper()}_SECTION=__attribute__((section(\".tbl\")))"))
    # the NAME_SECTION hook: image + index, and nothing else but the compiler's alignment of each array (< 4 B)
    assert sum(placed.symbols[s] for s in ex.table_symbols) == ex.flash_bytes
    assert ex.flash_bytes <= placed.sections.get(".tbl", 0) < ex.flash_bytes + 4 * len(ex.table_symbols)
