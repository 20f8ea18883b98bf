"""The generic arm model: FK against plain matrix products and the Robotics Toolbox, the analytic
Jacobian against differences, the numerical inverse, the PUMA's closed form against the chain."""
import dataclasses
import json
import math
import os

import numpy as np
import pytest

from fixedpoint_som.robot import (BUILTINS, PUMA560, ArmError, ArmModel, Joint, builtin, dh_text, fk_scalar,
                                  parse_dh)
from naive.arms import fk_naive, jacobian_fd

HERE = os.path.dirname(os.path.abspath(__file__))
REF = os.path.join(HERE, "rtb_reference.json")


def poses(arm, n, seed):
    lim = arm.qlim_array
    return lim[:, 0] + (lim[:, 1] - lim[:, 0]) * np.random.default_rng(seed).random((n, 3))


def generic(arm):
    return arm.as_chain()


@pytest.mark.parametrize("name", list(BUILTINS))
def test_fk_and_jacobian_against_plain_matrix_products(name):
    arm = builtin(name)
    q = poses(arm, 40, 1)
    assert np.abs(arm.fk(q) - np.array([fk_naive(arm, t) for t in q])).max() < 1e-12
    J = arm.jacobian(q)
    assert np.abs(J - np.array([jacobian_fd(arm, t) for t in q])).max() < 1e-8
    A, det = arm.inverse_jacobian(q, return_det=True)
    good = np.abs(det) > 1e-6
    assert np.abs(np.einsum("nij,njk->nik", A[good], J[good]) - np.eye(3)).max() < 1e-8
    assert np.allclose(det, np.linalg.det(J), rtol=1e-9, atol=1e-15)


def test_fk_against_stored_toolbox_values():
    ref = json.load(open(REF))
    assert set(ref["arms"]) == set(BUILTINS)
    for name, r in ref["arms"].items():
        arm = builtin(name)
        assert np.abs(arm.fk(np.array(r["q"])) - np.array(r["p"])).max() < 1e-9, name
        assert np.abs(generic(arm).fk(np.array(r["q"])) - np.array(r["p"])).max() < 1e-9, name


def test_fk_against_live_toolbox():
    pytest.importorskip("roboticstoolbox")
    from robot.make_rtb_reference import poses as ref_poses, toolbox_model, toolbox_point
    for name in BUILTINS:
        arm = builtin(name)
        rob = toolbox_model(arm)
        q = ref_poses(arm, 8, seed=5)
        p = np.array([toolbox_point(rob, arm, t) for t in q])
        assert np.abs(arm.fk(q) - p).max() < 1e-9, name


def test_puma_closed_form_agrees_with_generic_chain_in_fk_jacobian_and_ik():
    arm = builtin("puma560")
    gen = generic(arm)
    assert arm.kernel_view.kind == 0 and gen.kernel_view.kind == 1
    q = np.random.default_rng(2).uniform(-3.2, 3.2, (2000, 3))
    assert np.abs(arm.fk(q) - gen.fk(q)).max() < 1e-9
    assert np.abs(PUMA560.fk(q) - arm.fk(q)).max() == 0.0        # the fast path is the old closed form
    assert np.abs(arm.jacobian(q) - gen.jacobian(q)).max() < 1e-9
    c = np.array([0.0, -0.55, 0.65])
    p = c + 0.35 * (np.random.default_rng(3).random((3000, 3)) - 0.5)
    for config in ("right-up", "left-down"):
        th = PUMA560.ikine_a(p, config)
        # numerical inverse by continuation from the closed-form solution at the centre
        qn = gen.ik_along(PUMA560.ikine_a(c, config), p)
        assert np.abs(gen.fk(qn) - p).max() < 1e-10
        assert np.abs(PUMA560.fk(th) - p).max() < 1e-9
        assert np.abs(gen.fk(qn) - PUMA560.fk(th)).max() < 1e-9
        # the same angles up to whole turns (the closed form wraps each point into the limits alone)
        turns = np.round((qn - th) / (2 * math.pi))
        assert np.abs(qn - th - 2 * math.pi * turns).max() < 1e-9


@pytest.mark.parametrize("name", [n for n in BUILTINS if n != "puma560"])
def test_numerical_inverse_round_trip(name):
    arm = builtin(name)
    q = arm.posture + 0.05 * (np.random.default_rng(4).random((500, 3)) - 0.5)
    p = arm.fk(q)
    qn = arm.ik_along(arm.posture, p)
    assert np.abs(arm.fk(qn) - p).max() <= 1e-10
    assert np.abs(qn - q).max() < 1e-7          # the branch of the posture, not another solution
    qd = arm.ik(p, q + 1e-3)
    assert np.abs(qd - q).max() < 1e-7


def test_unreachable_point_is_refused_not_returned():
    arm = builtin("leg3")
    with pytest.raises(ArmError, match="not solved"):
        arm.ik([[1.0, 0.0, 0.0]], arm.posture)
    q, ok = arm.ik([[1.0, 0.0, 0.0], arm.fk(arm.posture)], arm.posture, strict=False)
    assert ok.tolist() == [False, True] and np.isnan(q[0]).all()


def test_with_offset_and_link_scale():
    arm = builtin("nonortho75")
    q = poses(arm, 20, 6)
    d = math.radians(3.0)
    worn = arm.with_offset(2, d)
    qq = q.copy()
    qq[:, 1] += d
    assert np.abs(worn.fk(q) - arm.fk(qq)).max() < 1e-12
    assert type(worn) is ArmModel and worn.closed_form is None and "joint 2" in worn.name and arm.joints[1].theta == 0.0
    longer = arm.with_link_scale(2, 1.01)
    assert longer.joints[1].a == pytest.approx(0.404) and longer.joints[1].d == pytest.approx(0.101)
    assert np.abs(longer.fk(q) - np.array([fk_naive(longer, t) for t in q])).max() < 1e-12
    # the PUMA's closed form is dropped: the derived arm runs the chain
    p = builtin("puma560").with_offset(1, 0.0)
    assert p.kernel_view.kind == 1
    st = builtin("stanford").with_offset(3, 0.01)         # prismatic: metres
    assert st.joints[2].d == pytest.approx(0.01)


def test_record_round_trip_is_exact():
    for name in BUILTINS:
        arm = builtin(name).with_offset(2, 0.01)
        back = ArmModel.from_dict(json.loads(json.dumps(arm.to_dict())))
        assert back == arm
    a = builtin("puma560")
    assert ArmModel.from_dict(a.to_dict()).kernel_view.kind == 0


def test_kernels_take_the_view_in_numba():
    from numba import njit
    v = builtin("irb140").kernel_view

    @njit
    def f(view, a, b, c):
        return fk_scalar(view, a, b, c)

    q = np.array([0.1, -0.4, 0.3])
    assert np.allclose(f(v, *q), builtin("irb140").fk(q), atol=0, rtol=0)


def test_model_validation():
    j = Joint("j", "revolute", lower=-1, upper=1)
    with pytest.raises(ArmError, match="three joints"):
        ArmModel("x", (j, j))
    with pytest.raises(ArmError, match="lower limit"):
        ArmModel("x", (j, j, Joint("k", lower=1, upper=0)))
    with pytest.raises(ArmError, match="cannot be held"):
        ArmModel("x", (j, j, Joint("k", hold=0.0)))
    with pytest.raises(ArmError, match="kind"):
        ArmModel("x", (j, j, Joint("k", kind="screw")))
    with pytest.raises(ArmError, match="tip frame"):
        ArmModel("x", (j, j, j), tip_frame=4)
    from fixedpoint_som.robot import Puma560
    with pytest.raises(ArmError, match="closed form"):
        Puma560("x", (j, j, j, Joint("w", hold=0.0)), tip_frame=4)
    rec = builtin("puma560").to_dict()
    with pytest.raises(ArmError, match="unknown closed form 'scara'; known: puma560"):
        ArmModel.from_dict({**rec, "closed_form": "scara"})
    assert type(ArmModel.from_dict(rec)) is Puma560 and ArmModel.from_dict(rec) == builtin("puma560")
    with pytest.raises(ArmError, match="unknown arm"):
        builtin("r2d2")


PUMA_FILE = """# the PUMA to its wrist centre, in mm and degrees
name: puma-mm
convention: standard
units: mm deg
joint waist    revolute a=0     alpha=90  d=671.83 theta=0 min=-160 max=160
joint shoulder revolute a=431.8 alpha=0   d=0      theta=0 min=-45  max=225
joint elbow    revolute a=20.3  alpha=-90 d=150.05 theta=0 min=-225 max=45
joint wrist    revolute a=0     alpha=90  d=431.8  theta=0 min=-110 max=170 hold=0
tip: 4
posture: -69 52 -177
cube: 0 -550 650 350
"""


def test_dh_file_in_other_units_is_the_puma():
    arm = parse_dh(PUMA_FILE, "puma.dh")
    q = poses(arm, 50, 7)
    assert np.abs(arm.fk(q) - PUMA560.fk(q)).max() < 1e-12
    assert arm.cube[0] == pytest.approx((0.0, -0.55, 0.65)) and arm.cube[1] == pytest.approx(0.35)
    assert arm.posture[0] == pytest.approx(math.radians(-69))
    assert arm.units == ("mm", "deg")
    assert arm.to_file_units([math.pi, 0, 0])[0] == pytest.approx(180.0)


def test_dh_text_round_trip_for_every_builtin():
    for name in BUILTINS:
        a = builtin(name)
        b = parse_dh(dh_text(a), "x.dh")
        q = poses(a, 20, 8)
        assert np.abs(a.fk(q) - b.fk(q)).max() < 1e-12 and b.tip_frame == a.tip_frame


def test_modified_dh_equals_standard_for_the_same_arm():
    # a chain written in both conventions: Craig's parameters are the standard ones shifted by one link
    std = parse_dh("convention: standard\nunits: m deg\n"
                   "joint a revolute a=0.3 alpha=75 d=0.2 theta=10 min=-180 max=180\n"
                   "joint b revolute a=0.4 alpha=-30 d=0.1 theta=0 min=-180 max=180\n"
                   "joint c prismatic a=0.1 alpha=0 d=0.2 theta=20 min=0 max=1\n", "s")
    mdh = parse_dh("convention: modified\nunits: m deg\n"
                   "joint a revolute a=0 alpha=0 d=0.2 theta=10 min=-180 max=180\n"
                   "joint b revolute a=0.3 alpha=75 d=0.1 theta=0 min=-180 max=180\n"
                   "joint c prismatic a=0.4 alpha=-30 d=0.2 theta=20 min=0 max=1\n"
                   "tool: 0.1 0 0\n", "m")
    q = poses(std, 30, 9)
    assert np.abs(std.fk(q) - mdh.fk(q)).max() < 1e-12
    assert np.abs(mdh.fk(q) - np.array([fk_naive(mdh, t) for t in q])).max() < 1e-12


@pytest.mark.parametrize("text, msg", [
    ("units: m deg\n", "convention"),
    ("convention: standard\n", "units"),
    ("convention: weird\nunits: m deg\n", "standard or modified"),
    ("convention: standard\nunits: furlong deg\n", "units are"),
    ("convention: standard\nunits: m deg\njoint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1\n", "three joints"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 min=0 max=1\n" * 3, "lacks theta"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=x alpha=0 d=0 theta=0 min=0 max=1\n" * 3,
     "line 3: a must be a number"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 theta=0 min=2 max=1\n" * 3,
     "not below"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1 hold=0\n" * 3,
     "cannot be held"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1 q=3\n" * 3,
     "unknown joint field"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1\n" * 3
     + "joint w revolute a=0 alpha=0 d=0 theta=0 min=0 max=1 hold=5\n", "outside"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1\n" * 3
     + "tip: 7\n", "tip frame 7"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1\n" * 3
     + "posture: 0 0\n", "expected 3 numbers"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=0 alpha=0 d=0 theta=0 min=0 max=1\n" * 3
     + "posture: 0 0 5\n", "outside its limits"),
    ("convention: standard\nunits: m deg\nconvention: modified\n", "twice"),
    ("convention: standard\nunits: m deg\nfoo: 1\n", "expected 'joint"),
    ("convention: standard\nunits: m deg\n" + "joint a hinge a=0\n" * 3, "a joint row is"),
    ("convention: standard\nunits: m deg\n" + "joint a revolute a=nan alpha=0 d=0 theta=0 min=0 max=1\n" * 3,
     "finite"),
])
def test_malformed_dh_files_are_one_line_errors(text, msg):
    with pytest.raises(ArmError, match=msg) as e:
        parse_dh(text, "bad.dh")
    assert "\n" not in str(e.value) and str(e.value).startswith("bad.dh")


def test_dh_chain_for_the_certificate():
    from fixedpoint_som.certify import dh_chain
    a = dh_chain(PUMA560)
    b = dh_chain(generic(builtin("puma560")))
    assert np.allclose(a.dh, b.dh, atol=0) and np.allclose(a.tool, b.tool, atol=1e-15)
    arm = builtin("nonortho75")
    rows, tool = arm.dh_chain()
    # the chain of rows and tool reproduces the arm's FK (base is the identity here)
    from naive.arms import dh_matrix
    q = poses(arm, 5, 3)
    for t in q:
        T = np.eye(4)
        for (d, a_, al, off), qi in zip(rows, t):
            T = T @ dh_matrix("standard", a_, al, d, qi + off)
        assert np.allclose((T @ np.array([*tool, 1.0]))[:3], arm.fk(t), atol=1e-12)
    with pytest.raises(ArmError, match="standard-DH chain of revolute"):
        builtin("stanford").dh_chain()
