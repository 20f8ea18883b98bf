"""The redundancy stage's chain and criteria: kinematics against the arm, every gradient against finite differences,
the registry (names, callables, the error listing the choices)."""
import os

import numpy as np
import pytest

from fixedpoint_som.redundancy import (CRITERIA, Box, Capsule, Clearance, KChain, Masses, Sphere, Weighted, criterion,
                                       min_clearance)
from fixedpoint_som.robot import builtin, load_arm

HERE = os.path.dirname(__file__)
PX150 = load_arm(os.path.join(HERE, "px150.dh"))


@pytest.fixture(scope="module")
def chain():
    return KChain(PX150)


def _postures(chain, n=40, seed=0):
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    return lo + (hi - lo) * (0.1 + 0.8 * np.random.default_rng(seed).random((n, chain.k)))


def test_chain_matches_the_arm_and_its_jacobian_the_differences(chain):
    q = _postures(chain)
    held = chain.held_posture(q[:, :3])
    np.testing.assert_allclose(chain.fk(held), PX150.fk(q[:, :3]), atol=1e-12)
    np.testing.assert_allclose(chain.fk(np.zeros((1, 4)))[0], [0.358575, 0, 0.25457], atol=1e-6)  # Interbotix's M
    J = chain.jacobian(q)
    h = 1e-6
    Jn = np.stack([(chain.fk(q + h * e) - chain.fk(q - h * e)) / (2 * h) for e in np.eye(chain.k)], axis=2)
    np.testing.assert_allclose(J, Jn, atol=1e-8)
    puma = KChain(builtin("puma560"))                   # a chain of the PUMA's four joints to its wrist centre
    qp = np.random.default_rng(1).uniform(-1, 1, (10, 4)) * [1, 1, 1, 0]
    np.testing.assert_allclose(puma.fk(qp), builtin("puma560").fk(qp[:, :3]), atol=1e-12)


OBSTACLES = (Box((0.25, 0.0, 0.05), (0.05, 0.2, 0.05)), Sphere((0.15, 0.05, 0.3), 0.05),
             Capsule((0.0, -0.2, 0.2), (0.3, -0.2, 0.2), 0.03))


def _all_criteria(chain):
    return {
        "posture": criterion("posture", chain, expected=[np.nan, 0.2, -0.1, np.nan], weights=[1, 2, 0.5, 1]),
        "limits": criterion("limits", chain),
        "margin": criterion("margin", chain, beta=20.0),
        "energy": criterion("energy", chain, masses=[0.1, 0.12, 0.1, 0.15]),
        "energy_body_points": criterion("energy", chain, masses=Masses((0.2, 0.1), (1, 3), ((0.03, 0.01, 0.0),
                                                                                           (0.02, 0.0, 0.01)),
                                                                      (0.5, 0.5))),
        "clearance": criterion("clearance", chain, obstacles=OBSTACLES, radii=0.02, influence=0.4),
        "user": criterion(lambda q: np.sin(q).sum(axis=1), chain),
        "sum": Weighted(((1.0, criterion("limits", chain)), (0.5, criterion("energy", chain, masses=[0.1] * 4)))),
    }


@pytest.mark.parametrize("name", ["posture", "limits", "margin", "energy", "energy_body_points", "clearance", "user", "sum"])
def test_gradient_matches_central_differences(chain, name):
    c = _all_criteria(chain)[name]
    q = _postures(chain, 30, seed=2)
    v, g = c.evaluate(chain, q)
    assert v.shape == (30,) and g.shape == (30, chain.k) and np.all(np.isfinite(g))
    h = 1e-6
    gn = np.stack([(c.evaluate(chain, q + h * e)[0] - c.evaluate(chain, q - h * e)[0]) / (2 * h)
                   for e in np.eye(chain.k)], axis=1)
    if name == "clearance":
        # where a link passes through a box the distance is a max of face distances, not differentiable at its
        # minimum along the link (the gradient there is one face's, a subgradient): compared elsewhere
        from fixedpoint_som.redundancy import link_distances
        smooth = link_distances(chain, q, OBSTACLES[:1], 0.02)[0].min(axis=(1, 2)) > -0.02
        assert np.count_nonzero(v[smooth]) >= 10 and smooth.sum() >= 25
        g, gn = g[smooth], gn[smooth]
    np.testing.assert_allclose(g, gn, atol=1e-5 * (1 + np.abs(gn).max()))


def test_criteria_values(chain):
    q = np.array([[0.0, 0.2, -0.1, 0.3]])
    assert criterion("posture", chain, expected=[np.nan, 0.3, np.nan, np.nan]).evaluate(chain, q)[0][0] == \
        pytest.approx(0.5 * 0.01)
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    assert criterion("limits", chain).evaluate(chain, 0.5 * (lo + hi)[None])[0][0] == 0
    qm = 0.5 * (lo + hi)[None] + [0, 0, 0, 1.0]
    smallest = np.minimum(qm - lo, hi - qm).min()
    v = criterion("margin", chain, beta=200.0).evaluate(chain, qm)[0][0]
    assert -smallest <= v <= -smallest + np.log(4) / 200
    # the energy of one mass at the tip is m g z of the tip
    m = Masses((0.5,), (3,), ((np.nan,) * 3,), (1.0,))
    assert criterion("energy", chain, masses=m).evaluate(chain, q)[0][0] == pytest.approx(0.5 * 9.81 * chain.fk(q)[0, 2])


def test_obstacle_distances():
    a, b = np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]])
    assert Sphere((0.5, 0.3, 0.0), 0.1).distance(a, b)[0][0] == pytest.approx(0.2)
    assert Sphere((1.5, 0.0, 0.0), 0.1).distance(a, b)[0][0] == pytest.approx(0.4)
    assert Box((0.5, 0.0, 0.5), (0.1, 0.1, 0.2)).distance(a, b)[0][0] == pytest.approx(0.3)
    assert Box((0.5, 0.0, 0.05), (0.1, 0.1, 0.1)).distance(a, b)[0][0] == pytest.approx(-0.05)    # overlapping
    assert Box((2.0, 0.3, 0.0), (0.1, 0.1, 0.1)).distance(a, b)[0][0] == pytest.approx(np.hypot(0.9, 0.2))
    assert Capsule((0.5, -1, 0.4), (0.5, 1, 0.4), 0.1).distance(a, b)[0][0] == pytest.approx(0.3)
    assert Capsule((2.0, 0.5, 0.0), (2.0, 0.5, 0.0), 0.0).distance(a, b)[0][0] == pytest.approx(np.hypot(1.0, 0.5))


def test_min_clearance_sees_a_link_in_a_box(chain):
    q = np.zeros((1, 4))                                   # the L posture: the forearm at z = 0.25457 m
    box = Box((0.2, 0.0, 0.25), (0.02, 0.02, 0.02))
    assert min_clearance(chain, q, (box,), 0.01)[0] < 0
    assert min_clearance(chain, q, (Box((0.2, 0.0, 0.5), (0.02, 0.02, 0.02)),), 0.01)[0] == pytest.approx(0.5 - 0.02 - 0.25457 - 0.01, abs=1e-6)


def test_registry_names_callables_and_errors(chain):
    assert set(CRITERIA) == {"posture", "limits", "margin", "energy", "clearance"}
    with pytest.raises(ValueError, match="unknown criterion 'speed'; choose posture, limits, margin, energy, clearance or pass a"):
        criterion("speed", chain)
    c = Clearance(OBSTACLES)
    assert criterion(c, chain) is c
    with pytest.raises(ValueError, match="expected joint values"):
        criterion("posture", chain)
    with pytest.raises(ValueError, match="4 entries"):
        criterion("posture", chain, expected=[0.0, 1.0])
    with pytest.raises(ValueError, match="link masses"):
        criterion("energy", chain)
    with pytest.raises(ValueError, match="at least one obstacle"):
        criterion("clearance", chain)
    with pytest.raises(ValueError, match="unknown kind 'cone'; choose sphere, box, capsule"):
        criterion("clearance", chain, obstacles=[{"kind": "cone"}])
    c = criterion("clearance", chain, obstacles=[{"kind": "box", "centre": [0.2, 0, 0.1], "half": [0.1, 0.1, 0.1]}])
    assert isinstance(c.obstacles[0], Box)
    g = criterion(lambda q: (q[:, 0] ** 2, np.stack([2 * q[:, 0]] + [0 * q[:, 0]] * 3, axis=1)), chain)
    v, gr = g.evaluate(chain, np.array([[0.5, 0, 0, 0]]))
    assert v[0] == 0.25 and gr[0].tolist() == [1.0, 0, 0, 0]


def test_masses_from_urdf(tmp_path, chain):
    urdf = tmp_path / "m.urdf"
    links = "".join(f'<link name="l{i}"><inertial><origin xyz="0.01 0 0.02"/><mass value="{0.1 * i}"/></inertial></link>'
                    for i in range(1, 5))
    joints = "".join(f'<joint name="{n}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/></joint>'
                     for i, n in enumerate(chain.names))
    urdf.write_text(f'<robot name="r"><link name="l0"/>{links}{joints}</robot>')
    m = Masses.from_urdf(str(urdf), chain)
    assert m.body == (0, 1, 2, 3) and m.mass == pytest.approx((0.1, 0.2, 0.3, 0.4)) and m.point[0] == (0.01, 0, 0.02)
