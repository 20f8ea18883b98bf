"""The generated C on real toolchains: host gcc (strict, then sanitizers), arm-none-eabi-gcc, qemu.

Each test skips with the missing tool's name when a toolchain is not installed
(Debian: gcc, gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm).
"""
import functools
import os
import shutil

import numpy as np
import pytest

from firmware_model import targets
from firmware_model import toolchain as tc
from firmware_model.codegen import Export
from firmware_model.vectors import input_vectors

from naive.firmware_tables import converged, k_joints, k_joints_blocked, wild

pytestmark = pytest.mark.toolchain

# (name, table, layout, word bits, search)
CONFIGS = [
    ("gbp", ("converged", (13, 11, 17)), "bitpacked", 32, "grid"),
    ("gnat", ("wild", (13, 11, 17)), "native", 32, "grid"),
    ("gw64", ("wild", (20, 20, 24)), "words", 32, "grid"),
    ("xw64", ("wild", (20, 20, 24)), "native", 32, "exact"),       # 64-bit rows and squared distances
    ("bw64", ("wild", (20, 20, 24)), "native", 32, "brute"),       # brute force, 64-bit squared distances
    ("xbp8", ("wild", (13, 11, 17)), "bitpacked", 8, "exact"),
    ("xneg", ("converged", (8, 24, 4)), "words", 32, "exact"),
    ("k4g", ("k_joints", (4, 12, 12, 12)), "bitpacked", 16, "grid"),     # a table answering 4 joints
    ("k5x", ("k_joints", (5, 13, 11, 17)), "native", 32, "exact"),       # 5 joints, the indexed search
    ("k4blk", ("k_joints_blocked", (4, 12, 12, 12)), "native", 32, "grid"),   # built with an obstacle: BLOCKED
    ("k4blx", ("k_joints_blocked", (4, 13, 11, 17)), "bitpacked", 8, "exact"),
]


def _need(*tools):
    missing = [t for t in tools if not shutil.which(t)]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed")


def _table(spec):
    kind, widths = spec
    return {"converged": converged, "wild": wild, "k_joints": k_joints, "k_joints_blocked": k_joints_blocked}[kind](*widths)


@functools.lru_cache(maxsize=None)
def _export(name, tmp):
    cfg = next(c for c in CONFIGS if c[0] == name)
    ex = Export(_table(cfg[1]), name, layout=cfg[2], word_bits=cfg[3], search=cfg[4], golden=256)
    d = os.path.join(tmp, name)
    ex.write(d)
    return ex, d


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return str(tmp_path_factory.mktemp("fwc"))


@pytest.mark.parametrize("name", [c[0] for c in CONFIGS])
def test_host_gcc_strict_bit_exact(name, tmp):
    _need("gcc")
    ex, d = _export(name, tmp)
    exe = tc.host_build(d, name)
    assert tc.host_run_golden(exe).strip().endswith(f"{ex.golden_total_with(double_entry=True)} passed, 0 failed")
    total = 100_000 if ex.plan.grid else 20_000
    x = input_vectors(ex.table, total=total, seed=11, max_grid=60_000 if ex.plan.grid else 8_000)
    assert len(x) >= total
    got, st, _ = tc.host_lookup(exe, x)
    want, wst = ex.ctl.lookup(x)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)


def _sanitized_bit_exact(name, tmp, seed, defines=()):
    """Host gcc with UBSan/ASan (``defines``: further -D macros): 20 000 inputs bit for bit, nothing on stderr."""
    _need("gcc")
    ex, d = _export(name, tmp)
    try:
        exe = tc.host_build(d, name, sanitize=True, opt="-O1", defines=defines)
    except tc.ToolError as exc:
        if "asan" in str(exc).lower() or "ubsan" in str(exc).lower():
            pytest.skip(f"sanitizer runtime missing: {exc}")
        raise
    x = input_vectors(ex.table, total=20_000, seed=seed, max_grid=10_000)
    got, st, err = tc.host_lookup(exe, x)
    assert err == ""
    want, wst = ex.ctl.lookup(x)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)
    return ex


@pytest.mark.parametrize("name", ["gbp", "gw64", "xneg", "k4g", "k5x", "k4blk"])
def test_host_sanitizers_clean(name, tmp):
    _sanitized_bit_exact(name, tmp, 12)


@pytest.mark.parametrize("name", ["gw64", "xw64", "bw64", "gbp", "xbp8"])
def test_host_armv6m_product_branches_bit_exact(name, tmp):
    """The ARMv6-M branches of the helpers (mul_u32, mul_s32_s32: no __aeabi_lmul; absdiff, LT64: no branch on
    their operands), compiled on the host with __ARM_ARCH_6M__ defined, under UBSan/ASan: the 64-bit rows, squared
    distances and comparisons bit for bit."""
    ex = _sanitized_bit_exact(name, tmp, 13, defines=("__ARM_ARCH_6M__",))
    assert ("mul_s32_s32" in ex.files[f"{name}.c"]) == any(r.bits == 64 for r in ex.plan.rows)


@pytest.mark.parametrize("name", [c[0] for c in CONFIGS])
def test_default_target_object_integer_only_and_sized(name, tmp):
    _need("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size")
    ex, d = _export(name, tmp)
    rep = targets.get(targets.DEFAULT).object(d, name, (f"-D{name.upper()}_NO_FLOAT",))
    assert rep.float_helpers == []          # raw and um entries: integers only
    assert not [s for s in rep.undefined if s in ("malloc", "free", "sqrt", "sin", "cos")]
    for sym, nbytes in ex.table_symbols.items():
        assert rep.symbols[sym] == nbytes, sym
    assert sum(ex.table_symbols.values()) == ex.flash_bytes == ex.image_bytes + ex.index_bytes + ex.blocked_bytes == rep.rodata
    assert (ex.blocked_bytes > 0) == (ex.table.blocked is not None)
    assert rep.text > 0
    print(f"{name}: .text {rep.text} B, .rodata {rep.rodata} B, image {ex.image_bytes} B")


@pytest.mark.parametrize("name", ["gbp", "gw64", "xneg"])
def test_qemu_golden_bit_exact(name, tmp):
    _need("arm-none-eabi-gcc", "qemu-system-arm")
    ex, d = _export(name, tmp)
    elf = targets.get(targets.DEFAULT).golden_elf(d, name)
    out = targets.get(targets.DEFAULT).run(elf, timeout=60)
    assert out.strip().endswith(f"{ex.golden_total} passed, 0 failed")
    got, st = tc.parse_outputs(out)
    np.testing.assert_array_equal(got, ex.golden_out)
    np.testing.assert_array_equal(st, ex.golden_status)
