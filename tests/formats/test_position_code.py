"""One position-code text for every consumer: the nearest code, ties up, decided exactly.

``floor(t + 1/2)`` is not that rule in float64: at t = 0.5 - 2^-54 the sum rounds to 1.0 (a tie
between 1 - 2^-53 and 1, to even) while the nearest integer of t is 0.  The learner's sensor
used to round that way while the lookup rounded exactly; now the lookup, the table kinds, the
certificate, the chip (through the lookup's encoder) and the learner all run
:func:`fixedpoint_som.formats.position_code`.
"""
import math

import numpy as np
import pytest
from numba import njit

import fixedpoint_som.formats as F
from naive.learning import position_code as naive_code, sensor as naive_sensor

T = 0.5 - 2.0 ** -54


@njit
def _code(x, offset, scale, hi, lo):
    return F.position_code(x, offset, scale, hi, lo)


def test_just_below_a_half_rounds_down():
    assert T < 0.5 and math.floor(T + 0.5) == 1          # the rule this replaces gets it wrong
    assert _code(T, 0.0, 1.0, 255.0, 0.0) == (0, False)
    assert _code(-T, 0.0, 1.0, 255.0, -4.0) == (0, False)
    assert _code(0.5, 0.0, 1.0, 255.0, 0.0) == (1, False)                      # a tie goes up
    assert _code(-0.5, 0.0, 1.0, 255.0, -4.0) == (0, False)
    assert F.quantise([T], F.FixedFormat(8, False, 1.0, 0.0)).tolist() == [0]   # quantise agrees
    assert naive_code(T, 0.0, 1.0, 255) == 0 and naive_sensor(T, 0.0, 1.0, -4, 255) == 0


def test_saturation_and_flag():
    assert _code(-3.0, 0.0, 1.0, 255.0, 0.0) == (0, True)
    assert _code(300.0, 0.0, 1.0, 255.0, 0.0) == (255, True)
    assert _code(-300.0, 0.0, 1.0, 511.0, -256.0) == (-256, True)              # the learner's extended sensor
    assert _code(255.4, 0.0, 1.0, 255.0, 0.0) == (255, False)


def test_against_the_naive_rule():
    rng = np.random.default_rng(0)
    off, scale = -0.3, 0.7 / 4095
    for x in rng.uniform(-0.35, 0.45, 2000):
        assert _code(x, off, scale, 4095.0, 0.0)[0] == naive_code(x, off, scale, 4095)
        assert _code(x, off, scale, 8191.0, -4096.0)[0] == naive_sensor(x, off, scale, -4096, 8191)


def test_every_consumer_runs_the_one_text():
    import fixedpoint_som.learning._kernels as LK
    import fixedpoint_som.lookup as L
    import fixedpoint_som.lookup._kernels as LKK
    import fixedpoint_som.table.kinds._kernels as KK
    import fixedpoint_som.certify._kernels as CK
    import fixedpoint_som.certify._kernels_vertex as CV
    for mod in (L, LKK, LK, KK, CK, CV):
        assert mod.position_code is F.position_code, mod.__name__
    assert not hasattr(LK, "sensor_code")


@pytest.mark.parametrize("k", [0, 1, 7, 1000])
def test_largest_double_below_each_half(k):
    t = np.nextafter(k + 0.5, -np.inf)
    assert _code(t, 0.0, 1.0, 4095.0, 0.0) == (k, False)
    assert _code(k + 0.5, 0.0, 1.0, 4095.0, 0.0) == (k + 1, False)
