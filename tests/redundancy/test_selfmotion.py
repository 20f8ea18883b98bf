"""The self-motion resolution (R.1): the task met, a local minimum of the criterion along the self-motion, limits
kept, continuation giving neighbouring solutions, a held joint held, an unreachable target reported."""
import os

import numpy as np
import pytest

from fixedpoint_som.redundancy import (KChain, Limits, criterion, damped_pinv, lattice_rings, neighbour_jump,
                                       resolve_lattice, resolve_points)
from fixedpoint_som.robot import Workspace, load_arm
from fixedpoint_som.table import lattice_centres

PX150 = load_arm(os.path.join(os.path.dirname(__file__), "px150.dh"))
N = 4


@pytest.fixture(scope="module")
def setup():
    ws = Workspace.for_arm(PX150)
    chain = KChain(PX150)
    pts = lattice_centres(ws, (N, N, N))
    held = chain.held_posture(ws.ik(pts))
    seed = chain.held_posture(ws.ik(np.array([ws.centre])))[0]
    seed[3] = np.radians(-45)                  # the wrist-down branch
    return ws, chain, pts, held, seed


@pytest.fixture(scope="module")
def preferred(setup):
    ws, chain, pts, held, seed = setup
    crit = criterion("posture", chain, expected=[np.nan, 0.0, np.nan, np.nan])
    return crit, resolve_lattice(chain, pts, (N, N, N), seed, crit)


def _null(chain, q):
    J = chain.jacobian(q)
    P = np.eye(chain.k)[None] - damped_pinv(J, 0.0) @ J
    w, V = np.linalg.eigh(0.5 * (P + np.transpose(P, (0, 2, 1))))
    return V[:, :, -1]                          # the one null-space direction of a 4-joint arm


def test_lattice_solutions_meet_the_task_within_limits(setup, preferred):
    ws, chain, pts, held, seed = setup
    crit, res = preferred
    assert res.converged.all() and res.error.max() <= 1e-9
    np.testing.assert_allclose(chain.fk(res.q), pts, atol=1e-9)
    assert np.all(res.q >= chain.limits[:, 0]) and np.all(res.q <= chain.limits[:, 1])


def test_each_solution_is_a_local_minimum_along_the_self_motion(setup, preferred):
    ws, chain, pts, held, seed = setup
    crit, res = preferred
    v0 = crit.evaluate(chain, res.q)[0]
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    for sgn in (1, -1):
        qt = res.q + sgn * 0.01 * _null(chain, res.q)
        for _ in range(20):                     # back onto the self-motion (Newton on the task)
            J = chain.jacobian(qt)
            qt = qt + np.einsum("nka,na->nk", damped_pinv(J, 0.0), pts - chain.fk(qt))
        inside = np.all((qt >= lo) & (qt <= hi), axis=1)
        vt = crit.evaluate(chain, qt)[0]
        assert np.all(vt[inside] >= v0[inside] - 1e-9), (vt - v0)[inside].min()


def test_the_expected_angle_is_kept_far_better_than_by_the_held_table(setup, preferred):
    ws, chain, pts, held, seed = setup
    crit, res = preferred
    dev_held, dev = np.abs(held[:, 1]), np.abs(res.q[:, 1])
    assert dev.mean() * 3 <= dev_held.mean() and dev.max() < dev_held.max()


def test_continuation_gives_neighbouring_solutions(setup, preferred):
    ws, chain, pts, held, seed = setup
    crit, res = preferred
    # one lattice step moves the point by a quarter of the cube; no joint turns by more than 0.5 rad between neighbours
    assert res.neighbour_step == neighbour_jump(res.q, (N, N, N)) < 0.5
    rings = lattice_rings((3, 3, 3), (1, 1, 1))
    assert [len(i) for i, _ in rings] == [1, 26]
    assert np.all(rings[1][1] == 13)            # every ring-1 point continues from the centre
    rings = lattice_rings((4, 1, 1), (0, 0, 0))
    assert [r[0].tolist() for r in rings] == [[0], [1], [2], [3]] and [r[1].tolist() for r in rings[1:]] == [[0], [1], [2]]


def test_joint_limit_criterion_raises_the_smallest_margin(setup):
    ws, chain, pts, held, seed = setup
    res = resolve_lattice(chain, pts, (N, N, N), seed, "limits")
    lim = chain.limits
    margin = lambda q: np.minimum(q - lim[:, 0], lim[:, 1] - q).min(axis=1)  # noqa: E731
    assert res.converged.all() and margin(res.q).min() > margin(held).min()
    assert Limits().evaluate(chain, res.q)[0].mean() < Limits().evaluate(chain, held)[0].mean()


def test_a_held_joint_stays_and_an_unreachable_target_is_reported(setup):
    ws, chain, pts, held, seed = setup
    crit = criterion("limits", chain)
    res = resolve_points(chain, pts[:5], held[:5] + [0, 0.01, 0, 0], crit, active=[True, True, True, False])
    np.testing.assert_array_equal(res.q[:, 3], held[:5, 3])
    assert res.converged.all()
    far = np.array([[1.0, 0.0, 0.2]])          # beyond the arm's reach (0.47 m from the shoulder)
    res = resolve_points(chain, far, seed[None], crit)
    assert not res.converged[0] and res.error[0] > 0.1 and not res.solved[0]


def test_bad_lattice_input_is_refused(setup):
    ws, chain, pts, held, seed = setup
    with pytest.raises(ValueError, match="points must be"):
        resolve_lattice(chain, pts[:5], (N, N, N), seed, "limits")
    with pytest.raises(ValueError, match="unknown criterion"):
        resolve_lattice(chain, pts, (N, N, N), seed, "nearest")


def test_clearance_takes_the_links_out_of_a_box_the_held_table_drives_them_into(setup):
    from fixedpoint_som.redundancy import Box, min_clearance
    ws, chain, pts, held, seed = setup
    box = Box((-0.06, 0.0, 0.24), (0.03, 0.1, 0.02))      # behind the shoulder, where the held elbows go
    assert (min_clearance(chain, held, (box,), 0.015) < 0).sum() >= 30
    crit = criterion("clearance", chain, obstacles=(box,), radii=0.015, influence=0.03)
    res = resolve_lattice(chain, pts, (N, N, N), seed, crit)
    assert res.converged.all() and min_clearance(chain, res.q, (box,), 0.015).min() > 0


def test_a_stalled_saddle_of_a_many_dimensional_self_motion_is_left():
    """The Panda's six joints at its cube centre, on the arm's plane of symmetry, the energy criterion from the held
    posture (joints 1, 3 and 5 at 0): the descent stalls on the plane at a saddle (75.4 J, before the second-order
    check ran on stalled points too); the criterion's posture is off the plane, as just off it (47.5 J)."""
    from fixedpoint_som.redundancy.claims import claim_criterion, inner_chain, panda6_case
    case = panda6_case()
    crit = claim_criterion(case, "energy")
    q0 = np.array([case.seed])
    on, off = (resolve_points(inner_chain(case.chain), np.array([[0.45, y, 0.45]]), q0, crit) for y in (0.0, 1e-4))
    assert on.solved.all() and off.solved.all()
    v_on, v_off = (crit.evaluate(case.chain, r.q)[0][0] for r in (on, off))
    assert v_on < 48.0 and abs(v_on - v_off) < 0.5
