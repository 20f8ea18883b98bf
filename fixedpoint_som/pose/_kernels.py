"""The pose lookup's integer arithmetic (numba); private to :mod:`fixedpoint_som.pose`.

Numbers (docs/pose.md section 3)
--------------------------------
* **Q30**: a rotation entry, cosine or sine v is the int64 ``round(v 2^30)`` (ONE = 2^30).
* **binary angle** (BAM): an angle phi is the int64 ``round(phi 2^32 / 2 pi)``: one turn is
  TURN = 2^32, pi is HALF = 2^31.  :func:`wrap` brings any BAM into [-2^31, 2^31) (the
  low 32 bits, read as two's complement: ``(uint64_t)a & 0xFFFFFFFF`` in C, then minus
  2^32 when >= 2^31; the mask of a negative int64 is two's complement in numba and C alike).
* products are formed in int64 from operands of at most 34 bits (|Q30| <= 2^31, a constant
  <= 2^31), so a sum of three products is below 3 . 2^62 / 2 < 2^63: no intermediate overflows
  (every bound is in docs/pose.md, table 3.1).

Rounding, written once: :func:`rshift`
--------------------------------------
Every narrowing of a wide product is ``rshift(v, s)`` = round(v / 2^s), **half up**:

    floor((v + 2^(s-1)) / 2^s)

(numba's ``>>`` of an int64 is the arithmetic shift, i.e. that floor; the C computes it on
unsigned operands, never with C's implementation-defined ``>>`` of a negative value); s = 0
returns v.  Its error is at most 1/2 LSB of the result (ties go up: rshift(-v) = -rshift(v)
except at a tie).
Saturation is explicit (:func:`sat`): clamp into [lo, hi].  Operands are widened to int64
before every multiplication.

sin/cos: a table and a polynomial; atan2: one division, a table and a polynomial (one home each)
-----------------------------------------------------------------------------------------------
:func:`sincos` is the one sine/cosine: the nearest of 256 table angles and a Taylor polynomial of the
rest (|rest| <= pi/256), one rotation of the table entry (docs/pose.md (P4)).
:func:`atan2m` is the one arctangent (docs/pose.md (P5)): (x, y) folded exactly into the first octant
0 <= y <= x (x < 0: negate both, add pi; y < 0: negate y; y > x: swap), both shifted left alike until x is in
[2^30, 2^31) (exact), t = floor(y / floor(x / 2^15)) -- ONE unsigned 32-bit division; t / 2^15 is within
1.0001 2^-15 of y / x --, atan(t / 2^15) by the nearest of the segment centres j / 32 (j = 0 .. 32) and its
Taylor quadratic in integer Horner form (two rshift roundings, ``ATAN_TAB`` rows 0-2; every product and sum of
the quadratic below 2^31, so 32-bit products in the C), the octant unfolded exactly; the magnitude
|(x, y)| = x sqrt(1 + t^2) by the same segment's quadratic (Q30, rows 3-5) and one rounding.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from fixedpoint_som.formats import saturate as sat  # noqa: F401  (v clamped into [lo, hi]: one text)

ONE_BITS = 30
ONE = 1 << ONE_BITS
TURN = 1 << 32
HALF = 1 << 31
QUARTER = 1 << 30
ATAN_F = 15              # t = y / x in Q15: the division's quotient
ATAN_SEG = 32            # segment centres j / ATAN_SEG, j = 0 .. ATAN_SEG (t reaches 1 + 2^-15: j = 32 holds it)
ATAN_USH = 10            # u = t - j 2^10 in [-2^9, 2^9)
ATAN_S1 = 7              # Horner: p = c0 + rshift(u (c1 + rshift(u c2, S2)), S1), every product below 2^31:
ATAN_S2 = 15             # |u| <= 2^9, |c1| + |u c2| / 2^S2 < 2^21.6, |c2| <= 2^21 (docs/pose.md (P5))


def _atan_tab():
    """(6, ATAN_SEG + 1) int64: per centre tj = j / ATAN_SEG the Taylor coefficients, per unit of u (t in Q15), of
    atan(t) in BAM (rows 0-2) and of sqrt(1 + t^2) in Q30 (rows 3-5): c0 = f(tj), c1 = f'(tj) 2^(S1-15),
    c2 = f''(tj) / 2 2^(S1+S2-30), each rounded once to the nearest integer."""
    bam = TURN / (2 * math.pi)
    tab = np.zeros((6, ATAN_SEG + 1), dtype=np.int64)
    for j in range(ATAN_SEG + 1):
        t = j / ATAN_SEG
        g = math.sqrt(1.0 + t * t)
        for k, f in enumerate((math.atan(t) * bam, bam / (1 + t * t), -bam * t / (1 + t * t) ** 2,
                               g * ONE, t / g * ONE, 0.5 / g ** 3 * ONE)):
            tab[k, j] = int(round(f * 2.0 ** [0, ATAN_S1 - ATAN_F, ATAN_S1 + ATAN_S2 - 2 * ATAN_F][k % 3]))
    return tab


ATAN_TAB = _atan_tab()

# sin/cos: a table of 2^SC_BITS angles over the turn and a polynomial of the rest (:func:`sincos`)
SC_BITS = 8
SC_STEP = 1 << (32 - SC_BITS)          # BAM between table angles
SC_HALF = SC_STEP >> 1
SC_P = int(round(math.pi * 2 ** 28))   # rshift(r SC_P, 29) = r pi / 2: BAM rest -> Q30 radians
SC_K3 = int(round(ONE / 3))
SC_TAB = np.array([[int(round(math.cos(2 * math.pi * j / (1 << SC_BITS)) * ONE)) for j in range(1 << SC_BITS)],
                   [int(round(math.sin(2 * math.pi * j / (1 << SC_BITS)) * ONE)) for j in range(1 << SC_BITS)]],
                  dtype=np.int64)
SINCOS_LSB = 3.0                       # Q30 units: the bound of sincos's error (docs/pose.md (P4))

STATUS_CLAMPED = 1       # the wrist centre was outside the table's cube (the position table's bit 0)
STATUS_SATURATED = 2     # a joint 1-3 output saturated (the position table's bit 1)
STATUS_SINGULAR = 4      # the wrist is within the singular band: joint 5 within beta_s of 0 or pi
STATUS_LIMIT = 8         # a joint 4-6 lies outside its limits (its code saturated)
STATUS_ORIENTATION = 16  # the quaternion's norm^2 is off 1 by more than 1/16: not an orientation


@nb.njit(cache=True, inline="always")
def rshift(v, s):
    """round(v / 2^s), half up: floor((v + 2^(s-1)) / 2^s) (the module docstring); 0 <= s <= 62, |v| < 2^62.

    Branch-free: one addition and numba's arithmetic shift of an int64 (the floor)."""
    return (v + ((np.int64(1) << s) >> 1)) >> s


@nb.njit(cache=True, inline="always")
def wrap(a):
    """A binary angle brought into [-2^31, 2^31) (one turn = 2^32)."""
    r = a & np.int64(TURN - 1)
    if r >= HALF:
        r -= TURN
    return r


@nb.njit(cache=True)
def sincos(a):
    """(cos a, sin a) in Q30 of the binary angle a (any int64): the one home of sin/cos (docs/pose.md (P4)).

    A table step and a polynomial: j = the angle's top SC_BITS bits, rounded (the nearest of 2^SC_BITS table
    angles), r = the rest in [-2^23, 2^23) BAM; d = rshift(r P, 29) = r pi/2 is the rest in Q30 radians
    (|delta| <= pi/256), h = rshift(d d, 31) = delta^2/2, t = rshift(d rshift(h K3, 30), 30) = delta^3/6;
    cos delta ~ ONE - h, sin delta ~ d - t; then one rotation of the table's (C_j, S_j), each entry rounded once.
    Every value within SINCOS_LSB (3) Q30 units of the exact cosine and sine of a (the derivation in the docs).
    """
    u = (a + np.int64(SC_HALF)) & np.int64(TURN - 1)
    j = u >> np.int64(32 - SC_BITS)
    r = (u & np.int64(SC_STEP - 1)) - np.int64(SC_HALF)
    d = rshift(r * np.int64(SC_P), 29)
    h = rshift(d * d, 31)
    t = rshift(d * rshift(h * np.int64(SC_K3), ONE_BITS), ONE_BITS)
    cd = np.int64(ONE) - h
    sd = d - t
    cj = SC_TAB[0, j]
    sj = SC_TAB[1, j]
    return rshift(cj * cd - sj * sd, ONE_BITS), rshift(sj * cd + cj * sd, ONE_BITS)


@nb.njit(cache=True, inline="always")
def _horner(tab, k, j, u):
    """Row k's quadratic of segment j at u: c0 + rshift(u (c1 + rshift(u c2, S2)), S1) (both products < 2^31)."""
    return tab[k, j] + rshift(u * (tab[k + 1, j] + rshift(u * tab[k + 2, j], ATAN_S2)), ATAN_S1)


@nb.njit(cache=True)
def atan2m(y, x, tab):
    """(atan2(y, x), |(x, y)|): the one home of atan2 (module docstring; docs/pose.md (P5)).  The angle in BAM
    within [-2^31, 2^31), the magnitude in the inputs' units; |x|, |y| < 2^31; (0, 0) -> (0, 0).

    Odd in y modulo a turn, bit for bit: atan2m(-y, x) = wrap(-atan2m(y, x)), as y's sign only decides ``neg``
    after the fold (the division and the quadratic see |y| alike) and z + p, z - p (z = 0 or pi) are negatives
    modulo 2^32; the other wrist branch's b is -b by it."""
    z = np.int64(0)
    if x < 0:
        x, y, z = -x, -y, np.int64(HALF)
    neg = y < 0
    if neg:
        y = -y
    swap = y > x
    if swap:
        x, y = y, x
    X = x if x > 0 else np.int64(1)            # (0, 0): t = 0
    Y = y
    for k in (16, 8, 4, 2, 1):                 # X into [2^30, 2^31), Y alike (exact)
        if X < (np.int64(1) << (31 - k)):
            X <<= k
            Y <<= k
    t = Y // (X >> ATAN_F)                     # the one division: 0 <= t <= 2^15 + 1
    j = (t + (np.int64(1) << (ATAN_USH - 1))) >> ATAN_USH
    u = t - (j << ATAN_USH)
    p = _horner(tab, 0, j, u)
    if swap:
        p = np.int64(QUARTER) - p
    if neg:
        p = -p
    mag = rshift(x * _horner(tab, 3, j, u), ONE_BITS)
    return wrap(z + p), mag


@nb.njit(cache=True)
def prepare(p, quat, f2, pmin, pmax, kt, gt, rot, centre, status):
    """Step (a) of every pose: R (Q30, times |q|^2) from the quaternion codes and the wrist centre codes.

    ``p`` (M, 3) tool-point codes, saturated into [pmin, pmax] (STATUS_CLAMPED when one was out: its wrist
    centre is then outside the cube), ``quat`` (M, 4) codes (w, x, y, z) with f fractional bits (f2 = 2 f),
    saturated into [-2^f, 2^f - 1],
    ``kt`` (3,) = round(t_j / s 2^gt); writes ``rot`` (M, 3, 3) Q30, ``centre`` (M, 3) position codes
    c = p - rshift(R kt, 30 + gt), ``status`` (M,) the orientation bit.
    """
    up = ONE_BITS - f2          # >= 0: exact left shift to Q30; < 0: rshift by -up
    vals = np.empty(10, dtype=np.int64)
    qmax = (np.int64(1) << (f2 // 2)) - 1
    for m in range(p.shape[0]):
        w = sat(np.int64(quat[m, 0]), -qmax - 1, qmax)
        x = sat(np.int64(quat[m, 1]), -qmax - 1, qmax)
        y = sat(np.int64(quat[m, 2]), -qmax - 1, qmax)
        z = sat(np.int64(quat[m, 3]), -qmax - 1, qmax)
        ww, xx, yy, zz = w * w, x * x, y * y, z * z
        xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
        raw = (ww + xx - yy - zz, 2 * (xy - wz), 2 * (xz + wy),
               2 * (xy + wz), ww - xx + yy - zz, 2 * (yz - wx),
               2 * (xz - wy), 2 * (yz + wx), ww - xx - yy + zz, ww + xx + yy + zz)
        for k in range(10):
            vals[k] = raw[k] << up if up >= 0 else rshift(raw[k], -up)
        n2 = vals[9]
        st = STATUS_ORIENTATION if abs(n2 - ONE) > (ONE >> 4) else 0
        for i in range(3):
            for j in range(3):
                # not an orientation (flagged): R = I, so that every later product stays in its range
                rot[m, i, j] = vals[3 * i + j] if st == 0 else (ONE if i == j else 0)
        for i in range(3):
            pi = np.int64(p[m, i])
            if pi < pmin or pi > pmax:
                st |= STATUS_CLAMPED
                pi = sat(pi, pmin, pmax)
            acc = rot[m, i, 0] * kt[0] + rot[m, i, 1] * kt[1] + rot[m, i, 2] * kt[2]
            centre[m, i] = pi - rshift(acc, ONE_BITS + gt)
        status[m] = np.uint8(st)


@nb.njit(cache=True, inline="always")
def _mat_mul(A, B, out):
    """out = A B for 3 x 3 Q30 int64 matrices, each entry rounded once (rshift 30)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = rshift(A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j], ONE_BITS)


@nb.njit(cache=True)
def r03_int(codes, ks, ko, gs, revolute, ident, pre, atan, R, tmp, th, act, cs, sn):
    """R03 (Q30) of the table's joint codes: pre0 Rz(th1) pre1 Rz(th2) pre2 Rz(th3) pre3 into ``R``.

    th_j (BAM) = rshift(ks_j code_j + ko_j, gs); a prismatic joint (revolute 0) has no Rz.  Where pre_k is
    the identity (``ident[k]``; exactly ONE I in Q30) it is not multiplied (the product would be exact),
    and two revolute joints k-1, k on either side of it turn as one: Rz(th_{k-1}) Rz(th_k) = Rz(th_{k-1} + th_k),
    the sum exact in BAM (parallel axes, e.g. the PUMA's shoulder and elbow).  ``tmp`` (3, 3), ``th``, ``cs``,
    ``sn`` (3,) int64 and ``act`` (3,) bool are scratch.  The sines and cosines of the turning joints are
    :func:`sincos`'s.
    """
    for k in range(3):
        th[k] = 0
        act[k] = False
        if revolute[k]:
            th[k] = rshift(ks[k] * np.int64(codes[k]) + ko[k], gs)
            act[k] = True
    for k in range(2):
        if act[k] and act[k + 1] and ident[k + 1]:
            th[k + 1] += th[k]
            act[k] = False
    for k in range(3):
        if act[k]:
            cs[k], sn[k] = sincos(th[k])
    for i in range(3):
        for j in range(3):
            R[i, j] = pre[0, i, j]
    for k in range(3):
        if act[k]:
            c, s = cs[k], sn[k]
            for i in range(3):
                r0, r1 = R[i, 0], R[i, 1]
                R[i, 0] = rshift(r0 * c + r1 * s, ONE_BITS)
                R[i, 1] = rshift(r1 * c - r0 * s, ONE_BITS)
        if not ident[k + 1]:
            _mat_mul(R, pre[k + 1], tmp)
            for i in range(3):
                for j in range(3):
                    R[i, j] = tmp[i, j]


@nb.njit(cache=True)
def wrist_euler(R03, rot, H, sb, atan):
    """(a, b, c): the ZYZ angles (BAM) of M = R03^T rot H^T on the branch of sign(sin b) = sb (+-1).

    Only M's third column and row are formed: u = rot h (h = H's third row), (m13, m23, m33) = R03^T u;
    w = R03[:, 2]^T rot, (m31, m32) = first two entries of H w.  Each entry one rshift 30.
    """
    u0 = rshift(rot[0, 0] * H[2, 0] + rot[0, 1] * H[2, 1] + rot[0, 2] * H[2, 2], ONE_BITS)
    u1 = rshift(rot[1, 0] * H[2, 0] + rot[1, 1] * H[2, 1] + rot[1, 2] * H[2, 2], ONE_BITS)
    u2 = rshift(rot[2, 0] * H[2, 0] + rot[2, 1] * H[2, 1] + rot[2, 2] * H[2, 2], ONE_BITS)
    m13 = rshift(R03[0, 0] * u0 + R03[1, 0] * u1 + R03[2, 0] * u2, ONE_BITS)
    m23 = rshift(R03[0, 1] * u0 + R03[1, 1] * u1 + R03[2, 1] * u2, ONE_BITS)
    m33 = rshift(R03[0, 2] * u0 + R03[1, 2] * u1 + R03[2, 2] * u2, ONE_BITS)
    w0 = rshift(R03[0, 2] * rot[0, 0] + R03[1, 2] * rot[1, 0] + R03[2, 2] * rot[2, 0], ONE_BITS)
    w1 = rshift(R03[0, 2] * rot[0, 1] + R03[1, 2] * rot[1, 1] + R03[2, 2] * rot[2, 1], ONE_BITS)
    w2 = rshift(R03[0, 2] * rot[0, 2] + R03[1, 2] * rot[1, 2] + R03[2, 2] * rot[2, 2], ONE_BITS)
    m31 = rshift(w0 * H[0, 0] + w1 * H[0, 1] + w2 * H[0, 2], ONE_BITS)
    m32 = rshift(w0 * H[1, 0] + w1 * H[1, 1] + w2 * H[1, 2], ONE_BITS)
    a, r = atan2m(sb * m23, sb * m13, atan)
    c, _ = atan2m(sb * m32, -sb * m31, atan)
    b, _ = atan2m(sb * r, m33, atan)
    return a, b, c


@nb.njit(cache=True, inline="always")
def wrist_joints(e, sign, const, lo, hi, q):
    """q_j = wrap(sign_j e_j + const_j) moved by one turn into [lo_j, hi_j] where that lands it inside;
    writes ``q`` (3,) BAM and returns True when every joint is inside its limits."""
    inside = True
    for j in range(3):
        v = wrap(sign[j] * e[j] + const[j])
        if v < lo[j] or v > hi[j]:
            if lo[j] <= v + TURN <= hi[j]:
                v += TURN
            elif lo[j] <= v - TURN <= hi[j]:
                v -= TURN
            else:
                inside = False
        q[j] = v
    return inside


@nb.njit(cache=True)
def wrist_lookup(codes, status_in, rot, ks, ko, gs, revolute, ident, pre, H, sb, fallback, band, sign, const, lo, hi,
                 kc, kd, gc, cmax, atan, out, status):
    """Steps (c) and (d): joints 4-6 codes ``out`` (M, 3) and the status of each pose (bits of the module).

    ``codes`` (M, 3) the table's joint codes, ``status_in`` (M,) the bits so far.  The Euler angles e of the
    branch ``sb`` give q (:func:`wrist_joints`); with ``fallback`` a pose whose q leaves a limit takes the
    other branch (a + pi, -b, c + pi) when that one is inside; if neither is, STATUS_LIMIT (with the branch sb's q).
    code_j = sat(rshift(q_j kc_j - kd_j, gc_j), 0, cmax_j).  Singular when min(|b|, pi - |b|) < band.
    """
    R03 = np.empty((3, 3), dtype=np.int64)
    tmp = np.empty((3, 3), dtype=np.int64)
    th = np.empty(3, dtype=np.int64)
    act = np.empty(3, dtype=np.bool_)
    cs = np.empty(3, dtype=np.int64)
    sn = np.empty(3, dtype=np.int64)
    e = np.empty(3, dtype=np.int64)
    q = np.empty(3, dtype=np.int64)
    q2 = np.empty(3, dtype=np.int64)
    for m in range(codes.shape[0]):
        r03_int(codes[m], ks, ko, gs, revolute, ident, pre, atan, R03, tmp, th, act, cs, sn)
        e[0], e[1], e[2] = wrist_euler(R03, rot[m], H, sb, atan)
        st = np.int64(status_in[m])
        ab = abs(e[1])
        if ab < band or HALF - ab < band:
            st |= STATUS_SINGULAR
        inside = wrist_joints(e, sign, const, lo, hi, q)
        if not inside and fallback:
            # the other branch: a + pi, c + pi and -b exactly, -b = atan2(-sb r, m33) bit for bit (:func:`atan2m`
            # is odd in y modulo a turn; docs/pose.md section 3): no fourth arctangent
            e[0], e[1], e[2] = wrap(e[0] + HALF), wrap(-e[1]), wrap(e[2] + HALF)
            if wrist_joints(e, sign, const, lo, hi, q2):
                inside = True
                q[0], q[1], q[2] = q2[0], q2[1], q2[2]
        if not inside:
            st |= STATUS_LIMIT
        for j in range(3):
            out[m, j] = sat(rshift(q[j] * kc[j] - kd[j], gc[j]), 0, cmax[j])
        status[m] = np.uint8(st)
