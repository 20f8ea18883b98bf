"""The controller's one text in two arithmetics: Python ints (checked) and numba int64/uint64 agree.

The primitives a C type would wrap are compared over the edges of every range
the plan (``firmware_model.ranges``) allows, up to the 64-bit limits; the whole
controller on the widest tables the plan accepts (64-bit rows with |acc| near
2**60, uint64 squared distances above 2**63).
"""
import numpy as np
import pytest
from numba import njit

from firmware_model import controller as C
from firmware_model.controller import Controller
from firmware_model.errors import ParameterError, RangeError
from firmware_model.vectors import input_vectors

from naive.firmware_tables import assert_reference_fast_core_agree, scattered, wild


@njit
def _biased_shift(acc, h, s, bits):
    return C.biased_shift_fast(acc, h, s, bits)


@njit
def _sum_squares(e0, e1, e2, bits):
    return C.sum_squares_fast(e0, e1, e2, bits)


@njit
def _chk(v):
    return C.chk_fast(v, 32, True, "v")


def _bias(acc_bound, s):
    """h = 2**(s-1) + B as firmware_model.ranges.analyse chooses it."""
    half = 1 << (s - 1)
    return half + max(0, -(-(acc_bound - half) // (1 << s)) * (1 << s))


@pytest.mark.parametrize("acc_bound_bits", [10, 31, 40, 55, 61, 62])
@pytest.mark.parametrize("s", [1, 2, 7, 22, 40, 61])
def test_biased_shift_python_equals_numba(acc_bound_bits, s):
    rng = np.random.default_rng(acc_bound_bits * 100 + s)
    for A in ((1 << acc_bound_bits) - 1, (1 << (acc_bound_bits - 1)) + 12345):
        h = _bias(A, s)
        bits = 32 if h + A <= (1 << 32) - 1 and A < (1 << 31) else 64
        if h + A > (1 << 64) - 1:
            continue                                  # the plan refuses this row
        accs = [-A, -A + 1, -1, 0, 1, A - 1, A] + [int(v) for v in rng.integers(-A, A, size=50, endpoint=True)]
        for acc in accs:
            want = C.biased_shift(acc, h, s, bits)
            assert want - (h - (1 << (s - 1)) >> s) == (acc + (1 << (s - 1))) >> s    # round half up
            assert int(_biased_shift(np.int64(acc), np.uint64(h), np.int64(s), np.int64(bits))) == want


def test_sum_squares_python_equals_numba():
    X = (1 << 31) - 1
    vals = [0, 1, -1, X, -X, X - 1, 1 << 30, -(1 << 30)]
    for e0 in vals:
        for e1 in vals:
            for e2 in vals:
                want = C.sum_squares(e0, e1, e2, 64)
                assert int(_sum_squares(np.int64(e0), np.int64(e1), np.int64(e2), np.int64(64))) == want
    assert C.sum_squares(X, X, X, 64) > (1 << 63)          # the uint64 range is used


def test_chk_checks_only_in_python():
    assert C.chk(5, 32, True, "v") == 5
    with pytest.raises(AssertionError, match="overflows int32_t"):
        C.chk(1 << 31, 32, True, "v")
    with pytest.raises(AssertionError, match="overflows uint32_t"):
        C.chk(-1, 32, False, "v")
    assert _chk(np.int64(1 << 40)) == 1 << 40              # compiled out


@pytest.mark.parametrize("tb,search", [(wild(31, 31, 31), "grid"), (wild(31, 20, 31), "exact"),
                                       (wild(28, 31, 30), "grid"), (scattered(31, 31, 8), "exact")])
def test_widest_tables_reference_fast_and_core(tb, search):
    ctl = Controller(tb, "bitpacked", 32, search)
    assert all(r.bits == 64 for r in ctl.plan.rows)
    x = input_vectors(tb, total=0, seed=7, max_grid=300)
    x = x[np.random.default_rng(7).choice(len(x), 120 if search == "grid" else 30, replace=False)]
    if search == "exact" and not tb.grid:
        x = np.concatenate([x, tb.w[:5].astype(np.int64), [[0, 0, 0], [2 ** 31 - 1] * 3]])
    assert_reference_fast_core_agree(ctl, x)


def test_errors_name_the_parameter():
    with pytest.raises(RangeError, match="product lattice") as e:
        Controller(scattered(), "native", 32, "grid")
    assert e.value.parameter == "search"
    with pytest.raises(ParameterError, match="does not fit") as e:
        Controller(wild(13, 11, 17), "words", 8, "grid")
    assert e.value.parameter == "word_bits"
    from firmware_model.codegen import check_name
    with pytest.raises(ParameterError, match="C identifier") as e:
        check_name("9x")
    assert e.value.parameter == "name"
