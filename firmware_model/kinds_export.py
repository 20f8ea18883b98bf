"""The target side of the vertex table kinds: memory image, (5.1)-counterpart check, range plan, ``NAME_lookup``.

:class:`VertexPart` is the vertex kinds' part of the one C export :class:`firmware_model.codegen.Export`
(registered in :data:`firmware_model.kinds.FIRMWARE_KINDS`); the entries in physical units, the
golden vectors and the test programs are the export's, the same as the llm table's.

Memory image of a vertex table (V vertices, fields per vertex in this order)::

    k = 0..2    Theta_v,k       unsigned r_theta-bit
    k = 3..11   G_v,i,a         signed r_A-bit two's complement, i = (k-3) // 3, a = (k-3) % 3 (blend only)

``native``    arrays ``theta`` (3V of uint8/16/32) and, for blend, ``grad`` (9V of int8/16/32)
``bitpacked`` one array ``image`` of ``word_bits``-bit words: vertex v's fields back to back from
              bit v B (B = bits per vertex), least significant bit first; ceil(V B / word_bits)
              words, i.e. (5.1)'s counterpart V B rounded up to a whole word.

The C lookup (templates ``kinds_vertex.c.in``, ``kinds_finish_*.c.in``) is the text of
``fixedpoint_som.lookup._vertex_kernels.vertex_codes`` with the integer types this module's range
plan chose: unsigned arithmetic for the trilinear sum (no shift of a negative value, no signed
division), int64 for the blend total, whose only right shift is of a non-negative value.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.kinds import kind_of
from fixedpoint_som.lookup import vertex_lookup_codes
from fixedpoint_som.table.kinds import (
    CORRECTED,
    VertexTable,
)

from .ctemplates import fill, fragment
from .errors import ParameterError, RangeError
from .memory import image_bytes, native_bits

LAYOUTS = ("bitpacked", "native")   # the default (what the optimiser counts) first
U32 = (1 << 32) - 1
I32 = (1 << 31) - 1
I64 = (1 << 63) - 1


@dataclass(frozen=True)
class VertexImage:
    """The arrays of a vertex table's image (name -> numpy array of the C element type), in order."""

    layout: str
    word_bits: int
    arrays: dict
    formula_bits: int

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.arrays.values())

    def to_bytes(self) -> bytes:
        return b"".join(np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<")).tobytes()
                        for a in self.arrays.values())


def field_groups(kind: str, r_theta: int, r_A: int) -> tuple:
    """A vertex's field groups (array, fields per vertex, width, signed), for :func:`firmware_model.memory.image_bytes`."""
    return (("theta", 3, r_theta, False),) + ((("grad", 9, r_A, True),) if kind in CORRECTED else ())


def vertex_fields(table: VertexTable) -> np.ndarray:
    """(V, k) field patterns of every vertex (unsigned bit patterns), in field order."""
    th = table.theta.astype(np.int64)
    if table.kind not in CORRECTED:
        return th
    r = table.fmt.r_A
    G = table.A.astype(np.int64).reshape(table.V, 9) & ((1 << r) - 1)
    return np.concatenate([th, G], axis=1)


def vertex_image(table: VertexTable, layout: str = "native", word_bits: int = 32) -> VertexImage:
    """The image of ``table`` in ``layout``; its bit count is checked against (5.1)'s counterpart."""
    if layout not in LAYOUTS:
        raise ParameterError(f"a {table.kind} table has the layouts {', '.join(LAYOUTS)}, not {layout!r}", "layout")
    if word_bits not in (8, 16, 32):
        raise ParameterError(f"word size must be 8, 16 or 32 bits, got {word_bits}", "word_bits")
    f = table.fmt
    V = table.V
    arrays = {}
    if layout == "native":
        arrays["theta"] = table.theta.astype({8: np.uint8, 16: np.uint16, 32: np.uint32}[native_bits(f.r_theta)])
        arrays["theta"] = arrays["theta"].reshape(-1)
        if table.kind in CORRECTED:
            arrays["grad"] = table.A.astype({8: np.int8, 16: np.int16, 32: np.int32}[native_bits(f.r_A)]).reshape(-1)
        word_bits = 0
    else:
        widths = [f.r_theta] * 3 + ([f.r_A] * 9 if table.kind in CORRECTED else [])
        B = sum(widths)
        vals = vertex_fields(table)
        total = V * B
        n_words = -(-total // word_bits)
        bits = np.zeros(n_words * word_bits, dtype=np.uint8)
        off = 0
        for k, r in enumerate(widths):
            pos = np.arange(V, dtype=np.int64) * B + off
            for b in range(r):
                bits[pos + b] = (vals[:, k] >> b) & 1
            off += r
        words = bits.reshape(n_words, word_bits).astype(np.uint64)
        w = (words << np.arange(word_bits, dtype=np.uint64)).sum(axis=1)
        arrays["image"] = w.astype({8: np.uint8, 16: np.uint16, 32: np.uint32}[word_bits])
    img = VertexImage(layout, word_bits, arrays, table.storage_bits)
    f = table.fmt
    if img.nbytes != image_bytes(field_groups(table.kind, f.r_theta, f.r_A), V, layout, word_bits or 32):
        raise AssertionError("vertex image bytes differ from firmware_model.memory.image_bytes")
    return img


def image_fields(table: VertexTable, img: VertexImage) -> np.ndarray:
    """Read every field back out of an image (the inverse of :func:`vertex_image`): (V, k) values."""
    f = table.fmt
    if img.layout == "native":
        th = img.arrays["theta"].astype(np.int64).reshape(-1, 3)
        if table.kind not in CORRECTED:
            return th
        return np.concatenate([th, img.arrays["grad"].astype(np.int64).reshape(-1, 9)], axis=1)
    widths = [f.r_theta] * 3 + ([f.r_A] * 9 if table.kind in CORRECTED else [])
    B = sum(widths)
    W = img.word_bits
    words = img.arrays["image"].astype(np.uint64)
    bits = ((words[:, None] >> np.arange(W, dtype=np.uint64)) & np.uint64(1)).reshape(-1).astype(np.int64)
    out = np.zeros((table.V, len(widths)), dtype=np.int64)
    off = 0
    for k, r in enumerate(widths):
        pos = np.arange(table.V, dtype=np.int64) * B + off
        for b in range(r):
            out[:, k] |= bits[pos + b] << b
        if k >= 3:
            out[:, k] = np.where(out[:, k] >= (1 << (r - 1)), out[:, k] - (1 << r), out[:, k])
        off += r
    return out


# ------------------------------------------------------------------------------- range plan

@dataclass(frozen=True)
class VertexPlan:
    """Worst-case bounds of the vertex lookup's intermediates and the C types they allow."""

    rows: tuple          # (intermediate, bound lo, bound hi, C type)
    T1: str
    T2: str
    T3: str
    TE: str
    half: int
    K: int
    split: bool = False  # the correction as int32 lerps h times shared int32 weights p (32 x 32 -> 64 products)
    wsum: bool = False   # c as four 32 x 32 -> 64 products of the axis-0 lerps and shared weights w_1 w_2
    TI: str = "int32_t"  # a partial sum of E_a's bilinear (a difference times f or g, plus another)


def _utype(hi: int) -> str:
    if hi <= U32:
        return "uint32_t"
    if hi <= (1 << 64) - 1:
        return "uint64_t"
    raise RangeError("an intermediate of the vertex lookup exceeds 64 bits", None)


def _diff_bound(table) -> int:
    """Largest |difference| entering E_a: the kind's (``TableKind.correction_bound``, at the table's r_A)."""
    return kind_of(table).correction_bound(table.fmt.r_A)


def mersenne_quotient(v, r: int):
    """floor(v / X), X = 2^r - 1, without a division: what the C lookup's CELL computes (uint32 v, numpy or int).

    ``(v >> r) + (((v & X) + (v >> r) + 1) >> r)`` = ``(v + (v >> r) + 1) >> r`` (the same sum, split at
    bit r so no 32-bit v overflows).  Exact for every v with floor(v / X) <= 2^r.  Proof: write v = a X + b,
    0 <= b < X, 0 <= a <= 2^r, so v = a 2^r + (b - a).  If b >= a, v >> r = a (0 <= b - a < 2^r) and
    v + a + 1 = a 2^r + (b + 1) with b + 1 <= X < 2^r: the shift gives a.  If b < a (so a >= 1),
    v >> r = a - 1 (0 <= 2^r + b - a < 2^r) and v + (a - 1) + 1 = a 2^r + b with b < 2^r: again a.
    The lookup meets the condition: u = q n <= X n with n < 2^r cells per axis (``quantise_vertex``), and
    the fraction's m = r_c 2^F + 2^(r-1) - 1 (r_c <= X, F <= r) has floor(m / X) <= 2^F <= 2^r; then
    floor(m / X) = floor((r_c 2^(F+1) + X) / 2X), X being odd (floor(floor(N / 2) / X) = floor(N / 2X)).
    tests/firmware/test_kinds_export.py checks it over every code and cell count of the small formats
    and at the edges of every r_w.
    """
    X = (1 << r) - 1
    h = v >> r
    return h + (((v & X) + h + 1) >> r)


def vertex_plan(table: VertexTable, acc_bits: int = 64) -> VertexPlan:
    """The range plan of a vertex table's lookup on a target with 32-bit int (RangeError if it cannot be done)."""
    f = table.fmt
    X = (1 << f.r_w) - 1
    F = f.frac_bits
    T = (1 << f.r_theta) - 1
    n = max(table.shape)
    m = (X << F) + (1 << (f.r_w - 1)) - 1
    rows = [("u = q n_a", 0, X * n, "uint32_t"), ("m = r 2^F + 2^(r_w-1) - 1", 0, m, "uint32_t"),
            ("m + (m >> r_w) + 1", 0, m + (m >> f.r_w) + 1, "uint32_t"), ("f, g", 0, 1 << F, "uint32_t")]
    if F > f.r_w:      # the fraction's quotient floor(m / X) <= 2^F must stay <= 2^r_w (mersenne_quotient)
        raise RangeError(f"F={F} fraction bits exceed r_w={f.r_w}", None)
    if X * n > U32 or m + (m >> f.r_w) + 1 > U32:
        raise RangeError(f"r_w={f.r_w} with {n} cells: the cell computation needs more than 32 bits", None)
    B = sum([f.r_theta] * 3 + ([f.r_A] * 9 if table.kind in CORRECTED else []))
    if table.V * B > U32:
        raise RangeError(f"{table.V} vertices x {B} bits: the image's bit offsets exceed 32 bits", None)
    T1, T2 = _utype(T << F), _utype(T << (2 * F))
    half = 1 << (3 * F - 1)
    T3 = _utype((T << (3 * F)) + half)
    rows += [("a (x lerp)", 0, T << F, T1), ("b (y lerp)", 0, T << (2 * F), T2), ("c (z lerp)", 0, T << (3 * F), T3)]
    TE, TI, K = "int32_t", "int32_t", 3 * F
    if table.kind in CORRECTED:
        gmax = _diff_bound(table)
        e = gmax << (2 * F)
        TI = "int32_t" if (gmax << F) * 2 <= I32 else "int64_t"      # a partial sum of E_a's bilinear
        TE = "int32_t" if TI == "int32_t" and e <= I32 else "int64_t"
        corr = 3 * ((1 << (2 * F - 2)) * e)
        what = kind_of(table).correction + " differences"
        hb, pb = gmax << F, 1 << (3 * F - 2)
        split = hb <= I32 and pb <= I32
        if split:   # E_a = h_a,0 g_c + h_a,1 f_c; f_a g_a E_a = (f_a g_a g_c) h_a,0 + (f_a g_a f_c) h_a,1
            rows += [(f"h_a,k (lerp of {what})", -hb, hb, "int32_t"), ("p_a,k = f_a g_a g_c, f_a g_a f_c", 0, pb,
                                                                         "int32_t")]
        rows += [(f"E_a (bilinear of {what})", -e, e, "int64_t" if split else TE), ("corr", -corr, corr, "int64_t")]
        for i, s in enumerate(f.grad_shift):
            sr, sl = max(s, 0), max(-s, 0)
            Ki = 4 * F + 1 + sr
            tot = (T << (F + 1 + sr)) + (corr << sl) + (1 << (Ki - 1))
            if tot > I64:
                raise RangeError(f"joint {i + 1}: the blend total reaches 2^{tot.bit_length()}", None)
            rows.append((f"total + 2^(K-1), joint {i + 1} (K = {Ki})", -(corr << sl), tot, "int64_t"))
    if acc_bits == 32 and any(r[3] in ("uint64_t", "int64_t") for r in rows):
        raise RangeError(f"the {table.kind} lookup of this table needs 64-bit intermediates; "
                         f"acc_bits 32 refuses it", "acc_bits")
    wsum = T1 == "uint32_t" and T3 == "uint64_t" and (1 << (2 * F)) <= U32
    return VertexPlan(tuple(rows), T1, T2, T3, TE, half, K, table.kind in CORRECTED and split, wsum, TI)


def describe_plan(plan: VertexPlan) -> list[dict]:
    return [{"intermediate": r[0], "min": r[1], "max": r[2], "bits": max(r[2], -r[1]).bit_length(),
             "C type": r[3]} for r in plan.rows]


# ------------------------------------------------------------------------------------ C export

def _lit(v: int, ctype: str) -> str:
    return f"UINT64_C({v})" if ctype == "uint64_t" else f"{v}u"


_CTYPE = {np.dtype(np.uint8): "uint8_t", np.dtype(np.uint16): "uint16_t", np.dtype(np.uint32): "uint32_t",
          np.dtype(np.int8): "int8_t", np.dtype(np.int16): "int16_t", np.dtype(np.int32): "int32_t"}


def golden_inputs(table: VertexTable, count: int, seed: int = 0) -> np.ndarray:
    """Deterministic golden inputs: code-cube corners, cell borders, out of range, extremes, random."""
    X = (1 << table.fmt.r_w) - 1
    vals = [0, X, X // 2, -(1 << 31), (1 << 31) - 1, -1, X + 1]
    fixed = [[a, b, c] for a in vals for b in vals[:3] for c in vals[:3]]
    for a, n in enumerate(table.shape):
        for i in range(n + 1):
            c = (i * X) // n
            for d in (-1, 0, 1):
                q = [X // 3, X // 2, (2 * X) // 3]
                q[a] = min(max(c + d, 0), X)
                fixed.append(q)
    rng = np.random.default_rng(seed)
    rand = rng.integers(-(X // 8) - 1, X + X // 8 + 2, size=(max(0, count - len(fixed)), 3))
    out = np.concatenate([np.array(fixed, dtype=np.int64), rand.astype(np.int64)])[:count]
    return np.clip(out, -(1 << 31), (1 << 31) - 1)


class VertexPart:
    """A vertex table's part of the C export (:class:`firmware_model.codegen.Export`): image, plan, NAME_lookup.

    ``NAME_lookup`` is the text of ``fixedpoint_som.lookup._vertex_kernels.vertex_codes``; its
    emulation is :func:`fixedpoint_som.lookup.vertex_lookup_codes`.  ``search`` and
    ``index_shift`` must be left at their defaults (a vertex table indexes its cell directly).
    """

    def __init__(self, table: VertexTable, layout: str = "bitpacked", word_bits: int = 32, search: str = "auto",
                 acc_bits: int = 64, index_shift: int | None = None):
        if index_shift is not None:
            raise ParameterError(f"a {table.kind} table has no winner search: no index to size", "index_shift")
        self.table = table
        self.layout = layout
        self.image = vertex_image(table, layout, word_bits)
        self.word_bits = self.image.word_bits
        self.plan = vertex_plan(table, acc_bits)
        if table.kind in CORRECTED and table.fmt.r_A > 24:
            raise RangeError(f"the {table.kind} export reads gradient differences in int32: r_A <= 24", None)

    def lookup(self, x_raw):
        """Joint codes and status of raw codes (the science side's integer kernel, bit for bit)."""
        return vertex_lookup_codes(self.table, x_raw)

    def golden_inputs(self, count: int) -> np.ndarray:
        return golden_inputs(self.table, count)

    image_bytes = property(lambda self: self.image.nbytes)
    index_bytes = 0
    formula_bits = property(lambda self: self.image.formula_bits)

    def digest_bytes(self) -> bytes:
        t = self.table
        return np.ascontiguousarray(t.theta).tobytes() + np.ascontiguousarray(t.A).tobytes()

    def describe_lines(self) -> list[str]:
        t, f = self.table, self.table.fmt
        return [" * joint codes at the (n1+1)(n2+1)(n3+1) cell corners" + kind_of(t).stores + " (docs/kinds.md).",
                f" * cells {t.shape[0]} x {t.shape[1]} x {t.shape[2]} (V = {t.V}), r_w = {f.r_w}, "
                f"r_theta = {f.r_theta}" + (f", r_A = {f.r_A}" if t.kind in CORRECTED else "")
                + f", F = {f.frac_bits}",
                f" * layout {self.layout}" + (f", {self.word_bits}-bit words" if self.word_bits else "")
                + ", no winner search (the cell is indexed directly)"]

    def kind_defines(self, N: str) -> list[str]:
        t = self.table
        return [f"#define {N}_N1 {t.shape[0]}u  /* cells per axis; vertices (N1+1)(N2+1)(N3+1) */",
                f"#define {N}_N2 {t.shape[1]}u", f"#define {N}_N3 {t.shape[2]}u",
                f"#define {N}_VERTICES {t.V}u",
                f"#define {N}_FRAC_BITS {t.fmt.frac_bits}  /* cell fraction: 2^-F of a cell edge */"]

    def size_defines(self, name: str) -> list[str]:
        N = name.upper()
        out = [f"#define {N}_FORMULA_BITS {self.image.formula_bits}u  /* vertices x bits per vertex: "
               f"(5.1)'s counterpart */", f"#define {N}_BITS_PER_VERTEX {self.table.fmt.bits_per_vertex}u"]
        out += [f"#define {N}_ARRAY_{k.upper()}_BYTES {a.nbytes}u  /* {name}_{k}: {a.size} x {_CTYPE[a.dtype]} */"
                for k, a in self.image.arrays.items()]
        return out

    def format_notes(self) -> list[str]:
        t, f = self.table, self.table.fmt
        if t.kind not in CORRECTED:
            return []
        what = kind_of(t).correction
        return [f" * {what} row {i + 1}: signed {f.r_A}-bit, {s} fraction bits of joint-LSB per cell edge"
                for i, s in enumerate(f.grad_shift)]

    def constants(self, N: str) -> list[str]:
        return []

    def table_symbols(self, name: str) -> dict:
        return {f"{name}_{k}": a.nbytes for k, a in self.image.arrays.items()}

    def cli_lines(self, name: str) -> list[str]:
        arrs = ", ".join(f"{name}_{k}: {a.size} x {a.dtype.name}" for k, a in self.image.arrays.items())
        types = sorted({r[3] for r in self.plan.rows})
        return [f"image: {self.image_bytes} bytes ({self.table.kind}, layout {self.layout}: {arrs})",
                "search: none (the cell is indexed directly), no index (0 bytes)",
                f"flash (image + index): {self.image_bytes} bytes",
                f"(5.1)'s counterpart: {self.image.formula_bits} bits = {self.image.formula_bits / 8:g} bytes; "
                f"image / formula = {self.image_bytes / (self.image.formula_bits / 8):.4f}",
                f"integer types of the lookup: {', '.join(types)} (fpsom ranges lists every intermediate)"]

    # -- the C text of NAME_lookup
    def _readers(self, n: str) -> str:
        f, t = self.table.fmt, self.table
        if self.layout == "native":   # tp, gp: the cell's lowest vertex (set up in the lookup)
            lines = ["/* field j of vertex base + o (o, j constants: one load with an immediate offset) */",
                     "#define TH(o, j) ((uint32_t)tp[3u * (o) + (j)])"]
            if t.kind in CORRECTED:
                lines.append("#define GR(o, j, a) ((int32_t)gp[9u * (o) + 3u * (j) + (a)])")
            return "\n".join(lines)
        W = self.image.word_bits
        B = f.bits_per_vertex
        lines = [f"#define BPV {B}u  /* bits per vertex */", f"#define WB {W}u  /* bits per image word */",
                 "/* r-bit field at bit `bit` of the little-endian bit stream (may straddle words) */",
                 "static uint32_t get_bits(uint32_t bit, uint32_t r, uint32_t mask)", "{",
                 "    uint32_t idx = bit / WB, off = bit % WB;",
                 f"    uint32_t v = (uint32_t){n}_image[idx] >> off;", "    uint32_t got = WB - off;",
                 "    while (got < r) {", "        idx++;",
                 f"        v |= (uint32_t){n}_image[idx] << got;   /* got < r <= 32 */", "        got += WB;",
                 "    }", "    return v & mask;", "}",
                 f"#define TH(o, j) get_bits((base + (o)) * BPV + (j) * {f.r_theta}u, {f.r_theta}u, "
                 f"0x{(1 << f.r_theta) - 1:X}u)"]
        if t.kind in CORRECTED:
            S = 1 << (f.r_A - 1)
            lines += ["/* r_A-bit two's-complement pattern to int32 */",
                      f"static int32_t rd_signed(uint32_t v) {{ return (int32_t)(v ^ 0x{S:X}u) - (int32_t)0x{S:X}; }}",
                      f"#define GR(o, j, a) rd_signed(get_bits((base + (o)) * BPV + {3 * f.r_theta}u + (3u * (j) + (a)) * "
                      f"{f.r_A}u, {f.r_A}u, 0x{(1 << f.r_A) - 1:X}u))"]
        return "\n".join(lines)

    def source(self, n: str, banner: str, conversions: str) -> str:
        """``NAME.c``: the image arrays, the vertex readers and NAME_lookup, then the entries in physical units."""
        t, f, p = self.table, self.table.fmt, self.plan
        per_line = {8: 16, 16: 12, 32: 8}
        arrays = [fragment("array.c.in", ctype=_CTYPE[a.dtype], name=n, NAME=n.upper(), section=k, n_elems=a.size,
                           values=_array_values(a, _CTYPE[a.dtype], per_line[a.dtype.itemsize * 8]))
                  for k, a in self.image.arrays.items()]
        F = f.frac_bits
        s1 = t.shape[2] + 1
        s0 = (t.shape[1] + 1) * s1
        T = (1 << f.r_theta) - 1
        X = (1 << f.r_w) - 1
        offs = dict(s0=s0, s1=s1, s0p1=s0 + 1, s01=s0 + s1, s1p1=s1 + 1, s01p1=s0 + s1 + 1)
        joints = []
        joint_t = "kinds_joint_w.c.in" if p.wsum else "kinds_joint.c.in"
        for j in range(3):
            if t.kind in CORRECTED:
                s = f.grad_shift[j]
                sr, sl = max(s, 0), max(-s, 0)
                K = 4 * F + 1 + sr
                e = _diff_bound(t) << (2 * F)
                if p.split:
                    kw = dict(up=1 << (F + 1 + sr), sl=1 << sl, half=1 << (K - 1), K=K, NAME=n.upper(), tmax=T, j=j)
                    finish = fragment(f"kinds_finish_{t.kind}_h.c.in", j=j, e_bound=e, h_bound=_diff_bound(t) << F,
                                      corr_bound=3 * (1 << (2 * F - 2)) * e,
                                      corr_total=fragment("kinds_corr_total.c.in", **kw), **offs)
                    joints.append(fragment(joint_t, j=j, T1=p.T1, T2=p.T2, T3=p.T3, b1=T << F,
                                           b2=T << (2 * F), b3=T << (3 * F), finish=finish,
                                           b_expr=_product_sum(p.T1, p.T2, "a00", "a10", "1"),
                                           b_expr1=_product_sum(p.T1, p.T2, "a01", "a11", "1"),
                                           c_expr=_product_sum(p.T2, p.T3, "b0", "b1", "2"), **offs))
                    continue
                if p.TE == "int32_t":     # f_a g_a <= 2^(2F-2) < 2^32: a 32 x 32 -> 64-bit product
                    corr = " + ".join(f"mul_s32(e{a}, f{a} * g{a})" for a in range(3))
                else:                     # branch-free on ARMv6-M: no __aeabi_lmul (mul_s64_u32.c.in)
                    corr = " + ".join(f"mul_s64_u32(e{a}, f{a} * g{a})" for a in range(3))
                finish = fragment(f"kinds_finish_{t.kind}.c.in", TE=p.TE, j=j, e_bound=e, corr=corr,
                                  corr_bound=3 * (1 << (2 * F - 2)) * e, NAME=n.upper(), tmax=T,
                                  up=1 << (F + 1 + sr), sl=1 << sl, half=1 << (K - 1), K=K, **offs)
            else:
                finish = fragment("kinds_finish_trilinear.c.in", half=_lit(p.half, p.T3), K=p.K, j=j)
            joints.append(fragment(joint_t, j=j, T1=p.T1, T2=p.T2, T3=p.T3, b1=T << F, b2=T << (2 * F),
                                   b3=T << (3 * F), finish=finish, b_expr=_product_sum(p.T1, p.T2, "a00", "a10", "1"),
                                   b_expr1=_product_sum(p.T1, p.T2, "a01", "a11", "1"),
                                   c_expr=_product_sum(p.T2, p.T3, "b0", "b1", "2"), **offs))
        emul = ""
        if t.kind in CORRECTED and not p.split:   # E_a's bilinear: EMUL1 a difference times f or g, EMUL2 their sum times f or g
            mul = {"int32_t": "((int32_t)(a) * (int32_t)(b))", "int64_t": "mul_s64_u32((int64_t)(a), (b))"}
            outer = mul[p.TE] if p.TE == p.TI else "mul_s32_u32((int32_t)(a), (b))"
            emul = (f"\n/* E_a's products (f, g <= 2^F): a difference's in {p.TI}, a partial sum's in {p.TE} */\n"
                    f"#define EMUL1(a, b) {mul[p.TI]}\n#define EMUL2(a, b) {outer}\n")
        setup = ""
        if self.layout == "native":
            th = self.image.arrays["theta"]
            setup = f"    const {_CTYPE[th.dtype]} *tp = {n}_theta + 3u * base;"
            if t.kind in CORRECTED:
                setup += f"\n    const {_CTYPE[self.image.arrays['grad'].dtype]} *gp = {n}_grad + 9u * base;"
        if p.wsum:
            setup += ("\n" if setup else "") + fragment("kinds_lerp_weights.c.in")
        if p.split:
            setup += ("\n" if setup else "") + fragment("kinds_corr_weights.c.in")
        return fill("kinds_vertex.c.in", banner=banner, name=n, NAME=n.upper(),
                    arrays="\n".join(arrays), readers=self._readers(n), xmax=X, r_w=f.r_w, F=F,
                    half_m1=(1 << (f.r_w - 1)) - 1,
                    n1=t.shape[0], n2=t.shape[1], n3=t.shape[2], one=1 << F, s0=s0, s1=s1,
                    setup=setup, emul=emul, joints="\n".join(joints), conversions=conversions,
                    mul="\n\n".join(_helper_text(m) for m in self._multipliers()))

    def _multipliers(self) -> list[str]:
        """The product helpers the lookup uses (an unused static function would fail -Werror)."""
        p = self.plan
        out = ["mul_u32.c.in"]
        if p.T2 == "uint64_t" and not p.wsum:   # T2 and T3 products of a 64-bit operand
            out.append("mul_u64_u32.c.in")
        if self.table.kind in CORRECTED and p.TE == "int32_t" and not p.split:
            out.append("mul_s32.c.in")
        if p.split:
            out.append("mul_s32_u31.c.in")
        if self.table.kind in CORRECTED and p.TE == "int64_t" and not p.split:
            out += [] if "mul_u64_u32.c.in" in out else [ARMV6M_ONLY + "mul_u64_u32.c.in"]   # mul_s64_u32's, on the M0
            out.append("mul_s64_u32.c.in")
            if p.TI == "int32_t":
                out.append("mul_s32_u32.c.in")
        return out


ARMV6M_ONLY = "armv6m:"   # a helper only the ARMv6-M branch of another calls (else: unused, -Werror)


def _helper_text(name: str) -> str:
    """A product helper's C text (``ARMV6M_ONLY`` + name: compiled for ARMv6-M only)."""
    if not name.startswith(ARMV6M_ONLY):
        return fragment(name)
    return ("#if defined(__ARM_ARCH_6M__) || defined(__ARM_ARCH_8M_BASE__)\n" + fragment(name[len(ARMV6M_ONLY):]).rstrip("\n")
            + "\n#endif")


def _product_sum(TI: str, TO: str, lo: str, hi: str, axis: str) -> str:
    """``lo * g + hi * f`` of the interpolation step along ``axis`` in type TO.

    A 32 x 32 -> 64-bit product goes through ``mul_u32`` (no 64-bit multiply helper on ARMv6-M).
    """
    if TO == "uint64_t" and TI == "uint32_t":
        return f"mul_u32({lo}, g{axis}) + mul_u32({hi}, f{axis})"
    if TO == "uint64_t" and TI == "uint64_t":
        return f"mul_u64_u32({lo}, g{axis}) + mul_u64_u32({hi}, f{axis})"
    return f"({TO}){lo} * g{axis} + ({TO}){hi} * f{axis}"


def _array_values(a: np.ndarray, ctype: str, per: int) -> str:
    vals = [int(v) for v in np.asarray(a).reshape(-1)]
    suffix = "u" if ctype.startswith("u") else ""
    return "\n".join("    " + ", ".join(f"{v}{suffix}" for v in vals[i:i + per]) + ","
                     for i in range(0, len(vals), per))


def vertex_measure(table: VertexTable, layout: str = "native", word_bits: int = 32, count: int = 100,
                   seed: int = 0, target: str | None = None) -> dict:
    """Instructions per lookup on ``target`` (qemu; default ``targets.DEFAULT``), .text/.rodata
    (NAME_NO_FLOAT) and float helpers of a vertex table's C.

    The same marker-pair count as :mod:`firmware_model.counts`.  Raises ToolMissing without the tools.
    """
    import tempfile

    from . import targets
    t = targets.get(target or targets.DEFAULT)
    X = (1 << table.fmt.r_w) - 1
    x = np.random.default_rng(seed).integers(0, X + 1, size=(count, 3))
    with tempfile.TemporaryDirectory() as tmp:
        from .codegen import Export
        name = f"k_{table.kind}_{layout}"
        ex = Export(table, name, layout=layout, word_bits=word_bits, golden=8)
        d = os.path.join(tmp, name)
        ex.write(d)
        rep = t.object(d, name, (f"-D{name.upper()}_NO_FLOAT",))    # as counts.lookup_counts: the integer entries
        elf = t.bench_lookup_elf(d, name, x, os.path.join(d, "bench"))
        c = t.count_instructions(elf, os.path.join(d, "bench", "trace.log"))
    return {"kind": table.kind, "target": t.name, "layout": layout if layout == "native" else f"{layout}/{word_bits}",
            "median": int(np.median(c)), "min": int(c.min()), "max": int(c.max()), "calls": len(c),
            "text": rep.text, "rodata": rep.rodata, "image_bytes": ex.image_bytes,
            "float_helpers": rep.float_helpers, "undefined": rep.undefined}
