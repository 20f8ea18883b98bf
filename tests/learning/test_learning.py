"""Learning: integer kernels bit for bit against the pure-Python reference, determinism, no IK."""
import math

import numpy as np
import pytest

from fixedpoint_som.learning import make_density
from fixedpoint_som.learning import Lattice, Neighbourhood, Schedule
from fixedpoint_som.learning import LearnConfig, Learner, train, map_quality, magnification_1d
from fixedpoint_som.table import load_table, save_table, table_bytes
from fixedpoint_som.robot import Workspace

import naive.learning as NV

WS = Workspace()


def _cfg(**kw):
    T = kw.pop("steps", 120)
    base = dict(shape=(2, 3, 2), steps=T, r_w=10, r_theta=10, r_A=10, mode="int", seed=3,
                gamma_w=Schedule("exponential", 0.6, 0.05, steps=T),
                nb_w=Neighbourhood("gaussian", Schedule("exponential", 2.0, 0.4, steps=T)),
                gamma_o=Schedule("harmonic", 0.7, tau=40.0),
                nb_o=Neighbourhood("gaussian", Schedule("exponential", 1.5, 0.3, steps=T)))
    base.update(kw)
    return LearnConfig(**base)


def _ref_int(lr, x):
    f = lr.fmt
    w = lr.w.tolist()
    th = lr.th.tolist()
    A = lr.A.tolist()
    NV.learn_int(x, int(lr.cfg.seed), w, th, A, lr.cfg.shape, lr.sched, lr.nb_w, lr.nb_o,
                 [p.offset for p in f.positions], f.positions[0].scale, f.r_w, list(f.gain_shift),
                 [j.code_max for j in f.joints], -(1 << (f.r_A - 1)), (1 << (f.r_A - 1)) - 1,
                 [j.offset for j in f.joints], [j.scale for j in f.joints], WS.arm.kernel_view,
                 {"paper": 0, "two-step": 1}[lr.cfg.rule], lr.cfg.rounding, int(lr.guard), lr.cfg.guard_rel,
                 t0=lr.t)
    return np.array(w), np.array(th), np.array(A)


@pytest.mark.parametrize("rule", ["two-step", "paper"])
@pytest.mark.parametrize("rounding", ["nearest", "floor", "stochastic"])
def test_integer_kernel_matches_reference(rule, rounding):
    lr = Learner(WS, _cfg(rule=rule, rounding=rounding))
    x = make_density(WS).sample(np.random.default_rng(5), 120)
    rw, rth, rA = _ref_int(lr, x)
    lr.run_samples(x)
    assert np.array_equal(lr.w, rw)
    assert np.array_equal(lr.th, rth)
    assert np.array_equal(lr.A, rA)
    # and learning did change the state
    assert not np.array_equal(rth, Learner(WS, _cfg(rule=rule, rounding=rounding)).th)


def test_integer_kernel_step_neighbourhood_and_16_bits():
    T = 80
    cfg = _cfg(r_w=16, r_theta=16, r_A=16, rounding="stochastic", steps=T,
               nb_w=Neighbourhood("step", Schedule("exponential", 2.0, 1.0, steps=T)),
               nb_o=Neighbourhood("step", Schedule("harmonic", 1.5, tau=30.0)))
    lr = Learner(WS, cfg)
    x = make_density(WS, "hotspot", sigma=0.05).sample(np.random.default_rng(6), T)
    # two chunks: the kernel state continues across calls
    rw, rth, rA = _ref_int(lr, x)
    lr.run_samples(x[:30])
    lr.run_samples(x[30:])
    assert np.array_equal(lr.w, rw) and np.array_equal(lr.th, rth) and np.array_equal(lr.A, rA)


@pytest.mark.parametrize("rule", ["two-step", "paper"])
def test_float_kernel_matches_reference(rule):
    lr = Learner(WS, _cfg(mode="float", rule=rule))
    x = make_density(WS).sample(np.random.default_rng(7), 120)
    w, th, A = lr.w.copy(), lr.th.copy(), lr.A.copy()
    NV.learn_float(x, w, th, A, lr.cfg.shape, lr.sched, lr.nb_w, lr.nb_o, WS.arm.kernel_view,
                   {"paper": 0, "two-step": 1}[rule], lr.cfg.guard_abs, lr.cfg.guard_rel)
    lr.run_samples(x)
    np.testing.assert_allclose(lr.w, w, rtol=0, atol=1e-12)
    # the paper rule divides by small dx and amplifies last-ulp differences of the numpy reference
    np.testing.assert_allclose(lr.th, th, rtol=0, atol=1e-6)
    np.testing.assert_allclose(lr.A, A, rtol=1e-6, atol=1e-6)


def test_splitmix_reference_agrees_with_core():
    from fixedpoint_som.formats import splitmix64
    for v in (0, 1, 12345, 2 ** 63 + 7):
        assert int(splitmix64(np.uint64(v))) == NV.splitmix64(v)


def test_same_seed_same_bytes_and_chunking_invariant():
    cfg = _cfg(shape=(3, 3, 3), steps=3000, rounding="stochastic", r_w=12, r_theta=12, r_A=12)
    a = train(WS, cfg, chunk=1000).table
    b = train(WS, cfg, chunk=777).table
    assert table_bytes(a) == table_bytes(b)
    c = train(WS, _cfg(shape=(3, 3, 3), steps=3000, rounding="stochastic", r_w=12, r_theta=12, r_A=12,
                       seed=4)).table
    assert table_bytes(a) != table_bytes(c)
    assert a.meta["source"] == "learned" and a.meta["seed"] == 3


def test_thread_count_does_not_change_the_table():
    import numba
    cfg = _cfg(shape=(3, 3, 3), steps=2000, rounding="stochastic")
    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = train(WS, cfg, curve_every=1000)
        numba.set_num_threads(max(1, numba.config.NUMBA_NUM_THREADS))
        b = train(WS, cfg, curve_every=1000)
    finally:
        numba.set_num_threads(n0)
    assert table_bytes(a.table) == table_bytes(b.table)
    assert a.curve == b.curve


def test_learner_never_calls_inverse_kinematics(monkeypatch, tmp_path):
    from fixedpoint_som.robot import ArmModel, Puma560
    from fixedpoint_som.table import TableFormat
    TableFormat.for_workspace(WS, 10, 10, 10)      # the storage format (cached) is the core's business

    def boom(*a, **k):
        raise AssertionError("inverse kinematics called during learning")
    monkeypatch.setattr(Puma560, "ikine_a", boom)
    monkeypatch.setattr(ArmModel, "ik", boom)
    monkeypatch.setattr(ArmModel, "inverse_jacobian", boom)
    for mode in ("int", "float"):
        for rule in ("two-step", "paper"):
            res = train(WS, _cfg(mode=mode, rule=rule, steps=500))
            assert res.table.N == 12


def test_learning_reduces_error_and_table_roundtrips(tmp_path):
    from fixedpoint_som.measure import evaluate, test_points
    ws = WS
    ts = test_points(ws, (4, 4, 4), 2000, 1)
    T = 40_000
    res = train(ws, LearnConfig(shape=(4, 4, 4), steps=T, mode="int", r_w=14, r_theta=14, r_A=14),
                curve_every=T // 2, curve_set=ts)
    assert res.curve[-1]["e_mean_mm"] < 0.2 * res.curve[0]["e_mean_mm"]
    p = tmp_path / "t.npz"
    save_table(res.table, p)
    tb = load_table(p)
    assert tb.meta["source"] == "learned" and "schedule" in tb.meta
    e_exact = evaluate(tb, ts, search="exact")
    e_brute = evaluate(tb, ts, search="brute")
    assert e_exact == e_brute
    assert evaluate(tb, ts) == e_exact          # auto -> exact for off-grid prototypes


def test_config_validation():
    with pytest.raises(ValueError, match="rule"):
        LearnConfig(rule="magic")
    with pytest.raises(ValueError, match="exceed 1"):
        LearnConfig(gamma_w=Schedule("harmonic", 1.5))
    with pytest.raises(ValueError, match="at least 2"):
        LearnConfig(shape=(10, 1, 1))
    with pytest.raises(ValueError, match="overflow"):
        Learner(WS, LearnConfig(mode="int", r_w=30, r_theta=30, r_A=30, steps=10))


def test_map_quality_on_a_perfect_grid():
    lat = Lattice((4, 4, 4))
    w = (lat.coords() + 0.5) / 4.0
    x = np.random.default_rng(0).random((20000, 3))
    q = map_quality(w, lat, x, rule=26)
    assert q["topographic_error"] == 0.0
    assert q["entropy_ratio"] > 0.99
    # shuffled prototypes: the topology is broken
    q2 = map_quality(w[np.random.default_rng(1).permutation(64)], lat, x, rule=6)
    assert q2["topographic_error"] > 0.5


def test_magnification_1d_small():
    r = magnification_1d(n=30, steps=30_000, seeds=(0, 1), slope=3.0)
    assert 0.2 < r["alpha"] < 1.2 and len(r["per_seed"]) == 2


def test_schedules_and_neighbourhoods():
    h = Schedule("harmonic", 0.5, tau=100.0)
    assert np.allclose(h.value([0, 100, 300]), [0.5, 0.25, 0.125]) and h.satisfies_2_3()
    e = Schedule("exponential", 2.0, 0.5, steps=100)
    assert np.allclose(e.value([0, 50, 100, 1000]), [2.0, 1.0, 0.5, 0.5])
    lat = Lattice((4, 5, 3))
    g = Neighbourhood("gaussian", Schedule("constant", 1.3), cutoff=2.0)
    for c in (0, 17, 59):
        ref = np.zeros(lat.N)
        for k, hv in NV.window(lat.shape, c, 0, 2.0, 1.3):
            ref[k] = hv
        np.testing.assert_allclose(g.weights(lat, c, 0), ref, rtol=1e-12, atol=0)
    s = Neighbourhood("step", Schedule("constant", 1.7))
    w = s.weights(lat, 17, 0)
    y = lat.coords()
    assert np.array_equal(w > 0, np.max(np.abs(y - y[17]), axis=1) <= 1)
    assert len(Lattice((3, 3, 3)).neighbours(6)[13]) == 6 and len(Lattice((3, 3, 3)).neighbours(18)[13]) == 18
    assert len(Lattice((3, 3, 3)).neighbours(26)[13]) == 26
    assert Lattice(7).shape == (7, 7, 7) and Lattice((5,)).shape == (5, 1, 1) and Lattice((5,)).dim == 1


def test_densities():
    rng = np.random.default_rng(0)
    d = make_density(WS, "hotspot", centre=WS.centre, sigma=0.02, weight=0.6)
    x = d.sample(rng, 20000)
    assert WS.contains(x).all()
    near = np.mean(np.linalg.norm(x - np.array(WS.centre), axis=1) < 0.04)
    assert 0.42 < near < 0.47           # 0.6 * P(chi_3 < 2) = 0.6 * 0.739 plus a uniform share of 0.0025
    u = make_density(WS).sample(rng, 20000)
    assert WS.contains(u).all() and np.mean(np.linalg.norm(u - np.array(WS.centre), axis=1) < 0.04) < 0.01
    # pdf integrates to ~1 over the cube
    g = WS.origin + WS.edge * rng.random((200000, 3))
    assert abs(np.mean(d.pdf(g)) * WS.edge ** 3 - 1) < 0.05


def test_information_3_1_and_3_2():
    from fixedpoint_som.learning import information_out, information_out_given_in
    N = 8
    assert math.isclose(information_out(np.full(N, 1 / N)), math.log(N), rel_tol=1e-15)   # (3.1): the maximum
    assert information_out([1.0, 0.0, 0.0]) == 0.0
    skew = np.array([0.5, 0.25, 0.125, 0.125])
    assert information_out(skew) < math.log(4) and math.isclose(information_out(skew), 1.75 * math.log(2))
    hard = np.eye(N)[np.random.default_rng(0).integers(0, N, 50)]                   # one winner per input
    assert information_out_given_in(hard) == 0.0                                     # (3.2): the minimum
    assert math.isclose(information_out_given_in(np.full((5, N), 1 / N)), math.log(N), rel_tol=1e-15)
