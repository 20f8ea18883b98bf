"""The target side of the vertex table kinds: memory image, (5.1)-counterpart check, range plan, C export.

The ``llm`` table's are :mod:`firmware_model.memory`, :mod:`firmware_model.ranges` and
:mod:`firmware_model.codegen`; :func:`export_for` chooses by the table's kind.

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

from fixedpoint_som.lookup import vertex_lookup_codes
from fixedpoint_som.table.kinds import (
    CORRECTED,
    VertexTable,
)

from .ctemplates import fill, fragment
from .errors import ParameterError, RangeError

LAYOUTS = ("native", "bitpacked")
U32 = (1 << 32) - 1
I32 = (1 << 31) - 1
I64 = (1 << 63) - 1


def _native_bits(r: int) -> int:
    for b in (8, 16, 32):
        if r <= b:
            return b
    raise ValueError(f"a {r}-bit field does not fit a 32-bit integer")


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
        arrays["theta"] = table.theta.astype({8: np.uint8, 16: np.uint16, 32: np.uint32}[_native_bits(f.r_theta)])
        arrays["theta"] = arrays["theta"].reshape(-1)
        if table.kind in CORRECTED:
            arrays["grad"] = table.A.astype({8: np.int8, 16: np.int16, 32: np.int32}[_native_bits(f.r_A)]).reshape(-1)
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
    if layout == "bitpacked" and img.nbytes * 8 != -(-img.formula_bits // word_bits) * word_bits:
        raise AssertionError("bitpacked vertex image is not (5.1)'s counterpart rounded up to a word")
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


def _utype(hi: int) -> str:
    if hi <= U32:
        return "uint32_t"
    if hi <= (1 << 64) - 1:
        return "uint64_t"
    raise RangeError("an intermediate of the vertex lookup exceeds 64 bits", None)


def _diff_bound(table) -> int:
    """Largest |difference| entering E_a: two gradient codes (blend), one edge-difference code (curvature)."""
    return (1 << table.fmt.r_A) - 1 if table.kind == "blend" else 1 << (table.fmt.r_A - 1)


def vertex_plan(table: VertexTable, acc_bits: int = 64) -> VertexPlan:
    """The range plan of a vertex table's lookup on a target with 32-bit int (RangeError if it cannot be done)."""
    f = table.fmt
    X = (1 << f.r_w) - 1
    F = f.frac_bits
    T = (1 << f.r_theta) - 1
    n = max(table.shape)
    rows = [("u = q n_a", 0, X * n, "uint32_t"), ("r 2^(F+1) + X", 0, X * (2 << F) + X, "uint32_t"),
            ("f, g", 0, 1 << F, "uint32_t")]
    if X * n > U32 or X * (2 << F) + X > U32:
        raise RangeError(f"r_w={f.r_w} with {n} cells: the cell computation needs more than 32 bits", None)
    B = sum([f.r_theta] * 3 + ([f.r_A] * 9 if table.kind in CORRECTED else []))
    if table.V * B > U32:
        raise RangeError(f"{table.V} vertices x {B} bits: the image's bit offsets exceed 32 bits", None)
    T1, T2 = _utype(T << F), _utype(T << (2 * F))
    half = 1 << (3 * F - 1)
    T3 = _utype((T << (3 * F)) + half)
    rows += [("a (x lerp)", 0, T << F, T1), ("b (y lerp)", 0, T << (2 * F), T2), ("c (z lerp)", 0, T << (3 * F), T3)]
    TE, K = "int32_t", 3 * F
    if table.kind in CORRECTED:
        gmax = _diff_bound(table)
        e = gmax << (2 * F)
        TE = "int32_t" if (gmax << F) * 2 <= I32 and e <= I32 else "int64_t"
        corr = 3 * ((1 << (2 * F - 2)) * e)
        what = "gradient differences" if table.kind == "blend" else "edge differences"
        rows += [(f"E_a (bilinear of {what})", -e, e, TE), ("corr", -corr, corr, "int64_t")]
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
    return VertexPlan(tuple(rows), T1, T2, T3, TE, half, K)


def describe_plan(plan: VertexPlan) -> list[dict]:
    return [{"intermediate": r[0], "min": r[1], "max": r[2], "bits": max(r[2], -r[1]).bit_length(),
             "C type": r[3]} for r in plan.rows]


# ------------------------------------------------------------------------------------ C export

def _lit(v: int, ctype: str) -> str:
    return f"UINT64_C({v})" if ctype == "uint64_t" else f"{v}u"


def _array(ctype: str, name: str, values) -> str:
    vals = [int(v) for v in np.asarray(values).reshape(-1)]
    per = 12
    lines = []
    for i in range(0, len(vals), per):
        chunk = vals[i:i + per]
        if ctype.startswith("u"):
            lines.append("    " + ", ".join(f"{v}u" for v in chunk) + ",")
        else:
            lines.append("    " + ", ".join(str(v) for v in chunk) + ",")
    return f"static const {ctype} {name}[{len(vals)}] = {{\n" + "\n".join(lines) + "\n};"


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


class VertexExport:
    """The generated C files of one vertex table (same API and file names as :class:`codegen.Export`).

    Raw codes only (no metre or micrometre entries): its golden header, host test and qemu
    driver are the ``kinds_*`` templates (``GOLDEN_MAIN`` for :func:`toolchain.m3_golden_elf`).
    """

    GOLDEN_MAIN = "kinds_m3_golden_main.c.in"

    def __init__(self, table: VertexTable, name: str, layout: str = "native", word_bits: int = 32,
                 acc_bits: int = 64, golden: int = 512):
        from .codegen import check_name
        self.name = check_name(name)
        self.table = table
        self.layout = layout
        self.image = vertex_image(table, layout, word_bits)
        self.plan = vertex_plan(table, acc_bits)
        if table.kind in CORRECTED and table.fmt.r_A > 24:
            raise RangeError(f"the {table.kind} export reads gradient differences in int32: r_A <= 24", None)
        self.golden_in = golden_inputs(table, golden)
        self.golden_out, self.golden_status = vertex_lookup_codes(table, self.golden_in)
        self.files = {f"{name}.h": self._header(), f"{name}.c": self._source(),
                      f"{name}_golden.h": self._golden(), f"{name}_test.c": self._test()}

    @property
    def image_bytes(self) -> int:
        return self.image.nbytes

    @property
    def formula_bytes(self) -> float:
        return self.image.formula_bits / 8

    @property
    def table_symbols(self) -> dict:
        return {f"{self.name}_{k}": a.nbytes for k, a in self.image.arrays.items()}

    def write(self, directory) -> list[str]:
        from .codegen import write_files
        return write_files(directory, self.files)

    def describe(self) -> str:
        arrs = ", ".join(f"{self.name}_{k}: {a.size} x {a.dtype.name}" for k, a in self.image.arrays.items())
        return f"{self.table.kind}, layout {self.layout}: {arrs}"

    def _banner(self, what: str) -> str:
        t, f = self.table, self.table.fmt
        digest = hashlib.sha256(np.ascontiguousarray(t.theta).tobytes() + np.ascontiguousarray(t.A).tobytes())
        return "\n".join([
            f"/* {self.name}{what} -- generated by fixedpoint_som (fpsom export-c) -- do not edit.",
            " *",
            " * PUMA 560 wrist-centre inverse kinematics as a fixed-point vertex table, kind " + t.kind + ":",
            " * joint codes at the (n1+1)(n2+1)(n3+1) cell corners"
            + {"blend": " and their gradients, trilinear + 1/2 the blend of the vertex models' linear terms",
               "curvature": " and the gradient differences along the cell edges, trilinear + curvature term"}.get(
                t.kind, ", integer trilinear interpolation") + " (docs/kinds.md).",
            f" * cells {t.shape[0]} x {t.shape[1]} x {t.shape[2]} (V = {t.V}), r_w = {f.r_w}, r_theta = {f.r_theta}"
            + (f", r_A = {f.r_A}" if t.kind in CORRECTED else "") + f", F = {f.frac_bits}, layout {self.layout}"
            + (f", {self.image.word_bits}-bit words" if self.image.word_bits else ""),
            f" * table fields sha256 {digest.hexdigest()}",
            " */"])

    def _header(self) -> str:
        t, f = self.table, self.table.fmt
        notes = [f" * positions x, y, z: unsigned {f.r_w}-bit code, scale {f.positions[0].scale:.17g} m, offsets "
                 + ", ".join(f"{p.offset:.17g}" for p in f.positions) + " m"]
        notes += [f" * theta{i + 1}: unsigned {f.r_theta}-bit code, scale {j.scale:.17g} rad, offset {j.offset:.17g} rad"
                  for i, j in enumerate(f.joints)]
        if t.kind in CORRECTED:
            notes += [f" * {'gradient' if t.kind == 'blend' else 'edge difference'} row {i + 1}: signed {f.r_A}-bit, {s} fraction bits of joint-LSB per cell edge"
                      for i, s in enumerate(f.grad_shift)]
        return fill("kinds_vertex.h.in", banner=self._banner(".h"), name=self.name, NAME=self.name.upper(),
                    kind=t.kind, n1=t.shape[0], n2=t.shape[1], n3=t.shape[2], V=t.V, r_w=f.r_w,
                    r_theta=f.r_theta, r_A=f.r_A, F=f.frac_bits, xmax=(1 << f.r_w) - 1, tmax=(1 << f.r_theta) - 1,
                    image_bytes=self.image_bytes, formula_bits=self.image.formula_bits, bpv=f.bits_per_vertex,
                    format_notes="\n".join(notes))

    def _readers(self) -> str:
        n, f, t = self.name, self.table.fmt, self.table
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

    def _source(self) -> str:
        t, f, p = self.table, self.table.fmt, self.plan
        n = self.name
        ctype = {np.dtype(np.uint8): "uint8_t", np.dtype(np.uint16): "uint16_t", np.dtype(np.uint32): "uint32_t",
                 np.dtype(np.int8): "int8_t", np.dtype(np.int16): "int16_t", np.dtype(np.int32): "int32_t"}
        arrays = [_array(ctype[a.dtype], f"{n}_{k}", a) for k, a in self.image.arrays.items()]
        F = f.frac_bits
        s1 = t.shape[2] + 1
        s0 = (t.shape[1] + 1) * s1
        T = (1 << f.r_theta) - 1
        X = (1 << f.r_w) - 1
        offs = dict(s0=s0, s1=s1, s0p1=s0 + 1, s01=s0 + s1, s1p1=s1 + 1, s01p1=s0 + s1 + 1)
        joints = []
        for j in range(3):
            if t.kind in CORRECTED:
                s = f.grad_shift[j]
                sr, sl = max(s, 0), max(-s, 0)
                K = 4 * F + 1 + sr
                e = _diff_bound(t) << (2 * F)
                finish = fragment(f"kinds_finish_{t.kind}.c.in", TE=p.TE, j=j, e_bound=e,
                                  corr_bound=3 * (1 << (2 * F - 2)) * e, NAME=n.upper(), tmax=T,
                                  up=1 << (F + 1 + sr), sl=1 << sl, half=1 << (K - 1), K=K, **offs)
            else:
                finish = fragment("kinds_finish_trilinear.c.in", half=_lit(p.half, p.T3), K=p.K, j=j)
            joints.append(fragment("kinds_joint.c.in", j=j, T1=p.T1, T2=p.T2, T3=p.T3, b1=T << F, b2=T << (2 * F),
                                   b3=T << (3 * F), finish=finish, **offs))
        setup = ""
        if self.layout == "native":
            th = self.image.arrays["theta"]
            setup = f"    const {ctype[th.dtype]} *tp = {n}_theta + 3u * base;"
            if t.kind in CORRECTED:
                setup += f"\n    const {ctype[self.image.arrays['grad'].dtype]} *gp = {n}_grad + 9u * base;"
        return fill("kinds_vertex.c.in", banner=self._banner(".c"), name=n, NAME=n.upper(),
                    arrays="\n".join(arrays), readers=self._readers(), xmax=X, two_F=2 << F, two_X=2 * X,
                    n1=t.shape[0], n2=t.shape[1], n3=t.shape[2], one=1 << F, s0=s0, s1=s1,
                    setup=setup, joints="\n".join(joints))

    def _golden(self) -> str:
        n = self.name
        st = [int(v) for v in self.golden_status]
        return fill("kinds_golden.h.in", banner=self._banner("_golden.h"), name=n, NAME=n.upper(), M=len(self.golden_in),
                    inputs="\n".join("    {%s}," % ", ".join("INT32_MIN" if int(v) == -(1 << 31) else str(int(v))
                                                          for v in r) for r in self.golden_in),
                    outputs="\n".join("    {%s}," % ", ".join(str(int(v)) for v in r) for r in self.golden_out),
                    status="\n".join("    " + ", ".join(str(v) for v in st[i:i + 32]) + ","
                                     for i in range(0, len(st), 32)))

    def _test(self) -> str:
        return fill("kinds_test.c.in", banner=self._banner("_test.c"), name=self.name, NAME=self.name.upper())


def export_for(table, name: str, layout: str | None = None, word_bits: int = 32, search: str = "grid",
               acc_bits: int = 64, golden: int = 512, index_shift: int | None = None):
    """The C export of a table of any kind: :class:`codegen.Export` for llm, :class:`VertexExport` otherwise.

    ``index_shift`` (llm, exact search only): the bucket width of the export-time search index.
    """
    if table.kind == "llm":
        from .codegen import Export
        return Export(table, name, layout=layout or "bitpacked", word_bits=word_bits, search=search,
                      acc_bits=acc_bits, golden=golden, index_shift=index_shift)
    return VertexExport(table, name, layout=layout or "native", word_bits=word_bits, acc_bits=acc_bits,
                        golden=golden)


def m3_vertex_measure(table: VertexTable, layout: str = "native", word_bits: int = 32, count: int = 100,
                      seed: int = 0) -> dict:
    """Cortex-M3 (qemu) instructions per lookup, .text/.rodata and float helpers of a vertex table's C.

    The same marker-pair count as :mod:`firmware_model.m3_measure`.  Raises ToolMissing without the tools.
    """
    import tempfile

    from . import toolchain as tc
    X = (1 << table.fmt.r_w) - 1
    x = np.random.default_rng(seed).integers(0, X + 1, size=(count, 3))
    with tempfile.TemporaryDirectory() as tmp:
        name = f"k_{table.kind}_{layout}"
        ex = VertexExport(table, name, layout=layout, word_bits=word_bits, golden=8)
        d = os.path.join(tmp, name)
        ex.write(d)
        rep = tc.m3_object(d, name)
        elf = tc.m3_bench_lookup_elf(d, name, x, os.path.join(d, "bench"))
        c = tc.count_instructions(elf, os.path.join(d, "bench", "trace.log"))
    return {"kind": table.kind, "layout": layout if layout == "native" else f"{layout}/{word_bits}",
            "median": int(np.median(c)), "min": int(c.min()), "max": int(c.max()), "calls": len(c),
            "text": rep.text, "rodata": rep.rodata, "image_bytes": ex.image_bytes,
            "float_helpers": rep.float_helpers, "undefined": rep.undefined}


def vertex_layout_bytes(kind: str, n, r_theta: int, r_A: int, layout: str, word_bits: int = 32):
    """Image bytes of a vertex table of ``kind`` on n cells per axis without building it ("n/a": no such layout)."""
    from fixedpoint_som.table.kinds import bits_per_vertex, vertices
    V = vertices(n)
    if layout == "native":
        b = 3 * V * _native_bits(r_theta) // 8
        return b + (9 * V * _native_bits(r_A) // 8 if kind in CORRECTED else 0)
    if layout == "bitpacked":
        return -(-V * bits_per_vertex(kind, r_theta, r_A) // word_bits) * word_bits // 8
    return "n/a"


def layout_bytes_of(kind: str, n, N, r_w: int, r_theta: int, r_A: int, layout: str, word_bits: int = 32):
    """Image bytes of a table of ``kind`` (n per axis, N entries) in ``layout`` without building it."""
    if kind == "llm":
        from .memory import layout_bytes
        return layout_bytes(N, r_w, r_theta, r_A, layout, word_bits)
    return vertex_layout_bytes(kind, n, r_theta, r_A, layout, word_bits)


def m3_lookup_instructions(table, count: int = 100):
    """Median Cortex-M3 instructions per lookup of a table's C, native layout (llm: grid search); ToolMissing."""
    if table.kind == "llm":
        from .m3_measure import m3_measurements
        rows, _ = m3_measurements(table, table.workspace, count=count, layouts=(("native", 32),),
                                  searches=("grid",), float_points=2)
        return rows[0]["median"]
    return m3_vertex_measure(table, "native", count=count)["median"]
