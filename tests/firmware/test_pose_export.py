"""The pose's C entries (``NAME_pose_lookup``, ``_um``, ``_f``) through the one export path.

Bit-exact against the emulator (``fixedpoint_som.pose.pose_lookup_codes`` and the unit conversions of
``firmware_model.pose_export``): gcc -Wall -Werror with UBSan/ASan on the host, and in qemu on every
registered target; with NAME_NO_FLOAT a Cortex-M0 object calls no float or 64-bit helper; a pose the
lookup cannot answer (outside, NaN, not an orientation, singular, beyond a limit) never returns 0; an
export without the pose is the same text as before.
"""
import functools
import os
import re

import numpy as np
import pytest

from firmware_model import targets, toolchain as tc
from firmware_model.codegen import Export
from firmware_model.errors import ParameterError
from firmware_model.pose_export import STATUS_OUTSIDE
from fixedpoint_som.kinds import build_kind_table
from fixedpoint_som.pose import STATUS_CLAMPED, STATUS_ORIENTATION, STATUS_SINGULAR, pose_table
from fixedpoint_som.robot import Workspace, builtin
from fixedpoint_som.table import build_table

# (name, arm, kind, r_R, branch, fallback): the PUMA (t = 0) with llm, the KR 5 (t = 115 mm) with a vertex
# kind, the IRB 140 at r_R = 20 (the quaternion products rounded down to Q30), the other branch
CONFIGS = {"ppuma": ("puma560", "llm", 16, 1, True), "pkr5": ("kr5", "trilinear", 16, 1, True),
           "pirb": ("irb140", "llm", 20, -1, False)}


@functools.lru_cache(maxsize=None)
def _table(arm, kind):
    ws = Workspace() if arm == "puma560" else Workspace.for_arm(builtin(arm))
    return build_table(ws, 4, 12, 12, 10) if kind == "llm" else build_kind_table(ws, kind, 5, 12, 12, 10)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return str(tmp_path_factory.mktemp("pose_export"))


@functools.lru_cache(maxsize=None)
def _export(name, tmp):
    arm, kind, r_R, branch, fallback = CONFIGS[name]
    tb = _table(arm, kind)
    ex = Export(tb, name, golden=96, pose=pose_table(tb, r_R=r_R, branch=branch, fallback=fallback))
    d = os.path.join(tmp, name)
    ex.write(d)
    return ex, d


def test_golden_vectors_cover_every_status_and_never_answer_the_unanswerable(tmp):
    ex, _ = _export("ppuma", tmp)
    ps = ex.pose
    st = ps.golden_status
    assert (st == 0).sum() > 32 and (st & STATUS_SINGULAR).any() and (st & STATUS_ORIENTATION).any()
    assert (st & STATUS_CLAMPED).any()
    assert (ps.golden_um_status & STATUS_OUTSIDE).any() and (ps.golden_f_status & STATUS_OUTSIDE).any()
    # NaN / inf tool points and a NaN or > 1 quaternion component are flagged in the float entry
    p, q = ps.golden_f_in
    bad = ~np.isfinite(p).all(axis=1) | ~np.isfinite(q).all(axis=1) | (np.abs(q) > 1).any(axis=1)
    assert bad.sum() >= 4 and (ps.golden_f_status[bad] != 0).all()
    # the raw entry is the library's pose lookup, bit for bit
    from fixedpoint_som.pose import pose_lookup_codes
    c, s = pose_lookup_codes(ex.pose.pt, *ps.golden_in)
    np.testing.assert_array_equal(c, ps.golden_out)
    np.testing.assert_array_equal(s, ps.golden_status)


def test_export_without_pose_is_unchanged(tmp):
    tb = _table("puma560", "llm")
    a = Export(tb, "plain", golden=32)
    assert "pose" not in a.files["plain.h"] and "pose" not in a.files["plain.c"]
    assert "pose" not in a.files["plain_test.c"] and "plain_pose_main.h" not in a.files
    with pytest.raises(ParameterError, match="built on the exported table"):
        Export(tb, "other", golden=32, pose=pose_table(_table("kr5", "trilinear")))


@pytest.mark.toolchain
@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_host_sanitized_bit_exact(name, tmp):
    try:
        tc.need("gcc")
    except tc.ToolMissing as exc:
        pytest.skip(str(exc))
    ex, d = _export(name, tmp)
    exe = tc.host_build(d, name, sanitize=True)
    out = tc.host_run_golden(exe)
    total = ex.golden_total_with(float_entry=True, double_entry=True)
    assert out.strip().endswith(f"{total} passed, 0 failed"), out[-400:]
    assert ex.pose.golden_count + ex.pose.golden_f_count > 100


@pytest.mark.toolchain
@pytest.mark.parametrize("target", targets.names())
def test_pose_golden_vectors_bit_exact_on_target(target, tmp):
    t = targets.get(target)
    why = t.available()
    if why:
        pytest.skip(why)
    name = "pkr5" if target == "rv32imc" else "ppuma"
    ex, d = _export(name, tmp)
    out = t.run(t.golden_elf(d, name, build_dir=os.path.join(d, t.name)), timeout=120)
    assert out.strip().endswith(f"{ex.golden_total} passed, 0 failed"), out[-300:]
    rows = [ln.split() for ln in out.splitlines() if ln.startswith("pose ")]
    got = np.array([r[1:] for r in rows], dtype=np.int64)
    np.testing.assert_array_equal(got[:, :6], ex.pose.golden_out)
    np.testing.assert_array_equal(got[:, 6], ex.pose.golden_status)
    um = np.array([ln.split()[1:] for ln in out.splitlines() if ln.startswith("pose_um ")], dtype=np.int64)
    np.testing.assert_array_equal(um[:, :6], ex.pose.golden_um_out)


@pytest.mark.toolchain
def test_m0_no_float_calls_no_float_or_64_bit_helper(tmp):
    t = targets.get("cortex-m0")
    why = t.available()
    if why:
        pytest.skip(why)
    for name in ("ppuma", "pkr5"):
        _, d = _export(name, tmp)
        rep = t.object(d, name, (f"-D{name.upper()}_NO_FLOAT",))
        helpers = [u for u in rep.undefined if re.match(r"__aeabi_|__\w+di3$|__\w+[sd]f", u)]
        assert helpers == [] and rep.float_helpers == [], rep.undefined
        assert rep.symbols.get(f"{name}_pose_lookup", 0) > 0


@pytest.mark.toolchain
def test_host_many_poses_bit_exact(tmp):
    """3 000 raw, 750 um and 750 float poses (both branches, the other branch taken, flagged ones) under UBSan/ASan."""
    try:
        tc.need("gcc")
    except tc.ToolMissing as exc:
        pytest.skip(str(exc))
    tb = _table("puma560", "llm")
    ex = Export(tb, "pmany", golden=32, pose=pose_table(tb, branch="+"), pose_golden=3000)
    d = os.path.join(tmp, "pmany")
    ex.write(d)
    assert ex.pose.golden_count + ex.pose.golden_f_count == 4500
    out = tc.host_run_golden(tc.host_build(d, "pmany", sanitize=True))
    assert out.strip().endswith(f"{ex.golden_total_with(True, True)} passed, 0 failed"), out[-300:]


@pytest.mark.toolchain
@pytest.mark.parametrize("target", targets.names())
@pytest.mark.parametrize("name", ("ppuma", "ptri", "pkr5"))
def test_pose_wcet_model_exact_and_bounds_every_measured_call(name, target, tmp):
    """firmware_model.wcet.certify_pose on every registered target: the structural model reproduces every measured
    call (poses of the set, edge inputs, fallbacks, both-branch limits), is certified, bounds them all, and the
    header gains NAME_POSE_WCET_INSTR_<TARGET>.  (pkr5: no pose finds the other branch inside where the chosen
    one leaves a limit, fixedpoint_som.pose.other_branch_inside_possible; that path is not missing.)"""
    from firmware_model import wcet
    t = targets.get(target)
    why = t.available()
    if why:
        pytest.skip(why)
    if name == "ptri":       # the PUMA with a vertex kind (its lookup's own certificate, firmware_model.wcet.certify)
        ex = _ptri()
    else:
        ex, _ = _export(name, tmp)
    r = wcet.certify_pose(ex, target, count=100)
    assert r.exact_fit, (r.unexercised, r.costs)
    # the fallback path (the other branch: a + pi, -b, c + pi) is a feature of the fit, measured; its cost is 0 where
    # its selects compile to conditional execution (ARMv7-M's IT blocks: pkr5 on the M3 and M4F)
    assert "fallback" in r.costs and r.costs["fallback"] >= 0
    # the lookup's own certificate (ppuma: an llm grid table whose data never saturate a row -- decided from its
    # winners' box corners, firmware_model.wcet.Features.saturation -- so no saturation path is missing)
    assert r.lookup_wcet is not None and r.rest_worst is not None
    assert r.unexercised == [] and r.wcet is not None and r.wcet >= r.max_measured >= r.median > 0
    import copy
    ex2 = copy.copy(ex)
    ex2.files = dict(ex.files)
    wcet.annotate_pose_header(ex2, [r])
    assert f"#define {wcet.pose_header_macro(name, target)} {r.wcet}u" in ex2.files[f"{name}.h"]


def test_other_branch_inside_possible_decides_the_fallback_path(tmp):
    """fixedpoint_som.pose.other_branch_inside_possible: the KR 5 (joints 4 and 6 hold every angle, joint 5's limits
    symmetric) never finds the other branch inside where the chosen one leaves a limit -- none of 6 000 poses over
    all rotations, hundreds of which take the fallback, does --, the PUMA does (some of the same poses), a table
    without the fallback never; the other branch's b, atan2m(-y, x), is -atan2m(y, x) modulo the turn bit for bit."""
    from fixedpoint_som.pose import ATAN_TAB, atan2m, encode_pose, other_branch_inside_possible, pose_set, wrap, wrist_path
    seen = {}
    for name in ("pkr5", "ppuma"):
        ex, _ = _export(name, tmp)
        pt = ex.pose.pt
        ps = pose_set(pt, 6000, 5, kind="all")
        pc, qc, _ = encode_pose(pt, ps.p, ps.quat)
        F = wrist_path(pt, pc, qc)
        assert F["fallback"].sum() > 100
        seen[name] = (other_branch_inside_possible(pt), bool(F["other_inside"].any()))
    assert seen == {"pkr5": (False, False), "ppuma": (True, True)}
    assert not other_branch_inside_possible(_export("pirb", tmp)[0].pose.pt)      # fallback off
    rng = np.random.default_rng(6)
    edge = [0, 1, -1, (1 << 30), -(1 << 30), (1 << 31) - 1, -(1 << 31) + 1]
    yx = np.concatenate([rng.integers(-(1 << 31) + 1, 1 << 31, size=(4000, 2)), rng.integers(-40, 41, size=(2000, 2)),
                         np.array([[a, b] for a in edge for b in edge])])
    for y, x in yx:
        a, m = atan2m(np.int64(y), np.int64(x), ATAN_TAB)
        b, n = atan2m(np.int64(-y), np.int64(x), ATAN_TAB)
        assert b == wrap(np.int64(-a)) and m == n, (y, x)


@functools.lru_cache(maxsize=None)
def _ptri():
    tb = build_kind_table(Workspace(), "trilinear", 5, 12, 12, 10)
    return Export(tb, "ptri", golden=64, pose=pose_table(tb, branch=-1))


def test_joint_limits_text_is_wrist_joints_for_limits_beyond_a_turn(tmp):
    """The C's pose_joints (written out per arm from int32 intervals, branch-free) moves each joint a turn up or
    down and flags it outside exactly as ``_kernels.wrist_joints`` does, on limits the built-ins do not have:
    ranges beyond a turn on either side, a narrow one, one of two turns."""
    from types import SimpleNamespace
    from fixedpoint_som.pose import _kernels as PK
    from firmware_model.pose_export import joints_text
    try:
        gcc = tc.need("gcc")
    except tc.ToolMissing as exc:
        pytest.skip(str(exc))
    deg = lambda d: int(round(d / 360.0 * PK.TURN))        # noqa: E731
    cases = [((0, 400), (-400, -20), (100, 120)), ((-350, 350), (-720, 0), (-30, 700)), ((-180, 179), (5, 6), (-1, 1))]
    rng = np.random.default_rng(4)
    ex, d = _export("ppuma", tmp)
    src = ex.files["ppuma.c"]
    helpers = "".join(re.search(r"POSE_INLINE %s\(.*?\n}\n" % f, src, re.S).group(0)
                      for f in (r"int32_t pose_i32", r"uint32_t pose_in"))
    e = rng.integers(-PK.HALF, PK.HALF, (400, 3))
    e[:6] = [[-PK.HALF] * 3, [PK.HALF - 1] * 3, [0] * 3, [deg(100)] * 3, [deg(-20)] * 3, [deg(120)] * 3]
    up = down = outside = 0
    for k, lim in enumerate(cases):
        v = SimpleNamespace(lo=np.array([deg(a) for a, _ in lim], dtype=np.int64),
                            hi=np.array([deg(b) for _, b in lim], dtype=np.int64),
                            sign=np.array([1, -1, 1], dtype=np.int64),
                            const=np.array([0, deg(30), deg(-200)], dtype=np.int64))
        body = ("#include <stdint.h>\n#include <stdio.h>\n#define POSE_INLINE static inline\n" + helpers
                + "static int pose_joints(const int32_t e[3], int64_t q[3])\n{\n    uint32_t inside = 1u;\n"
                + joints_text(v) + "\n    return (int)inside;\n}\nstatic const int32_t E[][3] = {"
                + ",".join("{%d,%d,%d}" % tuple(int(x) for x in r) for r in e) + "};\n"
                "int main(void)\n{\n    unsigned m;\n    for (m = 0; m < sizeof E / sizeof E[0]; m++) {\n"
                "        int64_t q[3];\n        int in = pose_joints(E[m], q);\n"
                "        printf(\"%d %lld %lld %lld\\n\", in, (long long)q[0], (long long)q[1], (long long)q[2]);\n"
                "    }\n    return 0;\n}\n")
        c = os.path.join(tmp, f"joints{k}.c")
        with open(c, "w") as fh:
            fh.write(body)
        exe = c[:-2]
        tc.run_tool([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wconversion", "-Werror", "-fsanitize=undefined",
                     "-fno-sanitize-recover", c, "-o", exe])
        out = tc.run_tool([exe]).stdout.split("\n")
        for m in range(len(e)):
            q = np.empty(3, dtype=np.int64)
            inside = PK.wrist_joints(e[m].astype(np.int64), v.sign, v.const, v.lo, v.hi, q)
            assert out[m].split() == [str(int(inside))] + [str(int(x)) for x in q], (k, m)
            up, down, outside = up + (q >= PK.HALF).sum(), down + (q < -PK.HALF).sum(), outside + (not inside)
    assert up and down and outside, (up, down, outside)     # joints moved a turn up, down, and left outside
