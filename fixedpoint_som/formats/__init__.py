"""Fixed-point formats: codes, rounding and overflow (the sign convention is stated once, in :mod:`.fixedpoint`)."""
from .fixedpoint import (MAX_BITS, Rounding, Overflow, check_bits, FixedFormat, smallest_dtype, quantise, dequantise, shift_round)  # noqa: F401
