"""Fixed-point formats against an exact fractions.Fraction reference, exhaustively for small formats."""
from fractions import Fraction
import math

import numpy as np
import pytest

from fixedpoint_som.formats import (FixedFormat, Overflow, Rounding, dequantise, quantise,
                                       shift_round, smallest_dtype)

from naive.formats import ref_overflow, ref_quantise, ref_round  # noqa: F401

DET_MODES = [Rounding.FLOOR, Rounding.NEAREST, Rounding.CONVERGENT, Rounding.TOWARD_ZERO]


@pytest.mark.parametrize("bits", [2, 3, 4, 5])
@pytest.mark.parametrize("signed", [False, True])
@pytest.mark.parametrize("omode", [Overflow.SATURATE, Overflow.WRAP])
def test_quantise_exhaustive_against_fraction(bits, signed, omode):
    fmt = FixedFormat(bits=bits, signed=signed, scale=0.25, offset=-0.75)
    # every multiple of 1/16 LSB from 3 code ranges below to 3 above: all ties and non-ties
    span = fmt.code_max - fmt.code_min + 1
    ks = np.arange((fmt.code_min - 3 * span) * 16, (fmt.code_max + 3 * span) * 16 + 1)
    values = fmt.offset + fmt.scale * ks / 16.0
    for mode in DET_MODES:
        got = quantise(values, fmt, mode, omode)
        want = [ref_quantise(float(v), fmt, mode, omode) for v in values]
        assert got.tolist() == want, (mode, omode)


def test_rounding_rules_on_ties():
    f = FixedFormat(8, True, 1.0)
    v = np.array([-2.5, -1.5, -0.5, 0.5, 1.5, 2.5])
    assert quantise(v, f, "nearest").tolist() == [-2, -1, 0, 1, 2, 3]
    assert quantise(v, f, "convergent").tolist() == [-2, -2, 0, 0, 2, 2]
    assert quantise(v, f, "floor").tolist() == [-3, -2, -1, 0, 1, 2]
    assert quantise(v, f, "toward_zero").tolist() == [-2, -1, 0, 0, 1, 2]


def test_dequantise_is_offset_plus_scale_code():
    f = FixedFormat(6, False, 0.125, 2.0)
    codes = np.arange(f.code_min, f.code_max + 1)
    assert np.array_equal(dequantise(codes, f), 2.0 + 0.125 * codes)
    # round trip of every code, every mode
    for mode in DET_MODES:
        assert np.array_equal(quantise(dequantise(codes, f), f, mode), codes)


def test_stochastic_quantise_matches_reference_draws():
    fmt = FixedFormat(5, True, 0.25, 0.0)
    values = fmt.scale * np.arange(-200, 201) / 7.0
    got = quantise(values, fmt, "stochastic", rng=123)
    u = np.random.default_rng(123).random(len(values))
    want = []
    for v, ui in zip(values, u):
        t = Fraction(float(v)) / Fraction(fmt.scale)
        f = math.floor(t)
        q = f + 1 if Fraction(float(ui)) < t - f else f
        want.append(ref_overflow(q, fmt, Overflow.SATURATE))
    assert got.tolist() == want
    assert np.array_equal(got, quantise(values, fmt, "stochastic", rng=123))  # seeded: same bytes


def test_stochastic_is_unbiased_and_exact_on_codes():
    fmt = FixedFormat(16, True, 1.0)
    v = np.full(200_000, 0.3)
    q = quantise(v, fmt, "stochastic", rng=7)
    assert set(np.unique(q)) == {0, 1}
    # mean 0.3, binomial standard error ~0.001: a 5-sigma bound
    assert abs(q.mean() - 0.3) < 0.0052
    exact = np.arange(-50, 50, dtype=float)
    assert np.array_equal(quantise(exact, fmt, "stochastic", rng=1), exact.astype(np.int64))


def test_stochastic_needs_a_seed():
    with pytest.raises(ValueError, match="seed"):
        quantise([0.5], FixedFormat(4, False, 1.0), "stochastic")


@pytest.mark.parametrize("s", range(0, 7))
def test_shift_round_exhaustive_against_fraction(s):
    v = np.arange(-300, 301, dtype=np.int64)
    for mode in DET_MODES:
        got = shift_round(v, s, mode)
        want = [ref_round(Fraction(int(x), 1 << s), mode) for x in v]
        assert got.tolist() == want, (s, mode)


def test_shift_round_stochastic_reference_and_extremes():
    s = 5
    v = np.arange(-1000, 1000, dtype=np.int64)
    got = shift_round(v, s, "stochastic", rng=9)
    rb = np.random.default_rng(9).integers(0, 1 << s, size=len(v), dtype=np.int64)
    want = [(int(x) >> s) + (1 if int(r) < (int(x) & ((1 << s) - 1)) else 0) for x, r in zip(v, rb)]
    assert got.tolist() == want
    big = np.array([np.iinfo(np.int64).min, np.iinfo(np.int64).max], dtype=np.int64)
    assert shift_round(big, 8, "floor").tolist() == [int(b) >> 8 for b in big.tolist()]
    assert shift_round(big, 8, "toward_zero").tolist() == [-(2 ** 55), (2 ** 63 - 1) >> 8]


def test_overflow_modes_on_wide_values():
    f = FixedFormat(4, True, 1.0)
    v = np.array([-1000.0, -9.0, -8.0, 7.0, 8.0, 1000.0])
    assert quantise(v, f, overflow="saturate").tolist() == [-8, -8, -8, 7, 7, 7]
    assert quantise(v, f, overflow="wrap").tolist() == [ref_overflow(int(x), f, Overflow.WRAP) for x in v]
    huge = np.array([1e300, -1e300])
    assert quantise(huge, f).tolist() == [7, -8]


def test_format_properties_and_validation():
    q = FixedFormat.q(1, 15)
    assert (q.bits, q.signed, q.code_min, q.code_max) == (16, True, -32768, 32767)
    assert q.q_notation() == "Q1.15"
    assert FixedFormat(12, False, 2.0 ** -4).q_notation() == "UQ8.4"
    assert FixedFormat(12, False, 0.1).q_notation() == ""
    s = FixedFormat.spanning(-1.0, 3.0, 10)
    assert s.value_min == -1.0 and abs(s.value_max - 3.0) < 1e-15
    assert smallest_dtype(0, 255) == np.uint8 and smallest_dtype(-1, 255) == np.int16
    assert FixedFormat(17, False, 1.0).dtype == np.uint32
    with pytest.raises(ValueError):
        FixedFormat(0, False, 1.0)
    with pytest.raises(ValueError):
        FixedFormat(33, False, 1.0)
    with pytest.raises(ValueError):
        FixedFormat(8, False, -1.0)
    with pytest.raises(ValueError, match="NaN"):
        quantise([float("nan")], s)
    with pytest.raises(ValueError):
        Rounding.parse("banker")
    with pytest.raises(dataclass_error()):
        s.bits = 3


def dataclass_error():
    import dataclasses
    return dataclasses.FrozenInstanceError


def test_kernels_are_callable_from_numba():
    from numba import njit
    from fixedpoint_som.formats._kernels import NEAREST, shift_round as k_shift

    @njit
    def f(v):
        return k_shift(v, 3, NEAREST, 0)

    assert f(np.int64(-13)) == math.floor(-13 / 8 + 0.5)
