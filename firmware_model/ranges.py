"""Worst-case range analysis of every intermediate of the integer lookup, and the C types it allows.

The lookup (see :mod:`firmware_model.controller`) on a target with 32-bit
``int`` computes, for clamped position codes q_a in [0, X], X = 2**r_w - 1:

=====================  ===============================================  ========================
intermediate           bound                                            type chosen
=====================  ===============================================  ========================
q_a * n_a  (grid)      [0, X n_a]                                       uint32 if < 2**32, else uint64
2 q_a, W_k + W_k+1     [0, 2 X]                                         uint32 (r_w <= 31)
d_a = q_a - w_c,a      |d| <= D (below)                                 int32
sum d_a**2 (brute)     [0, 3 X**2]                                      uint32 if < 2**32, else uint64
sum d_a**2 (exact)     [0, max candidate distance of the index]         uint32 if < 2**32, else uint64
A_ij d_j               |.| <= 2**(r_A-1) D                              acc type of row i
acc_i (partial sums)   |.| <= 3 2**(r_A-1) D                            int32 if it fits, else int64
u_i = acc_i + h_i      [h_i - ACC, h_i + ACC],  h_i = 2**(s_i-1) + B_i  unsigned of the acc width
delta_i = u_i>>s - B'  [floor((h - ACC)/2**s), floor((h + ACC)/2**s)]  acc type
t_i = theta + delta_i  [delta_lo, 2**r_theta - 1 + delta_hi]            acc type
=====================  ===============================================  ========================

D, the bound on the winner's offset: on a product lattice the exact bound from each
axis's Voronoi intervals (``fixedpoint_som.table.max_offset``); otherwise (a learned
table) the bound the static search index proves bucket by bucket
(:mod:`firmware_model.search_index`: the winner's offset on each axis is at most the
box's extent from the bucket's candidates and at most sqrt(D*), D* the smallest largest
squared distance from the box -- the winner's Voronoi cell within the bucket lies inside
that ball).  Both are exact computations on the table, so a learned table's rows are
int32 whenever 3 2**(r_A-1) D and the rounding fit, as for a converged one.

B_i, a multiple of 2**s_i, makes u_i non-negative so that the rounding
floor((acc + 2**(s-1)) / 2**s) (round half up, as the core) is a right shift
of an unsigned value: ``(u >> s) - B_i / 2**s``; C never shifts a negative
value right and never divides.  A row uses int32 when every one of its
intermediates fits int32 (and u_i fits uint32), else int64; a row that needs
more than the target's widest accumulator (``acc_bits`` 32 or 64) is
refused with the reason, as is a format whose codes do not fit the int32_t
API (r_w or r_theta of 32 bits) or a table too large to index in 32 bits.
"""
from __future__ import annotations

from dataclasses import dataclass

from fixedpoint_som.table import max_offset

from .errors import ParameterError, RangeError

INT32_MAX = (1 << 31) - 1
UINT32_MAX = (1 << 32) - 1
INT64_MAX = (1 << 63) - 1
UINT64_MAX = (1 << 64) - 1


def _fits_signed(lo: int, hi: int, bits: int) -> bool:
    return -(1 << (bits - 1)) <= lo and hi <= (1 << (bits - 1)) - 1


@dataclass(frozen=True)
class RowPlan:
    """Integer widths of joint row i: ``bits`` 32 or 64 for acc/delta/t and u."""

    shift: int
    bits: int
    acc_bound: int
    half_bias: int          # h_i = 2**(s-1) + B_i added before the shift (s > 0), else 0
    bias_q: int             # B_i >> s_i subtracted after it
    delta_lo: int
    delta_hi: int
    t_lo: int
    t_hi: int


@dataclass(frozen=True)
class Plan:
    """Everything the controller and the C need to know about widths, with the bounds."""

    r_w: int
    r_theta: int
    r_A: int
    shape: tuple
    grid: bool              # search: grid (direct index + walk), else exact (index) or brute
    max_d: int
    start_bits: tuple       # per axis 32 or 64 for q * n_a (grid)
    dist_bits: int          # 32 or 64 for the squared distance (exact)
    rows: tuple             # 3 RowPlan
    acc_limit: int
    intermediates: tuple    # rows of (name, lo, hi, ctype) for reports
    search: str = "grid"    # 'grid', 'exact' (bucket index) or 'brute'
    index: object = None    # the SearchIndex of exact search (else None)
    wide: tuple = ()        # (intermediate, reason) of every int64 the plan chose

    @property
    def xmax(self) -> int:
        return (1 << self.r_w) - 1

    @property
    def tmax(self) -> int:
        return (1 << self.r_theta) - 1


SEARCHES = ("auto", "grid", "exact", "brute")


def resolve_search(table, search: str) -> str:
    """``auto``: grid on a product lattice, else exact (the bucket index)."""
    if search not in SEARCHES:
        raise ParameterError(f"unknown search {search!r}; choose {', '.join(SEARCHES)}", "search")
    if search == "auto":
        return "grid" if table.grid else "exact"
    return search


def analyse(table, search: str = "auto", acc_bits: int = 64, index_shift: int | None = None) -> Plan:
    """Bounds and C types for ``table`` looked up with ``search``.

    Parameters
    ----------
    table : fixedpoint_som.table.FixedTable
    search : {'auto', 'grid', 'exact', 'brute'}
        ``grid`` needs the prototypes on a product lattice (``table.grid``); ``exact``
        scans the candidate list of a static bucket index
        (:mod:`firmware_model.search_index`; for r_w > 29, where the index's int64
        arithmetic does not reach, it is brute force: ``Plan.search`` says which),
        ``brute`` every neuron; ``auto`` is grid on a lattice, else exact.
    index_shift : int, optional
        Bucket edge 2^k codes of the exact search's index (default: chosen from the table,
        :func:`firmware_model.search_index.choose_index`: the coarsest whose longest candidate
        list is at most ``MAX_CANDIDATES``).
    acc_bits : {32, 64}
        The widest integer the target may use (64: int64_t, as C99 provides on
        a Cortex-M3 through 32-bit register pairs).

    Raises
    ------
    RangeError
        With the reason, when a value cannot be held by the allowed types.
    """
    f = table.fmt
    search = resolve_search(table, search)
    if acc_bits not in (32, 64):
        raise ParameterError(f"accumulator limit must be 32 or 64 bits, got {acc_bits}", "acc_bits")
    grid = search == "grid"
    if grid and not table.grid:
        raise RangeError("grid search needs prototypes on a product lattice; exact search works on any table",
                         "search")
    if f.r_w > 31:
        raise RangeError(f"r_w={f.r_w}: position codes up to 2^{f.r_w}-1 do not fit the int32_t inputs "
                         f"of the C API (at most 31 bits)")
    if f.r_theta > 31:
        raise RangeError(f"r_theta={f.r_theta}: joint codes up to 2^{f.r_theta}-1 do not fit the int32_t "
                         f"outputs of the C API (at most 31 bits)")
    N = table.N
    if N * f.bits_per_neuron > UINT32_MAX or 3 * len(f.joints) * N > UINT32_MAX:
        raise RangeError(f"N={N}: the image's bit offsets do not fit 32-bit indices on a 32-bit target")
    X = (1 << f.r_w) - 1
    T = (1 << f.r_theta) - 1
    index = None
    if table.grid:
        D = max_offset(table)
    elif f.r_w > 29:                        # the index is computed in int64: no cell bound, the whole range
        D = X
    else:
        from .search_index import choose_index
        index = choose_index(table.w, f.r_w, index_shift)
        D = max(index.max_offset)
    if search == "exact" and f.r_w > 29:
        search = "brute"                    # the index is computed in int64; brute force is as exact
    if search == "exact" and index is None:
        from .search_index import choose_index
        index = choose_index(table.w, f.r_w, index_shift)
    wide = []
    inter = [("x_raw (input)", -(1 << 31), INT32_MAX, "int32_t"),
             ("q_a (clamped code)", 0, X, "uint32_t")]
    start_bits = []
    if grid:
        for a, n in enumerate(table.shape):
            hi = X * n
            b = 32 if hi <= UINT32_MAX else 64
            if b == 64:
                wide.append((f"q_{a} * n_{a}", f"{X} * {n} exceeds 2^32 - 1"))
            start_bits.append(b)
            inter.append((f"q_{a} * n_{a}", 0, hi, f"uint{b}_t"))
        inter.append(("2 q_a, W_k + W_k+1", 0, 2 * X, "uint32_t"))
        dist_bits = 0
    else:
        if search == "exact":
            nb = index.n_buckets
            inter.append(("bucket (q_a >> k, row-major)", 0, nb - 1, "uint32_t"))
            inter.append(("|q - w| (candidates)", 0, max(index.max_extent), "uint32_t"))
            dist = index.max_dist
        else:
            inter.append(("|q - w|", 0, X, "uint32_t"))
            dist = 3 * X * X
        dist_bits = 32 if dist <= UINT32_MAX else 64
        inter.append(("sum (q_a - w_a)^2", 0, dist, f"uint{dist_bits}_t"))
        if dist_bits == 64:
            wide.append(("sum (q_a - w_a)^2", f"the largest squared distance {dist} a {search} search compares "
                                              f"exceeds 2^32 - 1"))
    inter.append(("d_a = q_a - w_a", -D, D, "int32_t"))
    amax = 1 << (f.r_A - 1)
    rows = []
    for i, s in enumerate(f.gain_shift):
        acc = 3 * amax * D
        if s > 0:
            half = 1 << (s - 1)
            # smallest multiple of 2**s making acc + half + B >= 0
            B = max(0, -(-(acc - half) // (1 << s)) * (1 << s))
            ulo, uhi = half + B - acc, half + B + acc
            dlo = (half - acc) >> s       # Python >> is floor division: the exact bound
            dhi = (half + acc) >> s
        elif s == 0:
            half = B = 0
            ulo = uhi = 0
            dlo, dhi = -acc, acc
        else:
            half = B = 0
            ulo = uhi = 0
            dlo, dhi = -acc << -s, acc << -s
        tlo, thi = dlo, T + dhi
        lo_all = min(-acc, dlo, tlo)
        hi_all = max(acc, dhi, thi)
        bits = None
        for b in (32, 64):
            if _fits_signed(lo_all, hi_all, b) and uhi <= (1 << b) - 1 and ulo >= 0:
                bits = b
                break
        if bits is None or bits > acc_bits:
            need = "more than 64" if bits is None else "64"
            raise RangeError(
                f"joint row {i + 1}: |acc| <= 3 * 2^{f.r_A - 1} * {D} = {acc} (shift {s}) needs {need}-bit "
                f"integers, the target allows {acc_bits}")
        if bits == 64:
            wide.append((f"acc_{i + 1}", f"|acc| <= 3 * 2^{f.r_A - 1} * {D} = {acc} (or its rounding sum, "
                                         f"shift {s}) exceeds int32"))
        ct = f"int{bits}_t"
        inter += [(f"A_{i + 1}j d_j", -amax * D, amax * D, ct), (f"acc_{i + 1}", -acc, acc, ct)]
        if s > 0:
            inter.append((f"u_{i + 1} = acc_{i + 1} + {half + B}", ulo, uhi, f"uint{bits}_t"))
        inter += [(f"delta_{i + 1}", dlo, dhi, ct), (f"t_{i + 1} = theta + delta", tlo, thi, ct)]
        rows.append(RowPlan(s, bits, acc, half + B, B >> s if s > 0 else 0, dlo, dhi, tlo, thi))
    return Plan(f.r_w, f.r_theta, f.r_A, tuple(table.shape), grid, D, tuple(start_bits), dist_bits,
                tuple(rows), acc_bits, tuple(inter), search, index if search == "exact" else None, tuple(wide))


def describe(plan: Plan) -> list[dict]:
    """The intermediates with their bounds, bits needed and C type, as rows for a report."""
    out = []
    for name, lo, hi, ct in plan.intermediates:
        need = max(lo.bit_length() if lo >= 0 else (-lo - 1).bit_length() + 1,
                   hi.bit_length() + (1 if lo < 0 else 0))
        out.append({"intermediate": name, "min": lo, "max": hi, "bits": need, "ctype": ct})
    return out
