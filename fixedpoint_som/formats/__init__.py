"""Fixed-point formats: codes, rounding and overflow (the sign convention is stated once, in :mod:`.fixedpoint`)."""
from .fixedpoint import (MAX_BITS, Rounding, Overflow, check_bits, FixedFormat, smallest_dtype, kernel_input, quantise, dequantise, shift_round)  # noqa: F401
from fixedpoint_som.fileio import lock_numba_cache  # noqa: E402
lock_numba_cache()   # before any kernel is loaded or compiled, in every process (fileio: "The kernel cache")
# jitted building blocks for other stages' kernels (no validation; rounding codes of Rounding):
# shift_round_code(v, s, mode, rbits) = round(v / 2**s) for s >= 0, splitmix64 the counter-based hash,
# round_code(t, mode, u) the float t rounded by mode, position_code(x, offset, scale, hi, lo=0) -> (code, clamped)
# the nearest (ties up) code of x saturated to [lo, hi]: every stage's position (and joint) code
# saturate(v, lo, hi) = v clamped into [lo, hi]
from ._kernels import (shift_round as shift_round_code, round_real as round_code, position_code, splitmix64,  # noqa: F401,E402
                       saturate,
                       FLOOR, NEAREST, STOCHASTIC)
