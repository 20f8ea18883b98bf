"""PUMA 560 kinematics: FK against a plain DH matrix product, IK round trips, Jacobians."""
import math

import numpy as np
import pytest

from fixedpoint_som.robot import CONFIGS, PUMA560, parse_config


def dh(theta, d, a, alpha):
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0, sa, ca, d], [0, 0, 0, 1]])


def fk_reference(q):
    """Standard DH, T = Rz(theta) Tz(d) Tx(a) Rx(alpha) per joint, wrist centre d4 along z3."""
    P = PUMA560
    T = dh(q[0], P.d1, 0.0, math.pi / 2) @ dh(q[1], 0.0, P.a2, 0.0) @ dh(q[2], P.d3, P.a3, -math.pi / 2)
    return (T @ np.array([0.0, 0.0, P.d4, 1.0]))[:3]


def test_fk_matches_dh_matrix_product():
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (500, 3))
    got = PUMA560.fk(q)
    want = np.array([fk_reference(t) for t in q])
    assert np.abs(got - want).max() < 1e-12


def test_named_poses():
    # the toolbox's qs (stretched horizontally) and qr (vertical ready pose)
    assert np.allclose(PUMA560.fk([0, 0, -np.pi / 2]), [PUMA560.a2 + PUMA560.d4, -PUMA560.d3, PUMA560.d1 - PUMA560.a3])
    assert np.allclose(PUMA560.fk([0, np.pi / 2, -np.pi / 2]), [PUMA560.a3, -PUMA560.d3, PUMA560.d1 + PUMA560.a2 + PUMA560.d4])


def reachable_points(rng, m):
    """Random points of the reachable shell (between the singular cylinder and the reach sphere)."""
    P = PUMA560
    L = P.forearm
    pts = []
    while len(pts) < m:
        p = rng.uniform([-0.9, -0.9, -0.2], [0.9, 0.9, 1.6], (4 * m, 3))
        D = np.sqrt(np.maximum(P.reach_squared(p), 0))
        rho2 = p[:, 0] ** 2 + p[:, 1] ** 2
        ok = (rho2 > P.d3 ** 2 + 1e-4) & (D < P.a2 + L - 1e-3) & (D > abs(P.a2 - L) + 1e-3)
        pts.extend(p[ok])
    return np.array(pts[:m])


@pytest.mark.parametrize("config", CONFIGS)
def test_fk_of_ik_round_trip(config):
    rng = np.random.default_rng(CONFIGS.index(config))
    p = reachable_points(rng, 10_000)
    th = PUMA560.ikine_a(p, config)
    assert np.abs(PUMA560.fk(th) - p).max() < 1e-9
    # configuration geometry: sign of the reach r and elbow above/below the shoulder-wrist line
    arm, elbow = parse_config(config)
    r = PUMA560.a2 * np.cos(th[:, 1]) + PUMA560.a3 * np.cos(th[:, 1] + th[:, 2]) \
        - PUMA560.d4 * np.sin(th[:, 1] + th[:, 2])
    assert np.all(np.sign(r) == arm)
    h = p[:, 2] - PUMA560.d1
    above = np.sign(r) * (r * np.sin(th[:, 1]) - h * np.cos(th[:, 1])) > 0
    assert np.all(above == (elbow > 0))


def test_ik_reports_unreachable_points():
    th, ok = PUMA560.ikine_a([[0.0, 0.0, 0.6], [3.0, 0.0, 0.6], [0.5, -0.2, 0.5]], strict=False)
    assert ok.tolist() == [False, False, True]
    assert np.isnan(th[0]).all()
    with pytest.raises(ValueError, match="out of reach"):
        PUMA560.ikine_a([[3.0, 0.0, 0.6]])


def test_ik_angles_inside_limits_when_possible():
    # the toolbox's nominal pose qn = (0, 45, 180) deg: joint 3 = 180 deg is outside [-225, 45] and
    # must come back as -180 deg
    p = PUMA560.fk([0.0, np.pi / 4, np.pi])
    th = PUMA560.ikine_a(p, "right-up")
    assert np.allclose(th, [0.0, np.pi / 4, -np.pi], atol=1e-9)
    assert PUMA560.within_limits(th)


def central_jacobian(q, eps=1e-6):
    J = np.empty((3, 3))
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = eps
        J[:, j] = (PUMA560.fk(q + dq) - PUMA560.fk(q - dq)) / (2 * eps)
    return J


def test_jacobian_against_central_differences():
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (200, 3))
    J = PUMA560.jacobian(q)
    for k in range(len(q)):
        assert np.abs(J[k] - central_jacobian(q[k])).max() < 1e-8


def test_inverse_jacobian_against_ik_differences():
    rng = np.random.default_rng(4)
    p = reachable_points(rng, 200)
    for config in CONFIGS:
        th = PUMA560.ikine_a(p, config)
        A, det = PUMA560.inverse_jacobian(th, return_det=True)
        assert np.abs(np.einsum("nij,njk->nik", A, PUMA560.jacobian(th)) - np.eye(3)).max() < 1e-8
        eps = 1e-6
        for k in range(0, 200, 20):
            num = np.empty((3, 3))
            for j in range(3):
                dx = np.zeros(3)
                dx[j] = eps
                num[:, j] = (PUMA560.ikine_a(p[k] + dx, config) - PUMA560.ikine_a(p[k] - dx, config)) / (2 * eps)
            assert np.abs(num - A[k]).max() < 1e-5 * max(1.0, np.abs(A[k]).max())


def test_kernels_callable_from_numba():
    from numba import njit
    from fixedpoint_som.robot._kernels import fk_scalar, ik_scalar
    geom, qlim, view = PUMA560.geom, PUMA560.qlim_array, PUMA560.kernel_view

    @njit
    def roundtrip(x, y, z):
        t1, t2, t3, ok = ik_scalar(geom, qlim, 1, 1, x, y, z)
        return fk_scalar(view, t1, t2, t3)

    assert np.allclose(roundtrip(0.4, -0.3, 0.6), (0.4, -0.3, 0.6), atol=1e-12)
