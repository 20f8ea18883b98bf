"""Learning a table of k > 3 joints, and the changed (2.4): the kernels bit for bit against the slow reference
(integer) and to 1e-9 (float), three-joint learning unchanged to the byte, the criterion lowering its cost."""
import hashlib
import math
import os

import numpy as np
import pytest

from fixedpoint_som.learning import LearnConfig, Learner, Schedule, Neighbourhood, k_joint_format, train
from fixedpoint_som.learning import simulate_log, train_from_log
from fixedpoint_som.lookup import lookup
from fixedpoint_som.redundancy import learn_resolved, learning_criterion
from fixedpoint_som.robot import Workspace, load_arm, parse_dh
from fixedpoint_som.table import table_bytes

import naive.learning as NV

PX150 = load_arm(os.path.join(os.path.dirname(__file__), "..", "redundancy", "px150.dh"))
ARM4 = PX150.with_table_joints((0, 1, 2, 3))
WS4 = Workspace.for_arm(ARM4)
SHOULDER = {"expected": [math.nan, 0.0, math.nan, math.nan]}


def _digest(table):
    return hashlib.sha256(table_bytes(table)).hexdigest()[:16]


# the table bytes of these runs before the learner took k joints (main at d9d1809)
GOLDEN = {"int_two_stoch": "c30a445f69da84ad", "int_paper_near": "4dd80b53e4af178f",
          "int_two_floor16": "e71fac7d0d5ae491", "float_two": "ee29fd47f32ca463", "float_paper": "8293d6babe75397b",
          "log_int": "88fcd990e6448404", "log_float": "d524b1fe2051beb7", "px150_int": "e0cb46b6beeee26a"}


PX150_THEN = """name: px150
convention: standard
units: mm deg
joint waist       revolute a=0       alpha=-90 d=104.57 theta=0       min=-180 max=180
joint shoulder    revolute a=158.114 alpha=0   d=0      theta=-71.565 min=-108 max=113
joint elbow       revolute a=150     alpha=0   d=0      theta=71.565  min=-123 max=92
joint wrist_angle revolute a=158.575 alpha=0   d=0      theta=0       min=-100 max=123 hold=0
tip: 4
tool: 0 0 0
posture: 0 0 0
cube: 250 0 150 100
source: Interbotix px150 (mr_descriptions screw axes; px150 specification limits); the gripper point
"""
"""The PincherX 150 file as it was when GOLDEN was recorded (the arm file's limits have changed since)."""


def test_three_joint_learning_is_byte_identical():
    ws = Workspace()
    got = {}
    for name, kw in [("int_two_stoch", dict(mode="int", rounding="stochastic", r_w=12, r_theta=12, r_A=12)),
                     ("int_paper_near", dict(mode="int", rule="paper", rounding="nearest", r_w=14, r_theta=14,
                                             r_A=14)),
                     ("int_two_floor16", dict(mode="int", rounding="floor")),
                     ("float_two", dict(mode="float")), ("float_paper", dict(mode="float", rule="paper"))]:
        got[name] = _digest(train(ws, LearnConfig(shape=(4, 4, 4), steps=6000, seed=3, **kw)).table)
    x, q = simulate_log(ws, 4000, sigma=0.0, seed=1)
    for mode in ("int", "float"):
        got["log_" + mode] = _digest(train_from_log(ws, LearnConfig(shape=(4, 4, 4), steps=5000, seed=2, mode=mode),
                                                    x, q, rest=0).table)    # rest=0: the arrays as recorded (the
        # digests of the log runs changed once, with the same arrays: the file now records the order and rest steps)
    got["px150_int"] = _digest(train(Workspace.for_arm(parse_dh(PX150_THEN)), LearnConfig(shape=(4, 4, 4), steps=6000,
                                                                                      seed=5, mode="int")).table)
    assert got == GOLDEN


def _cfg(mode, rounding="stochastic", eta=1.0, T=300, **kw):
    return LearnConfig(shape=(2, 3, 2), steps=T, mode=mode, seed=3, eta=eta, null_cap=0.5, r_w=12, r_theta=12,
                       r_A=12, refresh=150, rounding=rounding,
                       gamma_w=Schedule("exponential", 0.6, 0.05, steps=T),
                       nb_w=Neighbourhood("gaussian", Schedule("exponential", 2.0, 0.4, steps=T)),
                       gamma_o=Schedule("harmonic", 0.7, tau=40.0),
                       nb_o=Neighbourhood("gaussian", Schedule("exponential", 1.5, 0.3, steps=T)), **kw)


PANDA6 = load_arm(os.path.join(os.path.dirname(__file__), "..", "..", "fixedpoint_som", "robot", "arms", "panda6.dh"))


def _panda(k):
    """The Panda's first k (5 or 6) joints to the hand's tool centre point (joint 6 held at 2 rad for k = 5): a
    self-motion of k - 3 dimensions; joint 3 expected at 0."""
    arm = PANDA6.with_table_joints(tuple(range(k)), held=(0, 1, 3))
    return Workspace.for_arm(arm, centre=(0.45, 0.0, 0.45), edge=0.3), arm, {"expected": [math.nan, math.nan, 0.0]
                                                                              + [math.nan] * (k - 3)}


CASES = {"px150": (WS4, ARM4, SHOULDER), "panda5": _panda(5), "panda6": _panda(6)}


def _learner(mode, arm="px150", **kw):
    ws, a, args = CASES[arm]
    prefer = learning_criterion("posture", a.table_chain, **args)
    cfg = _cfg(mode, **kw)
    return Learner(ws, cfg, fmt=k_joint_format(ws, 12, 12, 12), prefer=prefer if cfg.eta else None)


def _samples(arm="px150"):
    ws = CASES[arm][0]
    return ws.origin + ws.edge * np.random.default_rng(5).random((300, 3))


X = _samples()


@pytest.mark.parametrize("arm,rounding,eta,gain", [
    ("px150", "stochastic", 1.0, "none"), ("px150", "nearest", 1.0, "none"), ("px150", "floor", 1.0, "none"),
    ("px150", "stochastic", 0.0, "none"), ("px150", "nearest", 0.0, "none"), ("px150", "stochastic", 1.0, "derivative"),
    ("px150", "nearest", 1.0, "derivative"), ("px150", "stochastic", 1.0, "pinv"), ("px150", "nearest", 1.0, "pinv"),
    ("px150", "floor", 1.0, "pinv"),
    ("panda5", "stochastic", 1.0, "pinv"), ("panda5", "nearest", 1.0, "none"), ("panda5", "stochastic", 1.0, "derivative"),
    ("panda6", "stochastic", 1.0, "pinv"), ("panda6", "floor", 1.0, "pinv"), ("panda6", "nearest", 1.0, "none"),
    ("panda6", "stochastic", 1.0, "derivative")])
def test_k_integer_kernel_matches_reference(arm, rounding, eta, gain, monkeypatch):
    """k = 4, 5 and 6 (a self-motion of one, two and three dimensions): the kernel bit for bit against the naive
    reference (the null space's basis, its orthogonalisation, each direction's step and the gain's projection)."""
    import fixedpoint_som.learning.motor as M
    monkeypatch.setattr(M, "GAIN_START", 0.0)     # the gain's correction from the start of this short run
    X = _samples(arm)
    lr = _learner("int", arm=arm, rounding=rounding, eta=eta, null_gain=gain)
    lr.run_samples(X[:150])                  # the forward Jacobian learned a while (the criterion's steps begin)
    v, f = lr.view, lr.fmt
    if eta:
        lr.refresh_null_target()             # step 150 refreshes anyway (refresh = 150): U is this one
        null = {"U": v.null_target.tolist(), "limits": v.limits.tolist(), "bits": int(v.null_bits),
                "J": v.Jf.tolist(), "jshift": v.jshift.tolist(), "jmax": int(v.jmax), "G": int(v.jrate),
                "UA": v.null_gain.tolist() if gain == "derivative" else None, "ashift": v.ashift.tolist(),
                "project": (v.gain_weights[0].tolist(), v.gain_weights[1].tolist(), int(v.gain_bits))
                if gain == "pinv" else None}
        assert np.abs(v.Jf).max() > 0 and np.abs(v.null_target).max() > 0
        assert gain != "derivative" or np.abs(v.null_gain).max() > 0
        assert gain != "pinv" or (int(v.gain_rule) == 1 and v.gain_weights.min() > 0)
    else:
        null = None
    w, th, A = lr.w.tolist(), lr.th.tolist(), lr.A.tolist()
    NV.learn_int(X[150:], 3, w, th, A, lr.cfg.shape, lr.sched, lr.nb_w, lr.nb_o, [p.offset for p in f.positions],
                 f.positions[0].scale, f.r_w, list(f.gain_shift), [j.code_max for j in f.joints],
                 -(1 << (f.r_A - 1)), (1 << (f.r_A - 1)) - 1, [j.offset for j in f.joints], [j.scale for j in f.joints],
                 v.kgeom, 1, rounding, int(lr.guard), lr.cfg.guard_rel, t0=lr.t, explore=int(v.explore), null=null)
    before = lr.th.copy()
    lr.run_samples(X[150:])
    assert np.array_equal(lr.w, w) and np.array_equal(lr.th, th) and np.array_equal(lr.A, A)
    if eta:
        assert np.array_equal(v.Jf, null["J"])
    assert not np.array_equal(before, lr.th)


def test_k4_criterion_changes_the_integer_state():
    a, b = _learner("int"), _learner("int", eta=0.0)
    a.run_samples(X)
    b.run_samples(X)
    assert not np.array_equal(a.th, b.th)


@pytest.mark.parametrize("arm,eta,gain", [("px150", 1.0, "none"), ("px150", 0.0, "none"), ("px150", 1.0, "derivative"),
                                          ("px150", 1.0, "pinv"), ("panda5", 1.0, "pinv"), ("panda6", 1.0, "pinv"),
                                          ("panda6", 1.0, "derivative"), ("panda6", 1.0, "none")])
def test_k_float_kernel_matches_reference(arm, eta, gain, monkeypatch):
    import fixedpoint_som.learning.motor as M
    monkeypatch.setattr(M, "GAIN_START", 0.0)
    X = _samples(arm)
    lr = _learner("float", arm=arm, eta=eta, null_gain=gain)
    lr.run_samples(X[:150])
    v = lr.view
    if eta:
        lr.refresh_null_target()
        null = {"U": v.null_target.copy(), "limits": v.limits, "J": v.Jf.copy(), "G": v.jrate,
                "UA": v.null_gain.copy() if gain == "derivative" else None, "project": gain == "pinv"}
    else:
        null = None
    w, th, A = lr.w.copy(), lr.th.copy(), lr.A.copy()
    NV.learn_float(X[150:], w, th, A, lr.cfg.shape, lr.sched, lr.nb_w, lr.nb_o, v.kgeom, 1, lr.cfg.guard_abs,
                   lr.cfg.guard_rel, t0=lr.t, explore=v.explore, seed=3, null=null, bounds=(v.tmin, v.tmax))
    lr.run_samples(X[150:])
    np.testing.assert_allclose(lr.w, w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lr.th, th, rtol=0, atol=1e-9)
    np.testing.assert_allclose(lr.A, A, rtol=1e-9, atol=1e-9)
    if eta:
        np.testing.assert_allclose(v.Jf, null["J"], rtol=1e-9, atol=1e-12)


def test_criterion_lowers_the_cost_with_the_same_steps():
    """PincherX 150, the shoulder expected at 0: the changed (2.4) against the same learning without it."""
    n = 6
    cfg = LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode="int", seed=0)
    plain = train(WS4, cfg, fmt=k_joint_format(WS4, 16, 16, 16)).table
    learned = learn_resolved(WS4, cfg, "posture", arguments=SHOULDER).table
    assert learned.meta["steps_done"] == plain.meta["steps_done"] == cfg.steps
    assert learned.meta["redundancy"]["criterion"] == "posture"
    x = WS4.origin + WS4.edge * np.random.default_rng(11).random((20000, 3))
    qp, qc = lookup(plain, x)[0], lookup(learned, x)[0]
    dp, dc = np.abs(qp[:, 1]), np.abs(qc[:, 1])
    assert dc.mean() < 0.2 * dp.mean() and dc.max() < 0.5 * dp.max()
    e = [np.linalg.norm(ARM4.table_fk(q) - x, axis=1) for q in (qp, qc)]
    assert e[1].mean() < 2.0 * e[0].mean()
    # the gain's own correction keeps the answers inside each cell on the criterion's postures too: 0.82x the
    # mean deviation of the pinv gain, whose null part is removed on every step (0.97x the fine move alone's)
    followed = learn_resolved(WS4, LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode="int", seed=0,
                                               null_gain=True), "posture", arguments=SHOULDER).table
    assert np.abs(lookup(followed, x)[0][:, 1]).mean() < 0.85 * dc.mean()


@pytest.mark.parametrize("mode", ["int", "float"])
def test_forward_jacobian_starts_at_the_rest_pose(mode):
    """Every neuron's J_c starts as the rest pose's Jacobian, from 2 k robot moves there (not zero)."""
    rest = (0.1, -0.5, 0.9, 0.7)
    lr = Learner(WS4, LearnConfig(shape=(2, 3, 2), steps=10, mode=mode, eta=1.0, rest_pose=rest),
                 fmt=k_joint_format(WS4, 16, 16, 16), prefer=learning_criterion("posture", ARM4.table_chain, **SHOULDER))
    J = ARM4.table_chain.jacobian(np.array([rest]))[0]
    got = lr.forward_rad()
    assert lr.rest_moves == 8 and (got == got[0]).all()
    # central differences over +-EXPLORE (6 mrad): the sensor's LSB (1.5 um) over the 12 mrad move, and the
    # O(delta^2) term, delta^2 / 6 = 6e-6 of the third derivative
    np.testing.assert_allclose(got[0], J, atol=3e-6 if mode == "float" else 1e-3)
    assert np.abs(_learner(mode, eta=0.0).view.Jf).max() == 0        # without a criterion: no J_c, no moves


@pytest.mark.parametrize("mode", ["int", "float"])
def test_learned_run_keeps_the_branch_its_seed_names(mode):
    """PincherX 150, the shoulder expected at 0, n = 8 and today's steps: every seed ends on the wrist's side its
    seed posture names, as the converged table does (with the forward Jacobians starting at zero, 2 of these 6
    integer runs and 1 of the 6 float runs ended on the other branch), and on the wrist-up branch every neuron's
    Theta_c is the criterion's posture at its own prototype to 1 deg (with the fine move exploring 2 mrad, neurons of
    one of the three integer wrist-up runs walked 43 deg along the self-motion off it)."""
    from fixedpoint_som.redundancy import criterion, default_seed, resolve_points
    n = 8
    prefer = criterion("posture", ARM4.table_chain, **SHOULDER)
    for wrist in (45.0, -45.0):
        q0 = default_seed(WS4)
        q0[3] = math.radians(wrist)
        for seed in (0, 1, 2):
            lr = learn_resolved(WS4, LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode=mode, seed=seed),
                                "posture", arguments=SHOULDER, seed=q0)
            assert (np.sign(lr.theta[:, 3]) == np.sign(wrist)).all(), (mode, wrist, seed)
            if wrist > 0:
                best = resolve_points(ARM4.table_chain, lr.w, lr.theta, prefer).q
                assert np.degrees(np.abs(lr.theta - best)).max() < 1.0, (mode, seed)


def test_learned_runs_keep_the_branch_at_n6():
    """n = 6, float, eight seeds of each branch: every run ends on the branch its seed posture names (with the fine
    move exploring 2 mrad and today's wide (2.2) neighbourhood, 11 of 32 such runs ended with 1-3 neurons across the
    ridge between the branches)."""
    from fixedpoint_som.redundancy import default_seed
    n = 6
    for wrist in (45.0, -45.0):
        q0 = default_seed(WS4)
        q0[3] = math.radians(wrist)
        for seed in range(8):
            lr = learn_resolved(WS4, LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode="float", seed=seed),
                                "posture", arguments=SHOULDER, seed=q0)
            assert (np.sign(lr.theta[:, 3]) == np.sign(wrist)).all(), (wrist, seed)


def test_chunking_does_not_change_a_criterion_run():
    prefer = learning_criterion("posture", ARM4.table_chain, **SHOULDER)
    cfg = LearnConfig(shape=(3, 3, 3), steps=3000, mode="int", seed=1, eta=1.0, r_w=12, r_theta=12, r_A=12)
    fmt = k_joint_format(WS4, 12, 12, 12)
    a = train(WS4, cfg, chunk=1000, fmt=fmt, prefer=prefer).table
    b = train(WS4, cfg, chunk=777, fmt=fmt, prefer=prefer).table
    assert table_bytes(a) == table_bytes(b)


def test_refusals():
    prefer = learning_criterion("posture", ARM4.table_chain, **SHOULDER)
    fmt = k_joint_format(WS4, 12, 12, 12)
    with pytest.raises(ValueError, match="needs a criterion"):
        Learner(WS4, LearnConfig(shape=(3, 3, 3), steps=10, eta=1.0), fmt=fmt)
    with pytest.raises(ValueError, match="two-step"):
        Learner(WS4, LearnConfig(shape=(3, 3, 3), steps=10, eta=1.0, rule="paper"), fmt=fmt, prefer=prefer)
    with pytest.raises(ValueError, match="k > 3 joints"):
        Learner(Workspace.for_arm(PX150), LearnConfig(shape=(3, 3, 3), steps=10, eta=1.0), prefer=prefer)
    with pytest.raises(ValueError, match="answering 4 joints"):
        Learner(Workspace.for_arm(PX150), LearnConfig(shape=(3, 3, 3), steps=10), fmt=fmt)
    lr = Learner(WS4, LearnConfig(shape=(3, 3, 3), steps=10, eta=1.0), fmt=fmt, prefer=prefer)
    with pytest.raises(ValueError, match="log"):
        lr.run_log(np.zeros((2, 3)) + WS4.centre, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="three joints"):
        learn_resolved(Workspace.for_arm(PX150), LearnConfig(shape=(3, 3, 3), steps=10), "posture")
    from fixedpoint_som.redundancy import Sphere, Weighted, criterion
    chain = WS4.arm.table_chain
    walls = criterion("clearance", chain, obstacles=(Sphere((0.25, 0.0, 0.3), 0.02),), radii=0.015)
    for crit in (walls, Weighted(((1.0, criterion("limits", chain)), (1.0, walls)), name="limits+clearance")):
        tb = learn_resolved(WS4, LearnConfig(shape=(3, 3, 3), steps=10), crit).table    # obstacles: flagged
        assert tb.blocked is not None and tb.meta["blocked"]["obstacles"][0]["kind"] == "sphere"
    from fixedpoint_som.redundancy.learned import resolved_neighbourhood
    with pytest.raises(ValueError, match="starting sigma"):
        resolved_neighbourhood(100, start=0.2)
    lr = learn_resolved(WS4, LearnConfig(shape=(3, 3, 3), steps=10), "posture", arguments=SHOULDER, nb_w_start=0.3)
    width = lr.table.meta["learning"]["nb_w"]["width"]
    assert width["start"] == 0.3 and width["end"] == 0.3      # the winner alone, as asked
    with pytest.raises(ValueError, match="finite"):
        bad = Learner(WS4, LearnConfig(shape=(3, 3, 3), steps=10, eta=1.0), fmt=fmt,
                      prefer=lambda q: (np.zeros(len(q)), np.full(q.shape, np.nan)))
        bad.run(5)


@pytest.mark.parametrize("rounding", ["stochastic", "nearest"])
def test_k4_log_learning_matches_reference(rounding):
    """Learning from a log of k = 4 joint values (no criterion: a log has no fine moves) bit for bit."""
    lr = _learner("int", rounding=rounding, eta=0.0)
    rng = np.random.default_rng(8)
    q = ARM4.table_posture(WS4.ik(X[:120])) + rng.uniform(-0.2, 0.2, (120, 4)) * np.array([0, 0, 0, 1])
    x = ARM4.table_fk(q)
    keep = np.all((x >= WS4.origin) & (x <= WS4.origin + WS4.edge), axis=1)
    x, q = x[keep], q[keep]
    assert len(x) > 50
    v, f = lr.view, lr.fmt
    w, th, A = lr.w.tolist(), lr.th.tolist(), lr.A.tolist()
    NV.learn_int(np.concatenate([x, q], axis=1).tolist(), 3, w, th, A, lr.cfg.shape, lr.sched, lr.nb_w, lr.nb_o,
                 [p.offset for p in f.positions], f.positions[0].scale, f.r_w, list(f.gain_shift),
                 [j.code_max for j in f.joints], -(1 << (f.r_A - 1)), (1 << (f.r_A - 1)) - 1,
                 [j.offset for j in f.joints], [j.scale for j in f.joints], v.kgeom, 1, rounding, int(lr.guard),
                 lr.cfg.guard_rel, t0=lr.t, log_l2=int(v.lscale2))
    before = lr.th.copy()
    lr.run_log(x, q)
    assert np.array_equal(lr.w, w) and np.array_equal(lr.th, th) and np.array_equal(lr.A, A)
    assert not np.array_equal(before, lr.th)


def test_cell_limited_step():
    """The criterion's step along n clipped so that Theta + s n keeps the cell's reach inside the limits."""
    from fixedpoint_som.learning.motor import cell_limited_step
    lim = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    A = np.zeros((3, 2, 3))
    A[:, 0, 0] = 10.0                      # joint 0 moves 10 rad/m along x: over a 0.02 m cell by +-0.1 rad
    n = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    theta = np.array([[0.5, 0.0], [0.95, 0.0], [0.95, 0.0]])
    got = cell_limited_step(theta, A, n, np.array([0.8, 0.0, 0.3]), lim, np.full(3, 0.02))
    np.testing.assert_allclose(got[:2], [0.4, -0.05])        # stops at 1 - 0.1; outside: back to it
    assert got[2] == 0.3                                      # joint 0 cannot move along this n: the step is kept


def test_learned_cells_stay_inside_the_limits(monkeypatch):
    """The wrist-down branch puts the wrist on its lower limit: with the criterion's step limited by each cell's
    reach the learned table's answers stay inside the limits (the lookup flags a handful of targets); unlimited,
    the lookup flags more than 1 % of the cube (answers there would pass the limit)."""
    import fixedpoint_som.learning.motor as M
    from fixedpoint_som.redundancy import default_seed
    n = 6
    q0 = default_seed(WS4)
    q0[3] = math.radians(-45.0)
    x = WS4.origin + WS4.edge * np.random.default_rng(11).random((20000, 3))
    lim = ARM4.table_chain.limits

    def flagged():
        lr = learn_resolved(WS4, LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode="float", seed=0), "posture",
                            arguments=SHOULDER, seed=q0)
        q, status = lookup(lr.table, x)[:2]
        assert ((q >= lim[:, 0]) & (q <= lim[:, 1])).all()          # saturated at a limit at worst, and flagged
        return np.count_nonzero(status) / len(x)

    assert flagged() < 0.002
    monkeypatch.setattr(M, "cell_limited_step", lambda theta, A, n, step, limits, h: step)
    assert flagged() > 0.01


def test_gain_projection_weights_are_the_rad_metric():
    """null_gain 'pinv': the kernel's gain_project removes A*'s null part in the joints' rad metric -- its integer
    formula (as tests/naive/learning.py computes it) with motor.gain_weights, on gain codes of a k-joint format with
    unequal joint LSBs and gain shifts, leaves each column's component along the self-motion at 0 in rad."""
    from fixedpoint_som.learning.motor import gain_bits, gain_weights
    f = k_joint_format(WS4, 16, 16, 16)
    D = np.array([j.scale for j in f.joints])
    assert np.ptp(D) > 0 and len(set(f.gain_shift)) > 1       # the metric matters here
    W0, W1 = gain_weights(f, "int").tolist()
    gb, ash = gain_bits(f), [s - min(f.gain_shift) for s in f.gain_shift]
    unit = np.array([f.gain_scale(a) for a in range(4)])      # rad/m per gain code of row a
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = rng.normal(size=4)
        n /= np.linalg.norm(n)
        m = [int(v) for v in np.rint(n / D / np.abs(n / D).max() * 2 ** gb)]   # joint codes, gb bits
        A = [[int(v) for v in row] for row in rng.integers(-2 ** 13, 2 ** 13, size=(4, 3))]
        den = sum(W1[a] * m[a] * m[a] for a in range(4))
        for j in range(3):
            num = sum(W0[b] * m[b] * A[b][j] for b in range(4))
            col = [A[a][j] - round(m[a] * num / den) * 2 ** ash[a] for a in range(4)]
            rad = np.array(col) * unit
            before = np.array([A[a][j] for a in range(4)]) * unit
            assert abs(n @ rad) < 1e-3 * np.abs(before).max() + 2 * unit.max()   # null part gone (to rounding)
            assert np.abs(rad - before - n * (n @ (rad - before))).max() < 2 * unit.max()   # moved along n only


def test_null_gain_modes():
    """The default of a criterion's run is 'pinv'; True and False name the other two."""
    assert LearnConfig().null_gain == "pinv" and LearnConfig(null_gain=True).null_gain == "derivative"
    assert LearnConfig(null_gain=False).null_gain == "none"
    with pytest.raises(ValueError, match="null_gain"):
        LearnConfig(null_gain="sideways")


def test_a_criterion_run_starts_at_the_criterion_posture_of_the_cube_centre():
    """learn_resolved without a seed posture starts every neuron at redundancy.criterion_start: the criterion's
    posture at the cube centre, from the held table's posture there (lower criterion, the same point); a seed
    posture given is kept."""
    from fixedpoint_som.redundancy import criterion_start, default_seed, learning_criterion
    cfg = LearnConfig(shape=(2, 2, 2), steps=50, mode="int", seed=0)
    q0 = criterion_start(WS4, "posture", arguments=SHOULDER)
    rest = learn_resolved(WS4, cfg, "posture", arguments=SHOULDER).table.meta["learning"]["rest_pose"]
    np.testing.assert_allclose(rest, q0, rtol=0, atol=1e-15)
    held = default_seed(WS4)
    c = learning_criterion("posture", ARM4.table_chain, **SHOULDER)
    assert c(q0[None])[0][0] < 0.01 * c(held[None])[0][0]
    np.testing.assert_allclose(ARM4.table_fk(q0[None])[0], WS4.centre, atol=1e-9)
    kept = learn_resolved(WS4, cfg, "posture", arguments=SHOULDER, seed=held).table.meta["learning"]["rest_pose"]
    np.testing.assert_allclose(kept, held, rtol=0, atol=0)


# the table bytes of these four-joint criterion runs before the learner took self-motions of more than one
# dimension (main at 3fd84d4)
K4_GOLDEN = {"int-pinv-posture": "4dd005df424c1a80", "int-derivative-margin": "c867b87e13a6597f",
             "int-none-posture": "fdfcef808c99b352", "float-pinv-posture": "2baa7aa5bfe41bab",
             "float-derivative-margin": "a3eb83f5a8518230", "float-none-margin": "072eb9afcbd6d589"}


def test_four_joint_criterion_learning_is_byte_identical():
    got = {}
    for name in K4_GOLDEN:
        mode, gain, crit = name.split("-")
        cfg = LearnConfig(shape=(4, 4, 4), steps=300 * 4 ** 3, mode=mode, seed=1, null_gain=gain, rounding="stochastic")
        got[name] = _digest(learn_resolved(WS4, cfg, crit, arguments=SHOULDER if crit == "posture" else None).table)
    assert got == K4_GOLDEN


def test_reference_null_directions_span_the_null_space():
    """The naive reference's own directions (those the kernel is checked against): k - 3 of them, each J e = 0 to
    its rounding (integer: 2^-bits of |J| |e|), mutually orthogonal to 2^-19 (integer) / 1e-12 (float)."""
    rng = np.random.default_rng(4)
    for k in (4, 5, 6, 7):
        for _ in range(20):
            J = rng.integers(-(1 << 17), 1 << 17, size=(3, k))
            E = NV.null_directions(J.tolist(), lambda v: NV.null_scale(v, [0] * k, 24), lambda v: NV.to_bits(v, 19),
                                   [1] * k)
            assert len(E) == k - 3
            En = np.array(E, dtype=np.float64)
            En /= np.linalg.norm(En, axis=1, keepdims=True)
            assert np.abs(J @ En.T).max() <= 2.0 ** -17 * np.abs(J).max() * k
            G = En @ En.T
            assert np.abs(G - np.eye(k - 3)).max() < 2.0 ** -16
            Jf = rng.normal(size=(3, k))
            unit = lambda v: list(np.array(v) / np.abs(v).max())  # noqa: E731
            Ef = np.array(NV.null_directions(Jf, lambda v: v, unit, [1.0] * k))
            Ef /= np.linalg.norm(Ef, axis=1, keepdims=True)
            assert np.abs(Jf @ Ef.T).max() < 1e-12 and np.abs(Ef @ Ef.T - np.eye(k - 3)).max() < 1e-12


@pytest.mark.parametrize("k,mode", [(5, "int"), (6, "int"), (6, "float")])
def test_criterion_follows_a_many_dimensional_self_motion(k, mode):
    """The Panda's first 5 or 6 joints to the hand's tool centre point (a self-motion of 2 or 3 dimensions), joint 3
    expected at 0, n = 6, today's steps: the changed (2.4) against the same learning without it (measured: its mean
    deviation 0.14-0.16x, max 0.13-0.18x, the mean position error 0.87-1.10x)."""
    ws, arm, args = CASES[f"panda{k}"]
    n = 6
    learned = learn_resolved(ws, LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode=mode, seed=0), "posture",
                             arguments=args).table
    rest = learned.meta["learning"]["rest_pose"]
    plain = train(ws, LearnConfig(shape=(n, n, n), steps=500 * n ** 3, mode=mode, seed=0, rest_pose=rest),
                  fmt=k_joint_format(ws, 16, 16, 16)).table
    assert learned.meta["steps_done"] == plain.meta["steps_done"]
    x = ws.origin + ws.edge * np.random.default_rng(11).random((20000, 3))
    qp, qc = lookup(plain, x)[0], lookup(learned, x)[0]
    dp, dc = np.abs(qp[:, 2]), np.abs(qc[:, 2])
    assert dc.mean() < 0.25 * dp.mean() and dc.max() < 0.3 * dp.max(), (dc.mean() / dp.mean(), dc.max() / dp.max())
    e = [np.linalg.norm(arm.table_chain.fk(q) - x, axis=1) for q in (qp, qc)]
    assert e[1].mean() < 1.3 * e[0].mean()


def test_more_than_seven_joints_are_refused():
    rows = "\n".join(f"joint j{i} revolute a=0.1 alpha=90 d=0 theta=0 min=-170 max=170" for i in range(8))
    arm = parse_dh(f"name: eight\nconvention: standard\nunits: m deg\n{rows}\ntip: 8\ntool: 0 0 0\n"
                   f"posture: 10 20 30\n").with_table_joints(tuple(range(8)), held=(0, 1, 2))
    ws = Workspace._unchecked(centre=(0.2, 0.2, 0.2), edge=0.1, arm=arm, posture=(0.2, 0.3, 0.5))
    from fixedpoint_som.table import TableFormat
    lim = np.array([[j.lower, j.upper] for j in arm.table_joint_models])
    fmt = TableFormat.for_workspace(ws, 12, 12, 12, ranges=(lim, np.full(8, 10.0)), limits=lim)
    with pytest.raises(ValueError, match="at most 7 joints"):
        Learner(ws, LearnConfig(shape=(2, 2, 2), steps=10), fmt=fmt)
