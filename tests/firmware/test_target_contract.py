"""One contract over every registered target (firmware_model.targets): build -> run -> bit-exact -> count.

For each target: the same generated C (every layout, grid / indexed / brute search, a vertex
kind) is cross-compiled with the strict flags, linked for the target's board and run in qemu;
every golden vector (raw codes, µm, float) must come back bit for bit; a corrupted golden
vector must make the run fail (the exit status is real); the lookup's instruction counts
are deterministic and the certified worst case bounds every measured call.
"""
import functools
import os

import numpy as np
import pytest

from firmware_model import targets, toolchain as tc, wcet
from firmware_model.codegen import Export

from naive.firmware_tables import converged, k_joints, k_joints_blocked, scattered, wild

pytestmark = pytest.mark.toolchain

NAMES = targets.names()

# (name, table, layout, word bits, search)
CONFIGS = [
    ("cgrid", lambda: converged(13, 11, 17), "native", 32, "grid"),
    ("wbp8", lambda: wild(13, 11, 17), "bitpacked", 8, "exact"),
    ("ww64", lambda: wild(20, 20, 24), "words", 32, "grid"),
    ("wx64", lambda: wild(20, 20, 24), "native", 32, "exact"),    # 64-bit rows and squared distances
    ("sbr", lambda: scattered(), "bitpacked", 16, "brute"),
    ("wnx", lambda: wild(13, 11, 17), "native", 32, "exact"),
    ("k4bp", lambda: k_joints(4), "bitpacked", 32, "grid"),       # a table answering 4 joints
    ("k5ex", lambda: k_joints(5, 11, 10, 9), "words", 16, "exact"),   # 5 joints, the indexed search
    ("k4blk", lambda: k_joints_blocked(4), "bitpacked", 32, "grid"),   # built with an obstacle: STATUS_BLOCKED
    ("k4blx", lambda: k_joints_blocked(4, 11, 10, 9), "words", 16, "exact"),
]


def _skip_missing(t):
    why = t.available()
    if why:
        pytest.skip(why)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return str(tmp_path_factory.mktemp("contract"))


@functools.lru_cache(maxsize=None)
def _export(name, tmp):
    cfg = next(c for c in CONFIGS if c[0] == name)
    ex = Export(cfg[1](), name, layout=cfg[2], word_bits=cfg[3], search=cfg[4], golden=96)
    d = os.path.join(tmp, name)
    ex.write(d)
    return ex, d


def test_registry_lists_the_four_targets_and_refuses_unknown_names():
    assert {"cortex-m0", "cortex-m3", "cortex-m4f", "rv32imc"} <= set(NAMES)
    assert targets.get("cortex-m4") is targets.get("cortex-m4f")          # the older spelling
    with pytest.raises(ValueError, match="choose cortex-m0, cortex-m3"):
        targets.get("cortex-m7")
    for t in targets.all_targets():
        assert t.linker_script and t.startup and t.emulator and t.placement and 32 in t.native_int_bits
    assert [t.name for t in targets.all_targets() if t.hard_float] == ["cortex-m4f"]


@pytest.mark.parametrize("target", NAMES)
@pytest.mark.parametrize("name", [c[0] for c in CONFIGS])
def test_golden_vectors_bit_exact_on_target(target, name, tmp):
    t = targets.get(target)
    _skip_missing(t)
    ex, d = _export(name, tmp)
    out = t.run(t.golden_elf(d, name, build_dir=os.path.join(d, t.name)), timeout=60)
    assert out.strip().endswith(f"{ex.golden_total} passed, 0 failed"), out[-300:]
    got, st = tc.parse_outputs(out)
    np.testing.assert_array_equal(got, ex.golden_out)
    np.testing.assert_array_equal(st, ex.golden_status)


@pytest.mark.parametrize("target", NAMES)
def test_object_has_no_float_on_a_core_without_fpu(target, tmp):
    t = targets.get(target)
    _skip_missing(t)
    ex, d = _export("wbp8", tmp)
    rep = t.object(d, "wbp8", t.no_float_flags("wbp8"))
    assert rep.float_helpers == [], rep.float_helpers
    for sym, nbytes in ex.table_symbols.items():
        assert rep.symbols[sym] == nbytes
    full = t.object(d, "wbp8")                        # with the float entry
    if t.hard_float:
        assert full.double_helpers == [] and full.float_helpers == []    # single precision in hardware
    else:
        assert full.float_helpers                                        # soft float, as declared


@pytest.mark.parametrize("target", NAMES)
def test_a_wrong_golden_vector_fails_the_run(target, tmp):
    t = targets.get(target)
    _skip_missing(t)
    ex, d = _export("cgrid", tmp)
    bad = os.path.join(tmp, f"bad-{t.name}")
    ex.write(bad)
    path = os.path.join(bad, "cgrid_golden.h")
    text = open(path).read()
    first = text.index("cgrid_golden_out")
    brace = text.index("{", text.index("{", first) + 1) + 1     # first number of the first row
    end = text.index(",", brace)
    with open(path, "w") as fh:
        fh.write(text[:brace] + str(int(text[brace:end]) + 1) + text[end:])
    with pytest.raises(tc.ToolError, match="exit"):
        t.run(t.golden_elf(bad, "cgrid", build_dir=os.path.join(bad, "b")), timeout=60)


@pytest.mark.parametrize("target", NAMES)
def test_an_undefined_instruction_fails_the_run(target, tmp):
    t = targets.get(target)
    _skip_missing(t)
    d = os.path.join(tmp, f"udf-{t.name}")
    os.makedirs(d, exist_ok=True)
    insn = ".short 0xde00" if t.prefix.startswith("arm") else ".word 0"      # Thumb UDF; RISC-V c.unimp
    src = os.path.join(d, "main.c")
    with open(src, "w") as fh:
        fh.write("void sh_write0(const char *s);\nint main(void)\n{\n    sh_write0(\"before\\n\");\n"
                 f"    __asm__ volatile (\"{insn}\");\n    sh_write0(\"after\\n\");\n    return 0;\n}}\n")
    elf = t.link(d, [src], os.path.join(d, "udf.elf"), flags=("-nostdlib",))
    with pytest.raises(tc.ToolError, match="exit"):
        t.run(elf, timeout=30)
    assert open(elf + ".out").read() == "before\n"


@pytest.mark.parametrize("target", NAMES)
@pytest.mark.parametrize("kind, layout, bits", [("trilinear", "bitpacked", 8), ("blend", "native", 32),
                                                ("curvature", "bitpacked", 32)])
def test_vertex_kind_bit_exact_on_target(target, kind, layout, bits, tmp):
    from fixedpoint_som.robot import Workspace
    from fixedpoint_som.kinds import build_kind_table
    t = targets.get(target)
    _skip_missing(t)
    tb = build_kind_table(Workspace(), kind, (3, 4, 2), 16, 13, 8)
    ex = Export(tb, "vtri", layout=layout, word_bits=bits)
    d = os.path.join(tmp, f"v{kind}-{t.name}")
    ex.write(d)
    out = t.run(t.golden_elf(d, "vtri", main_template=ex.GOLDEN_MAIN), timeout=60)
    assert out.strip().endswith(f"{ex.golden_total} passed, 0 failed")
    got, st = tc.parse_outputs(out)
    np.testing.assert_array_equal(got, ex.golden_out)


@pytest.mark.parametrize("target", NAMES)
@pytest.mark.parametrize("name", ["cgrid", "wnx", "ww64", "wbp8", "k4bp", "k5ex", "k4blk", "k4blx"])
def test_counts_are_deterministic_and_the_worst_case_bounds_every_call(target, name, tmp):
    t = targets.get(target)
    _skip_missing(t)
    ex, d = _export(name, tmp)
    x = np.array(ex.golden_in[:12])
    elf = t.bench_lookup_elf(d, name, x, os.path.join(d, f"bench-{t.name}"))
    a = t.count_instructions(elf, os.path.join(d, "trace.log"))
    b = t.count_instructions(elf, os.path.join(d, "trace.log"))
    np.testing.assert_array_equal(a, b)
    assert len(a) == len(x) and a.min() > 10
    r = wcet.certify(ex, t, count=40)
    # the model is exact on every target, the 64-bit rows' (ww64) on the M0 too: mul_s32_s32, no __aeabi_lmul
    assert r.exact_fit and r.unexercised == [] and r.wcet is not None, r
    assert r.adversarial_max <= r.wcet and r.max_random <= r.wcet and a.max() <= r.wcet
    assert r.min <= r.median <= r.max_random


@pytest.mark.parametrize("target", NAMES)
@pytest.mark.parametrize("name", ["ww64", "wx64", "sbr"])
def test_64_bit_lookups_call_no_multiply_helper_and_are_certified(target, name, tmp):
    """Tables whose joint rows need 64-bit accumulators (ww64, wx64: r_theta 20, r_A 24), whose squared distances
    need 64 bits (wx64) and a brute-force search (sbr): the integer object references no libgcc multiply helper
    (__aeabi_lmul, __muldi3: operand-dependent counts) on any target, the Cortex-M0 included (mul_s32_s32 through
    mul_u32), and the worst case is certified there (on ARMv6-M and rv32imc, which have no conditional execution,
    the 64-bit comparison LT64 and absdiff are branch-free too)."""
    t = targets.get(target)
    _skip_missing(t)
    ex, d = _export(name, tmp)
    rep = t.object(d, name, t.no_float_flags(name))
    assert not {"__aeabi_lmul", "__muldi3"} & set(rep.undefined), rep.undefined
    assert not set(wcet.VARIABLE_HELPERS) & set(rep.undefined), rep.undefined
    r = wcet.certify(ex, t, count=40)
    assert r.wcet is not None and r.exact_fit and r.unexercised == [], r
    elf = t.bench_lookup_elf(d, name, np.array(ex.golden_in), os.path.join(d, f"bench64-{t.name}"))
    c = t.count_instructions(elf, os.path.join(d, f"bench64-{t.name}", "trace.log"))
    assert c.max() <= r.wcet and r.adversarial_max <= r.wcet and r.max_random <= r.wcet


@functools.lru_cache(maxsize=None)
def _vertex_table(kind, r_theta):
    from fixedpoint_som.kinds import build_kind_table
    from fixedpoint_som.robot import Workspace
    return build_kind_table(Workspace(), kind, (3, 4, 2), 16, r_theta, 8)


@pytest.mark.parametrize("target", NAMES)
@pytest.mark.parametrize("kind, layout, bits", [("trilinear", "bitpacked", 8), ("blend", "native", 32),
                                                ("curvature", "bitpacked", 32)])
def test_vertex_kind_wcet_bounds_every_measured_call(target, kind, layout, bits, tmp):
    """A vertex kind's certified worst case (firmware_model.wcet.VertexFeatures) bounds its golden inputs' counts
    (corners, cell borders, out of range, extremes: not the inputs it was fitted on), on every target: the
    lookup divides by no helper call (CELL's quotient by X is kinds_export.mersenne_quotient), so the M0's too."""
    t = targets.get(target)
    _skip_missing(t)
    ex = Export(_vertex_table(kind, 13), "vw", layout=layout, word_bits=bits, golden=200)
    r = wcet.certify(ex, t, count=40)
    assert r.exact_fit and r.unexercised == [] and r.wcet is not None, r
    d = os.path.join(tmp, f"vw-{kind}-{t.name}")
    ex.write(d)
    elf = t.bench_lookup_elf(d, "vw", np.array(ex.golden_in), os.path.join(d, "bench"))
    c = t.count_instructions(elf, os.path.join(d, "bench", "trace.log"))
    assert c.max() <= r.wcet and r.adversarial_max <= r.wcet and r.max_random <= r.wcet
    assert r.min <= r.median <= r.max_random


def test_vertex_wcet_saturation_rows_from_the_data():
    """Per row, whether the saturation paths are possible is decided from the per-cell bound of the total; the
    pre-saturation codes (fixedpoint_som.lookup.vertex_unsaturated_codes) clip to the lookup's codes and status."""
    from fixedpoint_som.lookup import vertex_lookup_codes, vertex_unsaturated_codes
    tb = _vertex_table("blend", 13)
    x = np.random.default_rng(3).integers(-100, (1 << 16) + 100, size=(4000, 3))
    u = vertex_unsaturated_codes(tb, x)
    tmax = np.array([j.code_max for j in tb.fmt.joints])
    codes, st = vertex_lookup_codes(tb, x)
    np.testing.assert_array_equal(np.clip(u, 0, tmax), codes)
    np.testing.assert_array_equal((st & 2) != 0, ((u < 0) | (u > tmax)).any(axis=1))
    mid = type(tb)(tb.workspace, tb.shape, tb.fmt, np.full_like(tb.theta, 1 << 12), np.zeros_like(tb.A), {})
    feat = wcet.VertexFeatures(Export(mid, "mid", layout="native", golden=1))
    assert feat.saturates and not any(v for k, v in feat.sat_possible().items() if k.startswith("sat_"))
    low = type(tb)(tb.workspace, tb.shape, tb.fmt, np.zeros_like(tb.theta), tb.A, {})
    twins = wcet.vertex_saturating_twins(Export(low, "mid", layout="native", golden=1))
    assert len(twins) == 2
    assert wcet.VertexFeatures(twins[0]).sat_possible()["sat_lo_0"]


def test_grid_saturation_paths_from_the_data_exactly():
    """Grid search: whether each row's saturation paths are possible is decided from the winner's box corners
    (firmware_model.wcet.Features.saturation), exactly: on a 5-bit table, against every one of the 2^15 input codes
    (and out-of-range ones), a row whose largest t is THETA_CODE_MAX exactly (no saturation), the same row one
    code higher on one neuron (saturating only there, where its correction is largest) and a wild row; the inputs
    it returns take the paths it says are possible."""
    from fixedpoint_som.table import FixedTable
    base = wild(5, 11, 17)
    T = (1 << 11) - 1
    rng = np.random.default_rng(4)
    th, A = base.theta.astype(np.int64).copy(), base.A.astype(np.int64).copy()
    A[:, 0, :] = A[:, 1, :] = rng.integers(1 << 10, 1 << 12, size=(base.N, 3))
    th[:, 0] = th[:, 1] = T // 2

    def table(theta):
        return FixedTable(base.workspace, base.shape, base.fmt, base.w.copy(), theta.astype(base.theta.dtype),
                          A.astype(base.A.dtype))

    X = (1 << 5) - 1
    every = np.stack(np.meshgrid(*[np.arange(-1, X + 2)] * 3, indexing="ij"), -1).reshape(-1, 3)
    probe = wcet.Features(Export(table(th), "gs", layout="native", search="grid", golden=1))
    win = np.array([probe._winner(q) for q in probe.clamp(every)])
    t0 = Export(table(th), "gs", layout="native", search="grid", golden=1).ctl.lookup(every)[0]
    for i in (0, 1):
        top = np.full(base.N, -1)
        np.maximum.at(top, win, t0[:, i] - T // 2)    # each neuron's largest delta of row i
        th[:, i] = T - top                             # largest t = THETA_CODE_MAX exactly
    th[int(np.argmax(top)), 1] += 1                    # row 1: one code more on one neuron
    ex = Export(table(th), "gs", layout="native", search="grid", golden=1)
    feat = wcet.Features(ex)
    ok, found = feat.saturation()
    F = feat.matrix(every)
    assert {n: bool(F[:, feat.names.index(n)].any()) for n in ok} == ok
    # the features' saturation (the nearest axis codes' winner) is the lookup's own status, input by input
    sat_cols = [feat.names.index(n) for n in ok]
    np.testing.assert_array_equal((ex.ctl.lookup(every)[1] & wcet.STATUS_SATURATED) != 0, F[:, sat_cols].any(axis=1))
    assert not ok["sat_hi_0"] and ok["sat_hi_1"] and ok["sat_lo_2"] and ok["sat_hi_2"]
    G = feat.matrix(found)
    for n, v in ok.items():
        assert bool(G[:, feat.names.index(n)].any()) == v, n
    assert feat.sat_worst({n: 5 for n in feat.names}, ok) == 5 * sum(ok[f"sat_lo_{i}"] or ok[f"sat_hi_{i}"]
                                                                     for i in range(3))


def test_a_64_bit_row_reaching_2_32_is_not_certified():
    """A 64-bit row whose t can reach 2^32 would saturate high by two paths of the word-wise test: reported so (no
    plan of the formats in the tests reaches it: the gain shift keeps delta near the code range)."""
    from firmware_model.ranges import RowPlan, analyse
    rows = analyse(wild(20, 20, 24)).rows
    assert all(r.bits == 64 for r in rows) and wcet.split_saturation_tests(rows, (1 << 20) - 1) == []
    wide = RowPlan(3, 64, 1 << 40, 0, 0, -(1 << 37), 1 << 37, -(1 << 37), (1 << 37) + 4095)
    assert wcet.split_saturation_tests((rows[0], wide), 4095) == [f"row 2: t up to {wide.t_hi} >= 2^32 (its "
                                                                  "saturation test has two high paths)"]


def test_a_worst_case_the_model_does_not_reproduce_is_reported_uncertified(tmp, monkeypatch):
    t = targets.get("cortex-m3")
    _skip_missing(t)
    ex, _ = _export("sbr", tmp)         # bitpacked brute force: certified as it is
    assert wcet.certify(ex, t, count=20).wcet is not None
    real = wcet._count

    def hidden_path(t, ex, x, d):       # a cost no feature of the model explains: one more instruction on odd x_0
        return real(t, ex, x, d) + (np.asarray(x)[:, 0] & 1)
    monkeypatch.setattr(wcet, "_count", hidden_path)
    r = wcet.certify(ex, t, count=20)
    assert r.wcet is None and not r.exact_fit
    ex2 = Export(scattered(), "hdr", layout="bitpacked", word_bits=16, search="brute", golden=8)
    wcet.annotate_header(ex2, [r])
    assert "HDR_WCET_INSTR_CORTEX_M3: not certified" in ex2.files["hdr.h"]
    assert "#define HDR_WCET_INSTR" not in ex2.files["hdr.h"]


def test_certified_header_macros_compile_and_hold_the_numbers(tmp):
    t = targets.get("cortex-m3")
    _skip_missing(t)
    ex = Export(wild(13, 11, 17), "hw", layout="native", search="exact", golden=16)
    r = wcet.certify(ex, t, count=20)
    wcet.annotate_header(ex, [r])
    d = os.path.join(tmp, "hw")
    ex.write(d)
    assert f"#define HW_WCET_INSTR_CORTEX_M3 {r.wcet}u" in ex.files["hw.h"]
    with open(os.path.join(d, "use.c"), "w") as fh:
        fh.write('#include "hw.h"\nunsigned hw_budget(void) { return HW_WCET_INSTR_CORTEX_M3 + '
                 'HW_MEDIAN_INSTR_CORTEX_M3; }\n')
    tc.run_tool([tc.need("gcc"), *tc.HOST_FLAGS, "-c", "-I", d, "-o", os.path.join(d, "use.o"),
                 os.path.join(d, "use.c")])
    exe = tc.host_build(d, "hw")
    assert tc.host_run_golden(exe).strip().endswith("passed, 0 failed")
