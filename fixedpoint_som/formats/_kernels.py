"""Numba kernels for fixed-point arithmetic (private: no validation here).

Every function works on int64 / float64 scalars or arrays and is usable from
other ``@njit`` code.  Rounding modes are passed as the integer codes of
:class:`fixedpoint_som.formats.Rounding`; overflow modes as the codes of
:class:`fixedpoint_som.formats.Overflow`.

Rounding codes
--------------
0 FLOOR        toward -inf
1 NEAREST      to nearest, ties toward +inf  (floor(t + 1/2))
2 CONVERGENT   to nearest, ties to even
3 TOWARD_ZERO  truncation
4 STOCHASTIC   up with probability frac(t); ``u`` in [0, 1) (float) or
               ``rbits`` in [0, 2**s) (integer) supplies the randomness
"""
from __future__ import annotations


import numpy as np
from numba import njit

FLOOR = 0
NEAREST = 1
CONVERGENT = 2
TOWARD_ZERO = 3
STOCHASTIC = 4

SATURATE = 0
WRAP = 1


@njit(cache=True, inline="always")
def shift_round(v, s, mode, rbits):
    """round(v / 2**s) for int64 ``v`` and ``s >= 0`` with an explicit rule.

    Uses only an arithmetic right shift of a value whose sign is handled
    explicitly, so the same text can be written in C without relying on
    implementation-defined behaviour (the C port shifts magnitudes).
    ``rbits`` (0 <= rbits < 2**s) is the random word for STOCHASTIC.
    """
    if s == 0:
        return v
    # floor division by 2**s, written without >> of a negative number
    if v >= 0:
        q = v >> s
    else:
        q = -((-(v + 1)) >> s) - 1
    r = v - (q << s)              # remainder, 0 <= r < 2**s
    half = np.int64(1) << (s - 1)
    if mode == FLOOR:
        return q
    if mode == NEAREST:
        return q + 1 if r >= half else q
    if mode == CONVERGENT:
        if r > half or (r == half and (q & 1) == 1):
            return q + 1
        return q
    if mode == TOWARD_ZERO:
        return q + 1 if (v < 0 and r != 0) else q
    # STOCHASTIC: up iff rbits < r, probability r / 2**s
    return q + 1 if rbits < r else q


@njit(cache=True, inline="always")
def round_real(t, mode, u):
    """Round the float64 ``t`` to an integer-valued float64 by ``mode``.

    ``u`` in [0, 1) is the uniform variate for STOCHASTIC.  The fraction
    ``t - floor(t)`` is exact for |t| < 2**52, so ties are detected exactly.
    """
    f = np.floor(t)
    d = t - f
    if mode == FLOOR:
        return f
    if mode == NEAREST:
        return f + 1.0 if d >= 0.5 else f
    if mode == CONVERGENT:
        if d > 0.5:
            return f + 1.0
        if d == 0.5:
            return f + 1.0 if (f % 2.0) != 0.0 else f
        return f
    if mode == TOWARD_ZERO:
        return f + 1.0 if (t < 0.0 and d != 0.0) else f
    return f + 1.0 if u < d else f


@njit(cache=True, inline="always")
def position_code(x, offset, scale, hi, lo=0.0):
    """The nearest code (ties toward +inf: :func:`round_real` NEAREST, exact) of the real ``x`` in the
    format (offset, scale), saturated to [lo, hi]; and whether it was saturated.

    The one text of a position's code (metres to an r_w-bit code, ``lo`` = 0) used by the lookup,
    the table kinds, the certificate and the learner's sensor (whose extended range has lo < 0),
    and of the learner's joint-angle codes.  Returns (int64 code, bool).
    """
    f = round_real((x - offset) / scale, NEAREST, 0.0)
    if f < lo:
        return np.int64(lo), True
    if f > hi:
        return np.int64(hi), True
    return np.int64(f), False


@njit(cache=True, inline="always")
def overflow_int(q, lo, hi, bits, mode):
    """Bring the integer ``q`` into [lo, hi] by saturation or two's-complement wrap."""
    if mode == SATURATE:
        if q < lo:
            return lo
        if q > hi:
            return hi
        return q
    span = np.int64(1) << bits
    return ((q - lo) % span) + lo


@njit(cache=True)
def quantise_array(values, offset, scale, lo, hi, bits, rmode, omode, u, out):
    """Codes of ``values`` (float64, flat) in the format (offset, scale, lo..hi)."""
    for i in range(values.shape[0]):
        t = (values[i] - offset) / scale
        q = round_real(t, rmode, u[i])
        # clip before the int conversion so huge values cannot overflow int64
        if q < -9.0e18:
            q = -9.0e18
        elif q > 9.0e18:
            q = 9.0e18
        out[i] = overflow_int(np.int64(q), lo, hi, bits, omode)


@njit(cache=True)
def shift_round_array(values, s, mode, rbits, out):
    """Element-wise :func:`shift_round` over int64 arrays."""
    for i in range(values.shape[0]):
        out[i] = shift_round(values[i], s, mode, rbits[i])


@njit(cache=True, inline="always")
def saturate(v, lo, hi):
    """v clamped into [lo, hi] (the saturation of every stage's integer kernels)."""
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@njit(cache=True, inline="always")
def splitmix64(x):
    """SplitMix64 finaliser: a counter-based hash giving 64 random bits.

    Used for stochastic rounding inside kernels: the random word of event
    ``k`` under seed ``s`` is ``splitmix64(s * 0x9E3779B97F4A7C15 + k)``, so
    results do not depend on the order or the thread that computes them.
    """
    z = np.uint64(x) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))
