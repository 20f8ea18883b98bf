"""C99 export of a table: ``NAME.h``, ``NAME.c``, golden vectors and a host test program.

The generated lookup is the text of :func:`firmware_model.controller.lookup_one`
with the C types chosen by :mod:`firmware_model.ranges`: integer-only (no
float, no libm, no malloc, no writable globals), rounding written out
explicitly (no ``>>`` of a negative value, no ``/`` of a signed value; the
only ``/`` and ``%`` are of unsigned indices by power-of-two or small
constants, for addressing).  Output depends only on the table and the
options: the same table gives the same bytes (no timestamps, no paths).

Files (``NAME`` is a C identifier):

``NAME.h``         API, formats (Q notation, scale and offset as exact rationals
                   and C99 hex-float literals), sizes, conversion macros
``NAME.c``         ``static const`` image arrays and ``NAME_lookup``
``NAME_golden.h``  golden vectors: inputs, expected joint codes and status
``NAME_test.c``    host test: checks the golden vectors ("N passed, N failed");
                   with ``--stdin`` answers "x0 x1 x2" lines with "t0 t1 t2 status"
"""
from __future__ import annotations

import hashlib
import os
import re

import numpy as np

from fixedpoint_som.fileio import atomic_write

from .controller import Controller
from .memory import Image

GOLDEN_DEFAULT = 512
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,62}$")
_C_KEYWORDS = {"auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
               "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict",
               "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union",
               "unsigned", "void", "volatile", "while", "main"}


def check_name(name: str) -> str:
    """``name`` if it is a usable C identifier prefix, else ValueError."""
    if not _IDENT.match(name or "") or name in _C_KEYWORDS:
        raise ValueError(f"--name must be a C identifier (letters, digits, _; not starting with a digit), "
                         f"got {name!r}")
    return name


# ---------------------------------------------------------------------------------- helpers

def _hexfloat(v: float) -> str:
    return float(v).hex()


def _rational(v: float) -> tuple[int, int]:
    """v = num / 2**k exactly (num integer, k >= 0)."""
    num, den = float(v).as_integer_ratio()
    return num, den.bit_length() - 1


def _array_lines(values, ctype: str, per_line: int) -> str:
    bits = int(re.search(r"(\d+)", ctype).group(1))
    signed = not ctype.startswith("u")
    out = []
    vals = [int(v) for v in values]
    for i in range(0, len(vals), per_line):
        chunk = vals[i:i + per_line]
        if signed:
            txt = ", ".join(_signed_literal(v, bits) for v in chunk)
        else:
            digits = bits // 4
            txt = ", ".join(f"0x{v:0{digits}X}u" for v in chunk)
        out.append("    " + txt + ",")
    return "\n".join(out)


def _signed_literal(v: int, bits: int) -> str:
    if bits == 32 and v == -(1 << 31):
        return "INT32_MIN"
    return str(v)


def _u32(v: int) -> str:
    return f"0x{v:08X}u"


def _fmt_q(bits: int, signed: bool, frac: int) -> str:
    return f"{'' if signed else 'U'}Q{bits - frac}.{frac}"


# ------------------------------------------------------------------------------- golden inputs

def golden_inputs(ctl: Controller, count: int = GOLDEN_DEFAULT, seed: int = 0) -> np.ndarray:
    """Deterministic golden inputs: corners of the code cube, cell corners, out of range, extremes, random."""
    X = (1 << ctl.layout.r_w) - 1
    imin, imax = -(1 << 31), (1 << 31) - 1
    vals = [0, X, X // 2, imin, imax, -1, X + 1]
    fixed = [[a, b, c] for a in vals for b in vals[:3] for c in vals[:3]]
    fixed += [[a, a, a] for a in vals]
    rng = np.random.default_rng(seed)
    n_rand = max(0, count - len(fixed))
    rand = rng.integers(-(X // 8) - 1, X + X // 8 + 2, size=(n_rand, 3))
    out = np.concatenate([np.array(fixed, dtype=np.int64), rand.astype(np.int64)])[:count]
    return np.clip(out, imin, imax)


# -------------------------------------------------------------------------------- generation

class Export:
    """The generated files of one table (text in memory; :meth:`write` puts them on disk)."""

    def __init__(self, table, name: str, layout: str = "bitpacked", word_bits: int = 32,
                 search: str = "grid", acc_bits: int = 64, golden: int = GOLDEN_DEFAULT):
        self.name = check_name(name)
        self.table = table
        self.ctl = Controller(table, layout, word_bits, search, acc_bits)
        self.image: Image = self.ctl.image
        self.lay = self.ctl.layout
        self.plan = self.ctl.plan
        self.golden_in = golden_inputs(self.ctl, golden)
        self.golden_out, self.golden_status = self.ctl.lookup(self.golden_in)
        self.files = {f"{name}.h": self._header(), f"{name}.c": self._source(),
                      f"{name}_golden.h": self._golden(), f"{name}_test.c": self._test()}

    # -- summary used by the CLI
    @property
    def image_bytes(self) -> int:
        return self.lay.nbytes

    @property
    def formula_bytes(self) -> float:
        return self.lay.formula_bits / 8

    @property
    def table_symbols(self) -> dict:
        """Array symbol name -> bytes (what ``arm-none-eabi-nm --size`` must show)."""
        return {f"{self.name}_{s.name}": s.nbytes for s in self.lay.sections}

    def write(self, directory) -> list[str]:
        os.makedirs(directory, exist_ok=True)
        paths = []
        for fname, text in self.files.items():
            p = os.path.join(directory, fname)
            atomic_write(p, text)
            paths.append(p)
        return paths

    # -- text
    def _banner(self, what: str) -> str:
        t = self.table
        digest = hashlib.sha256(b"".join([np.ascontiguousarray(t.w).tobytes(),
                                          np.ascontiguousarray(t.theta).tobytes(),
                                          np.ascontiguousarray(t.A).tobytes()])).hexdigest()
        f = t.fmt
        return (f"/* {self.name}{what} -- generated by fixedpoint_som (fpsom export-c) -- do not edit.\n"
                f" *\n"
                f" * PUMA 560 wrist-centre inverse kinematics as a fixed-point lookup table (Brause):\n"
                f" * Theta(x) = Theta_c + A_c (x - w_c), c the winner neuron (2.1, 4.1).\n"
                f" * lattice {t.shape[0]} x {t.shape[1]} x {t.shape[2]} (N = {t.N}), r_w = {f.r_w}, "
                f"r_theta = {f.r_theta}, r_A = {f.r_A}\n"
                f" * layout {self.lay.name}" + (f", {self.lay.word_bits}-bit words" if self.lay.word_bits else "")
                + f", search {'grid' if self.plan.grid else 'exact'}\n"
                f" * table fields sha256 {digest}\n"
                f" */\n")

    def _header(self) -> str:
        n, f, lay, plan = self.name, self.table.fmt, self.lay, self.plan
        N = n.upper()
        L = [self._banner(".h"), f"#ifndef {N}_H", f"#define {N}_H", "", "#include <stdint.h>", "",
             "#ifdef __cplusplus", 'extern "C" {', "#endif", ""]
        t = self.table
        L += [f"#define {N}_N1 {t.shape[0]}u", f"#define {N}_N2 {t.shape[1]}u", f"#define {N}_N3 {t.shape[2]}u",
              f"#define {N}_N {t.N}u", f"#define {N}_R_W {f.r_w}", f"#define {N}_R_THETA {f.r_theta}",
              f"#define {N}_R_A {f.r_A}",
              f"#define {N}_X_CODE_MAX {(1 << f.r_w) - 1}  /* position codes 0 .. 2^r_w - 1 */",
              f"#define {N}_THETA_CODE_MAX {(1 << f.r_theta) - 1}  /* joint codes 0 .. 2^r_theta - 1 */",
              "", "/* status bits returned by the lookup (as fixedpoint_som.lookup) */",
              f"#define {N}_STATUS_CLAMPED 1    /* an input was outside 0 .. X_CODE_MAX and was clamped */",
              f"#define {N}_STATUS_SATURATED 2  /* an output joint code was saturated to its range */", "",
              "/* sizes (bytes): the image of the table arrays in NAME.c, and formula (5.1) */",
              f"#define {N}_IMAGE_BYTES {lay.nbytes}u",
              f"#define {N}_FORMULA_BITS {lay.formula_bits}u  /* N (3 r_w + 3 r_theta + 9 r_A) */",
              f"#define {N}_BITS_PER_NEURON {lay.bits_per_neuron}u", ""]
        for s in lay.sections:
            L.append(f"#define {N}_{s.name.upper()}_BYTES {s.nbytes}u  /* {n}_{s.name}: {s.n_elems} x {s.ctype} */")
        L += ["", "/* Formats.  Every value = offset + scale * code; scale and offset are given exactly as",
              " * NUM / 2^LOG2DEN (integers) and as C99 hexadecimal double literals (same value).", " *"]
        px = f.positions[0]
        L.append(f" * positions x, y, z: unsigned {f.r_w}-bit code ({_fmt_q(f.r_w, False, 0)} integer), metres;")
        L.append(f" *   scale {px.scale:.17g} m, offsets {', '.join(f'{p.offset:.17g}' for p in f.positions)} m")
        for i, j in enumerate(f.joints):
            L.append(f" * theta{i + 1}: unsigned {f.r_theta}-bit code ({_fmt_q(f.r_theta, False, 0)} integer), "
                     f"radians; scale {j.scale:.17g}, offset {j.offset:.17g}")
        for i in range(3):
            s = f.gain_shift[i]
            L.append(f" * A row {i + 1}: signed {f.r_A}-bit, {_fmt_q(f.r_A, True, s) if s >= 0 else f'Q{f.r_A}.0 * 2^{-s}'} "
                     f"in joint-{i + 1} LSB per position LSB ({f.gain_scale(i):.9g} rad/m per code)")
        L += [" */"]

        def const(tag, v, unit):
            num, k = _rational(v)
            return [f"#define {N}_{tag}_NUM INT64_C({num})", f"#define {N}_{tag}_LOG2DEN {k}",
                    f"#define {N}_{tag} {_hexfloat(v)}  /* {v:.17g} {unit} */"]
        L += const("POS_SCALE", px.scale, "m")
        for a, p in zip("XYZ", f.positions):
            L += const(f"{a}_OFFSET", p.offset, "m")
        for i, j in enumerate(f.joints):
            L += const(f"THETA{i + 1}_SCALE", j.scale, "rad")
            L += const(f"THETA{i + 1}_OFFSET", j.offset, "rad")
        for i in range(3):
            L.append(f"#define {N}_A{i + 1}_FRAC_BITS {f.gain_shift[i]}")
        L += ["", "/* Conversions between raw codes and metres / radians.  These use double and are meant for",
              " * the host or an FPU side; the lookup in NAME.c never uses them.  Define",
              f" * {N}_NO_FLOAT to leave them out.  To-code rounding is nearest, ties up, saturated: as",
              " * fixedpoint_som.lookup.encode_positions. */",
              f"#ifndef {N}_NO_FLOAT",
              f"#define {N}_X_TO_M(q) ({N}_X_OFFSET + {N}_POS_SCALE * (double)(q))",
              f"#define {N}_Y_TO_M(q) ({N}_Y_OFFSET + {N}_POS_SCALE * (double)(q))",
              f"#define {N}_Z_TO_M(q) ({N}_Z_OFFSET + {N}_POS_SCALE * (double)(q))"]
        for i in range(3):
            L.append(f"#define {N}_THETA{i + 1}_TO_RAD(q) ({N}_THETA{i + 1}_OFFSET + {N}_THETA{i + 1}_SCALE * (double)(q))")
        L += [f"static inline int32_t {n}_code_from_metres(double m, double offset)",
              "{",
              f"    double t = (m - offset) / {N}_POS_SCALE;",
              "    int64_t f;",
              "    if (!(t >= 0.0)) return 0;",
              f"    if (t >= (double){N}_X_CODE_MAX) return {N}_X_CODE_MAX;",
              "    f = (int64_t)t;               /* t >= 0: truncation is floor */",
              "    if (t - (double)f >= 0.5) f++;",
              "    return (int32_t)f;",
              "}",
              f"#define {N}_M_TO_X(m) {n}_code_from_metres((m), {N}_X_OFFSET)",
              f"#define {N}_M_TO_Y(m) {n}_code_from_metres((m), {N}_Y_OFFSET)",
              f"#define {N}_M_TO_Z(m) {n}_code_from_metres((m), {N}_Z_OFFSET)",
              f"#endif /* {N}_NO_FLOAT */", "",
              "/* Joint codes theta_raw of wrist position codes x_raw (any int32 value; clamped into range).",
              f" * Returns 0 inside the workspace, else a combination of {N}_STATUS_CLAMPED and",
              f" * {N}_STATUS_SATURATED.  Integer-only, reentrant, no writable state. */",
              f"int {n}_lookup(const int32_t x_raw[3], int32_t theta_raw[3]);", "",
              "#ifdef __cplusplus", "}", "#endif", f"#endif /* {N}_H */", ""]
        return "\n".join(L)

    # -- the lookup
    def _readers(self) -> list[str]:
        n, lay = self.name, self.lay
        L = []
        masks = {k: (1 << r) - 1 for k, r in (("w", lay.r_w), ("theta", lay.r_theta), ("A", lay.r_A))}
        if lay.name == "bitpacked":
            W = lay.word_bits
            pre = lay.field_prefix()
            L += [f"#define BPN {lay.bits_per_neuron}u  /* bits per neuron: 3 r_w + 3 r_theta + 9 r_A */",
                  f"#define WB {W}u  /* bits per image word */", "",
                  "/* r-bit field at bit `bit` of the little-endian bit stream (may straddle words) */",
                  "static uint32_t get_bits(uint32_t bit, uint32_t r, uint32_t mask)", "{",
                  "    uint32_t idx = bit / WB;                /* WB a power of two: a shift */",
                  "    uint32_t off = bit % WB;",
                  f"    uint32_t v = (uint32_t){n}_image[idx] >> off;",
                  "    uint32_t got = WB - off;",
                  "    while (got < r) {",
                  "        idx++;",
                  f"        v |= (uint32_t){n}_image[idx] << got;   /* got < r <= 32 */",
                  "        got += WB;", "    }",
                  "    return v & mask;", "}", "",
                  "static uint32_t rd_w(uint32_t c, uint32_t a)",
                  f"{{ return get_bits(c * BPN + {pre[0]}u + a * {lay.r_w}u, {lay.r_w}u, {_u32(masks['w'])}); }}",
                  "static uint32_t rd_th(uint32_t c, uint32_t i)",
                  f"{{ return get_bits(c * BPN + {pre[3]}u + i * {lay.r_theta}u, {lay.r_theta}u, {_u32(masks['theta'])}); }}",
                  "static uint32_t rd_a_bits(uint32_t c, uint32_t i, uint32_t j)",
                  f"{{ return get_bits(c * BPN + {pre[6]}u + (3u * i + j) * {lay.r_A}u, {lay.r_A}u, {_u32(masks['A'])}); }}"]
        elif lay.name == "words":
            for kind, fn, idx, args in (("w", "rd_w", "3u * c + a", "uint32_t c, uint32_t a"),
                                        ("theta", "rd_th", "3u * c + i", "uint32_t c, uint32_t i"),
                                        ("A", "rd_a_bits", "9u * c + 3u * i + j", "uint32_t c, uint32_t i, uint32_t j")):
                s = lay.section(kind)
                L += [f"static uint32_t {fn}({args})", "{",
                      f"    uint32_t e = {idx};   /* element; {s.per_word} per {s.elem_bits}-bit word */",
                      f"    return ((uint32_t){n}_{s.name}[e / {s.per_word}u] >> ((e % {s.per_word}u) * {s.width}u)) & {_u32(masks[kind])};",
                      "}"]
        else:
            L += [f"static uint32_t rd_w(uint32_t c, uint32_t a) {{ return (uint32_t){n}_w[3u * c + a]; }}",
                  f"static uint32_t rd_th(uint32_t c, uint32_t i) {{ return (uint32_t){n}_theta[3u * c + i]; }}",
                  f"static int32_t rd_a(uint32_t c, uint32_t i, uint32_t j) {{ return (int32_t){n}_A[9u * c + 3u * i + j]; }}"]
        if lay.name != "native":
            S = 1 << (lay.r_A - 1)
            if lay.r_A < 32:
                body = f"return (int32_t)(v ^ {_u32(S)}) - (int32_t){_u32(S)};"
            else:
                body = f"return (int32_t)((int64_t)(v ^ {_u32(S)}) - (int64_t){_u32(S)});"
            L += ["/* two's-complement r_A-bit pattern to int32: (v ^ S) - S, S = 2^(r_A - 1) */",
                  "static int32_t rd_a(uint32_t c, uint32_t i, uint32_t j)",
                  f"{{ uint32_t v = rd_a_bits(c, i, j); {body} }}"]
        return L

    def _source(self) -> str:
        n, lay, plan, t = self.name, self.lay, self.plan, self.table
        N = n.upper()
        f = t.fmt
        L = [self._banner(".c"), f'#include "{n}.h"', "",
             "/* ---- the table image: exactly the bytes firmware_model.memory lays out ---- */"]
        for s in lay.sections:
            a = self.image.arrays[s.name]
            per_line = {8: 16, 16: 12, 32: 8}[s.elem_bits]
            L += [f"static const {s.ctype} {n}_{s.name}[{s.n_elems}] = {{", _array_lines(a, s.ctype, per_line), "};"]
        L += ["", "/* ---- field readers (firmware_model.controller: get_bits, read_w, read_theta, read_A) ---- */"]
        L += self._readers()
        X = (1 << f.r_w) - 1
        L += ["", "/* ---- inputs: clamp to the code range 0 .. X = 2^r_w - 1 (status bit 0) ---- */",
              "static uint32_t clamp_pos(int32_t v)",
              f"{{ return v < 0 ? 0u : ((uint32_t)v > {X}u ? {X}u : (uint32_t)v); }}", ""]
        if plan.grid:
            strides = (t.shape[1] * t.shape[2], t.shape[2], 1)
            L += ["/* ---- winner, grid search: direct index, then walk to the nearest axis code.",
                  " * |q - W[k-1]| <= |q - W[k]|  <=>  2q <= W[k-1] + W[k]  (W strictly increasing) ---- */"]
            for a in range(3):
                na = t.shape[a]
                st = strides[a]
                if plan.start_bits[a] == 32:
                    start = f"(q * {na}u) >> {f.r_w}"
                else:
                    start = f"(uint32_t)(((uint64_t)q * {na}u) >> {f.r_w})"
                L += [f"static uint32_t axis{a}(uint32_t q, uint32_t *wq)", "{",
                      f"    uint32_t k = {start};   /* <= n - 1 */",
                      "    uint32_t q2 = 2u * q;",
                      f"    uint32_t wk = rd_w(k * {st}u, {a}u), wn;",
                      "    /* q < W[k]: down while the lower code is no farther; else up while the upper one is",
                      "     * nearer (q >= W[k] never steps down, q < W[k] never up) */",
                      "    if (q < wk) {",
                      f"        while (k > 0u && q2 <= (wn = rd_w((k - 1u) * {st}u, {a}u)) + wk) {{ k--; wk = wn; }}",
                      "    } else {",
                      f"        while (k < {na - 1}u && q2 > (wn = rd_w((k + 1u) * {st}u, {a}u)) + wk) {{ k++; wk = wn; }}",
                      "    }",
                      "    *wq = wk;   /* the winner's prototype coordinate w_c,a */",
                      "    return k;", "}"]
        else:
            DT = f"uint{plan.dist_bits}_t"
            L += ["/* ---- winner, exact search: nearest prototype, ties to the lowest index ---- */",
                  "static uint32_t absdiff(uint32_t a, uint32_t b) { return a >= b ? a - b : b - a; }",
                  "static uint32_t exact_winner(uint32_t q0, uint32_t q1, uint32_t q2)", "{",
                  f"    uint32_t best = 0u, c;", f"    {DT} bd = 0u;",
                  f"    for (c = 0u; c < {t.N}u; c++) {{",
                  "        uint32_t e0 = absdiff(q0, rd_w(c, 0u));",
                  "        uint32_t e1 = absdiff(q1, rd_w(c, 1u));",
                  "        uint32_t e2 = absdiff(q2, rd_w(c, 2u));",
                  f"        {DT} dist = ({DT})e0 * e0 + ({DT})e1 * e1 + ({DT})e2 * e2;",
                  "        if (c == 0u || dist < bd) { bd = dist; best = c; }", "    }",
                  "    return best;", "}"]
        T = (1 << f.r_theta) - 1
        L += ["", "/* ---- joint i: acc = sum_j A_ij d_j; delta = round half up (acc / 2^s); t = theta + delta,",
              " * saturated (status bit 1).  Rounding without >> of a negative value: u = acc + H is",
              " * non-negative for every acc the formats allow (H = 2^(s-1) + B, B a multiple of 2^s, see",
              " * firmware_model.ranges), and floor((acc + 2^(s-1)) / 2^s) = (u >> s) - B / 2^s. ---- */"]
        for i, row in enumerate(plan.rows):
            AT = f"int{row.bits}_t"
            UT = f"uint{row.bits}_t"
            L += [f"static int32_t joint{i}(uint32_t c, int32_t d0, int32_t d1, int32_t d2, int *st)", "{",
                  f"    /* |acc| <= {row.acc_bound}; delta in [{row.delta_lo}, {row.delta_hi}] */"]
            if row.shift > 0:
                lit = f"{row.half_bias}u" if row.bits == 32 else f"UINT64_C({row.half_bias})"
                L += [f"    /* u = acc + H, summed modulo 2^{row.bits} in unsigned arithmetic: its true value is in",
                      f"     * [{row.half_bias - row.acc_bound}, {row.half_bias + row.acc_bound}], so nothing wraps */",
                      f"    {UT} u = {lit} + ({UT})rd_a(c, {i}u, 0u) * ({UT})d0 + ({UT})rd_a(c, {i}u, 1u) * ({UT})d1"
                      f" + ({UT})rd_a(c, {i}u, 2u) * ({UT})d2;",
                      f"    {AT} delta = ({AT})(u >> {row.shift}) - {row.bias_q};"]
            else:
                L.append(f"    {AT} acc = ({AT})rd_a(c, {i}u, 0u) * d0 + ({AT})rd_a(c, {i}u, 1u) * d1"
                         f" + ({AT})rd_a(c, {i}u, 2u) * d2;")
            if row.shift == 0:
                L.append(f"    {AT} delta = acc;")
            elif row.shift < 0:
                L.append(f"    {AT} delta = acc * {1 << -row.shift};")
            L.append(f"    {AT} t = ({AT})rd_th(c, {i}u) + delta;")
            if row.t_lo < 0 or row.t_hi > T:
                L += [f"    if (({UT})t > {T}u) {{   /* t < 0 or t > THETA_CODE_MAX */",
                      f"        *st |= {N}_STATUS_SATURATED;",
                      f"        return t < 0 ? 0 : {T};", "    }"]
            L += ["    return (int32_t)t;", "}"]
        L += ["", "/* ---- the lookup (firmware_model.controller.lookup_one) ---- */",
              f"int {n}_lookup(const int32_t x_raw[3], int32_t theta_raw[3])", "{",
              "    int st = 0;",
              "    uint32_t q0 = (uint32_t)x_raw[0], q1 = (uint32_t)x_raw[1], q2 = (uint32_t)x_raw[2];",
              "    /* X = 2^r_w - 1, so (q0 | q1 | q2) > X iff some q > X; a negative x_raw converts to",
              "     * a value >= 2^31 > X.  One test on the common path. */",
              f"    if ((q0 | q1 | q2) > {X}u) {{",
              f"        st = {N}_STATUS_CLAMPED;",
              "        q0 = clamp_pos(x_raw[0]); q1 = clamp_pos(x_raw[1]); q2 = clamp_pos(x_raw[2]);",
              "    }"]
        L.append("    uint32_t w0, w1, w2;")
        if plan.grid:
            L.append(f"    uint32_t c = (axis0(q0, &w0) * {t.shape[1]}u + axis1(q1, &w1)) * {t.shape[2]}u"
                     f" + axis2(q2, &w2);")
        else:
            L += ["    uint32_t c = exact_winner(q0, q1, q2);",
                  "    w0 = rd_w(c, 0u); w1 = rd_w(c, 1u); w2 = rd_w(c, 2u);"]
        L += ["    int32_t d0 = (int32_t)q0 - (int32_t)w0;   /* |d| <= %d */" % plan.max_d,
              "    int32_t d1 = (int32_t)q1 - (int32_t)w1;",
              "    int32_t d2 = (int32_t)q2 - (int32_t)w2;",
              "    theta_raw[0] = joint0(c, d0, d1, d2, &st);",
              "    theta_raw[1] = joint1(c, d0, d1, d2, &st);",
              "    theta_raw[2] = joint2(c, d0, d1, d2, &st);",
              "    return st;", "}", ""]
        return "\n".join(L)

    def _golden(self) -> str:
        n = self.name
        N = n.upper()
        M = len(self.golden_in)
        L = [self._banner("_golden.h"), f"#ifndef {N}_GOLDEN_H", f"#define {N}_GOLDEN_H",
             "#include <stdint.h>", "",
             "/* inputs x_raw, the expected theta_raw and status of the emulated controller */",
             f"#define {N}_GOLDEN_COUNT {M}u", f"static const int32_t {n}_golden_in[{M}][3] = {{"]
        L += ["    {%s}," % ", ".join(_signed_literal(int(v), 32) for v in r) for r in self.golden_in]
        L += ["};", f"static const int32_t {n}_golden_out[{M}][3] = {{"]
        L += ["    {%s}," % ", ".join(str(int(v)) for v in r) for r in self.golden_out]
        L += ["};", f"static const uint8_t {n}_golden_status[{M}] = {{"]
        st = [int(v) for v in self.golden_status]
        L += ["    " + ", ".join(str(v) for v in st[i:i + 32]) + "," for i in range(0, M, 32)]
        L += ["};", f"#endif /* {N}_GOLDEN_H */", ""]
        return "\n".join(L)

    def _test(self) -> str:
        n = self.name
        N = n.upper()
        return "\n".join([
            self._banner("_test.c"),
            "#include <stdio.h>", "#include <string.h>", f'#include "{n}.h"', f'#include "{n}_golden.h"', "",
            "int main(int argc, char **argv)", "{",
            "    unsigned k, passed = 0u, failed = 0u;",
            '    if (argc > 1 && strcmp(argv[1], "--stdin") == 0) {',
            "        long a, b, c;",
            '        while (scanf("%ld %ld %ld", &a, &b, &c) == 3) {',
            "            int32_t x[3], t[3];",
            "            int s;",
            "            x[0] = (int32_t)a; x[1] = (int32_t)b; x[2] = (int32_t)c;",
            f"            s = {n}_lookup(x, t);",
            '            printf("%ld %ld %ld %d\\n", (long)t[0], (long)t[1], (long)t[2], s);',
            "        }", "        return 0;", "    }",
            f"    for (k = 0u; k < {N}_GOLDEN_COUNT; k++) {{",
            "        int32_t t[3];",
            f"        int s = {n}_lookup({n}_golden_in[k], t);",
            f"        if (s == (int){n}_golden_status[k] && t[0] == {n}_golden_out[k][0] &&",
            f"            t[1] == {n}_golden_out[k][1] && t[2] == {n}_golden_out[k][2]) {{",
            "            passed++;", "        } else {", "            failed++;",
            '            printf("mismatch %u: got %ld %ld %ld status %d\\n", k, (long)t[0], (long)t[1], (long)t[2], s);',
            "        }", "    }",
            '    printf("%u passed, %u failed\\n", passed, failed);',
            "    return failed == 0u ? 0 : 1;", "}", ""])


def export_c(table, directory, name: str, **kw) -> Export:
    """Generate and write the C files of ``table``; returns the :class:`Export`."""
    ex = Export(table, name, **kw)
    ex.write(directory)
    return ex
