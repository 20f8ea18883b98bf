"""The vertex kinds on the target: image vs (5.1)'s counterpart, range plan, C on gcc (UBSan, ASan) and qemu M3."""
import functools
import os
import shutil

import numpy as np
import pytest

from firmware_model import targets
from firmware_model import toolchain as tc
from firmware_model.errors import ParameterError, RangeError
from firmware_model.codegen import Export
from firmware_model.kinds_export import (
    VertexPart,
    image_fields,
    vertex_fields,
    vertex_image,
    vertex_plan,
)
from fixedpoint_som.kinds import build_kind_table
from fixedpoint_som.lookup import vertex_lookup_codes

# (name, kind, cells, r_w, r_theta, r_A, layout, word bits)
CONFIGS = [
    ("tnat", "trilinear", (5, 4, 6), 12, 12, 8, "native", 32),
    ("tbp8", "trilinear", (3, 4, 2), 16, 13, 8, "bitpacked", 8),
    ("t64", "trilinear", (2, 3, 2), 20, 16, 8, "bitpacked", 32),
    ("bnat", "blend", (4, 3, 5), 12, 12, 9, "native", 32),
    ("bbp", "blend", (3, 3, 3), 14, 11, 7, "bitpacked", 16),
    ("cnat", "curvature", (5, 3, 4), 16, 16, 8, "native", 32),
    ("cbp", "curvature", (3, 4, 3), 12, 10, 6, "bitpacked", 32),
    ("b64", "blend", (3, 3, 3), 16, 16, 16, "native", 32),          # E_a in int64 (mul_s64_u32)
    ("c64", "curvature", (3, 2, 3), 16, 16, 16, "bitpacked", 16),
]


@functools.cache
def _table(kind, shape, r_w, r_theta, r_A):
    from fixedpoint_som.robot import Workspace
    return build_kind_table(Workspace(), kind, shape, r_w, r_theta, r_A)


@functools.cache
def _export(name, tmp):
    c = next(c for c in CONFIGS if c[0] == name)
    ex = Export(_table(*c[1:6]), name, layout=c[6], word_bits=c[7], golden=300)
    d = os.path.join(tmp, name)
    ex.write(d)
    return ex, d


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return str(tmp_path_factory.mktemp("kinds_c"))


def _need(*tools):
    missing = [t for t in tools if not shutil.which(t)]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed")


@pytest.mark.parametrize("name", [c[0] for c in CONFIGS])
def test_image_reads_back_and_matches_formula(name):
    c = next(c for c in CONFIGS if c[0] == name)
    tb = _table(*c[1:6])
    for layout, W in (("native", 32), ("bitpacked", 8), ("bitpacked", 16), ("bitpacked", 32)):
        img = vertex_image(tb, layout, W)
        np.testing.assert_array_equal(image_fields(tb, img)[:, :3], tb.theta)
        if tb.kind != "trilinear":
            np.testing.assert_array_equal(image_fields(tb, img)[:, 3:].reshape(-1, 3, 3), tb.A)
        assert img.formula_bits == tb.V * tb.fmt.bits_per_vertex == tb.storage_bits
        if layout == "bitpacked":    # (5.1)'s counterpart rounded up to a word and nothing more
            assert img.nbytes == -(-tb.storage_bits // W) * W // 8
    assert vertex_fields(tb).shape == (tb.V, 3 if tb.kind == "trilinear" else 12)


def test_plan_and_refusals():
    tb = _table("trilinear", (2, 3, 2), 20, 16, 8)
    plan = vertex_plan(tb)
    assert plan.T3 == "uint64_t"
    with pytest.raises(RangeError, match="64-bit"):
        vertex_plan(tb, acc_bits=32)
    with pytest.raises(ParameterError, match="layouts bitpacked, native"):
        vertex_image(tb, "words")
    small = _table("trilinear", (5, 4, 6), 8, 10, 8)    # F = 6: 10 + 3 F = 28 bits
    assert vertex_plan(small, acc_bits=32).T3 == "uint32_t"
    assert isinstance(Export(small, "x", golden=4).part, VertexPart)


@pytest.mark.toolchain
@pytest.mark.parametrize("name", [c[0] for c in CONFIGS])
def test_host_gcc_sanitizers_bit_exact(name, tmp):
    _need("gcc")
    ex, d = _export(name, tmp)
    exe = tc.host_build(d, name, sanitize=True)
    assert tc.host_run_golden(exe).strip().endswith(f"{ex.golden_total_with(double_entry=True)} passed, 0 failed")
    X = (1 << ex.table.fmt.r_w) - 1
    q = np.random.default_rng(3).integers(-5, X + 6, size=(3000, 3))
    got, st, err = tc.host_lookup(exe, q)
    want, wst = vertex_lookup_codes(ex.table, q)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)
    assert "runtime error" not in err


@pytest.mark.toolchain
@pytest.mark.parametrize("name", ["tnat", "tbp8", "bnat", "cnat"])
def test_default_target_object_and_qemu_golden(name, tmp):
    _need("arm-none-eabi-gcc", "qemu-system-arm")
    ex, d = _export(name, tmp)
    no_float = (f"-D{name.upper()}_NO_FLOAT",)
    rep = targets.get(targets.DEFAULT).object(d, name, no_float)
    assert rep.float_helpers == [] and not rep.undefined
    m0 = targets.get("cortex-m0").object(d, name, no_float)     # ARMv6-M: no FPU, no UMULL, no divide
    assert m0.undefined == [], m0.undefined                      # CELL divides by none (mersenne_quotient)
    for sym, nbytes in ex.table_symbols.items():
        assert rep.symbols[sym] == nbytes
    out = targets.get(targets.DEFAULT).run(targets.get(targets.DEFAULT).golden_elf(d, name, main_template=ex.GOLDEN_MAIN), timeout=60)
    assert out.strip().endswith(f"{ex.golden_total} passed, 0 failed")
    got, st = tc.parse_outputs(out)
    np.testing.assert_array_equal(got, ex.golden_out)
    np.testing.assert_array_equal(st, ex.golden_status)


def test_cell_quotient_without_division_is_exact():
    """CELL's multiply-free floor(v / X), X = 2^r_w - 1 (kinds_export.mersenne_quotient), in 32-bit arithmetic:
    for r_w <= 10 over every code q in 0..X and every cell count n < 2^r_w (u = q n), and every fraction
    remainder r in 0..X at every F <= r_w with r_w + F <= 30; for every r_w <= 29 at the proof's edges
    (v = a X + b, b in {0, 1, a - 1, a, a + 1, X - 1}, a up to 2^r_w) and the largest u and m the plan allows."""
    from firmware_model.kinds_export import mersenne_quotient

    def check(v, r):
        v = np.asarray(v, dtype=np.uint64)
        X = np.uint64((1 << r) - 1)
        assert int(v.max(initial=0)) <= (1 << 32) - 1
        got = mersenne_quotient(v.astype(np.uint32), r)          # the C's uint32 arithmetic, wrapping
        np.testing.assert_array_equal(got.astype(np.uint64), v // X)

    def cell(q, n, r, F):          # the C's CELL against the division it replaces
        X = (1 << r) - 1
        u = (q * n).astype(np.uint32)
        i = mersenne_quotient(u, r) - ((q + np.uint32(1)) >> np.uint32(r))      # the last cell for q = X
        rc = (u - i * np.uint32(X)).astype(np.uint32)
        m = ((rc << np.uint32(F)) + np.uint32((1 << (r - 1)) - 1)).astype(np.uint32)
        f = (m + (m >> np.uint32(r)) + np.uint32(1)) >> np.uint32(r)
        qi = q.astype(np.int64) * n
        i_ref = np.minimum(qi // X, n - 1)
        f_ref = ((qi - i_ref * X) * (2 << F) + X) // (2 * X)
        np.testing.assert_array_equal(i, i_ref)
        np.testing.assert_array_equal(f, f_ref)

    for r in range(1, 11):
        X = (1 << r) - 1
        q = np.arange(X + 1, dtype=np.uint32)
        for n in range(1, X + 1):
            check(q.astype(np.uint64) * n, r)
            for F in sorted({1, r // 2, r} - {0}):
                cell(q, n, r, F)
    for r in range(1, 30):
        X = (1 << r) - 1
        a = np.unique(np.r_[0:min(X, 300), X - 300:X + 2, 1 << (r - 1)].clip(0, 1 << r)).astype(np.uint64)
        b = np.stack([np.zeros_like(a), a * 0 + 1, a - 1, a, a + 1, a * 0 + X - 1], axis=1) % np.uint64(X)
        v = (a[:, None] * np.uint64(X) + b).ravel()
        check(v[v <= (1 << 32) - 1], r)
        n_max = min(X, ((1 << 32) - 1) // X)          # vertex_plan: u = q n <= X n < 2^32, n < 2^r_w
        check(np.uint64(X) * np.arange(max(n_max - 300, 1), n_max + 1, dtype=np.uint64), r)
        for F in range(1, min(r, 30 - r) + 1):
            rc = np.r_[0:min(X, 1000), X - 1000:X + 1].clip(0, X).astype(np.uint64)
            check((rc << np.uint64(F)) + np.uint64((1 << (r - 1)) - 1), r)


@pytest.mark.toolchain
@pytest.mark.parametrize("name", ["tnat", "b64", "c64"])
def test_m0_golden_in_qemu_without_helpers(name, tmp):
    """On the Cortex-M0 (no divide, no UMULL) the integer lookup calls no libgcc helper -- neither a division
    for CELL nor __aeabi_lmul for E_a's 64-bit products -- and reproduces the golden vectors in qemu."""
    t = targets.get("cortex-m0")
    why = t.available()
    if why:
        pytest.skip(why)
    ex, d = _export(name, tmp)
    if name != "tnat":
        assert ex.plan.TE == "int64_t"              # the int64 path of E_a (mul_s64_u32)
    m0 = t.object(d, name, (f"-D{name.upper()}_NO_FLOAT",))
    assert m0.undefined == [], m0.undefined
    out = t.run(t.golden_elf(d, name, main_template=ex.GOLDEN_MAIN), timeout=120)
    assert out.strip().endswith(f"{ex.golden_total} passed, 0 failed")
    got, st = tc.parse_outputs(out)
    np.testing.assert_array_equal(got, ex.golden_out)
