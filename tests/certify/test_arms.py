"""The certificate for every arm the tool models (issue 10, point 1): soundness on non-PUMA arms.

Every built-in arm (the Stanford arm's prismatic joint, the wrist-partitioned IRB 140 and KR 5,
the leg, the non-orthogonal 75 deg arm), one modified-DH arm and one URDF arm (with general
joint origins and axes off z, built from the IRB 140 / KR 5 values: the same FK, checked):

* the second-derivative bound (C.3) against central finite differences of the arm's own FK at
  random joint values within the limits;
* on small tables, every position code of the cube (r_w = 7 here; r_w = 8 in the slow test):
  no neuron's exact maximum error exceeds its certified bound.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fixedpoint_som.certify import (
    certify,
    code_errors,
    exhaustive_cell_errors,
    hessian_bounds,
    serial_chain,
    uncertifiable_reason,
)
from fixedpoint_som.lookup import winner_codes
from fixedpoint_som.robot import BUILTINS, ArmModel, Joint, Workspace, builtin
from fixedpoint_som.table import build_table


def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _tr(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _after(j):
    """The constant part after a standard-DH joint's motion: (Rz(theta) | Tz(d)) Tx(a) Rx(alpha)."""
    return (_rz(j.theta) if j.prismatic else _tr(0, 0, j.d)) @ _tr(j.a, 0, 0) @ _rx(j.alpha)


def _tail(arm):
    """The table's point in the frame after joint 3's standard-DH motion, through the held joints."""
    T = _after(arm.joints[2])
    for j in arm.joints[3:arm.tip_frame]:
        q = (j.hold or 0.0)
        T = T @ (_tr(0, 0, q + j.d) if j.prismatic else _rz(q + j.theta)) @ _after(j)
    return (T @ np.array([*arm.tool, 1.0]))[:3]


def modified_dh(arm: ArmModel) -> ArmModel:
    """The standard-DH ``arm`` written in Craig's modified DH (a row's a, alpha are those before it)."""
    js = arm.joints[:3]
    rows = []
    for i, j in enumerate(js):
        a, al = (0.0, 0.0) if i == 0 else (js[i - 1].a, js[i - 1].alpha)
        rows.append(Joint(j.name, j.kind, a=a, alpha=al, d=j.d, theta=j.theta, lower=j.lower, upper=j.upper))
    tail = _tail(arm)
    # modified frame 3 = standard frame 3 before its Tx(a3) Rx(alpha3): the tail as computed
    return ArmModel(f"{arm.name}-mdh", tuple(rows), convention="modified", tool=tuple(tail), base=arm.base,
                    posture=arm.posture, cube=arm.cube, source="modified-DH copy for tests")


def _rotation_to(u):
    u = np.asarray(u, float) / np.linalg.norm(u)
    h = np.array([1.0, 0, 0]) if abs(u[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(h, u)
    x /= np.linalg.norm(x)
    S = np.eye(4)
    S[:3, 0], S[:3, 1], S[:3, 2] = x, np.cross(u, x), u
    return S


def urdf_arm(arm: ArmModel, seed: int = 0) -> ArmModel:
    """The standard-DH ``arm`` as a URDF-convention chain: joint axes off z (random), general origins."""
    rng = np.random.default_rng(seed)
    S = [_rotation_to(rng.normal(size=3)) for _ in range(3)]
    js = arm.joints[:3]
    joints = []
    for i, j in enumerate(js):
        X = np.array(arm.base) if i == 0 else S[i - 1] @ _after(js[i - 1])
        origin = X @ S[i].T
        joints.append(Joint(j.name, j.kind, d=j.d if j.prismatic else 0.0, theta=0.0 if j.prismatic else j.theta,
                            lower=j.lower, upper=j.upper, origin=tuple(tuple(r) for r in origin),
                            axis=tuple(S[i][:3, 2])))
    tool = (S[2] @ np.array([*_tail(arm), 1.0]))[:3]
    return ArmModel(f"{arm.name}-urdf", tuple(joints), convention="urdf", tool=tuple(tool),
                    posture=arm.posture, cube=arm.cube, source="URDF-convention copy for tests")


def arms():
    out = {name: builtin(name) for name in BUILTINS}
    out["irb140-mdh"] = modified_dh(builtin("irb140"))
    out["kr5-urdf"] = urdf_arm(builtin("kr5"))
    out["stanford-urdf"] = urdf_arm(builtin("stanford"), seed=1)
    return out


ARMS = arms()
NON_PUMA = [n for n in ARMS if n != "puma560"]


def poses(arm, n, seed):
    lim = arm.qlim_array
    return lim[:, 0] + (lim[:, 1] - lim[:, 0]) * np.random.default_rng(seed).random((n, 3))


@pytest.mark.parametrize("name", ["irb140-mdh", "kr5-urdf", "stanford-urdf"])
def test_the_copies_have_the_arms_fk(name):
    arm = ARMS[name]
    ref = builtin(name.split("-")[0])
    q = poses(ref, 50, 4)
    assert np.abs(arm.fk(q) - ref.fk(q)).max() < 1e-12
    assert arm.convention == ("modified" if name.endswith("mdh") else "urdf")


@pytest.mark.parametrize("name", list(ARMS))
def test_hessian_bound_against_finite_differences(name):
    """|d^2 p / dq_i dq_j| <= H_ij (C.3) at random joint values within the limits, mixed units."""
    arm = ARMS[name]
    H = hessian_bounds(arm)
    ch = serial_chain(arm)
    for i in range(3):                 # the units of (C.3): 0 below a prismatic proximal joint, 1/rad beside
        for j in range(3):
            k, l = min(i, j), max(i, j)
            if ch.prismatic[k]:
                assert H[i, j] == 0.0
            elif ch.prismatic[l]:
                assert H[i, j] == 1.0
    q = poses(arm, 400, 2)
    h = 1e-4
    E = np.eye(3) * h
    worst = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            d2 = (arm.fk(q + E[i] + E[j]) - arm.fk(q + E[i] - E[j]) - arm.fk(q - E[i] + E[j])
                  + arm.fk(q - E[i] - E[j])) / (4 * h * h)
            worst[i, j] = np.linalg.norm(d2, axis=1).max()
    assert np.all(worst <= H * (1 + 1e-4) + 1e-6), (worst, H)
    assert worst.max() >= 0.5 * H.max()       # and it is a bound of the right size, not a huge one


def test_every_llm_arm_is_certifiable():
    for name, arm in ARMS.items():
        tb = build_table(Workspace.for_arm(arm), 2, 6, 6, 6)
        assert uncertifiable_reason(tb) is None, name


def _sound(tb):
    cert = certify(tb)
    exact = exhaustive_cell_errors(tb)
    assert np.all(exact <= cert.cell_bound), (np.max(exact - cert.cell_bound), tb.workspace.arm.name)
    assert cert.found <= exact.max() + 1e-15 <= cert.bound + 1e-15
    return cert, exact.max()


@pytest.mark.parametrize("name", list(ARMS))
def test_exhaustive_every_arm(name):
    """Every position code of a 4^3 table at 7/7/7 bits: no neuron's exact error above its bound."""
    tb = build_table(Workspace.for_arm(ARMS[name]), 4, 7, 7, 7)
    cert, emax = _sound(tb)
    assert cert.bound <= 1.25 * emax


def test_exhaustive_enumeration_is_the_code_errors(fixed_table):
    """The enumeration kernel equals code_errors + the lookup's winners on every code (r_w = 6)."""
    tb = build_table(Workspace.for_arm(ARMS["stanford"]), 3, 6, 7, 6)
    g = np.arange(64)
    q = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    ref = np.zeros(tb.N)
    np.maximum.at(ref, winner_codes(tb, q), code_errors(tb, q))
    np.testing.assert_array_equal(exhaustive_cell_errors(tb), ref)
    np.testing.assert_array_equal(exhaustive_cell_errors(tb, search="exact"), ref)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["stanford", "kr5-urdf"])
def test_exhaustive_arms_n6_r8(name):
    """n = 6 at 8/10/9 (2^24 codes): the prismatic arm and a URDF arm (every arm: benchmarks/certify_arms.py)."""
    _sound(build_table(Workspace.for_arm(ARMS[name]), 6, 8, 10, 9))
