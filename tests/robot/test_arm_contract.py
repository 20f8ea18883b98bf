"""The contract every registered arm keeps (one suite over all of them, as scikit-learn's
``parametrize_with_checks``): every built-in, the plain chain of every closed-form arm, an arm
read through every registered file format (:data:`fixedpoint_som.robot.ARM_FORMATS`) and a
derived (worn) arm.

* FK: ``fk`` (and the jitted ``fk_scalar`` of its kernel view) against plain matrix products of
  the joints (tests/naive/arms.py), and a closed form against its own chain;
* the Jacobian against central differences of those products; the inverse Jacobian against it;
* the inverse against FK: the damped Newton from a nearby seed, the closed form on every named
  configuration, the workspace's inverse over the arm's default cube;
* limits: ``qlim_array``, ``within_limits`` with and without margins, the workspace's solutions
  inside them; the record round trip through the closed-form registry.
"""

import dataclasses

import numpy as np
import pytest
from numba import njit

from fixedpoint_som.robot import (ARM_FORMATS, BUILTINS, CLOSED_FORMS, ArmError, ArmModel, Workspace, arm_format,
                                  builtin, dh_text, fk_scalar, load_arm)
from naive.arms import fk_naive, jacobian_fd


def _dh_file(tmp):
    f = tmp / "bent.dh"
    f.write_text(dh_text(builtin("nonortho75")))
    return load_arm(str(f))


def _urdf_file(tmp):
    pytest.importorskip("yourdfpy")
    from fixedpoint_som.robot.urdf import urdf_text
    f = tmp / "leg.urdf"
    leg = builtin("leg3")
    f.write_text(urdf_text(leg, "leg"))
    # a URDF states no cube nor branch: the leg's own (the same chain, checked by test_fk_is_the_chain)
    return dataclasses.replace(load_arm(str(f), tip="tip"), cube=leg.cube, posture=leg.posture)


ARMS = {**{f"builtin:{n}": (lambda tmp, n=n: builtin(n)) for n in BUILTINS},
        **{f"chain:{n}": (lambda tmp, n=n: builtin(n).as_chain()) for n in BUILTINS if builtin(n).closed_form},
        "dh-file:nonortho75": _dh_file,
        "urdf-file:leg3": _urdf_file,
        "worn:stanford": lambda tmp: builtin("stanford").with_offset(2, 0.05).with_link_scale(1, 1.01)}


@pytest.fixture(scope="module", params=list(ARMS))
def arm(request, tmp_path_factory):
    return ARMS[request.param](tmp_path_factory.mktemp("arm"))


def test_every_format_and_closed_form_is_in_the_contract():
    """A new arm format or closed-form class must be added to ARMS above."""
    kinds = {k.split(":")[0] for k in ARMS}
    assert {"builtin", "dh-file", "urdf-file"} <= kinds and set(ARM_FORMATS) == {"builtin", "dh", "urdf"}
    assert set(CLOSED_FORMS) == {builtin(n).closed_form for n in BUILTINS if builtin(n).closed_form}


def poses(arm, n, seed, margin=0.0):
    lim = arm.qlim_array
    return lim[:, 0] + margin + (lim[:, 1] - lim[:, 0] - 2 * margin) * np.random.default_rng(seed).random((n, 3))


@njit(cache=True)
def _fk_jit(v, q):
    out = np.empty_like(q)
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = fk_scalar(v, q[i, 0], q[i, 1], q[i, 2])
    return out


def test_fk_is_the_chain(arm):
    q = poses(arm, 40, 1)
    p = arm.fk(q)
    assert np.abs(p - np.array([fk_naive(arm, t) for t in q])).max() < 1e-12
    assert np.abs(_fk_jit(arm.kernel_view, q) - p).max() == 0.0          # one text: the kernel is fk
    assert np.abs(arm.as_chain().fk(q) - p).max() < 1e-12                # a closed form agrees with its chain
    assert arm.fk(q[0]).shape == (3,) and p.shape == (40, 3)


def test_jacobian_is_the_derivative_of_fk(arm):
    q = poses(arm, 30, 2)
    J = arm.jacobian(q)
    assert np.abs(J - np.array([jacobian_fd(arm, t) for t in q])).max() < 1e-8
    assert np.abs(arm.as_chain().jacobian(q) - J).max() < 1e-12
    A, det = arm.inverse_jacobian(q, return_det=True)
    good = np.abs(det) > 1e-6
    assert good.sum() > 20
    assert np.abs(np.einsum("nij,njk->nik", A[good], J[good]) - np.eye(3)).max() < 1e-8
    assert np.allclose(det, np.linalg.det(J), rtol=1e-9, atol=1e-15)


def test_inverse_is_the_inverse_of_fk(arm):
    q = poses(arm, 40, 3, margin=0.05)
    sv = arm.singular_values(q)
    q = q[sv[:, 2] > 0.05 * sv[:, 0]][:20]          # away from singularities
    assert len(q) >= 5
    p = arm.fk(q)
    got = arm.ik(p, q + 0.02)                        # a nearby seed: its branch
    assert np.abs(arm.fk(got) - p).max() < 1e-9
    assert np.abs(got - q).max() < 1e-6


def test_closed_form_is_an_inverse_on_every_configuration(arm):
    if not arm.configs:
        with pytest.raises(ArmError, match="no closed-form inverse"):
            arm.ikine_a(np.zeros(3), "right-up")
        with pytest.raises(ArmError, match="posture"):
            arm.check_config("right-up")
        return
    c, e = arm.cube
    p = np.array(c) + e * (np.random.default_rng(4).random((200, 3)) - 0.5)
    for config in arm.configs:
        th, ok = arm.ikine_a(p, config, strict=False)
        assert ok.all(), config
        assert np.abs(arm.fk(th) - p).max() < 1e-9, config
        assert np.abs(arm.as_chain().fk(th) - p).max() < 1e-9, config
    with pytest.raises(ArmError, match="out of reach"):
        arm.ikine_a(np.array([[10.0, 0.0, 0.0]]), arm.configs[0])
    with pytest.raises(ArmError, match="choose from"):
        arm.check_config("sideways")


def test_workspace_inverse_stays_inside_the_limits(arm):
    ws = Workspace.for_arm(arm, check_grid=9, **({"posture": arm.posture} if arm.configs else {}))
    assert not ws.fast
    p = ws.origin + ws.edge * np.random.default_rng(5).random((50, 3))
    q = ws.ik(p)
    assert np.abs(arm.fk(q) - p).max() < 1e-9
    assert arm.within_limits(q).all()
    if arm.configs:
        fast = Workspace.for_arm(arm, check_grid=9)
        assert fast.fast and fast.config in arm.configs
        qf = fast.ik(p)
        assert np.abs(arm.fk(qf) - p).max() < 1e-9 and arm.within_limits(qf).all()


def test_limits(arm):
    lim = arm.qlim_array
    assert lim.shape == (3, 2) and np.isfinite(lim).all() and (lim[:, 0] < lim[:, 1]).all()
    mid = lim.mean(axis=1)
    assert arm.within_limits(mid) and arm.within_limits(lim[:, 0]) and arm.within_limits(lim[:, 1])
    half = (lim[:, 1] - lim[:, 0]) / 2
    for j in range(3):
        out = mid.copy()
        out[j] = lim[j, 1] + 1e-9
        assert not arm.within_limits(out)
        out[j] = lim[j, 0] - 1e-9
        assert not arm.within_limits(out)
        edge = mid.copy()
        edge[j] = lim[j, 1] - 0.5 * half[j]
        m = np.zeros(3)
        m[j] = 0.6 * half[j]
        assert arm.within_limits(edge) and not arm.within_limits(edge, m)
    assert arm.joint_units == tuple("m" if p else "rad" for p in arm.prismatic)


def test_record_round_trip_keeps_the_class(arm):
    back = ArmModel.from_dict(arm.to_dict())
    assert back == arm and type(back) is type(arm)
    assert type(arm.as_chain()) is ArmModel and arm.as_chain().closed_form is None


def test_arm_formats_registry(tmp_path):
    assert arm_format("puma560") is ARM_FORMATS["builtin"]
    (tmp_path / "x.urdf").write_text("")
    (tmp_path / "x.txt").write_text("")
    assert arm_format(str(tmp_path / "x.urdf")) is ARM_FORMATS["urdf"]
    assert arm_format(str(tmp_path / "x.txt")) is ARM_FORMATS["dh"]        # any other file: a DH file
    with pytest.raises(ArmError) as e:
        load_arm("r2d2")
    msg = str(e.value)
    assert "\n" not in msg and all(n in msg for n in BUILTINS) and ".dh" in msg and ".urdf" in msg
