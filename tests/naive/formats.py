"""Exact-rational references of the fixed-point formats (Fraction arithmetic)."""
from fractions import Fraction
import math

from fixedpoint_som.formats import FixedFormat, Overflow, Rounding


def ref_round(t: Fraction, mode: Rounding) -> int:
    """Exact rounding of a rational t by the stated rule."""
    f = math.floor(t)
    d = t - f
    if mode == Rounding.FLOOR:
        return f
    if mode == Rounding.NEAREST:          # ties toward +inf
        return f + 1 if d >= Fraction(1, 2) else f
    if mode == Rounding.CONVERGENT:       # ties to even
        if d > Fraction(1, 2) or (d == Fraction(1, 2) and f % 2 == 1):
            return f + 1
        return f
    if mode == Rounding.TOWARD_ZERO:
        return math.trunc(t)
    raise AssertionError(mode)


def ref_overflow(q: int, fmt: FixedFormat, mode: Overflow) -> int:
    if mode == Overflow.SATURATE:
        return min(max(q, fmt.code_min), fmt.code_max)
    span = 1 << fmt.bits
    return (q - fmt.code_min) % span + fmt.code_min


def ref_quantise(v: float, fmt: FixedFormat, rmode, omode) -> int:
    t = (Fraction(v) - Fraction(fmt.offset)) / Fraction(fmt.scale)
    return ref_overflow(ref_round(t, rmode), fmt, omode)
