"""Property tests of the fixed-point formats: round-trip bounds, monotonicity, saturation, wrap."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fixedpoint_som.formats import FixedFormat, Rounding, dequantise, quantise, shift_round

from naive.formats import ref_round

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
DETERMINISTIC = ["floor", "nearest", "convergent", "toward_zero"]


@st.composite
def formats(draw, pow2=False):
    bits = draw(st.integers(1, 32))
    signed = draw(st.booleans())
    if pow2:
        scale = 2.0 ** draw(st.integers(-20, 10))
        offset = 0.0
    else:
        scale = draw(st.floats(1e-6, 1e3, allow_nan=False, allow_infinity=False))
        offset = draw(st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False))
    return FixedFormat(bits, signed, scale, offset)


def _in_range_values(draw, f, k):
    return [draw(st.floats(f.value_min, f.value_max, allow_nan=False, allow_infinity=False))
            for _ in range(k)]


@SETTINGS
@given(data=st.data(), f=formats())
def test_round_trip_error_bounds(data, f):
    vals = np.array(_in_range_values(data.draw, f, 8))
    # float64 error of t = (v - offset) / scale and of offset + scale*q, in LSBs
    eps = 8 * np.finfo(float).eps * (abs(f.offset) + max(abs(f.value_min), abs(f.value_max))) / f.scale + 1e-9
    for mode in ("nearest", "convergent", "floor"):
        q = quantise(vals, f, mode)
        assert q.dtype == np.int64
        assert np.all((q >= f.code_min) & (q <= f.code_max))
        err = (vals - dequantise(q, f)) / f.scale       # in LSBs
        if mode == "floor":
            assert np.all(err >= -eps) and np.all(err < 1.0 + eps)
        else:
            assert np.all(np.abs(err) <= 0.5 + eps)
    qt = quantise(vals, f, "toward_zero")
    assert np.all(np.abs((vals - dequantise(qt, f)) / f.scale) < 1.0 + eps)


@SETTINGS
@given(data=st.data(), f=formats(), mode=st.sampled_from(DETERMINISTIC))
def test_monotone(data, f, mode):
    span = f.value_max - f.value_min
    v = np.sort(np.array([data.draw(st.floats(f.value_min - span, f.value_max + span, allow_nan=False))
                          for _ in range(10)]))
    q = quantise(v, f, mode, "saturate")
    assert np.all(np.diff(q) >= 0)


@SETTINGS
@given(f=formats(), mode=st.sampled_from(DETERMINISTIC), k=st.floats(1.0, 1e12))
def test_saturation(f, mode, k):
    over = f.value_max + k * f.scale
    under = f.value_min - k * f.scale
    q = quantise([over, under], f, mode, "saturate")
    assert q.tolist() == [f.code_max, f.code_min]


@pytest.mark.parametrize("mode", DETERMINISTIC)
def test_saturation_beyond_int64(mode):
    """+-inf and values beyond 2**63 LSBs saturate to the right end (found by this file; fixed in core)."""
    f = FixedFormat(8, True, 1.0, 0.0)
    assert quantise([math.inf, 1e300, -math.inf, -1e300], f, mode).tolist() == [127, 127, -128, -128]


@SETTINGS
@given(f=formats(pow2=True), t=st.lists(st.integers(-(2 ** 40), 2 ** 40), min_size=1, max_size=12))
def test_wrap_is_twos_complement(f, t):
    # values on the grid: offset + scale * t exactly (power-of-two scale, |t| < 2**40)
    vals = np.array(t, dtype=np.float64) * f.scale
    q = quantise(vals, f, "nearest", "wrap")
    span = 1 << f.bits
    want = [((x - f.code_min) % span) + f.code_min for x in t]
    assert q.tolist() == want
    # and saturation of the same integers
    qs = quantise(vals, f, "nearest", "saturate")
    assert qs.tolist() == [min(max(x, f.code_min), f.code_max) for x in t]


@SETTINGS
@given(f=formats(pow2=True), t=st.integers(-(2 ** 30), 2 ** 30), frac=st.sampled_from([0.25, 0.5, 0.75]))
def test_ties_and_fractions_exact(f, t, frac):
    assume(f.code_min <= t and t + 1 <= f.code_max)
    v = (t + frac) * f.scale
    got = {m: int(quantise([v], f, m)[0]) for m in DETERMINISTIC}
    assert got["floor"] == t
    assert got["nearest"] == (t + 1 if frac >= 0.5 else t)
    assert got["convergent"] == (t + 1 if frac > 0.5 or (frac == 0.5 and t % 2) else t)
    assert got["toward_zero"] == (t + 1 if t < 0 else t)


def _shift_ref(v: int, s: int, mode: str) -> int:
    """v / 2^s rounded by ``mode``: the exact-rational reference of :mod:`naive.formats`."""
    return ref_round(Fraction(v, 1 << s), Rounding.parse(mode))


@SETTINGS
@given(v=st.lists(st.integers(-(2 ** 62), 2 ** 62), min_size=1, max_size=16), s=st.integers(0, 62),
       mode=st.sampled_from(DETERMINISTIC))
def test_shift_round_matches_exact_reference(v, s, mode):
    got = shift_round(np.array(v, dtype=np.int64), s, mode).tolist()
    assert got == [_shift_ref(x, s, mode) for x in v]


@SETTINGS
@given(v=st.lists(st.integers(-(2 ** 40), 2 ** 40), min_size=1, max_size=16), s=st.integers(1, 20),
       seed=st.integers(0, 2 ** 32))
def test_stochastic_shift_between_floor_and_ceiling(v, s, seed):
    a = np.array(v, dtype=np.int64)
    got = shift_round(a, s, "stochastic", rng=seed)
    fl = shift_round(a, s, "floor")
    exact = (a % (1 << s)) == 0
    assert np.all((got == fl) | (got == fl + 1))
    assert np.all(got[exact] == fl[exact])
    assert np.array_equal(got, shift_round(a, s, "stochastic", rng=seed))   # seeded: reproducible
