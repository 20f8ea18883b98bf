"""The emulated controller: the table lookup as the chip runs it, reading fields out of the image.

:func:`lookup_reference` is the slow, obvious pure-Python text of the
generated C (``firmware_model/templates/lookup.c.in``): the same statements
in the same order, with every intermediate checked against the C type the
range analysis (:mod:`firmware_model.ranges`) chose for it.  Read the two
side by side:

===========================================  ==============================================
Python (this module)                         C (NAME.c)
===========================================  ==============================================
``get_bits(img, bit, r)``                    ``static uint32_t get_bits(uint32_t bit, ...)``
``read_w / read_theta / read_A``             ``RD_W / RD_TH / RD_A`` (static inline)
``clamp(v)``                                 ``if (v < 0) ... else if (v > XMAX) ...``
``axis_winner``                              ``axis0 / axis1 / axis2``
``exact_winner``                             ``exact_winner``
``joint``                                    ``joint0 / joint1 / joint2``
===========================================  ==============================================

The arithmetic is the core's (``fixedpoint_som._lookup_kernels``, steps 1-5)
with two rewrites that are exact identities, so the result is bit-identical:

* the nearest-code walk compares ``|q - W[k-1]| <= |q - W[k]|``; since
  W[k-1] < W[k] this is ``2 q <= W[k-1] + W[k]`` (and ``<`` for the upward
  step becomes ``2 q > W[k] + W[k+1]``), computed in uint32 (2 X < 2**32);
  the upward walk is not skipped after a downward move (the core skips it):
  its first test is then false by the last downward test, so nothing changes;
  the walk keeps W[k], which on a product lattice is the winner's w_c,a, so
  d_a = q_a - W_a[k] needs no second read;
* clamping tests ``(q0 | q1 | q2) > X`` on the inputs converted to uint32
  (X = 2**r_w - 1 is all ones, and a negative value converts to >= 2**31 > X),
  saturation ``(uintN_t)t > T``: one comparison each on the common path;
* the grid start ``(q n) >> r_w`` is at most n - 1 for q <= 2**r_w - 1, so
  the core's clamp of k is never active and is left out;
* round half up ``floor((acc + 2**(s-1)) / 2**s)`` is computed as
  ``((acc + h) mod 2**b) >> s  -  B >> s`` with h = 2**(s-1) + B, B a multiple
  of 2**s with acc + h >= 0 for every acc the formats allow (ranges.py).

:func:`lookup` runs the numba twin (``_controller_kernels``) on many inputs.
"""
from __future__ import annotations

import numpy as np

from . import _controller_kernels as CK
from .memory import Image, build_image
from .ranges import Plan, analyse

STATUS_CLAMPED = 1      # as fixedpoint_som.lookup.STATUS_CLAMPED
STATUS_SATURATED = 2    # as fixedpoint_som.lookup.STATUS_SATURATED
_LAYOUT_CODE = {"bitpacked": CK.BITPACKED, "words": CK.WORDS, "native": CK.NATIVE}


class Controller:
    """An image plus its range plan: what the generated C holds.

    Parameters
    ----------
    table : fixedpoint_som.table.FixedTable
    layout : {'bitpacked', 'words', 'native'}
    word_bits : {8, 16, 32}
    search : {'grid', 'exact'}
    acc_bits : {32, 64}
        Widest accumulator the target allows (see :func:`firmware_model.ranges.analyse`).
    """

    def __init__(self, table, layout: str = "bitpacked", word_bits: int = 32, search: str = "grid",
                 acc_bits: int = 64):
        self.table = table
        self.plan: Plan = analyse(table, search, acc_bits)
        self.image: Image = build_image(table, layout, word_bits)
        self.layout = self.image.layout
        self.shape = tuple(int(v) for v in table.shape)
        self.search = search
        self._lists = {k: [int(v) for v in a] for k, a in self.image.arrays.items()}
        self._P = kernel_params(self)
        secs = [self.image.arrays[self.layout.section(k).name].astype(np.int64) for k in ("w", "theta", "A")]
        self._k_arrays = tuple(np.ascontiguousarray(a) for a in secs)

    # ------------------------------------------------------------------ fast path
    def lookup(self, x_raw) -> tuple[np.ndarray, np.ndarray]:
        """Joint codes (M, 3) int64 and status (M,) uint8 of int32 raw inputs ``x_raw`` (M, 3)."""
        x = _inputs(x_raw)
        out = np.empty(x.shape, dtype=np.int64)
        status = np.empty(x.shape[0], dtype=np.uint8)
        iw, it, ia = self._k_arrays
        CK.lookup_batch(self._P, iw, it, ia, x, out, status)
        return out, status

    # ------------------------------------------------------------- slow reference
    def lookup_reference(self, x_raw) -> tuple[np.ndarray, np.ndarray]:
        """The same, one query at a time in pure Python (the text of the C)."""
        x = _inputs(x_raw)
        out = np.empty(x.shape, dtype=np.int64)
        status = np.empty(x.shape[0], dtype=np.uint8)
        for m in range(x.shape[0]):
            t, s = lookup_one(self, [int(v) for v in x[m]])
            out[m] = t
            status[m] = s
        return out, status


def _inputs(x_raw) -> np.ndarray:
    x = np.asarray(x_raw)
    if x.ndim == 1:
        x = x.reshape(1, -1)
    if x.ndim != 2 or x.shape[1] != 3 or x.dtype.kind not in "iu":
        raise ValueError(f"raw inputs must be integers of shape (M, 3), got {x.dtype} {x.shape}")
    if x.size and (x.min() < -(1 << 31) or x.max() > (1 << 31) - 1):
        raise ValueError("raw inputs of the C API are int32_t: values outside [-2^31, 2^31 - 1]")
    return np.ascontiguousarray(x, dtype=np.int64)


def kernel_params(ctl: Controller) -> np.ndarray:
    lay = ctl.layout
    P = np.zeros(CK.NPARAM, dtype=np.int64)
    P[CK.LAYOUT] = _LAYOUT_CODE[lay.name]
    P[CK.WBITS] = lay.word_bits
    P[CK.N0:CK.N0 + 3] = ctl.shape
    P[CK.RW] = lay.r_w
    P[CK.XMAX] = (1 << lay.r_w) - 1
    P[CK.BPN] = lay.bits_per_neuron
    P[CK.GRID] = 1 if ctl.plan.grid else 0
    P[CK.R_KIND:CK.R_KIND + 3] = (lay.r_w, lay.r_theta, lay.r_A)
    if lay.name == "words":
        P[CK.PER_KIND:CK.PER_KIND + 3] = [lay.section(k).per_word for k in ("w", "theta", "A")]
    P[CK.PREFIX:CK.PREFIX + 15] = lay.field_prefix()
    for i, r in enumerate(ctl.plan.rows):
        P[CK.ROW + 5 * i:CK.ROW + 5 * i + 4] = (r.shift, r.bits, r.half_bias, r.bias_q)
    P[CK.TMAX] = (1 << lay.r_theta) - 1
    P[CK.NNEUR] = lay.N
    return P


# ---------------------------------------------------------------------------------------
# The reference: one query, statement for statement the generated C.

def _chk(v: int, bits: int, signed: bool, what: str) -> int:
    """Check that ``v`` is representable in the C type the range plan chose (else the plan is wrong)."""
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
    if not lo <= v <= hi:
        raise AssertionError(f"{what} = {v} overflows {'' if signed else 'u'}int{bits}_t")
    return v


def get_bits(img: list, bit: int, r: int, W: int) -> int:
    """C: ``v = IMG[bit / W] >> (bit % W); got = W - off; while (got < r) v |= next << got;``"""
    idx = bit // W
    off = bit % W
    v = img[idx] >> off
    got = W - off
    while got < r:
        idx += 1
        v |= (img[idx] << got) & 0xFFFFFFFF      # (uint32_t) of the shifted word
        got += W
    return v & ((1 << r) - 1)


_PREFIX: dict = {}


def _field(ctl: Controller, kind: str, j: int, c: int, k: int) -> int:
    lay = ctl.layout
    r = {"w": lay.r_w, "theta": lay.r_theta, "A": lay.r_A}[kind]
    sec = lay.section(kind)
    img = ctl._lists[sec.name]
    if lay.name == "bitpacked":
        prefix = _PREFIX.setdefault(lay, lay.field_prefix())
        return get_bits(img, _chk(c * lay.bits_per_neuron + prefix[k], 32, False, "bit"), r, lay.word_bits)
    if lay.name == "words":
        return (img[j // sec.per_word] >> ((j % sec.per_word) * r)) & ((1 << r) - 1)
    return img[j]


def read_w(ctl, c, a):
    return _field(ctl, "w", 3 * c + a, c, a)


def read_theta(ctl, c, i):
    return _field(ctl, "theta", 3 * c + i, c, 3 + i)


def read_A(ctl, c, i, j):
    v = _field(ctl, "A", 9 * c + 3 * i + j, c, 6 + 3 * i + j)
    if ctl.layout.name == "native":
        return v
    s = 1 << (ctl.layout.r_A - 1)
    return (v ^ s) - s                           # C: (int32_t)(v ^ S) - (int32_t)S


def axis_code(ctl, a, k):
    n0, n1, n2 = ctl.shape
    return read_w(ctl, k * n1 * n2, 0) if a == 0 else (read_w(ctl, k * n2, 1) if a == 1 else read_w(ctl, k, 2))


def axis_winner(ctl, a, q):
    """C: ``static uint32_t axisA(uint32_t q, uint32_t *wq)``: (k, W_a[k])."""
    n = ctl.shape[a]
    k = _chk(q * n, ctl.plan.start_bits[a], False, "q*n") >> ctl.layout.r_w
    q2 = _chk(2 * q, 32, False, "2q")
    wk = axis_code(ctl, a, k)
    while k > 0 and q2 <= _chk((wn := axis_code(ctl, a, k - 1)) + wk, 32, False, "W+W"):
        k -= 1
        wk = wn
    while k < n - 1 and q2 > _chk((wn := axis_code(ctl, a, k + 1)) + wk, 32, False, "W+W"):
        k += 1
        wk = wn
    return k, wk


def exact_winner(ctl, q0, q1, q2):
    best, bd = 0, 0
    db = ctl.plan.dist_bits
    for c in range(ctl.layout.N):
        e0 = q0 - read_w(ctl, c, 0)            # C: uint32_t e = q >= w ? q - w : w - q
        e1 = q1 - read_w(ctl, c, 1)
        e2 = q2 - read_w(ctl, c, 2)
        dist = _chk(e0 * e0 + e1 * e1 + e2 * e2, db, False, "dist")
        if c == 0 or dist < bd:
            bd = dist
            best = c
    return best


def joint(ctl, c, i, d0, d1, d2):
    row = ctl.plan.rows[i]
    b = row.bits
    acc = 0
    for j, d in enumerate((d0, d1, d2)):
        acc = _chk(acc + _chk(read_A(ctl, c, i, j) * d, b, True, "A*d"), b, True, "acc")
    if row.shift > 0:
        u = _chk(acc + row.half_bias, b, False, "u")   # C: (uintN_t)acc + H  (no wrap: checked)
        delta = (u >> row.shift) - row.bias_q
    elif row.shift == 0:
        delta = acc
    else:
        delta = acc * (1 << -row.shift)
    t = _chk(read_theta(ctl, c, i) + _chk(delta, b, True, "delta"), b, True, "t")
    tmax = (1 << ctl.layout.r_theta) - 1
    if (t & ((1 << b) - 1)) > tmax:              # C: (uintN_t)t > TMAX
        return (0 if t < 0 else tmax), STATUS_SATURATED
    return t, 0


def lookup_one(ctl: Controller, x_raw: list) -> tuple[list, int]:
    """C: ``int NAME_lookup(const int32_t x_raw[3], int32_t theta_raw[3])``."""
    xmax = (1 << ctl.layout.r_w) - 1
    st = 0
    q = [_chk(v, 32, True, "x_raw") & 0xFFFFFFFF for v in x_raw]     # C: (uint32_t)x_raw[a]
    if (q[0] | q[1] | q[2]) > xmax:                # X = 2^r_w - 1: some q > X (negative: >= 2^31)
        st = STATUS_CLAMPED
        q = [0 if v < 0 else (xmax if v > xmax else v) for v in x_raw]   # clamp_pos
    if ctl.plan.grid:
        (i, w0), (j, w1), (k, w2) = (axis_winner(ctl, a, q[a]) for a in range(3))
        c = (i * ctl.shape[1] + j) * ctl.shape[2] + k
    else:
        c = exact_winner(ctl, *q)
        w0, w1, w2 = (read_w(ctl, c, a) for a in range(3))
    d = [_chk(q[a] - w, 32, True, "d") for a, w in enumerate((w0, w1, w2))]
    theta = []
    for i in range(3):
        t, f = joint(ctl, c, i, *d)
        theta.append(t)
        st |= f
    return theta, st
