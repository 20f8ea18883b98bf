"""The emulated controller is bit-identical to the core lookup kernel on every input."""
import numpy as np
import pytest

from firmware_model.controller import Controller
from firmware_model.vectors import axis_specials, input_vectors
from fixedpoint_som.lookup import lookup_codes

from naive.firmware_tables import assert_reference_fast_core_agree, converged, scattered, wild

CASES = [  # (table factory args, layouts)
    ("converged", (13, 11, 17)), ("converged", (16, 16, 16)), ("converged", (10, 12, 4)),
    ("converged", (10, 13, 4)), ("converged", (9, 12, 5)), ("converged", (8, 24, 4)),
    ("wild", (13, 11, 17)), ("wild", (20, 20, 24)), ("wild", (31, 31, 8)), ("wild", (10, 11, 4)),
]
LAYOUTS = [("bitpacked", 8), ("bitpacked", 32), ("words", 32), ("native", 32)]


def _table(kind, widths):
    return {"converged": converged, "wild": wild}[kind](*widths)


def test_cases_cover_every_shift_sign_and_both_widths():
    shifts = {s for k, w in CASES for s in _table(k, w).fmt.gain_shift}
    assert any(s > 0 for s in shifts) and 0 in shifts and any(s < 0 for s in shifts)
    bits = {r.bits for k, w in CASES for r in Controller(_table(k, w), "native").plan.rows}
    assert bits == {32, 64}


@pytest.mark.parametrize("kind,widths", CASES)
@pytest.mark.parametrize("layout,W", LAYOUTS)
def test_grid_matches_core(kind, widths, layout, W):
    tb = _table(kind, widths)
    ctl = Controller(tb, layout, W, "grid")
    x = input_vectors(tb, total=20_000, seed=3)
    got, st = ctl.lookup(x)
    want, wst = lookup_codes(tb, x, "grid")
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)
    assert (wst & 1).any() and (wst == 0).any()


@pytest.mark.parametrize("kind,widths", CASES[:7:3] + [("wild", (20, 20, 24))])
@pytest.mark.parametrize("layout,W", [("bitpacked", 16), ("native", 32)])
def test_exact_matches_core(kind, widths, layout, W):
    tb = _table(kind, widths)
    ctl = Controller(tb, layout, W, "exact")
    x = input_vectors(tb, total=5_000, seed=4, max_grid=2_000)
    got, st = ctl.lookup(x)
    want, wst = lookup_codes(tb, x, "brute")
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)


def test_scattered_prototypes_exact_search():
    tb = scattered()
    assert not tb.grid
    with pytest.raises(ValueError, match="product lattice"):
        Controller(tb, "native", 32, "grid")
    ctl = Controller(tb, "bitpacked", 32, "exact")
    x = input_vectors(tb, total=20_000, seed=5)
    x = np.concatenate([x, tb.w.astype(np.int64)])          # on the prototypes (incl. the duplicate)
    got, st = ctl.lookup(x)
    want, wst = lookup_codes(tb, x, "brute")
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)


@pytest.mark.parametrize("kind,widths", [("wild", (13, 11, 17)), ("wild", (20, 20, 24)), ("converged", (8, 24, 4)),
                                         ("converged", (10, 12, 4))])
@pytest.mark.parametrize("search", ["grid", "exact"])
def test_reference_matches_numba_and_core(kind, widths, search):
    """The slow pure-Python text of the C (with every intermediate range-checked) agrees too."""
    tb = _table(kind, widths)
    x = input_vectors(tb, total=0, seed=6, max_grid=150)
    x = x[np.random.default_rng(6).choice(len(x), 150 if search == "grid" else 25, replace=False)]
    x = np.concatenate([x[:-3], [[-(2 ** 31)] * 3, [2 ** 31 - 1] * 3, [0, -1, 2 ** 31 - 1]]])
    for layout, W in (("bitpacked", 8), ("words", 32), ("native", 32)):
        ctl = Controller(tb, layout, W, search)
        assert_reference_fast_core_agree(ctl, x)


def test_vectors_hit_every_boundary():
    tb = converged(13, 11, 17)
    for a in range(3):
        W = tb.axes[a].astype(np.int64)
        sp = set(axis_specials(tb, a))
        for lo, hi in zip(W[:-1], W[1:]):
            m = (lo + hi) // 2
            assert {int(lo), int(hi), int(m), int(m) + 1} <= sp


def test_inputs_validated():
    ctl = Controller(converged(), "native")
    with pytest.raises(ValueError, match="int32"):
        ctl.lookup(np.array([[2 ** 31, 0, 0]]))
    with pytest.raises(ValueError, match="integers"):
        ctl.lookup(np.array([[0.5, 0, 0]]))
