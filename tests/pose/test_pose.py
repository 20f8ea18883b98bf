"""The pose stage: spherical-wrist detection, the integer pose lookup bit for bit against the naive
reference, the arctangent and the rounding rule, status bits, and FK of the six joints against the target pose."""
from __future__ import annotations

import dataclasses
import functools
import math
from fractions import Fraction

import numpy as np
import pytest

from fixedpoint_som.pose import (PoseError, evaluate_pose, flange_pose, matrix_from_quaternion, pose_errors,
                                 pose_lookup, pose_lookup_codes, pose_set, pose_table, quaternion_from_matrix,
                                 rotation_angle, encode_pose, status_counts, STATUS_SINGULAR, STATUS_LIMIT,
                                 STATUS_ORIENTATION, STATUS_CLAMPED, atan_residual, magnitude_residual)
from fixedpoint_som.pose import _kernels as PK
from fixedpoint_som.robot import (WristError, Workspace, builtin, centre_offset, pose_fk, spherical_wrist,
                                  wrist_centre_arm)
from fixedpoint_som.table import build_table
from tests.naive import pose as NP

SIX_AXIS = ("puma560", "irb140", "kr5", "stanford")


@functools.lru_cache(maxsize=None)
def table_of(name: str, n: int = 4, bits=(12, 12, 10), kind: str = "llm"):
    arm = builtin(name)
    ws = Workspace() if name == "puma560" else Workspace.for_arm(arm)
    if kind == "llm":
        return build_table(ws, n, *bits)
    from fixedpoint_som.kinds import build_kind_table
    return build_kind_table(ws, kind, n, *bits)


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    Z = np.zeros(np.shape(t) + (3, 3))
    Z[..., 0, 0], Z[..., 0, 1], Z[..., 1, 0], Z[..., 1, 1], Z[..., 2, 2] = c, -s, s, c, 1.0
    return Z


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    Z = np.zeros(np.shape(t) + (3, 3))
    Z[..., 0, 0], Z[..., 0, 2], Z[..., 2, 0], Z[..., 2, 2], Z[..., 1, 1] = c, s, -s, c, 1.0
    return Z


# ------------------------------------------------------------------------------------ the wrist's facts

@pytest.mark.parametrize("name", SIX_AXIS)
def test_builtin_wrist_decomposition(name):
    arm = builtin(name)
    w = spherical_wrist(arm)
    rng = np.random.default_rng(3)
    lim = np.array([[j.lower, j.upper] for j in arm.joints])
    q = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * rng.random((200, 6))
    T = pose_fk(arm, q)
    R, p = T[:, :3, :3], T[:, :3, 3]
    e = (q[:, 3:] - w.const) / w.sign                       # the ZYZ angles of q4..q6
    M = np.swapaxes(w.r03(q[:, :3]), -1, -2) @ R @ w.H.T
    assert np.abs(M - _rz(e[:, 0]) @ _ry(e[:, 1]) @ _rz(e[:, 2])).max() < 1e-12
    # the wrist centre c = p - R t is the table's point (FK of joints 1-3 alone)
    assert np.abs(p - np.einsum("mij,j->mi", R, w.t) - arm.fk(q[:, :3])).max() < 1e-12
    assert centre_offset(arm) < 1e-12
    assert np.array_equal(w.limits, np.array([[j.lower, j.upper] for j in arm.joints[3:]]))


def test_wrist_to_tool_offsets_are_the_models():
    assert np.abs(spherical_wrist(builtin("puma560")).t).max() < 1e-15
    assert np.allclose(spherical_wrist(builtin("irb140")).t, (0, 0, 0.065), atol=1e-15)
    assert np.allclose(spherical_wrist(builtin("kr5")).t, (0, 0, 0.115), atol=1e-15)


def _one_line(exc):
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_refusals_of_arms_without_a_spherical_wrist():
    for name in ("leg3", "nonortho75"):
        with pytest.raises(WristError) as e:
            spherical_wrist(builtin(name))
        assert "six-joint" in _one_line(e)
    puma = builtin("puma560")
    offset = puma.with_joint(5, a=0.01)
    with pytest.raises(WristError) as e:
        spherical_wrist(offset)
    assert "do not meet in one point" in _one_line(e) and "not a spherical wrist" in str(e.value)
    slanted = puma.with_joint(4, alpha=1.0)
    with pytest.raises(WristError) as e:
        spherical_wrist(slanted)
    assert "orthogonal" in _one_line(e)
    # a table for an arm without a wrist: refused by the pose table, one line
    with pytest.raises(WristError):
        pose_table(build_table(Workspace.for_arm(builtin("leg3")), 2, 6, 6, 6))


def test_six_joint_dh_file_and_urdf(tmp_path):
    from fixedpoint_som.robot import dh_text, load_dh
    puma = builtin("puma560")
    f = tmp_path / "puma.dh"
    f.write_text(dh_text(puma))
    w0, w1 = spherical_wrist(puma), spherical_wrist(load_dh(str(f)))
    assert np.allclose(w0.pre, w1.pre) and np.allclose(w0.sign, w1.sign) and np.allclose(w0.const, w1.const)
    pytest.importorskip("yourdfpy")
    from fixedpoint_som.robot.urdf import load_urdf, urdf_text
    irb = builtin("irb140")                     # its flange is 65 mm beyond the wrist centre
    flange = dataclasses.replace(irb, tip_frame=6)
    u = tmp_path / "irb6.urdf"
    u.write_text(urdf_text(flange, "irb6"))
    arm = load_urdf(str(u), "tip")
    assert arm.convention == "urdf" and len(arm.joints) == 6
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, (50, 6))
    # the pose is the last joint's frame (link6): the file's fixed tip offset (d6) is the table point's only
    d6 = np.eye(4)
    d6[2, 3] = 0.065
    assert np.abs(pose_fk(arm, q) @ d6 - pose_fk(irb, q)).max() < 1e-12
    wu = spherical_wrist(arm)
    assert np.abs(wu.t).max() < 1e-12
    # the URDF's tip is the flange: its table point is not the wrist centre until moved there
    assert centre_offset(arm) > 0.01
    wc = wrist_centre_arm(arm)
    assert centre_offset(wc) < 1e-12
    T = pose_fk(arm, q)
    e = (q[:, 3:] - wu.const) / wu.sign
    M = np.swapaxes(wu.r03(q[:, :3]), -1, -2) @ T[:, :3, :3] @ wu.H.T
    assert np.abs(M - _rz(e[:, 0]) @ _ry(e[:, 1]) @ _rz(e[:, 2])).max() < 1e-12


# ------------------------------------------------------------------------------------ arithmetic

def test_rshift_is_round_half_up():
    rng = np.random.default_rng(1)
    for v in list(rng.integers(-2 ** 62, 2 ** 62, 2000)) + [-3, -2, -1, 0, 1, 2, 3, 5, -5]:
        for s in (0, 1, 2, 7, 30, 45):
            want = Fraction(int(v), 2 ** s)
            r = PK.rshift(np.int64(v), s)
            assert r == NP.rshift(int(v), s)
            assert abs(r - want) <= Fraction(1, 2) and (abs(r - want) < Fraction(1, 2) or r > want)   # ties up
    assert [int(PK.rshift(np.int64(v), 1)) for v in (-3, -1, 1, 3)] == [-1, 0, 1, 2]


def test_sincos_and_atan2_against_naive_and_math():
    rng = np.random.default_rng(2)
    angles = list(rng.integers(-2 ** 33, 2 ** 33, 3000)) + [0, PK.QUARTER, -PK.QUARTER, PK.HALF, -PK.HALF,
                                                          PK.HALF - 1, PK.TURN, 3 * PK.QUARTER]
    # the table's own angles and the edges of their intervals (the largest rest, both signs)
    angles += [j * PK.SC_STEP + e for j in range(0, 1 << PK.SC_BITS, 7) for e in (0, PK.SC_HALF - 1, -PK.SC_HALF)]
    worst = 0.0
    for a in angles:
        c, s = PK.sincos(np.int64(a))
        assert (c, s) == NP.sincos(int(a))
        t = int(a) * 2 * math.pi / PK.TURN
        worst = max(worst, abs(c - math.cos(t) * PK.ONE), abs(s - math.sin(t) * PK.ONE))
    assert worst <= PK.SINCOS_LSB      # docs/pose.md (P4)
    # atan2m: bit for bit the naive reference; the angle within atan_residual of math.atan2 of its inputs, the
    # magnitude within magnitude_residual of |(x, y)| (+ 1/2), on random pairs of every size and the octant edges
    rho, rel = atan_residual(), magnitude_residual()
    pairs = [(int(y) >> int(s), int(x) >> int(s)) for (x, y), s in zip(rng.integers(-2 ** 31 + 1, 2 ** 31, (6000, 2)),
                                                                        rng.integers(0, 31, 6000))]
    pairs += [(y, x) for v in (1, 2 ** 15 - 1, 2 ** 30, 2 ** 31 - 1) for y, x in
              ((v, v), (-v, v), (v, -v), (-v, -v), (v - 1, v), (v, v - 1), (0, v), (v, 0), (0, -v), (-v, 0))] + [(0, 0)]
    for y, x in pairs:
        a, r = PK.atan2m(np.int64(y), np.int64(x), PK.ATAN_TAB)
        assert (a, r) == NP.atan2(y, x)
        # odd in y modulo a turn, bit for bit (the other wrist branch's b is -b by it)
        assert PK.atan2m(np.int64(-y), np.int64(x), PK.ATAN_TAB) == (PK.wrap(np.int64(-a)), r)
        if x or y:
            d = a * 2 * math.pi / PK.TURN - math.atan2(y, x)
            assert abs((d + math.pi) % (2 * math.pi) - math.pi) <= rho
            assert abs(r - math.hypot(x, y)) <= math.hypot(x, y) * rel + 0.5
    assert PK.atan2m(np.int64(0), np.int64(0), PK.ATAN_TAB) == (0, 0)


def test_atan_quadratic_fits_32_bits_for_every_segment_and_rest():
    """(P5)'s Horner products and sums, over every segment j and every rest u the division can leave (and more:
    all |u| <= 2^9), stay below 2^31 with the rounding's offset added: the C's 32-bit products are exact."""
    tab = PK.ATAN_TAB
    u = np.arange(-(1 << (PK.ATAN_USH - 1)), (1 << (PK.ATAN_USH - 1)) + 1, dtype=np.int64)[:, None]
    for k in (0, 3):
        inner = u * tab[k + 2][None, :]
        t = tab[k + 1][None, :] + ((inner + (1 << (PK.ATAN_S2 - 1))) >> PK.ATAN_S2)
        outer = u * t
        for v, s in ((inner, PK.ATAN_S2), (outer, PK.ATAN_S1)):
            assert np.abs(v).max() + (1 << (s - 1)) < 1 << 31
        assert np.abs(tab[k] + ((outer + (1 << (PK.ATAN_S1 - 1))) >> PK.ATAN_S1)).max() < 1 << 31


# ------------------------------------------------------------------------------------ the lookup, bit for bit

def _edge_poses(pt, n, seed):
    ps = pose_set(pt, n, seed, cone_deg=180.0)
    p, q = ps.p.copy(), ps.quat.copy()
    q[0] = (1, 0, 0, 0)
    q[1] = (0, 1, 0, 0)
    q[2] = (-0.5, 0.5, -0.5, 0.5)
    p[3] += 1.0                                 # far outside the cube
    pc, qc, _ = encode_pose(pt, p, q)
    qc[4] = 0                                   # no orientation
    qc[5] = (1 << pt.fmt.quat_frac) + 9        # saturated components
    pc[6] = (2 ** 40, -2 ** 40, 7)             # outside the tool point's format
    return pc, qc


@pytest.mark.parametrize("name,kind,r_R,branch,fallback", [
    ("puma560", "llm", 16, 1, True), ("puma560", "llm", 23, -1, False), ("puma560", "trilinear", 12, 1, True),
    ("kr5", "llm", 16, 1, True), ("irb140", "llm", 10, -1, True), ("stanford", "llm", 16, 1, False)])
def test_kernels_bit_exact_against_naive(name, kind, r_R, branch, fallback):
    pt = pose_table(table_of(name, kind=kind, n=3 if kind == "trilinear" else 4), r_R=r_R, branch=branch,
                    fallback=fallback, singular_deg=2.0)
    pc, qc = _edge_poses(pt, 250, 7)
    got, st = pose_lookup_codes(pt, pc, qc)
    want, wst = NP.naive_pose_codes(pt, pc, qc)
    assert np.array_equal(got, want)
    assert np.array_equal(st, wst)
    assert st[4] & STATUS_ORIENTATION and st[5] & STATUS_ORIENTATION and st[3] & STATUS_CLAMPED and st[6] & STATUS_CLAMPED


# ------------------------------------------------------------------------------------ what the answer reaches

@pytest.mark.parametrize("name", SIX_AXIS)
def test_fk_of_the_six_joints_reaches_the_pose(name):
    tb = table_of(name, n=6, bits=(14, 14, 12))
    pt = pose_table(tb)
    ps = pose_set(pt, 3000, 11, cone_deg=30.0)
    q6, st = pose_lookup(pt, ps.p, ps.quat)
    ok = st == 0
    assert ok.mean() > 0.9
    et, eo = pose_errors(pt, q6, ps.p, ps.R)
    # the float reference: exact IK of the same poses, FK reaches them to rounding
    qf, sing, inside = NP.float_pose_ik(pt, ps.p, ps.R)
    ef, of = pose_errors(pt, qf, ps.p, ps.R)
    assert ef[inside].max() < 1e-9 and of[inside].max() < 1e-9
    # the orientation error comes from the wrist: its output codes (half an LSB each), the quaternion's
    # quantisation (at most 2 |dq| <= 2 * 2 * 2^-f) and the arithmetic's rounding; the tool point's from the table
    tol = sum(f.scale for f in pt.fmt.joints) / 2 + 4 * 2.0 ** -pt.fmt.quat_frac + 1e-6
    assert eo[ok].max() < tol
    ec = np.linalg.norm(tb.workspace.arm.fk(q6[:, :3]) - ps.centre, axis=1)
    t = np.linalg.norm(pt.wrist.t)
    assert np.all(et[ok] <= ec[ok] + t * eo[ok] + 1e-6)
    # the wrist joints are the float reference's, shifted only by joints 1-3's table error
    d = np.abs((q6[:, 3:] - qf[:, 3:] + np.pi) % (2 * np.pi) - np.pi)
    assert np.median(d[ok & ~sing]) < 0.05


def test_status_bits_singular_limit_and_branches():
    tb = table_of("puma560", n=6, bits=(14, 14, 12))
    pt = pose_table(tb, singular_deg=3.0, fallback=False)
    ws = tb.workspace
    c = np.array(ws.centre)
    q123 = ws.ik(c[None])[0]
    # q5 = 0: axes 4 and 6 aligned -> singular; q5 = 40 deg, q4 = 150 deg: inside on one branch only
    for q456, singular in (((0.3, 0.0, 0.2), True), ((2.6, 0.7, 0.1), False)):
        q6 = np.array([[*q123, *q456]])
        T = pose_fk(tb.workspace.arm, q6)
        quat = quaternion_from_matrix(T[:, :3, :3])
        for branch in (1, -1):
            got, st = pose_lookup(pose_table(tb, singular_deg=3.0, branch=branch, fallback=False), T[:, :3, 3], quat)
            assert bool(st[0] & STATUS_SINGULAR) == singular
            if not singular:
                # branch +1 is the model's q5 > 0 solution: within limits (q4 = 150 deg) -> the same joints;
                # branch -1 needs q4 = -30 deg, q5 = -40 deg, q6 = 0.1 - 180 deg: inside the PUMA's limits too
                if branch == 1:
                    assert not st[0] & STATUS_LIMIT
                    assert np.abs(got[0, 3:] - q456).max() < 0.02   # joints 1-3 carry the table's error
                else:
                    assert got[0, 4] < 0


def test_limit_bit_when_neither_branch_fits():
    arm = builtin("puma560")
    js = list(arm.joints)
    js[3] = dataclasses.replace(js[3], lower=-0.3, upper=0.3)
    js[5] = dataclasses.replace(js[5], lower=-0.3, upper=0.3)
    narrow = dataclasses.replace(arm, joints=tuple(js))
    tb = build_table(Workspace(arm=narrow), 4, 12, 12, 10)
    pt = pose_table(tb)                     # fallback on
    ws = tb.workspace
    q123 = ws.ik(np.array(ws.centre)[None])[0]
    # q4 = 1.0 rad is outside [-0.3, 0.3]; the other branch needs q4 = 1.0 - pi: outside too
    T = pose_fk(narrow, np.array([[*q123, 1.0, 0.8, 0.1]]))
    _, st = pose_lookup(pt, T[:, :3, 3], quaternion_from_matrix(T[:, :3, :3]))
    assert st[0] & STATUS_LIMIT
    T = pose_fk(narrow, np.array([[*q123, 0.1, 0.8, 0.1]]))
    q, st = pose_lookup(pt, T[:, :3, 3], quaternion_from_matrix(T[:, :3, :3]))
    assert st[0] == 0 and abs(q[0, 3] - 0.1) < 0.05


def test_validation_is_one_line():
    pt = pose_table(table_of("puma560"))
    for bad in (lambda: pose_table(table_of("puma560"), r_R=2), lambda: pose_table(table_of("puma560"), branch=0),
                lambda: pose_table(table_of("puma560"), singular_deg=90),
                lambda: pose_lookup(pt, [[0, -0.5, 0.6]], [[1, 0, 0, 0.1]]),
                lambda: pose_lookup(pt, [[0, -0.5, np.nan]], [[1, 0, 0, 0]]),
                lambda: pose_lookup(pt, [[0, -0.5, 0.6]], [[1, 0, 0]]),
                lambda: pose_lookup_codes(pt, [[0.5, 1, 2]], [[1, 0, 0, 0]])):
        with pytest.raises(ValueError) as e:
            bad()
        assert "\n" not in str(e.value)


def test_quaternion_helpers_round_trip():
    rng = np.random.default_rng(5)
    q = rng.standard_normal((500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    R = matrix_from_quaternion(q)
    assert np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max() < 1e-12
    assert rotation_angle(matrix_from_quaternion(quaternion_from_matrix(R)), R).max() < 1e-7


def test_evaluate_pose_is_reproducible_and_complete():
    pt = pose_table(table_of("kr5", n=4))
    a = evaluate_pose(pt, 2000, seed=3, worst=4, jitter=8)
    b = evaluate_pose(pt, 2000, seed=3, worst=4, jitter=8)
    assert a == b
    assert a["poses"] == 2000 and a["ok"] + a["singular"] + a["limit"] + a["clamped"] >= 2000
    assert a["e_tool_worst_mm"] >= a["e_tool_max_mm"] > 0 and a["e_orient_worst_deg"] >= a["e_orient_max_deg"] > 0
    assert status_counts(np.array([0, 4, 12], dtype=np.uint8)) == {
        "clamped": 0, "saturated": 0, "singular": 2, "limit": 1, "orientation": 0, "ok": 1}


def test_pose_fk_of_a_flange_matches_flange_pose():
    pt = pose_table(table_of("irb140"))
    q = np.zeros((1, 6))
    p, R = flange_pose(pt, q)
    assert np.allclose(pose_fk(pt.arm, q)[0, :3, 3], p[0]) and np.allclose(R[0], pose_fk(pt.arm, q)[0, :3, :3])


def test_pose_equation_table_resolves_to_public_names():
    import importlib
    import re

    import fixedpoint_som
    doc = fixedpoint_som.__doc__
    block = doc[doc.index("Pose (docs/pose.md) -> function"):]
    paths = re.findall(r"^\(P\d\).*`([\w.]+)`\s*$", block, re.M)
    assert len(paths) == 9
    for p in paths:
        mod, name = p.rsplit(".", 1)
        assert not name.startswith("_")
        assert hasattr(importlib.import_module(f"fixedpoint_som.{mod}"), name), p


@pytest.mark.slow
@pytest.mark.parametrize("name", ("puma560", "kr5"))
def test_certified_pose_bound_holds_on_samples(name):
    from fixedpoint_som.certify import certify
    from fixedpoint_som.pose import pose_bound
    tb = table_of(name, n=3, bits=(12, 12, 10))
    pt = pose_table(tb, singular_deg=2.0)
    b = pose_bound(pt, certify(tb).bound)
    r = evaluate_pose(pt, 20000, seed=5, cone_deg=60.0, worst=16, jitter=32)
    assert r["e_tool_worst_mm"] <= b["tool_mm"]
    assert r["e_orient_worst_deg"] <= b["orient_deg"]
    # near the singular band, where a and c are least conditioned
    ps = pose_set(pt, 20000, 6, cone_deg=180.0)
    q6, st = pose_lookup(pt, ps.p, ps.quat)
    et, eo = pose_errors(pt, q6, ps.p, ps.R)
    ok = st == 0
    assert et[ok].max() <= b["tool_m"] and eo[ok].max() <= b["orient_rad"]


def test_wrist_path_follows_the_lookup():
    """fixedpoint_som.pose.wrist_path (the branch quantities the C's instruction count is fitted to) takes the
    branch the lookup takes: the fallback where the chosen branch leaves a limit, the other branch inside exactly
    where the lookup answers without LIMIT."""
    from fixedpoint_som.pose import STATUS_LIMIT, joint_paths_possible, wrist_path
    pt = pose_table(table_of("puma560"))
    ps = pose_set(pt, 300, 5, kind="all")
    pc, qc, _ = encode_pose(pt, ps.p, ps.quat)
    F = wrist_path(pt, pc, qc)
    _, st = pose_lookup_codes(pt, pc, qc)
    pt_nf = pose_table(pt.table, fallback=False)
    _, st_nf = pose_lookup_codes(pt_nf, pc, qc)
    np.testing.assert_array_equal(F["fallback"], (st_nf & STATUS_LIMIT) != 0)
    np.testing.assert_array_equal(F["fallback"] & (1 - F["other_inside"]), (st & STATUS_LIMIT) != 0)
    assert F["fallback"].any() and F["other_inside"].any()
    for n in ("atan_fold", "atan_neg", "atan_swap"):
        assert (F[n] <= 3).all() and F[n].any()
    assert joint_paths_possible(pt) >= {"below", "above"}


def test_with_pose_columns_is_pose_figures_per_row_and_lends_the_certificate():
    from fixedpoint_som.kinds import get_kind
    from fixedpoint_som.pose import pose_figures, with_pose_columns
    ws, kind = Workspace(), get_kind("llm")
    rows = [{"n": 4, "r_w": 12, "r_theta": 12, "r_A": 10}, {"n": 4, "r_w": 12, "r_theta": 14, "r_A": 10}]
    tb = kind.build(ws, 4, 12, 12, 10)
    pb = kind.certify(tb).bound * 1e3
    got = with_pose_columns(ws, [{**rows[0], "e_bound_mm": pb}, rows[1]], kind, bound=True, n_random=200, seed=1)
    assert got[0] == {**rows[0], "e_bound_mm": pb, **pose_figures(tb, n_random=200, seed=1, bound=True)}
    assert got[1]["e_tool_bound_mm"] >= got[1]["e_tool_worst_mm"] > 0
    assert got[1]["e_orient_bound_deg"] >= got[1]["e_orient_worst_deg"] > 0
    # a position certificate lent by the row is the one the tool-point bound is built on
    fake = with_pose_columns(ws, [{**rows[0], "e_bound_mm": pb + 1.0}], kind, bound=True, n_random=200, seed=1)
    assert fake[0]["e_tool_bound_mm"] == pytest.approx(got[0]["e_tool_bound_mm"] + 1.0, abs=1e-9)
    # sampled only: no certified column
    assert set(with_pose_columns(ws, rows[:1], kind, n_random=200, seed=1)[0]) == set(rows[0]) | {"e_tool_worst_mm",
                                                                                                 "e_orient_worst_deg"}


def test_pose_optimum_refuses_an_orientation_tolerance_without_a_tolerance():
    from fixedpoint_som.kinds import get_kind
    from fixedpoint_som.pose import pose_optimum
    with pytest.raises(PoseError, match="orientation tolerance"):
        pose_optimum(Workspace(), [get_kind("llm")], budget_bytes=1e6, orientation_tolerance_deg=0.05)
