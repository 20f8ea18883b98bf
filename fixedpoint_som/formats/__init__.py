"""Fixed-point formats: codes, rounding and overflow (the sign convention is stated once, in :mod:`.fixedpoint`)."""
from .fixedpoint import (MAX_BITS, Rounding, Overflow, check_bits, FixedFormat, smallest_dtype, quantise, dequantise, shift_round)  # noqa: F401
# jitted building blocks for other stages' kernels (no validation; rounding codes of Rounding):
# shift_round_code(v, s, mode, rbits) = round(v / 2**s) for s >= 0, splitmix64 the counter-based hash
from ._kernels import shift_round as shift_round_code, splitmix64, FLOOR, NEAREST, STOCHASTIC  # noqa: F401,E402
