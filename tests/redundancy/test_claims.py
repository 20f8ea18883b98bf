"""The claims' machinery (fixedpoint_som.redundancy.claims) on small lattices: the tables, the refusals, the search."""
import os

import numpy as np
import pytest

from fixedpoint_som.lookup import STATUS_BLOCKED
from fixedpoint_som.redundancy import Box, min_clearance
from fixedpoint_som.redundancy.claims import (claim_criterion, deviation_figures, energy_figures, free_posture,
                                              held_table, learned_start, learned_table, margin_figures, measure, measure_learned,
                                              obstacle_figures, panda4_case, px150_case, resolved_table, targets)

URDF = os.path.join(os.path.dirname(os.path.abspath(__file__)), "px150.urdf")


@pytest.fixture(scope="module")
def px150():
    return px150_case(URDF)


def test_the_held_table_holds_its_joint_and_answers_the_point(px150):
    tb = held_table(px150, 4)
    x = targets(px150, 500, 1)
    q = tb.answer(x)
    assert np.all(q[:, list(px150.held_joints)] == px150.held_values)
    assert np.linalg.norm(px150.chain.fk(q) - x, axis=1).max() < 5e-3


def test_the_resolved_gain_is_a_right_inverse_and_answers_stay_in_the_limits(px150):
    tb, res = resolved_table(px150, 4, "margin")
    assert res.solved.all()
    J = px150.chain.jacobian(tb.theta)
    assert np.abs(J @ tb.A - np.eye(3)).max() < 1e-9
    h = tb.edge / np.array(tb.shape)
    reach = np.abs(tb.A) @ (h / 2)                      # (4.1)'s joint range over each cell, exactly
    lim = px150.chain.limits
    assert np.all(tb.theta - reach >= lim[:, 0]) and np.all(tb.theta + reach <= lim[:, 1])


def test_the_gain_null_part_is_zero_for_the_converged_pinv_gain_and_not_for_another_right_inverse(px150):
    from fixedpoint_som.redundancy.claims import gain_null_part
    tb, _ = resolved_table(px150, 3, "margin")
    g = gain_null_part(px150, tb.theta, tb.A)
    assert g["gain_null_max"] < 1e-9 and g["gain_inverse_max"] < 1e-9
    J = px150.chain.jacobian(tb.theta)
    n = np.linalg.svd(J)[2][:, -1, :]
    other = tb.A + 0.5 * n[:, :, None] * np.ones((1, 1, 3))       # still a right inverse, with a null part 0.5
    g = gain_null_part(px150, tb.theta, other)
    assert g["gain_null_median"] == pytest.approx(0.5) and g["gain_inverse_max"] < 1e-9


@pytest.mark.parametrize("make", [lambda: px150_case(URDF), panda4_case], ids=["px150", "panda4"])
def test_claims_on_a_small_lattice(make):
    case = make()
    r = measure(case, n=4, M=3000, seed=2, claims=("expected", "obstacle"))
    e, o = r["expected"], r["obstacle"]
    assert e["mean_deg"] < e["held_mean_deg"] and e["outside_limits"] == 0
    assert o["held_meets"] > 0                          # the box is one the held table drives a link into
    assert o["answered_meets"] == 0 and o["outside_limits"] == 0


def test_targets_of_blocked_cells_are_refused_and_the_rest_clear(px150):
    r = measure(px150, n=5, M=4000, seed=3, claims=("post",))
    p = r["post"]
    assert p["refused"] > 0 and p["answered_meets"] == 0
    tb = r["_tables"]["post"]
    x = targets(px150, 4000, 3)
    win = tb.winners(x)
    answered = ~tb.blocked[win]
    q = tb.answer(x[answered], win[answered])
    assert (min_clearance(px150.chain, q, (px150.post,), px150.radii) >= 0).all()
    assert 0 <= p["unreachable_fraction_estimate"] <= p["refused_fraction"]


def test_free_posture_finds_none_inside_the_box_and_one_away_from_it(px150):
    box = Box((0.25, 0.0, 0.15), (0.01, 0.01, 0.01))
    x = np.array([[0.25, 0.0, 0.15], [0.22, 0.0, 0.12]])
    seeds = [held_table(px150, 4).answer(x)]
    assert free_posture(px150, x, seeds, box, steps=9).tolist() == [False, True]


def test_the_panda_is_stored_in_fixed_point():
    """The Panda's k-joint table names its held arm (joints 1, 2, 4): stored at 16 bits it is answered by the integer
    lookup as the PincherX's, within a few micrometres of the float64 table's errors."""
    case = panda4_case()
    r = measure(case, n=4, M=2000, seed=2, bits=(16, 16, 16), claims=("expected",))
    f = measure(case, n=4, M=2000, seed=2, bits=None, claims=("expected",))
    tb = r["_tables"]["expected"]
    assert tb.fixed is not None and tb.fixed.k == 4 and tb.fixed.workspace.arm.held_joint_indices == (0, 1, 3)
    assert r["_tables"]["held"].fixed is not None
    e, ef = r["expected"], f["expected"]
    assert e["flagged"] == 0 and r["held_table"]["flagged"] == 0 and e["outside_limits"] == 0
    assert abs(e["e_max_mm"] - ef["e_max_mm"]) < 0.05 and abs(e["mean_deg"] - ef["mean_deg"]) < 0.05


# -- the learned counterparts (the changed (2.4)): small lattices, few steps -------------------------------

def learned_answers(case, claim, n=4, steps=16_000, M=3000, seed=2):
    """The learned table of a claim (its criterion, the case's seed posture, 16-bit, integer mode) answering M targets:
    (table, answers, refused, targets)."""
    tb, _ = learned_table(case, n, claim_criterion(case, claim), (16, 16, 16), steps=steps)
    x = targets(case, M, seed)
    q, refused = tb.answer_refused(x)
    return tb, q, refused, x


def test_the_learned_margin_table_keeps_farther_from_the_limits_than_the_held_table(px150):
    _, q, _, x = learned_answers(px150, "limits")
    learned = margin_figures(px150.chain, q)["min_margin_deg"]
    held = margin_figures(px150.chain, held_table(px150, 4).answer(x))["min_margin_deg"]
    assert learned > held + 10


def test_the_learned_energy_table_lowers_the_mean_energy(px150):
    _, q, _, x = learned_answers(px150, "energy")
    c = claim_criterion(px150, "energy")
    assert energy_figures(c, px150.chain, q)["mean_J"] < energy_figures(c, px150.chain, held_table(px150, 4).answer(x))["mean_J"]


def test_the_learned_expected_angle_table_deviates_less_than_the_held_table(px150):
    _, q, _, x = learned_answers(px150, "expected")
    assert deviation_figures(px150, q)["mean_deg"] < 0.5 * deviation_figures(px150, held_table(px150, 4).answer(x))["mean_deg"]


def test_the_learned_obstacle_table_refuses_through_the_lookup_and_answers_no_target_meeting_the_box(px150):
    """The box inside the cube: learn_resolved blocks neurons, the integer lookup's STATUS_BLOCKED refuses their
    targets (some of whose answers would meet the box), and no answered target's links meet it."""
    tb, q, refused, x = learned_answers(px150, "post", n=3, steps=4000)
    assert tb.blocked is not None and tb.blocked.any()
    assert np.array_equal(refused, (tb.status & STATUS_BLOCKED) != 0)
    f = obstacle_figures(px150, px150.post, x, q, refused)
    assert 0 < f["refused"] < len(x) and f["refused_would_meet"] > 0
    assert f["answered_meets"] == 0


def test_measure_learned_states_each_ratio_the_way_its_claim_reads(px150):
    conv = measure(px150, n=4, M=2000, seed=2, bits=(16, 16, 16), claims=("limits", "energy"))
    r = measure_learned(px150, n=4, M=2000, seed=2, bits=(16, 16, 16), claims=("limits", "energy"), steps=16_000,
                        converged=conv)
    lim, en = r["limits"], r["energy"]
    assert lim["ratios"]["margin"] == pytest.approx(conv["limits"]["min_margin_deg"] / lim["learned"]["min_margin_deg"])
    e = conv["energy"]
    assert en["ratios"]["reduction"] == pytest.approx((e["held_mean_J"] - en["learned"]["mean_J"])
                                                      / (e["held_mean_J"] - e["mean_J"]))
    assert r["steps"] == 16_000 and r["held_steps"] == 500 * 4 ** 3
    with pytest.raises(ValueError, match="another n"):
        measure_learned(px150, n=5, M=2000, seed=2, claims=("limits",), converged=conv)


def test_the_learned_start_at_the_optimum_reaches_the_centre_with_a_lower_criterion(px150):
    crit = claim_criterion(px150, "energy")
    q = learned_start(px150, crit, "optimum")
    assert np.linalg.norm(px150.chain.fk(q[None])[0] - np.asarray(px150.centre)) < 1e-6
    assert crit.evaluate(px150.chain, q[None])[0][0] < crit.evaluate(px150.chain, np.asarray(px150.seed)[None])[0][0]
    assert np.array_equal(learned_start(px150, crit, "seed"), np.asarray(px150.seed))
    assert np.array_equal(learned_start(px150, crit), q)            # the default: the learner's own
    with pytest.raises(ValueError, match="choose seed, optimum"):
        learned_start(px150, crit, "centre")


def test_the_panda6_case_holds_three_joints_and_its_criterion_chooses():
    """The Panda's six joints to its tool centre point: the held table (joints 3, 5, 6 held; float and stored, the
    lookup's three answered joints put back among the held ones) answers the point; the resolved expected-angle
    table beats it."""
    from fixedpoint_som.redundancy.claims import panda6_case
    case = panda6_case()
    assert case.held_joints == (2, 4, 5) and case.answered == (0, 1, 3) and case.held_values == (0.0, 0.0, 2.0)
    x = targets(case, 2000, 1)
    for bits in (None, (16, 16, 16)):
        q = held_table(case, 4, bits).answer(x)
        assert np.all(q[:, [2, 4, 5]] == [0.0, 0.0, 2.0])
        assert np.linalg.norm(case.chain.fk(q) - x, axis=1).max() < 1e-2
    r = measure(case, n=4, M=2000, seed=1, claims=("expected",))
    assert r["expected"]["mean_deg"] < 0.2 * r["expected"]["held_mean_deg"]
