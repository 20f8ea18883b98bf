"""The unit conversions of the C API, emulated bit for bit: metres/radians (double, float) and µm/µrad.

The generated ``NAME.c`` has, beside the raw-code ``NAME_lookup``, entry points that
take a target in physical units and return joint angles in physical units:

=================================  =============================  ===========================================
C entry                            arithmetic                     emulated here by
=================================  =============================  ===========================================
``NAME_lookup_f`` (float)          IEEE single precision          :func:`codes_from_metres` (``float32``),
                                                                  :func:`angles_from_codes` (``float32``)
``NAME_lookup_um`` (int32 µm)      integers only (uint32/uint64)  :func:`codes_from_um`, :func:`urad_from_codes`
``NAME_lookup_d`` (double,         IEEE double precision          :func:`codes_from_metres` (``float64``):
``NAME_WITH_DOUBLE`` only)                                        the rounding of ``fpsom lookup``
=================================  =============================  ===========================================

**Safety.**  Every one of them reports a target the table cannot answer for --
outside the cube, NaN, +-inf -- with :data:`STATUS_OUTSIDE` (together with
:data:`STATUS_CLAMPED`, because the code is then clamped to the cube: the angles
returned belong to the nearest point of the cube, a NaN coordinate taken as the
lower face) *before* any clamping, so no unreachable target ever returns 0.

**Rounding, metres to code** (float and double): ``t = (x - offset) / scale`` in
the entry's precision (offset and scale rounded to it), then nearest code, ties up:
``t < -1/2`` (or NaN) is outside below, ``t >= 2^r_w`` outside above; else
``f = (uint32)t`` for t >= 0 (a floor), ``f + 1`` if ``t - f >= 1/2``, outside
above if that is 2^r_w.  In double this is exactly
``fixedpoint_som.lookup.encode_positions``; in float it is the same steps in
single precision.

**Rounding, µm to code** (integer): with ``M = round(2^F / s)``, s the scale in µm,
and ``K = round(2^F offset / scale)``, the code is ``floor((x M - K + 2^(F-1)) / 2^F)``
(M < 2^32, a relative error of M below 2^-31: within one part in 2^31 of the exact
nearest code).  The target is inside iff that is in [0, 2^r_w - 1], i.e. iff
``LO <= x_um <= HI`` (exact integer thresholds found at export), and then the code is
``(C0 + (x_um - LO) M) >> F`` with ``C0 = LO M - K + 2^(F-1)`` in [0, M): uint32 and
uint64 only, never a shift of a negative value.

**Rounding, code to µrad**: ``floor((code TM + TK) / 2^TF) - TB`` with
``TM = round(2^TF s_theta)`` (s_theta in µrad), ``TK = round(2^TF (offset_urad + TB + 1/2))``
and TB an integer bias making the sum non-negative: the nearest µrad (ties up) of
``offset + scale * code`` to within one part in 2^31.
**Code to radians**: ``offset + scale * (REAL)code`` in the entry's precision
(two roundings, no fused multiply-add: ``-std=c99`` or ``-ffp-contract=off``).
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .errors import RangeError

STATUS_CLAMPED = 1      # as fixedpoint_som.lookup.STATUS_CLAMPED
STATUS_SATURATED = 2    # as fixedpoint_som.lookup.STATUS_SATURATED
STATUS_OUTSIDE = 4      # the target (metres, µm) is outside the cube or not a number: answered for the clamped point
STATUS_BLOCKED = 8      # as fixedpoint_som.lookup.STATUS_BLOCKED: the winner's cell lets a link meet an obstacle
I32_MIN, I32_MAX = -(1 << 31), (1 << 31) - 1
U32 = (1 << 32) - 1


def _round(v: Fraction) -> int:
    """Nearest integer, ties up (floor(v + 1/2)), of an exact rational."""
    return int((v + Fraction(1, 2)).__floor__())


@dataclass(frozen=True)
class UmAxis:
    """Integer constants converting µm to the position code of one axis (see the module docstring)."""

    M: int          # multiplier, < 2^32
    F: int          # shift
    K: int          # 2^F offset / scale (rounded)
    LO: int         # smallest x_um whose code is >= 0
    HI: int         # largest x_um whose code is <= X
    C0: int         # LO M - K + 2^(F-1), in [0, M)


@dataclass(frozen=True)
class UradJoint:
    """Integer constants converting a joint code to µrad (see the module docstring)."""

    TM: int
    TF: int
    TK: int
    TB: int


def um_axis(offset: float, scale: float, r_w: int) -> UmAxis:
    """The µm-to-code constants of an axis with ``value = offset + scale * code`` (metres)."""
    X = (1 << r_w) - 1
    s_um = Fraction(scale) * 10 ** 6
    F = 0
    while F < 62 - r_w and Fraction(1 << (F + 1)) / s_um < U32:
        F += 1
    M = _round(Fraction(1 << F) / s_um)
    K = _round(Fraction(1 << F) * Fraction(offset) / Fraction(scale))
    H = 1 << (F - 1) if F > 0 else 0
    LO = -((H - K) // M)                         # ceil((K - H) / M): smallest x with x M - K + H >= 0
    HI = -((H - K - ((X + 1) << F)) // M) - 1   # largest x with x M - K + H < (X + 1) 2^F
    if not (I32_MIN <= LO <= HI <= I32_MAX):
        raise RangeError(f"the cube in µm [{LO}, {HI}] does not fit the int32_t µm inputs")
    C0 = LO * M - K + H
    assert 0 <= C0 < M and (HI - LO) * M + C0 < (1 << 64)
    return UmAxis(M, F, K, LO, HI, C0)


def urad_joint(offset: float, scale: float, r_theta: int) -> UradJoint:
    """The code-to-µrad constants of a joint with ``value = offset + scale * code`` (radians)."""
    T = (1 << r_theta) - 1
    s_u = Fraction(scale) * 10 ** 6
    o_u = Fraction(offset) * 10 ** 6
    lo = min(o_u, o_u + s_u * T)
    hi = max(o_u, o_u + s_u * T)
    TB = max(0, -int(lo.__floor__())) + 1
    if hi + TB + 1 > I32_MAX:
        raise RangeError(f"joint angles up to {float(hi) * 1e-6:g} rad do not fit int32_t µrad")
    TF = 0
    while (Fraction(1 << (TF + 1)) * s_u < U32 and T * Fraction(1 << (TF + 1)) * s_u
           + Fraction(1 << (TF + 1)) * (hi + TB + 1) < (1 << 63)):
        TF += 1
    TM = _round(Fraction(1 << TF) * s_u)
    TK = _round(Fraction(1 << TF) * (o_u + TB + Fraction(1, 2)))
    assert TK >= 0 and T * TM + TK < (1 << 64)
    return UradJoint(TM, TF, TK, TB)


# ------------------------------------------------------------------------ the conversions

def codes_from_metres(x, offsets, scale: float, r_w: int, dtype=np.float64):
    """Position codes (M, 3) int64 and OUTSIDE|CLAMPED status (M,) uint8 of metres ``x`` in ``dtype``.

    The C ``code_f`` / ``code_d`` step for step (see the module docstring); NaN and
    infinities are allowed (outside).
    """
    x = np.asarray(x, dtype=dtype)
    if x.ndim == 1:
        x = x.reshape(1, -1)
    X = (1 << r_w) - 1
    codes = np.empty(x.shape, dtype=np.int64)
    out = np.zeros(x.shape[0], dtype=bool)
    sc = dtype(scale)
    xp1 = dtype(1 << r_w)
    half = dtype(0.5)
    with np.errstate(invalid="ignore", over="ignore"):
        for a in range(3):
            t = (x[:, a] - dtype(offsets[a])) / sc                  # one rounding each, in dtype
            inside = (t >= 0) & (t < xp1)
            f = np.where(inside, t, 0).astype(np.int64)              # trunc = floor for t >= 0
            up = inside & ((t - f.astype(dtype)) >= half)
            f = f + up
            over = inside & (f > X)
            neg_small = (t >= -half) & (t < 0)
            bad = ~inside & ~neg_small                               # NaN compares false: bad
            f = np.where(over, X, f)
            f = np.where(neg_small, 0, f)
            f = np.where(bad, np.where(t > 0, X, 0), f)
            codes[:, a] = f
            out |= over | bad
    return codes, np.where(out, STATUS_OUTSIDE | STATUS_CLAMPED, 0).astype(np.uint8)


def codes_from_um(x_um, axes, r_w: int) -> tuple[np.ndarray, np.ndarray]:
    """Position codes and OUTSIDE|CLAMPED status of int32 µm inputs (the C ``code_um``, Python ints)."""
    X = (1 << r_w) - 1
    x = np.asarray(x_um)
    if x.ndim == 1:
        x = x.reshape(1, -1)
    if x.dtype.kind not in "iu" or (x.size and (x.min() < I32_MIN or x.max() > I32_MAX)):
        raise ValueError("µm inputs of the C API are int32_t")
    codes = np.empty(x.shape, dtype=np.int64)
    st = np.zeros(x.shape[0], dtype=np.uint8)
    for m, row in enumerate(x.tolist()):
        for a, v in enumerate(row):
            ax = axes[a]
            if v < ax.LO:
                codes[m, a] = 0
                st[m] = STATUS_OUTSIDE | STATUS_CLAMPED
            elif v > ax.HI:
                codes[m, a] = X
                st[m] = STATUS_OUTSIDE | STATUS_CLAMPED
            else:
                u = (v - ax.LO) & U32                                 # C: (uint32_t)x - (uint32_t)LO
                codes[m, a] = (ax.C0 + u * ax.M) >> ax.F              # uint64: < 2^64 by um_axis
    return codes, st


def angles_from_codes(codes, joints, dtype=np.float64) -> np.ndarray:
    """``offset + scale * (REAL)code`` per joint in ``dtype`` (two roundings, no fused multiply-add)."""
    c = np.asarray(codes)
    out = np.empty(c.shape, dtype=dtype)
    for i, j in enumerate(joints):
        out[:, i] = dtype(j.offset) + dtype(j.scale) * c[:, i].astype(dtype)
    return out


def urad_from_codes(codes, joints_u) -> np.ndarray:
    """µrad (int64 holding int32) of joint codes: ``((code TM + TK) >> TF) - TB`` in uint64 (C ``urad``)."""
    c = np.asarray(codes)
    out = np.empty(c.shape, dtype=np.int64)
    for m, row in enumerate(c.tolist()):
        for i, v in enumerate(row):
            j = joints_u[i]
            out[m, i] = ((v * j.TM + j.TK) >> j.TF) - j.TB
    return out


def exact_code_of_um(x_um: int, offset: float, scale: float, r_w: int) -> int:
    """The exact nearest code (ties up) of x_um µm, unclamped: the value the integer path approximates."""
    return _round((Fraction(x_um, 10 ** 6) - Fraction(offset)) / Fraction(scale))
