"""Fixed-point formats: quantise and dequantise with explicit rounding and overflow.

Sign convention (stated once, used everywhere)
----------------------------------------------
A format maps an integer *code* ``q`` to the real value

    value = offset + scale * q,        scale > 0,

with ``q`` in ``[code_min, code_max]``: ``[0, 2**bits - 1]`` for an unsigned
format and ``[-2**(bits-1), 2**(bits-1) - 1]`` (two's complement) for a signed
one.  A Q-format ``Qm.f`` is the special case ``scale = 2**-f``, ``offset = 0``.

Rounding modes
--------------
FLOOR (toward -inf), NEAREST (ties toward +inf, i.e. ``floor(t + 1/2)``, as
MATLAB's ``fi`` 'Nearest'), CONVERGENT (ties to even), TOWARD_ZERO
(truncation), STOCHASTIC (up with probability equal to the fraction; seeded).

Overflow modes
--------------
SATURATE clamps to ``[code_min, code_max]``; WRAP reduces modulo ``2**bits``
into the same range (two's-complement wrap-around).

The jitted integer implementations live in :mod:`fixedpoint_som.formats._kernels`
and are called both from here and from the lookup kernels.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.formats import _kernels as K
MAX_BITS = 32


class Rounding(enum.IntEnum):
    """Rounding rule applied when a value falls between two codes."""

    FLOOR = K.FLOOR
    NEAREST = K.NEAREST
    CONVERGENT = K.CONVERGENT
    TOWARD_ZERO = K.TOWARD_ZERO
    STOCHASTIC = K.STOCHASTIC

    @classmethod
    def parse(cls, name: "str | Rounding") -> "Rounding":
        return _parse_mode(cls, name, "rounding mode")


class Overflow(enum.IntEnum):
    """What happens to a code outside the format's range."""

    SATURATE = K.SATURATE
    WRAP = K.WRAP

    @classmethod
    def parse(cls, name: "str | Overflow") -> "Overflow":
        return _parse_mode(cls, name, "overflow mode", "saturate or wrap")


def _parse_mode(cls, name, what: str, choices: str | None = None):
    """The member of enum ``cls`` named ``name`` (case-insensitive, '-' for '_'), or a ValueError."""
    if isinstance(name, cls):
        return name
    try:
        return cls[str(name).strip().upper().replace("-", "_")]
    except KeyError:
        choices = choices or "from " + ", ".join(m.name.lower() for m in cls)
        raise ValueError(f"unknown {what} {name!r}; choose {choices}") from None


def check_bits(bits: int, what: str = "bit width", lo: int = 2, hi: int = MAX_BITS) -> int:
    """Validate a bit width, returning it as int; raise ValueError otherwise."""
    if isinstance(bits, bool) or int(bits) != bits:
        raise ValueError(f"{what} must be an integer, got {bits!r}")
    bits = int(bits)
    if not lo <= bits <= hi:
        raise ValueError(f"{what} must be between {lo} and {hi} bits, got {bits}")
    return bits


@dataclass(frozen=True)
class FixedFormat:
    """An integer code format: ``value = offset + scale * code``.

    Parameters
    ----------
    bits : int
        Word length in bits (1 ... 32).
    signed : bool
        Two's-complement codes if True, else unsigned codes.
    scale : float
        Value of one least significant bit (LSB), in the quantity's unit; > 0.
    offset : float
        Value of code 0, in the quantity's unit.
    """

    bits: int
    signed: bool
    scale: float
    offset: float = 0.0

    def __post_init__(self):
        check_bits(self.bits, "word length", lo=1, hi=MAX_BITS)
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"scale must be a positive finite number, got {self.scale!r}")
        if not math.isfinite(self.offset):
            raise ValueError(f"offset must be finite, got {self.offset!r}")

    # -- construction -----------------------------------------------------
    @classmethod
    def q(cls, int_bits: int, frac_bits: int, signed: bool = True) -> "FixedFormat":
        """The Q-format ``Q<int_bits>.<frac_bits>``: scale 2**-frac_bits, offset 0.

        ``int_bits`` counts the sign bit for signed formats (ARM convention:
        Q1.15 is a 16-bit signed format).
        """
        return cls(bits=int_bits + frac_bits, signed=signed, scale=2.0 ** -frac_bits)

    @classmethod
    def spanning(cls, lo: float, hi: float, bits: int, signed: bool = False) -> "FixedFormat":
        """Unsigned (or signed) format whose code range covers [lo, hi] exactly end to end."""
        if not hi > lo:
            raise ValueError(f"empty range [{lo}, {hi}]")
        f = cls(bits=bits, signed=signed, scale=1.0)
        scale = (hi - lo) / (f.code_max - f.code_min)
        return cls(bits=bits, signed=signed, scale=scale, offset=lo - scale * f.code_min)

    # -- properties --------------------------------------------------------
    @property
    def code_min(self) -> int:
        return -(1 << (self.bits - 1)) if self.signed else 0

    @property
    def code_max(self) -> int:
        return (1 << (self.bits - 1)) - 1 if self.signed else (1 << self.bits) - 1

    @property
    def value_min(self) -> float:
        return self.offset + self.scale * self.code_min

    @property
    def value_max(self) -> float:
        return self.offset + self.scale * self.code_max

    @property
    def dtype(self) -> np.dtype:
        """The smallest numpy integer dtype holding every code."""
        return smallest_dtype(self.code_min, self.code_max)

    def q_notation(self) -> str:
        """Q-notation if the scale is a power of two and the offset 0, else ''."""
        m, e = math.frexp(self.scale)
        if m != 0.5 or self.offset != 0.0:
            return ""
        frac = -(e - 1)
        ib = self.bits - frac
        return f"{'' if self.signed else 'U'}Q{ib}.{frac}"

    def describe(self) -> str:
        kind = "signed" if self.signed else "unsigned"
        q = self.q_notation()
        return (f"{kind} {self.bits}-bit, value = {self.offset:.17g} + {self.scale:.17g} * code"
                + (f" ({q})" if q else ""))

    def to_dict(self) -> dict:
        return {"bits": self.bits, "signed": self.signed, "scale": self.scale, "offset": self.offset}

    @classmethod
    def from_dict(cls, d: dict) -> "FixedFormat":
        return cls(bits=int(d["bits"]), signed=bool(d["signed"]),
                   scale=float(d["scale"]), offset=float(d["offset"]))

    # -- conversion --------------------------------------------------------
    def quantise(self, values, rounding="nearest", overflow="saturate", rng=None):
        """Codes (int64 array) of real ``values``; see :func:`quantise`."""
        return quantise(values, self, rounding, overflow, rng)

    def dequantise(self, codes):
        """Real values (float64) of integer ``codes``: ``offset + scale * code``."""
        return dequantise(codes, self)


def kernel_input(a, dtype) -> np.ndarray:
    """``a`` as a C-contiguous, read-only array of ``dtype``: the one type of a numba kernel's input.

    numba compiles a kernel once per argument type, and a writeable and a read-only array (or two
    integer widths) are two types; every public function passes its kernels' inputs through this,
    so each kernel is compiled once.  No copy when ``a`` is already C-contiguous ``dtype`` (a read-only
    view then; the caller's array keeps its flags).  A value is converted as ``np.asarray(a, dtype)``
    does: call it only where every value is held exactly by ``dtype`` (codes into int64, reals into float64).
    """
    v = np.ascontiguousarray(a, dtype=dtype).view()
    v.flags.writeable = False
    return v


def smallest_dtype(lo: int, hi: int) -> np.dtype:
    """Smallest of int8/uint8/.../int64 that holds every integer in [lo, hi]."""
    for dt in (np.uint8, np.int8, np.uint16, np.int16, np.uint32, np.int32, np.int64):
        info = np.iinfo(dt)
        if info.min <= lo and hi <= info.max:
            return np.dtype(dt)
    raise ValueError(f"no integer dtype holds [{lo}, {hi}]")


def _rng(rng):
    if rng is None:
        raise ValueError("stochastic rounding needs a seed or numpy Generator (rng=...)")
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


def quantise(values, fmt: FixedFormat, rounding="nearest", overflow="saturate", rng=None):
    """Quantise real values to integer codes of ``fmt``.

    Computes ``t = (value - offset) / scale`` in float64, rounds ``t`` by
    ``rounding`` and brings the result into the code range by ``overflow``.
    The result is exact whenever ``t`` is computed exactly (always the case
    for power-of-two scales and inputs of moderate precision).

    Parameters
    ----------
    values : array_like of float
        Real values in the format's unit.  NaN is refused.
    fmt : FixedFormat
    rounding : Rounding or str
    overflow : Overflow or str
    rng : int or numpy.random.Generator, optional
        Seed or generator; required for STOCHASTIC rounding.

    Returns
    -------
    numpy.ndarray of int64, same shape as ``values``.
    """
    rmode = Rounding.parse(rounding)
    omode = Overflow.parse(overflow)
    v = np.asarray(values, dtype=np.float64)
    if np.isnan(v).any():
        raise ValueError("cannot quantise NaN")
    flat = kernel_input(v.reshape(-1), np.float64)
    if rmode == Rounding.STOCHASTIC:
        u = _rng(rng).random(flat.shape[0])
    else:
        u = np.zeros(flat.shape[0])
    out = np.empty(flat.shape[0], dtype=np.int64)
    K.quantise_array(flat, float(fmt.offset), float(fmt.scale), np.int64(fmt.code_min),
                     np.int64(fmt.code_max), np.int64(fmt.bits), int(rmode), int(omode), u, out)
    return out.reshape(v.shape)


def dequantise(codes, fmt: FixedFormat):
    """Real values ``offset + scale * code`` (float64) of integer codes."""
    c = np.asarray(codes)
    if c.dtype.kind not in "iu":
        raise ValueError("codes must be integers")
    return fmt.offset + fmt.scale * c.astype(np.float64)


def shift_round(values, shift: int, rounding="nearest", rng=None):
    """Integer division by ``2**shift`` with an explicit rounding rule.

    The operation the lookup uses to bring a wide product back to an output
    format.  ``values`` are int64; ``shift`` >= 0.
    """
    rmode = Rounding.parse(rounding)
    v = kernel_input(np.asarray(values, dtype=np.int64).reshape(-1), np.int64)
    shift = int(shift)
    if not 0 <= shift <= 62:
        raise ValueError(f"shift must be in 0..62, got {shift}")
    if rmode == Rounding.STOCHASTIC and shift > 0:
        rb = _rng(rng).integers(0, 1 << shift, size=v.shape[0], dtype=np.int64)
    else:
        rb = np.zeros(v.shape[0], dtype=np.int64)
    out = np.empty_like(v)
    K.shift_round_array(v, np.int64(shift), int(rmode), rb, out)
    return out.reshape(np.shape(values))
