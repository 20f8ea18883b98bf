"""The emulated controller: the table lookup as the chip runs it, reading fields out of the image.

One text, run two ways.  The functions below (``get_bits`` ... ``lookup_batch``,
listed in :data:`TEXT`) are the obvious text of the generated C
(``firmware_model/templates/lookup.c.in`` and :mod:`firmware_model.codegen`):
the same statements in the same order.

* As defined here they are the slow **reference**: Python integers (exact,
  unbounded) and every intermediate checked by :func:`chk` against the C type
  the range analysis (:mod:`firmware_model.ranges`) chose for it;
* :func:`compile_text` gives the same code objects new globals, in which the
  three primitives below are their numba forms and the text's names are the
  compiled functions, and ``njit(cache=True)``-s each: :data:`FAST`, the
  **fast path** (``FAST.lookup_batch``), where :func:`chk` is the identity.

The arithmetic primitives, each with its Python and its numba form:

==================  ================================  ===========================================
primitive           Python (reference)                numba (fast path)
==================  ================================  ===========================================
``chk(v, b, s, _)`` ``v``, after checking it fits     ``v``
                    the b-bit (un)signed C type
``biased_shift``    ``chk(acc + h, b, False) >> s``   ``int64((uint64(acc) + h) >> s)``: the sum
                                                      modulo 2**64, exact since the range plan
                                                      shows 0 <= acc + h < 2**b
``sum_squares``     ``chk(e0^2 + e1^2 + e2^2, b)``    ``uint64(e0^2) + uint64(e1^2) + uint64(e2^2)``
                                                      (each square < 2**62, the sum < 2**64)
==================  ================================  ===========================================

Every other intermediate is, over the ranges the plan allows, an int64 in the
fast path (the plan refuses any row whose values need more than 64 bits): the
two arithmetics give the same integers.  The parameters travel as one
:class:`ControllerView` (built once per :class:`Controller`, one instance per
arithmetic: Python ints and lists, or numpy scalars and int64 arrays).

Read the text side by side with the C:

===========================================  ==============================================
Python (this module)                         C (NAME.c)
===========================================  ==============================================
``get_bits(img, at, bit, r, W)``             ``static uint32_t get_bits(uint32_t bit, ...)``
``read_w / read_theta / read_A``             ``rd_w / rd_th / rd_a`` (static)
``clamp_pos(x, xmax)``                       ``clamp_pos``
``axis_winner``                              ``axis0 / axis1 / axis2``
``indexed_winner``                           ``exact_winner`` (exact search, bucket index)
``exact_winner``                             ``exact_winner`` (brute force)
``joint``                                    ``joint0 / joint1 / ... / joint(J-1)``
``lookup_one``                               ``NAME_lookup``
===========================================  ==============================================

The arithmetic is the core's (``fixedpoint_som.lookup``, steps 1-5)
with rewrites that are exact identities, so the result is bit-identical:

* the nearest-code walk compares ``|q - W[k-1]| <= |q - W[k]|``; since
  W[k-1] < W[k] this is ``2 q <= W[k-1] + W[k]`` (and ``<`` for the upward
  step becomes ``2 q > W[k] + W[k+1]``), computed in uint32 (2 X < 2**32);
  for q < W[k] only the downward walk can move, for q >= W[k] only the upward
  one; the walk keeps W[k], which on a product lattice is the winner's w_c,a,
  so d_a = q_a - W_a[k] needs no second read;
* clamping tests ``(q0 | q1 | q2) > X`` on the inputs converted to uint32
  (X = 2**r_w - 1 is all ones, and a negative value converts to >= 2**31 > X),
  saturation ``(uintN_t)t > T``, i.e. ``t < 0 or t > T`` for a signed t: one
  comparison each on the common path;
* the grid start ``(q n) >> r_w`` is at most n - 1 for q <= 2**r_w - 1, so
  the core's clamp of k is never active and is left out;
* round half up ``floor((acc + 2**(s-1)) / 2**s)`` is computed as
  ``((acc + h) mod 2**b) >> s  -  B >> s`` with h = 2**(s-1) + B, B a multiple
  of 2**s with acc + h >= 0 for every acc the formats allow (ranges.py).
"""
from __future__ import annotations

import types
from typing import NamedTuple

import numpy as np
from numba import njit

from fixedpoint_som.lookup import raw_codes

from . import convert as cv
from .memory import Image, build_image
from .ranges import Plan, analyse

STATUS_CLAMPED = cv.STATUS_CLAMPED        # as fixedpoint_som.lookup.STATUS_CLAMPED
STATUS_SATURATED = cv.STATUS_SATURATED    # as fixedpoint_som.lookup.STATUS_SATURATED
STATUS_OUTSIDE = cv.STATUS_OUTSIDE        # entries in physical units: target outside the cube or not a number
BITPACKED, WORDS, NATIVE = 0, 1, 2
_LAYOUT_CODE = {"bitpacked": BITPACKED, "words": WORDS, "native": NATIVE}
_KINDS = ("w", "theta", "A")


class ControllerView(NamedTuple):
    """Everything the lookup text reads: the image arrays and the widths, as one value.

    Two instances per controller hold the same numbers: ``python`` (Python ints,
    images as lists: the reference) and ``fast`` (numpy scalars, images as int64
    arrays: what numba is given).
    """

    layout: int             # BITPACKED, WORDS or NATIVE
    word_bits: int          # W, bits per word of the bitpacked stream
    n: tuple                # lattice (n0, n1, n2)
    N: int                  # neurons
    r: tuple                # field widths (r_w, r_theta, r_A)
    J: int                  # joints per neuron (3: the paper's table)
    xmax: int               # X = 2**r_w - 1
    tmax: int               # T = 2**r_theta - 1
    bpn: int                # bits per neuron (5.1), bitpacked
    per_word: tuple         # fields per word of w, theta, A (words layout; else 1)
    prefix: tuple           # bit offset P_k of field k in a neuron (3 + 4 J, bitpacked)
    grid: bool              # grid search (else exact or brute)
    indexed: bool           # exact search through the bucket index (else brute force, when not grid)
    start_bits: tuple       # C width of q_a * n_a per axis (grid; else 0)
    dist_bits: int          # C width of the squared distance (exact/brute; else 0)
    ix_shift: int           # bucket edge 2^k of the index (indexed; else 0)
    ix_dims: tuple          # buckets per axis (indexed; else (1, 1, 1))
    ix_start: object        # per bucket: first candidate (B + 1 entries)
    ix_cand: object         # candidate neuron indices
    shift: tuple            # per joint row: s_i
    bits: tuple             # per joint row: 32 or 64
    half_bias: tuple        # per joint row: h_i = 2**(s-1) + B_i (uint64 in the fast view)
    bias_q: tuple           # per joint row: B_i >> s_i
    base: tuple             # where the section of w, theta, A starts in ``img`` (all 0 when bitpacked)
    img: object             # the image sections back to back, one element per word/field


def controller_view(image: Image, plan: Plan | None = None, fast: bool = True) -> ControllerView:
    """The view of ``image`` looked up as ``plan`` says (``None``: field reading only).

    ``fast`` gives numpy scalars and int64 arrays (for numba), else Python ints and lists.
    """
    lay = image.layout
    num = np.int64 if fast else int
    starts, words = {}, []                  # the bitpacked stream is one section for all three kinds
    for kind in _KINDS:
        s = lay.section(kind).name
        if s not in starts:
            starts[s] = len(words)
            words += [int(v) for v in image.arrays[s]]
    base = tuple(starts[lay.section(kind).name] for kind in _KINDS)
    img = np.array(words, dtype=np.int64) if fast else words
    per_word = tuple(lay.section(k).per_word if lay.name == "words" else 1 for k in _KINDS)
    if plan is None:
        grid, start_bits, dist_bits, rows, ix = False, (0, 0, 0), 0, (), None
    else:
        grid, start_bits, dist_bits, rows = plan.grid, plan.start_bits or (0, 0, 0), plan.dist_bits, plan.rows
        ix = plan.index
    if ix is None:
        ix_shift, ix_dims, ix_start, ix_cand = 0, (1, 1, 1), [0, 0], [0]
    else:
        ix_shift, ix_dims = ix.shift, ix.dims
        ix_start, ix_cand = [int(v) for v in ix.start], [int(v) for v in ix.cand]
    if fast:
        ix_start, ix_cand = np.array(ix_start, dtype=np.int64), np.array(ix_cand, dtype=np.int64)
    J = lay.joints
    shift = tuple(r.shift for r in rows) or (0,) * J
    bits = tuple(r.bits for r in rows) or (64,) * J
    half = tuple(r.half_bias for r in rows) or (0,) * J
    bias_q = tuple(r.bias_q for r in rows) or (0,) * J
    n = plan.shape if plan is not None else (lay.N, 1, 1)

    def ints(t):
        return tuple(num(v) for v in t)
    return ControllerView(
        _LAYOUT_CODE[lay.name], num(lay.word_bits), ints(n), num(lay.N), ints((lay.r_w, lay.r_theta, lay.r_A)), num(J),
        num((1 << lay.r_w) - 1), num((1 << lay.r_theta) - 1), num(lay.bits_per_neuron), ints(per_word),
        ints(lay.field_prefix()), bool(grid), ix is not None, ints(start_bits), num(dist_bits), num(ix_shift),
        ints(ix_dims), ix_start, ix_cand, ints(shift), ints(bits),
        tuple((np.uint64 if fast else int)(h) for h in half), ints(bias_q), ints(base), img)


class Controller:
    """An image plus its range plan: what the generated C holds.

    Parameters
    ----------
    table : fixedpoint_som.table.FixedTable
    layout : {'bitpacked', 'words', 'native'}
    word_bits : {8, 16, 32}
    search : {'auto', 'grid', 'exact', 'brute'}
        Winner search (see :func:`firmware_model.ranges.analyse`): exact scans a static
        bucket index's candidate list, brute every neuron; both give brute force's winner.
    acc_bits : {32, 64}
        Widest accumulator the target allows (see :func:`firmware_model.ranges.analyse`).
    index_shift : int, optional
        Bucket edge 2^k of the exact search's index.
    """

    def __init__(self, table, layout: str = "bitpacked", word_bits: int = 32, search: str = "auto",
                 acc_bits: int = 64, index_shift: int | None = None):
        self.table = table
        self.plan: Plan = analyse(table, search, acc_bits, index_shift)
        search = self.plan.search
        self.image: Image = build_image(table, layout, word_bits)
        self.layout = self.image.layout
        self.shape = tuple(int(v) for v in table.shape)
        self.search = search
        self.view = controller_view(self.image, self.plan, fast=True)
        self.reference_view = controller_view(self.image, self.plan, fast=False)

    def lookup(self, x_raw) -> tuple[np.ndarray, np.ndarray]:
        """Joint codes (M, J) int64 and status (M,) uint8 of int32 raw inputs ``x_raw`` (M, 3): the fast path."""
        return _run(lookup_batch_jit, self.view, x_raw)

    def lookup_reference(self, x_raw) -> tuple[np.ndarray, np.ndarray]:
        """The same, the same text run in pure Python with every intermediate range-checked."""
        return _run(lookup_batch, self.reference_view, x_raw)

    def lookup_metres(self, x_m, precision: str = "float") -> tuple[np.ndarray, np.ndarray]:
        """``NAME_lookup_f`` (precision 'float') or ``NAME_lookup_d`` ('double'), bit for bit.

        Angles (M, J) in float32 / float64 and status (M,) uint8, OUTSIDE|CLAMPED for a target
        outside the cube, NaN or infinite (see :mod:`firmware_model.convert`).
        """
        dt = {"float": np.float32, "double": np.float64}[precision]
        f = self.table.fmt
        q, st = cv.codes_from_metres(x_m, [p.offset for p in f.positions], f.positions[0].scale, f.r_w, dt)
        codes, st2 = self.lookup(q)
        return cv.angles_from_codes(codes, f.joints, dt), st | st2

    def lookup_um(self, x_um) -> tuple[np.ndarray, np.ndarray]:
        """``NAME_lookup_um``, bit for bit: µrad (M, J) int64 of int32 µm targets, and the status."""
        f = self.table.fmt
        q, st = cv.codes_from_um(x_um, self.um_axes, f.r_w)
        codes, st2 = self.lookup(q)
        return cv.urad_from_codes(codes, self.urad_joints), st | st2

    @property
    def um_axes(self):
        f = self.table.fmt
        return tuple(cv.um_axis(p.offset, p.scale, f.r_w) for p in f.positions)

    @property
    def urad_joints(self):
        f = self.table.fmt
        return tuple(cv.urad_joint(j.offset, j.scale, f.r_theta) for j in f.joints)


def _run(batch, view, x_raw) -> tuple[np.ndarray, np.ndarray]:
    x = raw_codes(x_raw, width=32)     # the C API's int32_t inputs: the lookup's one validation
    out = np.empty((x.shape[0], int(view.J)), dtype=np.int64)
    status = np.empty(x.shape[0], dtype=np.uint8)
    batch(view, x, out, status)
    return out, status


# ---------------------------------------------------------------------------------------
# The arithmetic primitives: Python (checked, exact) and numba (int64 / uint64) forms.

def chk(v, bits, signed, what):
    """``v``, checked to be representable in the C type the range plan chose (else the plan is wrong)."""
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
    if not lo <= v <= hi:
        raise AssertionError(f"{what} = {v} overflows {'' if signed else 'u'}int{bits}_t")
    return v


def biased_shift(acc, h, s, bits):
    """C: ``((uintN_t)acc + H) >> s``: the biased accumulator (never wraps: checked) shifted right."""
    return chk(acc + h, bits, False, "u") >> s


def sum_squares(e0, e1, e2, bits):
    """C: ``(uintN_t)e0 * e0 + (uintN_t)e1 * e1 + (uintN_t)e2 * e2``: the squared distance."""
    return chk(e0 * e0 + e1 * e1 + e2 * e2, bits, False, "dist")


@njit(cache=True, inline="always")
def chk_fast(v, bits, signed, what):
    """:func:`chk` compiled: the identity (the checks were made by the reference)."""
    return v


@njit(cache=True, inline="always")
def biased_shift_fast(acc, h, s, bits):
    """:func:`biased_shift` on int64 ``acc`` and uint64 ``h``: the sum modulo 2**64, exact by the plan."""
    return np.int64((np.uint64(acc) + h) >> np.uint64(s))


@njit(cache=True, inline="always")
def sum_squares_fast(e0, e1, e2, bits):
    """:func:`sum_squares` on int64 ``e`` (|e| < 2**31): uint64 squares, sum < 2**64."""
    return np.uint64(e0 * e0) + np.uint64(e1 * e1) + np.uint64(e2 * e2)


# ---------------------------------------------------------------------------------------
# The text: one query, statement for statement the generated C.

def get_bits(img, at, bit, r, W):
    """C: ``v = IMG[bit / W] >> (bit % W); got = W - off; while (got < r) v |= next << got;``

    (``IMG`` starts at element ``at`` of ``img``.)
    """
    idx = at + bit // W
    off = bit % W
    v = img[idx] >> off
    got = W - off
    while got < r:
        idx += 1
        v |= (img[idx] << got) & 0xFFFFFFFF      # (uint32_t) of the shifted word
        got += W
    return v & ((1 << r) - 1)


def get_field(v, kind, j, c, k):
    """Element j of array ``kind`` (0 w, 1 theta, 2 A) = field k of neuron c, as a bit pattern."""
    r = v.r[kind]
    at = v.base[kind]
    if v.layout == BITPACKED:
        return get_bits(v.img, at, chk(c * v.bpn + v.prefix[k], 32, False, "bit"), r, v.word_bits)
    if v.layout == WORDS:
        per = v.per_word[kind]
        return (v.img[at + j // per] >> ((j % per) * r)) & ((1 << r) - 1)
    return v.img[at + j]


def read_w(v, c, a):
    return get_field(v, 0, 3 * c + a, c, a)


def read_theta(v, c, i):
    return get_field(v, 1, v.J * c + i, c, 3 + i)


def read_A(v, c, i, j):
    p = get_field(v, 2, 3 * v.J * c + 3 * i + j, c, 3 + v.J + 3 * i + j)
    if v.layout == NATIVE:
        return p
    s = 1 << (v.r[2] - 1)
    return (p ^ s) - s                           # C: (int32_t)(v ^ S) - (int32_t)S


def axis_code(v, a, k):
    """W_a[k]: coordinate a of the prototype at lattice index k along axis a."""
    if a == 0:
        return read_w(v, k * v.n[1] * v.n[2], 0)
    if a == 1:
        return read_w(v, k * v.n[2], 1)
    return read_w(v, k, 2)


def axis_winner(v, a, q):
    """C: ``static uint32_t axisA(uint32_t q, uint32_t *wq)``: (k, W_a[k])."""
    n = v.n[a]
    k = chk(q * n, v.start_bits[a], False, "q*n") >> v.r[0]
    q2 = chk(2 * q, 32, False, "2q")
    wk = axis_code(v, a, k)
    if q < wk:
        while k > 0:
            wn = axis_code(v, a, k - 1)
            if not q2 <= chk(wn + wk, 32, False, "W+W"):
                break
            k -= 1
            wk = wn
    else:
        while k < n - 1:
            wn = axis_code(v, a, k + 1)
            if not q2 > chk(wn + wk, 32, False, "W+W"):
                break
            k += 1
            wk = wn
    return k, wk


def distance(v, c, q0, q1, q2):
    e0 = q0 - read_w(v, c, 0)                    # C: uint32_t e = q >= w ? q - w : w - q
    e1 = q1 - read_w(v, c, 1)
    e2 = q2 - read_w(v, c, 2)
    return sum_squares(e0, e1, e2, v.dist_bits)


def indexed_winner(v, q0, q1, q2):
    """C: ``exact_winner`` (indexed): the nearest of the bucket's candidates, in increasing index order.

    Every candidate list holds the winner of each point of its bucket (search_index.py), so
    this is brute force's winner, ties to the lowest index.
    """
    k = v.ix_shift
    b = chk(((q0 >> k) * v.ix_dims[1] + (q1 >> k)) * v.ix_dims[2] + (q2 >> k), 32, False, "bucket")
    p = v.ix_start[b]
    end = v.ix_start[b + 1]
    best = v.ix_cand[p]
    bd = distance(v, best, q0, q1, q2)
    p += 1
    while p < end:
        c = v.ix_cand[p]
        dist = distance(v, c, q0, q1, q2)
        if dist < bd:
            bd = dist
            best = c
        p += 1
    return best


def exact_winner(v, q0, q1, q2):
    """C: ``exact_winner`` (brute): the nearest prototype, ties to the lowest index."""
    best = 0
    bd = distance(v, 0, q0, q1, q2)
    for c in range(1, v.N):
        dist = distance(v, c, q0, q1, q2)
        if dist < bd:
            bd = dist
            best = c
    return best


def joint(v, c, i, d0, d1, d2):
    """C: ``jointI``: joint code of row i (4.1) and its saturation flag."""
    b = v.bits[i]
    s = v.shift[i]
    acc = chk(read_A(v, c, i, 0) * d0, b, True, "A*d")
    acc = chk(acc + chk(read_A(v, c, i, 1) * d1, b, True, "A*d"), b, True, "acc")
    acc = chk(acc + chk(read_A(v, c, i, 2) * d2, b, True, "A*d"), b, True, "acc")
    if s > 0:
        delta = biased_shift(acc, v.half_bias[i], s, b) - v.bias_q[i]
    elif s == 0:
        delta = acc
    else:
        delta = acc * (1 << -s)
    t = chk(read_theta(v, c, i) + chk(delta, b, True, "delta"), b, True, "t")
    if t < 0 or t > v.tmax:                      # C: (uintN_t)t > TMAX
        return (0 if t < 0 else v.tmax), STATUS_SATURATED
    return t, 0


def clamp_pos(x, xmax):
    return 0 if x < 0 else (xmax if x > xmax else x)


def lookup_one(v, x0, x1, x2, out):
    """C: ``int NAME_lookup(const int32_t x_raw[3], int32_t theta_raw[J])``: the J joint codes to ``out``; the status."""
    xmax = v.xmax
    st = 0
    q0 = chk(x0, 32, True, "x_raw") & 0xFFFFFFFF       # C: (uint32_t)x_raw[a]
    q1 = chk(x1, 32, True, "x_raw") & 0xFFFFFFFF
    q2 = chk(x2, 32, True, "x_raw") & 0xFFFFFFFF
    if (q0 | q1 | q2) > xmax:                    # X = 2^r_w - 1: some q > X (negative: >= 2^31)
        st = STATUS_CLAMPED
        q0 = clamp_pos(x0, xmax)
        q1 = clamp_pos(x1, xmax)
        q2 = clamp_pos(x2, xmax)
    if v.grid:
        i, w0 = axis_winner(v, 0, q0)
        j, w1 = axis_winner(v, 1, q1)
        k, w2 = axis_winner(v, 2, q2)
        c = (i * v.n[1] + j) * v.n[2] + k
    else:
        if v.indexed:
            c = indexed_winner(v, q0, q1, q2)
        else:
            c = exact_winner(v, q0, q1, q2)
        w0 = read_w(v, c, 0)
        w1 = read_w(v, c, 1)
        w2 = read_w(v, c, 2)
    d0 = chk(q0 - w0, 32, True, "d")
    d1 = chk(q1 - w1, 32, True, "d")
    d2 = chk(q2 - w2, 32, True, "d")
    for i in range(v.J):                         # C: theta_raw[i] = jointI(c, d0, d1, d2, &st)
        t, f = joint(v, c, i, d0, d1, d2)
        out[i] = t
        st |= f
    return st


def lookup_batch(v, x, out, status):
    """Lookup of raw int32 inputs ``x`` (M, 3) int64: codes to ``out`` (M, J), status to ``status`` (M,)."""
    for m in range(x.shape[0]):
        status[m] = lookup_one(v, int(x[m, 0]), int(x[m, 1]), int(x[m, 2]), out[m])


# ---------------------------------------------------------------------------------------
# The text compiled a second time.

TEXT = ("get_bits", "get_field", "read_w", "read_theta", "read_A", "axis_code", "axis_winner", "distance",
        "indexed_winner", "exact_winner", "joint", "clamp_pos", "lookup_one", "lookup_batch")
_INLINE = {"get_bits", "get_field", "read_w", "read_theta", "read_A", "axis_code", "distance", "clamp_pos"}


def compile_text(primitives: dict, jit=None) -> types.SimpleNamespace:
    """The functions of the text (:data:`TEXT`) with ``primitives`` (name -> function) in place of
    :func:`chk`, :func:`biased_shift` and :func:`sum_squares`.

    The same code objects get a globals dict in which the primitives and the text's own names
    are rebound; ``jit(name, function)`` (e.g. numba's njit) compiles each.  This module's
    functions are the instance with the Python primitives; :data:`FAST` the numba one.
    """
    g = dict(globals())
    g.update(primitives)
    out = {}
    for name in TEXT:
        f = globals()[name]
        fn = types.FunctionType(f.__code__, g, name, f.__defaults__)
        fn.__qualname__, fn.__doc__ = f.__qualname__, f.__doc__
        g[name] = out[name] = jit(name, fn) if jit is not None else fn
    return types.SimpleNamespace(**out)


def _njit(name, fn):
    return njit(cache=True, inline="always")(fn) if name in _INLINE else njit(cache=True)(fn)


FAST = compile_text({"chk": chk_fast, "biased_shift": biased_shift_fast, "sum_squares": sum_squares_fast}, _njit)
"""The text compiled by numba with the int64/uint64 primitives: ``FAST.lookup_batch`` is the fast path."""
lookup_batch_jit = FAST.lookup_batch
