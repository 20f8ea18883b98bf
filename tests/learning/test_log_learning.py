"""Learning from a robot's log and relearning after a worn joint (issue 16, points 4 and 5)."""
import math

import numpy as np
import pytest
from click.testing import CliRunner

from cli.main import cli, main
from fixedpoint_som.fileio import PointsError
from fixedpoint_som.learning import (SENSOR_TOLERANCE, Learner, admit_to_cube, arm_errors, epoch_indices,
                                     log_learning_steps, config_from_options, heldout_errors, log_text, read_log,
                                     log_format, log_rest_steps, relearn, relearn_config, simulate_log, train, train_from_log,
                                     train_from_log_stream, with_headroom)
from fixedpoint_som.measure import errors_fixed, summarise
from fixedpoint_som.measure import test_points as protocol_points
from fixedpoint_som.robot import Workspace, builtin
from fixedpoint_som.table import build_table, load_table

ARM = builtin("nonortho75")


@pytest.fixture(scope="module")
def ws():
    return Workspace.for_arm(ARM)


@pytest.fixture(scope="module")
def log(ws):
    return simulate_log(ws, 6000, 1e-4, seed=1)


def run(args):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


def _write(tmp_path, text, name="log.csv"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


# -- the reader --------------------------------------------------------------------------------

@pytest.mark.parametrize("body,line,what", [
    ("1,2,3,0,-0.5,0.55\n1,2,3,0,-0.5\n", 3, "expected 6 values, got 5"),
    ("1,2,3,0,-0.5,0.55\n1,2,x,0,-0.5,0.55\n", 3, "not numbers"),
    ("1,2,3,0,-0.5,0.55\n\n1,2,3,0,inf,0.55\n", 4, "NaN or infinite"),
    ("1,2,nan,0,-0.5,0.55\n", 2, "NaN or infinite"),
])
def test_reader_refuses_rows_with_line_number(tmp_path, body, line, what):
    p = _write(tmp_path, "q1,q2,q3,x,y,z\n" + body)
    with pytest.raises(PointsError) as e:
        read_log(p)
    assert e.value.line == line and what in str(e.value)


def test_reader_units_and_columns(tmp_path):
    p = _write(tmp_path, "q1,q2,q3,x,y,z\n10,20,30,0.1,0.2,0.3\n")
    x, q = read_log(p)
    assert x.tolist() == [[0.1, 0.2, 0.3]] and q.tolist() == [[10, 20, 30]]
    deg = builtin("puma560")          # a file in degrees converts to radians
    x, q = read_log(p, deg)
    np.testing.assert_allclose(q, np.asarray(deg.from_file_units(np.array([[10.0, 20, 30]]))))


def test_cli_refuses_bad_rows_and_unused_options(tmp_path, ws, log, capsys):
    bad = _write(tmp_path, "q1,q2,q3,x,y,z\n1,2,3,0,-0.5,0.55\n1,2,3,0,nan,0.55\n", "bad.csv")
    out = tmp_path / "t.npz"
    for args, msg in [
        (["--samples", bad], "line 3: NaN or infinite"),
        (["--samples", bad, "--rule", "paper"], "--rule is not used when learning from a log"),
        (["--samples", bad, "--guard", "1e-4"], "--guard is not used"),
        (["--samples", bad, "--density", "uniform"], "--density is not used"),
        (["--samples", bad, "--curve", str(tmp_path / "c.csv")], "--curve is not used"),
        (["--hot-sigma", "0.1"], "--hot-sigma is not used with --density uniform"),
        (["--curve-every", "10"], "--curve-every is used only with --curve"),
    ]:
        with pytest.raises(SystemExit) as e:
            main(["train", "-n", "2", "--arm", "nonortho75", "-o", str(out)] + args)
        err = capsys.readouterr().err
        assert e.value.code == 2 and msg in err and len(err.strip().splitlines()) == 1, (args, err)
        assert not out.exists()
    good = _write(tmp_path, log_text(*log, ARM), "good.csv")
    tb = tmp_path / "g.npz"
    assert run(["train", "-n", "3", "--steps", "2000", "--arm", "nonortho75", "--samples", good, "-o", str(tb)]).exit_code == 0
    with pytest.raises(SystemExit) as e:
        main(["evaluate", str(tb), "--samples", good, "--random", "10"])
    assert e.value.code == 2 and "--random is not used with --samples" in capsys.readouterr().err
    outside = _write(tmp_path, "q1,q2,q3,x,y,z\n1,2,3,0.1,-0.5,0.55\n1,2,3,5,5,5\n", "out.csv")
    r = CliRunner().invoke(cli, ["evaluate", str(tb), "--samples", outside, "--format", "json"])
    assert r.exit_code == 0, r.output
    assert "1 inside the cube, 0 outside by at most the sensor tolerance 0.1 mm" in r.stderr
    assert "1 farther out (skipped), the first at data row 2" in r.stderr
    row = __import__("json").loads(r.stdout)["rows"][0]
    assert (row["rows"], row["rows_clamped"], row["rows_skipped"]) == (2, 0, 1)
    far = _write(tmp_path, "q1,q2,q3,x,y,z\n1,2,3,5,5,5\n", "far.csv")
    with pytest.raises(SystemExit) as e:
        main(["evaluate", str(tb), "--samples", far])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "no logged position lies in the cube" in err and len(err.strip().splitlines()) == 1
    for args, msg in [(["evaluate", str(tb), "--sensor-tolerance", "1e-3"], "--sensor-tolerance is used only with --samples"),
                      (["train", "-n", "2", "--arm", "nonortho75", "--sensor-tolerance", "1e-3", "-o", str(out)],
                       "--sensor-tolerance is used only when learning from a log")]:
        with pytest.raises(SystemExit) as e:
            main(args)
        err = capsys.readouterr().err
        assert e.value.code == 2 and msg in err, err


# -- learning from a log ----------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["float", "int"])
def test_log_learning_converges_without_an_arm(ws, log, mode, monkeypatch):
    x, q = log
    n = 4
    cfg = config_from_options((n, n, n), 300 * n ** 3, mode=mode, seed=2)
    ts = protocol_points(ws, (n, n, n), 2000, 12345)
    start = Learner(ws, cfg, fmt=None).table()
    e0 = summarise(*errors_fixed(start, ts))["e_mean_mm"]
    # no arm model during log learning: FK and IK raise
    from fixedpoint_som.robot import ArmModel

    def boom(*a, **k):
        raise AssertionError("the log learner used the arm")
    with monkeypatch.context() as m:
        for name in ("fk", "ik", "jacobian", "inverse_jacobian"):
            m.setattr(ArmModel, name, boom)
        res = train_from_log(ws, cfg, x, q)
    st = summarise(*errors_fixed(res.table, ts))
    assert st["e_mean_mm"] < 0.04 * e0 and st["e_mean_mm"] < 5.0, (e0, st)
    # the held-out measure without an arm agrees with the true Cartesian error to first order
    hx, hq = simulate_log(ws, 1500, 0.0, seed=5)
    h = heldout_errors(res.table, hx, hq)
    true, _ = arm_errors(res.table, ARM, hx)
    assert h["singular"] == 0
    assert abs(np.mean(h["cart_lin"]) / np.mean(true) - 1) < 0.15


# -- the cube and the sensor tolerance -----------------------------------------------------------

def test_admission_uses_rows_within_the_tolerance_and_skips_the_rest(ws):
    lo, hi = np.asarray(ws.origin), np.asarray(ws.origin) + ws.edge
    mid = (lo + hi) / 2
    x = np.array([mid, [lo[0] - 7e-6, mid[1], mid[2]], [mid[0], hi[1] + 1e-4, hi[2] + 5e-5], [mid[0], mid[1], lo[2] - 5e-3],
                  hi, [hi[0] + 2e-4, mid[1], mid[2]]])
    used, keep, adm = admit_to_cube(x, ws.origin, ws.edge)
    assert SENSOR_TOLERANCE == 1e-4
    assert (adm.inside, adm.clamped, adm.skipped, adm.used) == (2, 2, 2, 4)
    assert keep.tolist() == [True, True, True, False, True, False] and adm.first_skipped == 4
    assert np.all(used >= lo) and np.all(used <= hi)
    np.testing.assert_array_equal(used[1], [lo[0], mid[1], mid[2]])        # moved onto the face, nothing else
    np.testing.assert_array_equal(used[2], [mid[0], hi[1], hi[2]])
    line = adm.line()
    assert "2 inside the cube, 2 outside by at most the sensor tolerance 0.1 mm" in line and "2 farther out" in line
    assert "\n" not in line and "the farthest 5 mm out" in line
    _, keep, adm = admit_to_cube(x, ws.origin, ws.edge, tolerance=0.0)
    assert (adm.inside, adm.clamped, adm.skipped) == (2, 0, 4)
    with pytest.raises(PointsError, match="no logged position lies in the cube"):
        admit_to_cube(x[[3]], ws.origin, ws.edge)
    with pytest.raises(PointsError, match="non-negative"):
        admit_to_cube(x, ws.origin, ws.edge, -1e-3)


def test_a_row_just_outside_no_longer_refuses_the_log(ws, log):
    x, q = log[0].copy(), log[1]
    x[0] = ws.origin - 7e-6                        # 7 um outside: the sensor's error, used on the face
    x[1] = ws.origin + ws.edge + 0.02              # 2 cm out: skipped
    cfg = config_from_options((3, 3, 3), 2000, mode="float", seed=1)
    res = train_from_log(ws, cfg, x, q)
    assert res.table.meta["log"]["admission"] == {"inside": len(x) - 2, "clamped": 1, "skipped": 1,
                                                   "sensor_tolerance_m": 1e-4}
    assert res.admission.used == len(x) - 1 and res.table.meta["log"]["rows"] == len(x)


def test_cli_train_reports_the_rows_outside_in_one_line_and_refuses_a_bad_tolerance(tmp_path, ws, log, capsys):
    x, q = log[0].copy(), log[1]
    x[0] = ws.origin - 7e-6                        # 7 um out: used on the face at the default 0.1 mm
    x[1] = ws.origin + ws.edge + 5e-5              # 50 um out
    x[2] = ws.origin - 0.02                        # 2 cm out: skipped
    logf = _write(tmp_path, log_text(x, q, ARM), "edge.csv")
    out = tmp_path / "t.npz"
    for tol, counts in [(None, (len(x) - 3, 2, 1)), ("10um", (len(x) - 3, 1, 2)), ("0", (len(x) - 3, 0, 3))]:
        r = run(["train", "-n", "3", "--steps", "500", "--mode", "float", "--arm", "nonortho75", "--samples", logf,
                 "-o", str(out)] + (["--sensor-tolerance", tol] if tol else []))
        err = [ln for ln in r.stderr.splitlines() if ln.startswith("log rows:")]
        assert r.exit_code == 0 and len(err) == 1, r.output
        assert (f"{counts[0]} inside the cube, {counts[1]} outside by at most the sensor tolerance "
                f"{'0.1' if tol is None else '0.01' if tol == '10um' else '0'} mm (used on the cube's face), "
                f"{counts[2]} farther out (skipped)") in err[0], err
        adm = load_table(out).meta["log"]["admission"]
        assert (adm["inside"], adm["clamped"], adm["skipped"]) == counts
    mm = x.copy()
    mm[:1000] *= 1000                                # a sixth of the rows in millimetres: the cause told
    r = run(["train", "-n", "3", "--steps", "500", "--mode", "float", "--arm", "nonortho75", "--samples",
             _write(tmp_path, log_text(mm, q, ARM), "mm.csv"), "-o", str(out)])
    assert r.exit_code == 0 and "they look like millimetres" in r.stderr and "1000 farther out (skipped)" in r.stderr
    out.unlink()
    with pytest.raises(SystemExit) as e:             # none left: refused in one line, with the cause
        main(["train", "-n", "3", "--steps", "500", "--arm", "nonortho75", "--samples",
              _write(tmp_path, log_text(mm[:1000], q[:1000], ARM), "allmm.csv"), "-o", str(out)])
    err = capsys.readouterr().err
    assert e.value.code == 2 and len(err.strip().splitlines()) == 1 and "they look like millimetres" in err, err
    assert not out.exists()
    for tol, msg in [("-1um", "must be at least 0"), ("5deg", "a length is a number"), ("abc", "a length is a number")]:
        with pytest.raises(SystemExit) as e:
            main(["train", "-n", "3", "--steps", "500", "--arm", "nonortho75", "--samples", logf, "--sensor-tolerance", tol,
                  "-o", str(out)])
        err = capsys.readouterr().err
        assert e.value.code == 2 and msg in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists()


def test_a_streamed_log_is_learned_as_the_same_rows_in_memory(ws, log):
    """train_from_log_stream on chunks of the rows in train_from_log's own (shuffled) order, with its format: the
    same table bytes and the same counts, rows numbered over the whole log; a chunk of skipped rows only is fine;
    the rows beyond cfg.steps are the rest phase of train_from_log."""
    x, q = log[0].copy(), log[1].copy()
    x[10] = ws.origin - 7e-6
    x[4000:4010] = ws.origin + ws.edge + 0.02      # 2 cm out: skipped (one chunk below holds only these)
    x[5000] = ws.origin - 1.0
    cfg = config_from_options((3, 3, 3), 5000, mode="int", seed=3)
    rest = 1500
    ref = train_from_log(ws, cfg, x, q, rest=rest)
    xu, keep, _ = admit_to_cube(x, ws.origin, ws.edge)
    fmt = log_format(ws.origin, ws.edge, xu, q[keep], cfg.r_w, cfg.r_theta, cfg.r_A)
    order = np.flatnonzero(keep)[np.concatenate(list(epoch_indices(int(keep.sum()), cfg.steps + rest, cfg.seed, 10 ** 6)))]
    full = np.concatenate([order[:4000], np.arange(4000, 4010), [5000], order[4000:]])   # skipped rows in their own chunk
    x2, q2 = x[full], q[full]
    bounds = [0, 1000, 4000, 4011, 4500, len(full)]
    res = train_from_log_stream(ws, cfg, ((x2[a:b], q2[a:b]) for a, b in zip(bounds[:-1], bounds[1:])), fmt)
    for name in ("w", "theta", "A"):
        assert np.array_equal(getattr(res.table, name), getattr(ref.table, name)), name
    a, b = res.admission, ref.admission
    assert (a.inside, a.clamped, a.skipped) == (len(full) - 12, 1, 11) and (b.inside, b.skipped) == (len(x) - 12, 11) and a.farthest_m == b.farthest_m
    assert a.first_skipped == 4001 and res.table.meta["log"]["order"] == "log order, once"
    assert res.table.meta["log"]["rows"] == len(full) and res.table.meta["steps_done"] == cfg.steps + rest
    assert res.table.meta["log"]["rest_steps"] == ref.table.meta["log"]["rest_steps"] == rest


def test_the_rest_phase_holds_w_and_learns_a_noisy_log_as_well_as_the_robot(ws):
    """After the schedules' steps, w stays (integer rate code 0) while Theta and A go on learning; on a noisy log
    (1 mm) the default rest brings the mean within 1.05x of robot-in-the-loop learning with as many steps as rows,
    where the schedules alone (rest=0, the former rule) give 1.19x (0.723 against 0.609 mm, float)."""
    x, q = simulate_log(ws, 3000, 1e-4, seed=2)
    cfg = config_from_options((3, 3, 3), 3000, mode="int", seed=1)
    a = train_from_log(ws, cfg, x, q, rest=0).table
    b = train_from_log(ws, cfg, x, q).table
    assert np.array_equal(a.w, b.w) and not np.array_equal(a.theta, b.theta)
    assert b.meta["log"]["rest_steps"] == log_rest_steps(3) == 500 * 27 and b.meta["steps_done"] == 3000 + 500 * 27
    with pytest.raises(ValueError, match="rest"):
        train_from_log(ws, cfg, x, q, rest=-1)
    n = 6
    rows = 500 * n ** 3
    x, q = simulate_log(ws, rows, 1e-3, seed=1)
    ts = protocol_points(ws, (n, n, n), 2000, 12345)
    lg = train_from_log(ws, config_from_options((n, n, n), log_learning_steps(rows, n), mode="float", seed=0), x, q)
    rl = train(ws, config_from_options((n, n, n), rows, mode="float", seed=0))
    e_log = summarise(*errors_fixed(lg.table, ts))["e_mean_mm"]
    e_loop = summarise(*errors_fixed(rl.table, ts))["e_mean_mm"]
    assert e_log <= 1.05 * e_loop, (e_log, e_loop)


def test_a_streamed_log_refuses_joint_values_outside_the_format(ws, log):
    x, q = log
    fmt = log_format(ws.origin, ws.edge, x, q, 16, 16, 16)
    q2 = q.copy()
    q2[1500, 1] = fmt.joints[1].value_max + 0.1    # beyond the joint range: would saturate in the encoder
    cfg = config_from_options((3, 3, 3), 2000, mode="float", seed=0)
    with pytest.raises(PointsError, match="data row 1501: joint values"):
        train_from_log_stream(ws, cfg, ((x[a:a + 1000], q2[a:a + 1000]) for a in range(0, 2000, 1000)), fmt)
    with pytest.raises(PointsError, match="no logged position lies in the cube"):
        train_from_log_stream(ws, cfg, [(x[:5] + 1.0, q[:5])], fmt)


def test_epochs_use_every_row_evenly():
    seen = np.concatenate(list(epoch_indices(7, 30, seed=3, chunk=4)))
    assert len(seen) == 30 and all(len(c) <= 4 for c in epoch_indices(7, 30, seed=3, chunk=4))
    counts = np.bincount(seen, minlength=7)
    assert counts.min() >= 4 and counts.max() <= 5
    for e in range(4):                             # each full epoch is a permutation of the rows
        assert sorted(seen[7 * e:7 * e + 7].tolist()) == list(range(7))
    assert np.array_equal(seen, np.concatenate(list(epoch_indices(7, 30, seed=3, chunk=5))))
    assert log_learning_steps(100, (4, 4, 4)) == 500 * 64 and log_learning_steps(10 ** 6, 4) == 10 ** 6


def test_a_short_log_is_learned_as_well_as_the_same_robot_moves(ws):
    """50 rows per neuron: the log, presented in epochs for log_learning_steps, within 1.2x of robot-in-the-loop
    learning with as many steps as rows, and within 1.5x of robot learning's default run (500 moves per neuron:
    1.74 against 1.34 mm here).  One step per row (the former run length) gave 13.9 mm: 10x the default run's
    -- the robot learner with as few steps is as undertrained (50.6 mm), so only the second bound catches it."""
    n = 4
    rows = 50 * n ** 3
    x, q = simulate_log(ws, rows, 1e-4, seed=6)
    ts = protocol_points(ws, (n, n, n), 2000, 12345)
    steps = log_learning_steps(rows, n)
    lg = train_from_log(ws, config_from_options((n, n, n), steps, mode="float", seed=0), x, q)
    rl = train(ws, config_from_options((n, n, n), rows, mode="float", seed=0))
    full = train(ws, config_from_options((n, n, n), None, mode="float", seed=0))
    assert full.table.meta["steps_done"] == steps == 10 * rows
    e_log = summarise(*errors_fixed(lg.table, ts))["e_mean_mm"]
    e_loop = summarise(*errors_fixed(rl.table, ts))["e_mean_mm"]
    e_full = summarise(*errors_fixed(full.table, ts))["e_mean_mm"]
    assert e_log <= 1.2 * e_loop and e_log <= 1.5 * e_full, (e_log, e_loop, e_full)


def test_log_learning_int_is_deterministic(ws, log):
    x, q = log
    cfg = config_from_options((3, 3, 3), 3000, mode="int", seed=4)
    a = train_from_log(ws, cfg, x, q).table
    b = train_from_log(ws, cfg, x, q).table
    assert np.array_equal(a.theta, b.theta) and np.array_equal(a.A, b.A)


# -- relearning ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def nominal():
    ws = Workspace()
    return ws, with_headroom(build_table(ws, 6, 16, 16, 16), math.radians(10))


@pytest.mark.parametrize("mode", ["float", "int"])
@pytest.mark.parametrize("change", ["offset", "link"])
def test_relearning_improves_over_unadapted(nominal, mode, change):
    ws, tb = nominal
    arm = builtin("puma560")
    worn = arm.with_offset(2, math.radians(3)) if change == "offset" else arm.with_link_scale(2, 1.01)
    pts = ws.origin + ws.edge * np.random.default_rng(3).random((3000, 3))
    c0, _ = arm_errors(tb, arm, pts)
    cu, _ = arm_errors(tb, worn, pts)
    out = relearn(tb, worn, 20, mode=mode)
    cr, _ = arm_errors(out, worn, pts)
    assert cu.mean() > 3 * c0.mean()
    assert cr.mean() < 0.5 * cu.mean() and cr.mean() < 1.3 * c0.mean(), (c0.mean(), cu.mean(), cr.mean())
    assert np.array_equal(out.w, tb.w)   # w frozen
    assert out.workspace.arm == worn and out.fmt == tb.fmt


def test_headroom_keeps_values_and_start_checks(nominal):
    ws, tb = nominal
    base = build_table(ws, 6, 16, 16, 16)
    pts = ws.origin + ws.edge * np.random.default_rng(4).random((500, 3))
    a, _ = arm_errors(base, builtin("puma560"), pts)
    b, _ = arm_errors(tb, builtin("puma560"), pts)
    assert abs(a.mean() - b.mean()) < 0.05 * a.mean()
    with pytest.raises(ValueError, match="lattice"):
        Learner(ws, relearn_config((5, 5, 5), ws.edge, 2), start=tb)


# -- bit for bit against the pure-Python reference ------------------------------------------------

def _small_cfg(**kw):
    from fixedpoint_som.learning import LearnConfig, Neighbourhood, Schedule
    T = 150
    base = dict(shape=(2, 3, 2), steps=T, r_w=10, r_theta=10, r_A=10, mode="int", seed=5,
                gamma_w=Schedule("exponential", 0.6, 0.05, steps=T),
                nb_w=Neighbourhood("gaussian", Schedule("exponential", 2.0, 0.4, steps=T)),
                gamma_o=Schedule("harmonic", 0.7, tau=40.0),
                nb_o=Neighbourhood("gaussian", Schedule("exponential", 1.5, 0.3, steps=T)))
    base.update(kw)
    return LearnConfig(**base)


def _reference(lr, samples, **kw):
    import naive.learning as NV
    f, v = lr.fmt, lr.view
    w, th, A = lr.w.tolist(), lr.th.tolist(), lr.A.tolist()
    NV.learn_int(samples, int(lr.cfg.seed), w, th, A, lr.cfg.shape, lr.sched, lr.nb_w, lr.nb_o,
                 [p.offset for p in f.positions], f.positions[0].scale, f.r_w, list(f.gain_shift),
                 [j.code_max for j in f.joints], -(1 << (f.r_A - 1)), (1 << (f.r_A - 1)) - 1,
                 [j.offset for j in f.joints], [j.scale for j in f.joints], v.geom, 1, lr.cfg.rounding,
                 int(lr.guard), lr.cfg.guard_rel, t0=lr.t, corr=int(v.corr),
                 guard_max=None if math.isinf(lr.cfg.guard_max) else int(v.guard_max), **kw)
    return np.array(w), np.array(th), np.array(A)


@pytest.mark.parametrize("rounding", ["nearest", "floor", "stochastic"])
def test_log_rule_integer_kernel_matches_reference(rounding):
    ws = Workspace()
    rng = np.random.default_rng(8)
    x = ws.origin + ws.edge * rng.random((150, 3))
    q = ws.ik(x) + 0.01 * rng.standard_normal((150, 3))
    lr = Learner(ws, _small_cfg(rounding=rounding))
    rows = np.concatenate([x, q], axis=1)
    rw, rth, rA = _reference(lr, rows.tolist(), log_l2=int(lr.view.lscale2))
    lr.run_log(x, q)
    assert np.array_equal(lr.w, rw) and np.array_equal(lr.th, rth) and np.array_equal(lr.A, rA)


@pytest.mark.parametrize("rounding", ["nearest", "stochastic"])
def test_relearning_integer_kernel_matches_reference(rounding):
    ws = Workspace()
    tb = with_headroom(build_table(ws, (2, 3, 2), 10, 10, 10), math.radians(10))
    worn = builtin("puma560").with_offset(2, math.radians(3))
    cfg = _small_cfg(rounding=rounding, target="correction", guard_max=0.05, guard_abs=5e-4)
    lr = Learner(ws, cfg, start=tb, arm=worn)
    x = ws.origin + ws.edge * np.random.default_rng(9).random((150, 3))
    rw, rth, rA = _reference(lr, x.tolist())
    lr.run_samples(x)
    assert np.array_equal(lr.th, rth) and np.array_equal(lr.A, rA) and np.array_equal(lr.w, rw)


def test_cli_log_without_arm_and_heldout_evaluate(tmp_path):
    ws = Workspace()                                   # the default cube; joints in rad, no --arm
    x, q = simulate_log(ws, 3000, 0.0, seed=3)
    logf = _write(tmp_path, log_text(x, q), "puma.csv")
    held = _write(tmp_path, log_text(*simulate_log(ws, 300, 0.0, seed=4)), "held.csv")
    out = tmp_path / "p.npz"
    r = run(["train", "-n", "3", "--steps", "3000", "--mode", "float", "--samples", logf, "-o", str(out)])
    assert r.exit_code == 0, r.output
    tb = load_table(out)
    assert tb.meta["log"]["rows"] == 3000 and tb.meta["log"]["arm"] is None and tb.meta["source"] == "learned"
    r = run(["evaluate", str(out), "--samples", held, "--format", "json"])
    assert r.exit_code == 0, r.output
    row = __import__("json").loads(r.stdout)["rows"][0]
    assert row["rows"] == 300 and 0 < row["cart_lin_mean_mm"] < 50 and row["singular_A"] == 0


def test_log_learned_table_without_arm_carries_no_arm(tmp_path, capsys):
    """A log learned without --arm is not checked against any arm's cube (here the KR 5's, which the PUMA
    cannot reach), the file records no arm, and a command that needs one says so in one line."""
    kr5 = Workspace.for_arm(builtin("kr5"))
    x, q = simulate_log(kr5, 2000, 0.0, seed=3)
    logf = _write(tmp_path, log_text(x, q), "kr5.csv")
    out = tmp_path / "k.npz"
    cube = ["--centre", ",".join(map(str, kr5.centre)), "--edge", str(kr5.edge)]
    r = run(["train", "-n", "3", "--steps", "2000", "--mode", "float", "--samples", logf, *cube, "-o", str(out)])
    assert r.exit_code == 0, r.output
    tb = load_table(out)
    assert tb.workspace.arm is None and tb.workspace.centre == kr5.centre and tb.workspace.checks() == []
    r = run(["evaluate", str(out), "--samples", logf])
    assert r.exit_code == 0, r.output
    for args in (["evaluate", str(out)], ["export-c", str(out), "-o", str(tmp_path / "c")],
                 ["relearn", str(out), "--joint-offset", "2:1deg", "-o", str(tmp_path / "r.npz")]):
        with pytest.raises(SystemExit) as ex:
            main(args)
        err = capsys.readouterr().err
        assert ex.value.code == 2 and "arm" in err and len(err.strip().splitlines()) == 1, err
    r = run(["export-c", str(out), "--no-accuracy", "-o", str(tmp_path / "c2")])
    assert r.exit_code == 0, r.output
    with pytest.raises(SystemExit) as ex:          # the arm's options are refused without --arm
        main(["train", "-n", "3", "--steps", "10", "--samples", logf, *cube, "--posture", "0,0,0", "-o",
              str(tmp_path / "p.npz")])
    assert ex.value.code == 2 and "--posture is not used" in capsys.readouterr().err
