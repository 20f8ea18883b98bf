"""The neural-chip memory table (firmware_model/chip.py): cycles, capacity, bit-exactness, chip distances."""
import functools
import json

import numpy as np
import pytest

import naive.chip as NC
import naive.firmware_tables as T
from firmware_model.chip import CM1K, IDEAL, NM500, ChipTable, PRESETS, evaluate_chip, preset
from firmware_model.errors import ParameterError
from fixedpoint_som.lookup import lookup_codes, winner_codes
from naive.cli import run


def _queries(tb, M=3000, seed=0):
    top = (1 << tb.fmt.r_w) - 1
    rng = np.random.default_rng(seed)
    q = rng.integers(-3, top + 4, size=(M, 3))
    q[:50] = tb.w[rng.integers(0, tb.N, 50)]          # exactly on prototypes: many equal distances
    q[50] = (0, 0, 0)
    q[51] = (top, top, top)
    return q


# -- the cycle model against the datasheets ---------------------------------------------------------

def test_nm500_cycle_model_is_the_datasheet_formula():
    """NM500 manual section 9.2: best match L+3+37, top-K L+3+37K, learn L+3+18, for L = 3 ... 256."""
    for L in range(3, 257):
        assert NM500.best_match_cycles(L) == L + 3 + 37
        assert NM500.best_match_cycles(L, N=64000) == L + 3 + 37          # independent of the neurons
        for K in (1, 2, 3, 10):
            assert NM500.top_k_cycles(L, K) == L + 3 + 37 * K
        assert NM500.learn_vector_cycles(L) == L + 3 + 18
        assert CM1K.best_match_cycles(L) == L + 3 + 37
    # the datasheet's microseconds at L = 256: learn 7.9 us at 35 MHz, status (L+3+1) 7.4 us, from the formula;
    # its best-match column (8.3 / 16.2 us at 35 / 18 MHz) is 2 % below the formula's 8.46 / 16.44 us and its
    # top-3 column (9.1 us) 14 % below 10.57 us: the model keeps the cycle formula (docs/chip.md)
    assert round(NM500.learn_vector_cycles(256) / 35e6 * 1e6, 1) == 7.9
    assert round((NM500.broadcast_cycles(256) + 1) / 35e6 * 1e6, 1) == 7.4
    assert NM500.best_match_cycles(256) / 35e6 * 1e6 == pytest.approx(8.3, rel=0.025)
    assert NM500.best_match_cycles(256) / 18e6 * 1e6 == pytest.approx(16.2, rel=0.025)
    with pytest.raises(ParameterError):
        NM500.best_match_cycles(257)


def test_capacity_and_clock():
    assert (NM500.chips(576), NM500.chips(577), NM500.chips(64000)) == (1, 2, 112)
    assert (CM1K.chips(1024), CM1K.chips(64000)) == (1, 63)
    assert IDEAL.chips(10 ** 9) == 1
    assert NM500.clock(576) == 35e6 and NM500.clock(577) == 18e6
    assert [IDEAL.winner_cycles(N) for N in (2, 1000, 1024, 1025, 64000)] == [1, 10, 10, 11, 16]
    assert set(PRESETS) == {"nm500", "cm1k", "ideal"}
    with pytest.raises(ParameterError):
        preset("nm9000")


def test_lookup_cycles_sum_the_phases():
    tb = T.converged()
    ch = ChipTable(tb, "nm500", "l1")
    c = ch.cycles()
    assert c["cycles_per_lookup"] == sum(c["phases"].values())
    assert c["best_match_cycles"] == 3 + 3 + 37
    assert c["phases"]["readout"] == 1 + ch.payload_components
    assert c["us_per_lookup"] == pytest.approx(c["cycles_per_lookup"] / NM500.clock(tb.N) * 1e6)
    # the Kohonen step walks the chain in save-and-restore mode: it grows with N, the lookup does not
    big = NM500.kohonen_step_cycles(3, 64000)
    assert big > NM500.kohonen_step_cycles(3, 1000) > NM500.lookup_cycles(3, 1000, 23)
    assert NM500.lookup_cycles(3, 64000, 23) == NM500.lookup_cycles(3, 1000, 23)


# -- per-unit memory = (5.1) / N, checked against the image ----------------------------------------

@pytest.mark.parametrize("widths", [(13, 11, 17), (8, 8, 8), (16, 16, 16), (12, 12, 12)])
def test_unit_memory_is_the_bitpacked_image(widths):
    tb = T.converged(*widths)
    ch = ChipTable(tb, "nm500", "l1")
    rw, rth, ra = widths
    assert ch.field_bits == 3 * rw + 3 * rth + 9 * ra == tb.storage_bits // tb.N
    assert ch.payload.shape == (tb.N, -(-ch.field_bits // 8))
    assert ch.components_used == 3 + ch.payload_components <= 256
    assert ch.width == min(rw, 8)
    ch.check_image()
    bad = ChipTable(tb, "nm500", "l1")
    bad.payload = bad.payload.copy()
    bad.payload[tb.N // 2, 1] ^= 4
    with pytest.raises(AssertionError):
        bad.check_image()


def test_refusals():
    tb = T.converged()
    with pytest.raises(ParameterError, match="L1 or L-sup"):
        ChipTable(tb, "nm500", "l2")
    with pytest.raises(ParameterError):
        ChipTable(tb, "ideal", "l3")
    with pytest.raises(ParameterError, match="30 bits"):
        ChipTable(T.converged(31, 12, 12), "ideal", "l2")
    with pytest.raises(ValueError):
        ChipTable(tb, "ideal").lookup_codes(np.zeros((2, 2), dtype=np.int64))


# -- bit-exact: squared Euclidean at full width = the integer lookup ----------------------------------

@functools.lru_cache(maxsize=None)
def _learned():
    from fixedpoint_som.learning import LearnConfig, train
    from fixedpoint_som.robot import Workspace
    cfg = LearnConfig(shape=(5, 5, 4), steps=4000, mode="int", r_w=12, r_theta=12, r_A=12, seed=5)
    return train(Workspace(), cfg).table


@pytest.mark.parametrize("kind", ["converged", "wild", "scattered", "learned"])
def test_l2_full_width_equals_integer_lookup(kind):
    tb = {"converged": T.converged, "wild": T.wild, "scattered": T.scattered, "learned": _learned}[kind]()
    assert tb.grid == (kind in ("converged", "wild"))
    ch = ChipTable(tb, "ideal", "l2")
    q = _queries(tb)
    out, st = ch.lookup_codes(q)
    ref_out, ref_st = lookup_codes(tb, q)
    assert np.array_equal(out, ref_out) and np.array_equal(st, ref_st)
    assert np.array_equal(ch.winners(q), winner_codes(tb, q))
    if kind == "wild":
        assert (st & 2).any() and (st & 1).any()         # saturation and clamping both exercised
    win, out2, st2 = ch.emulate(q[:200])                 # the five phases literally, one query at a time
    assert np.array_equal(out2, out[:200]) and np.array_equal(st2, st[:200])


def test_l2_matches_fpsom_lookup_raw(tmp_path, capsys):
    from fixedpoint_som.table import save_table
    for name, tb in (("conv", T.converged()), ("learned", _learned())):
        path = tmp_path / f"{name}.npz"
        save_table(tb, str(path))
        q = _queries(tb, 300, seed=7)
        pts = tmp_path / "q.csv"
        pts.write_text("\n".join(",".join(str(int(v)) for v in r) for r in q) + "\n")
        code, out, err = run(["lookup", str(path), str(pts), "--raw", "--format", "json"], capsys)
        assert code == 0, err
        rows = json.loads(out)["rows"]
        ref = np.array([[r["theta1_code"], r["theta2_code"], r["theta3_code"], r["status"]] for r in rows])
        o, s = ChipTable(tb, "ideal", "l2").lookup_codes(q)
        assert np.array_equal(np.column_stack([o, s]), ref)


# -- L1 and L-sup (and capped components): the exact nearest by that distance ----------------------------

@pytest.mark.parametrize("chip,distance", [("nm500", "l1"), ("nm500", "linf"), ("cm1k", "linf"),
                                           ("ideal", "l1"), ("ideal", "linf"), ("ideal", "l2")])
@pytest.mark.parametrize("kind", ["converged", "scattered"])
def test_winner_is_brute_force_nearest(chip, distance, kind):
    tb = T.converged() if kind == "converged" else T.scattered()
    ch = ChipTable(tb, chip, distance)
    q = _queries(tb, 400, seed=3)
    win = ch.winners(q)
    ref = [NC.chip_winner(tb, row, distance, ch.width) for row in q]
    assert win.tolist() == ref
    w2, _, _ = ch.emulate(q[:100])
    assert w2.tolist() == ref[:100]


def test_capped_distance_ties_go_to_the_lowest_unit():
    tb = T.scattered()                                   # w[1] == w[0]: a duplicate prototype
    for d in ("l1", "linf"):
        ch = ChipTable(tb, "nm500", d)
        assert ch.winners(tb.w[[1, 0]]).tolist() == [0, 0]


def test_chip_errors_under_the_protocol(fixed_table):
    """ideal + l2 is the table: exactly evaluate's numbers (samples, exact code errors, ascent); other
    chips: their samples and the exact code errors of their own answers at the worst codes."""
    from fixedpoint_som.measure import errors_fixed, evaluate, summarise, test_points
    tb = fixed_table(6, 14, 14, 14)
    ts = test_points(tb.workspace, tb.shape, 3000, 0)
    ideal = evaluate_chip(ChipTable(tb, "ideal", "l2"), ts)
    ev = evaluate(tb, ts)
    assert {k: v for k, v in ideal.items() if k != "chip_protocol"} == ev      # exactly, every statistic
    assert ideal["e_max_mm"] > summarise(*errors_fixed(tb, ts))["e_max_mm"]    # more than the samples found
    l1 = evaluate_chip(ChipTable(tb, "nm500", "l1"), ts)
    linf = evaluate_chip(ChipTable(tb, "nm500", "linf"), ts)
    assert l1["e_mean_mm"] > ideal["e_mean_mm"] and linf["e_mean_mm"] > ideal["e_mean_mm"]
    for st, d in ((l1, "l1"), (linf, "linf")):   # the code errors are the chip's own answers' (C.1), >= samples
        ch = ChipTable(tb, "nm500", d)
        assert st["e_max_mm"] >= summarise(*_chip_samples(ch, ts))["e_max_mm"]
        assert ch.bound_reason() is not None and "picks other winners" in ch.bound_reason()
    assert ChipTable(tb, "ideal", "l2").bound_reason() is None


def _chip_samples(ch, ts):
    from fixedpoint_som.lookup import decode_joints, encode_positions
    tb = ch.table
    xq, _ = encode_positions(tb, ts.points)
    th = decode_joints(tb, ch.lookup_codes(xq)[0])
    return np.linalg.norm(tb.workspace.arm.fk(th) - ts.points, axis=1), np.abs(th - ts.theta).max(axis=1)


def test_chip_command_ideal_l2_is_evaluate(capsys, saved_table):
    path = str(saved_table(5, 12, 12, 12))
    code, out, err = run(["chip", path, "--preset", "ideal", "--distance", "l2", "--random", "500", "--no-count",
                          "--format", "json"], capsys)
    assert code == 0, err
    (row,) = json.loads(out)["rows"]
    code, out, err = run(["evaluate", path, "--random", "500", "--format", "json"], capsys)
    assert code == 0, err
    (ev,) = json.loads(out)["rows"]
    assert row["e_max_mm"] == ev["e_max_mm"] and row["e_mean_mm"] == ev["e_mean_mm"]
    assert row["e_bound_mm"] >= row["e_max_mm"]
    code, out, err = run(["chip", path, "--preset", "nm500", "--random", "500", "--no-count", "--format", "json"], capsys)
    (row,) = json.loads(out)["rows"]
    assert row["e_bound_mm"] is None and "picks other winners" in row["e_bound_note"]


# -- the command -----------------------------------------------------------------------------------

def test_chip_command(tmp_path, capsys, saved_table):
    path = str(saved_table(5, 12, 12, 12))
    code, out, err = run(["chip", path, "--preset", "nm500", "--random", "500", "--no-count", "--format", "json"],
                         capsys)
    assert code == 0, err
    (row,) = json.loads(out)["rows"]
    for k in ("chips", "components", "cycles_per_lookup", "us_per_lookup", "cycles_per_learning_step",
              "e_max_mm", "e_mean_mm", "target_instructions"):
        assert k in row
    assert row["chips"] == 1 and row["components"] == 3 and row["distance"] == "l1"
    assert row["cycles_per_lookup"] == sum(row[k] for k in ("cycles_broadcast", "cycles_distance", "cycles_winner",
                                                             "cycles_readout", "cycles_linear_4_1"))
    code, out, err = run(["chip", path, "--preset", "nm500", "--distance", "l2", "--no-count"], capsys)
    assert code == 2 and "L1 or L-sup" in err and out == ""
    code, out, err = run(["chip", path, "--preset", "cm1k", "--random", "200", "--no-count", "--format", "csv"],
                         capsys)
    assert code == 0 and [ln for ln in out.splitlines() if not ln.startswith("#")][0].startswith("preset,")
    code, out, err = run(["chip", str(tmp_path / "missing.npz")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.toolchain
@pytest.mark.slow
def test_target_count_of_the_same_table():
    from firmware_model.chip import instructions
    from firmware_model.toolchain import ToolMissing, need
    try:
        need("arm-none-eabi-gcc")
        need("qemu-system-arm")
    except ToolMissing as exc:
        pytest.skip(str(exc))
    grid = instructions(T.converged(), count=4)
    exact = instructions(T.scattered(), count=2)
    assert grid["target_search"] == "grid" and exact["target_search"] == "exact"
    assert grid["target"] == exact["target"] == "cortex-m3"
    assert 0 < grid["target_instructions"] < exact["target_instructions"]


@pytest.mark.parametrize("distance", ["l1", "linf"])
def test_32_bit_components(distance):
    """Full-width 32-bit codes (ideal chip): the ring search's bounds and distances stay exact in int64."""
    tb = T.converged(32, 12, 12)
    ch = ChipTable(tb, "ideal", distance)
    q = np.random.default_rng(1).integers(-3, 2 ** 32 + 3, size=(300, 3))
    assert ch.winners(q).tolist() == [NC.chip_winner(tb, r, distance, 32) for r in q]
    if distance == "l1":   # on a product lattice the L1-nearest is the per-axis nearest: the lookup's winner
        assert np.array_equal(ch.lookup_codes(q)[0], lookup_codes(tb, q)[0])
