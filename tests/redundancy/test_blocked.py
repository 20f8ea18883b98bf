"""A k-joint table built with obstacles carries its blocked neurons: the rule (decided over every position each
neuron answers; no answered target's link capsule meets an obstacle), the table file's ``blocked`` record (round trip, refused
when corrupt), STATUS_BLOCKED from every lookup and search, and the protocol counting blocked points apart."""
import json
import os

import numpy as np
import pytest

from fixedpoint_som.lookup import STATUS_BLOCKED, lookup, lookup_codes, lookup_given_winners, winners
from fixedpoint_som.measure import evaluate
from fixedpoint_som.measure import test_points as protocol_points
from fixedpoint_som.measure.protocol import summarise
from fixedpoint_som.redundancy import (Box, blocked_neurons, build_resolved, build_resolved_table, criterion,
                                       link_reach, min_clearance, quantise_resolved, table_meta)
from fixedpoint_som.robot import Workspace, load_arm
from fixedpoint_som.table import load_table, quantise_table, save_table, table_bytes
from fixedpoint_som.table.fileformat import TableFileError

PX150 = load_arm(os.path.join(os.path.dirname(__file__), "px150.dh"))
ARM4 = PX150.with_table_joints((0, 1, 2, 3))
WS4 = Workspace.for_arm(ARM4)
POST = Box((0.28, 0.03, 0.12), (0.015, 0.015, 0.05))      # inside the cube: some targets cannot avoid it
RADII = 0.02


@pytest.fixture(scope="module")
def built():
    crit = criterion("clearance", ARM4.table_chain, obstacles=(POST,), radii=RADII, influence=0.03)
    rt = build_resolved(WS4, 4, crit)
    return rt, quantise_resolved(rt.table, 12, 12, 12, meta=table_meta(rt))


def test_no_answered_target_meets_the_obstacle(built):
    """The rule decides over every position a neuron answers: of 2 10^5 random targets, every one the float table
    or the stored table answers (its own answers, its own winner search) keeps each link capsule clear of the box;
    a neuron is flagged wherever one of its cell's 8 corners or its centre, answered by it, meets the box (those
    are targets it answers); and not every neuron is flagged."""
    rt, tb = built
    ft, chain = rt.table, ARM4.table_chain
    flag = blocked_neurons(chain, ft.w, ft.theta, ft.A, (POST,), RADII, origin=WS4.origin, edge=WS4.edge,
                           shape=ft.shape)
    assert rt.blocked["neurons"] == int(flag.sum()) and 0 < flag.sum() < ft.N
    rng = np.random.default_rng(11)
    x = WS4.origin + rng.random((200_000, 3)) * WS4.edge
    cell = ft.cell
    ijk = np.clip(np.floor((x - WS4.origin) / cell).astype(int), 0, np.array(ft.shape) - 1)
    win = np.ravel_multi_index(ijk.T, ft.shape)
    q = ft.theta[win] + np.einsum("mka,ma->mk", ft.A[win], x - ft.w[win])
    free = ~flag[win]
    assert min_clearance(chain, q[free], (POST,), RADII).min() >= 0.0
    qs, st = lookup(tb, x)                   # the stored table: its own blocked record, answers and search
    ok = st == 0
    assert ((st & STATUS_BLOCKED) > 0).sum() > 0 and ok.sum() > 10_000
    assert min_clearance(chain, qs[ok], (POST,), RADII).min() >= 0.0
    for c in range(ft.N):                   # slow and obvious: 9 points of the cell, (4.1), the clearance
        for o in [(i, j, l) for i in (-0.5, 0.5) for j in (-0.5, 0.5) for l in (-0.5, 0.5)] + [(0, 0, 0)]:
            p = ft.w[c] + np.array(o) * cell
            if min_clearance(chain, (ft.theta[c] + ft.A[c] @ (p - ft.w[c]))[None], (POST,), RADII)[0] < 0:
                assert flag[c], (c, o)
    assert tb.meta["blocked"]["obstacles"] == [{"kind": "box", "centre": [0.28, 0.03, 0.12],
                                                "half": [0.015, 0.015, 0.05]}]


def test_the_taylor_bound_holds_over_a_box():
    """taylor_motion bounds how far each link's points move when the targets range over a box and the answer is
    (4.1) affine in them (plus a rounding): checked at random postures, gains, boxes and points."""
    from fixedpoint_som.redundancy.blocked import taylor_motion
    chain = ARM4.table_chain
    rho = link_reach(chain)
    rng = np.random.default_rng(4)
    lim = chain.limits
    P = 300
    q0 = lim[:, 0] + rng.random((P, chain.k)) * (lim[:, 1] - lim[:, 0])
    A = rng.normal(size=(P, chain.k, 3)) * 8.0
    half = rng.random((P, 3)) * 0.05
    slack = rng.random((P, chain.k)) * 1e-3
    dq = np.einsum("pka,pa->pk", np.abs(A), half) + slack
    bound = taylor_motion(chain, q0, A, half, slack, dq, rho)
    p0, o0, _, _ = chain.kinematics(q0)
    s0 = chain.segments(o0, p0)
    for _ in range(20):
        u = rng.uniform(-1, 1, size=(P, 3)) * half
        e = rng.uniform(-1, 1, size=(P, chain.k)) * slack
        p1, o1, _, _ = chain.kinematics(q0 + np.einsum("pka,pa->pk", A, u) + e)
        s1 = chain.segments(o1, p1)
        for t in (0.0, 0.5, 1.0):
            move = np.linalg.norm((1 - t) * (s1[:, :, 0] - s0[:, :, 0]) + t * (s1[:, :, 1] - s0[:, :, 1]), axis=2)
            assert (move <= bound + 1e-12).all()


def test_link_reach_bounds_every_link_point_s_motion():
    """|c(q + dq) - c(q)| <= sum_j rho[j, s] |dq_j| for points c of link s (rho = link_reach), at random postures and
    steps; and rho is the chain's link lengths summed from joint j to the end of link s."""
    chain = ARM4.table_chain
    rho = link_reach(chain)
    L = chain.link_lengths()
    assert np.allclose(rho[0], np.cumsum(L)) and np.all(np.tril(rho, -1) == 0)
    rng = np.random.default_rng(2)
    lim = chain.limits
    for _ in range(200):
        q = lim[:, 0] + rng.random(chain.k) * (lim[:, 1] - lim[:, 0])
        dq = rng.normal(size=chain.k) * 0.3
        p0, o0, _, _ = chain.kinematics(q[None])
        p1, o1, _, _ = chain.kinematics((q + dq)[None])
        s0, s1 = chain.segments(o0, p0)[0], chain.segments(o1, p1)[0]
        for s in range(chain.k):
            for t in (0.0, 0.3, 1.0):
                move = np.linalg.norm((1 - t) * (s1[s, 0] - s0[s, 0]) + t * (s1[s, 1] - s0[s, 1]))
                assert move <= np.abs(dq) @ rho[:, s] + 1e-12


def test_without_obstacles_no_flag_and_the_same_bytes():
    tb = build_resolved_table(WS4, 3, 10, 10, 10, "limits")
    assert tb.blocked is None and "blocked" not in tb.meta


def test_file_round_trip_and_corrupt_records_refused(built, tmp_path):
    _, tb = built
    p = tmp_path / "blk.npz"
    save_table(tb, p)
    back = load_table(p)
    assert np.array_equal(back.blocked, tb.blocked) and table_bytes(back) == table_bytes(tb)
    rec = tb.meta["blocked"]
    for bad, msg in ((dict(rec, neurons=rec["neurons"] + 1), "differs from the bitmap"),
                     (dict(rec, bitmap=rec["bitmap"][:-2]), "hex digits"),
                     (dict(rec, bitmap="zz" + rec["bitmap"][2:]), "not hexadecimal"),
                     (dict(rec, radii=[]), "radii")):
        t2 = quantise_table(built[0].table, 12, 12, 12, meta={"redundancy": tb.meta["redundancy"], "blocked": bad})
        q = tmp_path / "bad.npz"
        try:
            save_table(t2, q)
        except ValueError:
            continue
        with pytest.raises(TableFileError, match=msg):
            load_table(q)
    from fixedpoint_som.table import blocked_flags, blocked_record
    with pytest.raises(ValueError, match="beyond the last neuron"):      # N = 60: 4 padding bits, all 0
        blocked_flags(dict(blocked_record(np.zeros(60, bool), [], []), bitmap="00" * 7 + "f0"), 60)
    t3 = quantise_table(built[0].table, 12, 12, 12, meta={"blocked": rec})      # no redundancy record
    save_table(t3, tmp_path / "lone.npz")
    with pytest.raises(TableFileError, match="redundant arm"):
        load_table(tmp_path / "lone.npz")


@pytest.mark.parametrize("search", ["auto", "grid", "brute", "exact"])
def test_every_lookup_sets_blocked_exactly_at_blocked_winners(built, search):
    _, tb = built
    rng = np.random.default_rng(4)
    x = WS4.origin + WS4.edge * rng.random((3000, 3))
    win = winners(tb, x, search)
    q, st = lookup(tb, x, search)
    assert np.array_equal((st & STATUS_BLOCKED) != 0, tb.blocked[win])
    assert ((st & STATUS_BLOCKED) != 0).any() and ((st & STATUS_BLOCKED) == 0).any()
    codes = rng.integers(-50, (1 << 12) + 50, size=(2000, 3))
    _, sc = lookup_codes(tb, codes, search)
    from fixedpoint_som.lookup import winner_codes
    assert np.array_equal((sc & STATUS_BLOCKED) != 0, tb.blocked[winner_codes(tb, codes, search)])
    _, sg = lookup_given_winners(tb, x, win)
    assert np.array_equal(sg, st)
    # the other bits are those of the same table without the flag
    plain = quantise_table(built[0].table, 12, 12, 12)
    q2, st2 = lookup(plain, x, search)
    assert np.array_equal(q2, q) and np.array_equal(st2, st & ~np.uint8(STATUS_BLOCKED))


def test_evaluate_counts_blocked_points_apart(built):
    _, tb = built
    st = evaluate(tb, n_random=4000, seed=1, bound=True)
    ts = protocol_points(WS4, tb.shape, 4000, 1)
    refused = tb.blocked[winners(tb, ts.points)]
    assert st["blocked_points"] == int(refused.sum()) > 0
    assert st["blocked_fraction"] == pytest.approx(refused.mean())
    from fixedpoint_som.measure import errors_fixed
    cart, joint = errors_fixed(tb, ts)
    free = summarise(cart[~refused], joint[~refused])
    assert st["e_mean_mm"] == free["e_mean_mm"] and st["e_max_mm"] >= free["e_max_mm"]
    assert st["e_max_mm"] <= st["e_bound_mm"]
    from fixedpoint_som.certify import certificate_report, certify
    cert = certify(tb)
    row, cells = certificate_report(tb, cert, cells=True)
    assert row["blocked_neurons"] == int(tb.blocked.sum())
    assert row["e_bound_answered_mm"] == pytest.approx(st["e_bound_mm"]) and row["e_bound_answered_mm"] <= row["e_bound_mm"]
    assert [r["blocked"] for r in cells] == tb.blocked.tolist()
    # the answered points' links never meet the box
    q, s = lookup(tb, ts.points)
    ok = (s & STATUS_BLOCKED) == 0
    assert (min_clearance(ARM4.table_chain, q[ok], (POST,), RADII) >= 0).all()


def test_cli_build_info_lookup_evaluate(capsys, tmp_path):
    from naive.cli import run
    obs = tmp_path / "post.json"
    obs.write_text(json.dumps({"obstacles": [{"kind": "box", "centre": list(POST.centre), "half": list(POST.half)}],
                               "radii": RADII, "influence": 0.03}))
    out_t = tmp_path / "blk.npz"
    code, out, err = run(["build", "--arm", os.path.join(os.path.dirname(__file__), "px150.dh"), "-n", "4", "--rw",
                          "12", "--rth", "12", "--rA", "12", "--joints", "1,2,3,4", "--obstacle", str(obs),
                          "-o", str(out_t)], capsys)
    assert code == 0 and "neurons blocked by the obstacles" in err
    tb = load_table(out_t)
    nb = int(tb.blocked.sum())
    code, out, err = run(["info", str(out_t)], capsys)
    assert code == 0 and f"blocked: {nb} of {tb.N} neurons" in out and '"kind": "box"' in out
    pts = tmp_path / "p.csv"
    x = WS4.origin + WS4.edge * np.random.default_rng(2).random((200, 3))
    pts.write_text("\n".join(",".join(f"{v:.6f}" for v in r) for r in x) + "\n")
    code, out, err = run(["lookup", str(out_t), str(pts), "--format", "csv"], capsys)
    rows = [r.split(",") for r in out.strip().splitlines() if not r.startswith("#")][1:]
    blocked = sum(int(r[-1]) & 8 != 0 for r in rows)
    assert code == 0 and blocked > 0 and f"{blocked} of 200 points refused" in err
    code, out, err = run(["evaluate", str(out_t), "--random", "2000", "--no-bound", "--format", "json"], capsys)
    row = json.loads(out)["rows"][0]
    assert code == 0 and row["blocked_points"] > 0 and 0 < row["blocked_fraction"] < 1


def test_a_saturated_answer_is_decided_as_the_lookup_gives_it():
    """A stored table's lookup saturates a joint's answer into its format's range: a neuron whose affine answer (4.1)
    keeps clear of the box everywhere, but whose saturated answer meets it, is blocked once the range is given
    (``joint_range``), and not without it -- the rule decides on the answers the lookup gives."""
    chain = ARM4.table_chain
    centre = np.asarray(WS4.centre, dtype=np.float64)
    q_far = np.array([0.0, -0.3, 0.5, 0.4])
    q_near = q_far.copy()
    q_near[0] = 1.0                                       # the waist turned: where the box stands
    p, o, _, _ = chain.kinematics(q_near[None])
    box = Box(tuple(0.5 * (o[0, 2] + o[0, 3])), (0.01, 0.01, 0.01))      # on link 3 of the turned arm
    assert min_clearance(chain, q_near[None], (box,), RADII)[0] < 0 < min_clearance(chain, q_far[None], (box,), RADII)[0]
    kw = dict(origin=WS4.origin, edge=WS4.edge, shape=(1, 1, 1))
    args = (chain, centre[None], q_far[None], np.zeros((1, 4, 3)), (box,), RADII)
    assert not blocked_neurons(*args, **kw)[0]
    rng = [(1.0, 2.0)] + [(-3.0, 3.0)] * 3               # the waist saturates up to 1.0 rad
    assert blocked_neurons(*args, joint_range=rng, **kw)[0]
