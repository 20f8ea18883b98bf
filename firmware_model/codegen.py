"""C99 export of a table of any kind: ``NAME.h``, ``NAME.c``, golden vectors and a host test program.

One path for every kind: :class:`Export` writes the same C API for each (raw codes, integer
µm, float metres unless ``NAME_NO_FLOAT``, double with ``NAME_WITH_DOUBLE``; the cube-bound
macros; the status bits CLAMPED, SATURATED, OUTSIDE; the accuracy found and certified; the
golden vectors and the host test), and takes the kind's own part -- memory image, range plan,
``NAME_lookup`` -- from its entry in :data:`firmware_model.kinds.FIRMWARE_KINDS`.

The C text is in ``firmware_model/templates/`` (``header.h.in``, ``lookup.c.in`` /
``kinds_vertex.c.in`` and their fragments, ``golden.h.in``, ``test.c.in``); this module chooses the
fragments and fills in the numbers.  The llm table's lookup (:class:`LlmPart`) is the text of
:func:`firmware_model.controller.lookup_one`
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

from . import convert as cv
from .controller import Controller
from .ctemplates import fill, fragment
from .errors import ParameterError
from .memory import Image
from .vectors import metre_targets, um_targets

GOLDEN_DEFAULT = 512
NO_CERTIFICATE = ("no certified bound stored in this table file; `fpsom certify TABLE --write OUT.npz` "
                  "(or `fpsom optimize ... --write-table`) stores one")
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,62}$")
_C_KEYWORDS = {"auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
               "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict",
               "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union",
               "unsigned", "void", "volatile", "while", "main"}


def check_name(name: str) -> str:
    """``name`` if it is a usable C identifier prefix, else ValueError."""
    if not _IDENT.match(name or "") or name in _C_KEYWORDS:
        raise ParameterError(f"the C name prefix must be a C identifier (letters, digits, _; not starting with "
                             f"a digit; not a keyword), got {name!r}", "name")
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


def _arm_name(ws) -> str:
    if ws.arm is None:
        return "none (learned from a robot log without an arm model)"
    return str(ws.arm.title)


def _frame_text(ws) -> str:
    if ws.arm is None:
        return "the frame of the robot log's measured positions"
    return str(getattr(ws.arm, "frame", "the base frame of the kinematic model: standard Denavit-Hartenberg "
                                        "frame 0, z up along joint 1's axis, origin at the base"))


def _angles_text(ws) -> str:
    if ws.arm is None:
        return "the units of the robot log's joint columns (radians; metres for a prismatic joint)"
    q = np.degrees(np.asarray(ws.arm.qlim_array, dtype=np.float64))     # the table's joints' limits (J, 2)
    lim = ", ".join(f"theta{i + 1} in [{q[i, 0]:g}, {q[i, 1]:g}] deg" for i in range(len(q)))
    return str(getattr(ws.arm, "angle_convention", "zero and sign as the model's standard DH joint "
                                                     "variables")) + f"; joint limits {lim}"


def _redundancy_text(table) -> str:
    """The header lines of a redundant arm's table (its ``redundancy`` record, fixedpoint_som.redundancy): which
    joints it answers, the criterion choosing each neuron's posture and its arguments; "" for any other table."""
    r = (getattr(table, "meta", None) or {}).get("redundancy")
    if not r:
        return ""
    crit = str(r.get("criterion"))
    args = r.get("arguments")
    if args:
        crit += " (" + ", ".join(f"{k}={v}" for k, v in sorted(args.items())) + ")"
    if r.get("learned"):             # a learned table: the criterion entered the learning rule
        how = f"learned by {r['learned']} (its null-space term)"
    else:                            # a converged table: the criterion's posture at each prototype
        seed = ", ".join(f"{float(v):.6g}" for v in r.get("seed", ()))
        how = f"gain {r.get('gain')}, seed posture {seed} rad"
    arm = getattr(getattr(table, "workspace", None), "arm", None)
    held = getattr(arm, "held_indices", None)
    cube = "" if held is None else (f"\n * held arm:      joints {', '.join(str(int(i) + 1) for i in held)} (the cube, branch and "
                                    f"checks are this three-joint arm's, the other table joints at their held values)")
    return (f" * joints:        theta1..{len(r['joints'])} are joints {', '.join(str(int(i) + 1) for i in r['joints'])} "
            f"of the arm (the others held)\n * criterion:     {crit}: each neuron's posture in the self-motion "
            f"({how})" + cube)


def table_certificate(table) -> dict | None:
    """The certificate stored in the table file's metadata (``fpsom certify --write``), or None.

    Valid only for the table it was computed on: :func:`fixedpoint_som.table.fileformat.certificate_of`
    drops it when the table's contents no longer match it.
    """
    from fixedpoint_som.table.fileformat import certificate_of
    return certificate_of(table)


def write_files(directory, files: dict) -> list[str]:
    """Write ``files`` ({name: text}) into ``directory`` (created), each atomically; returns the paths."""
    os.makedirs(directory, exist_ok=True)
    paths = []
    for fname, text in files.items():
        p = os.path.join(directory, fname)
        atomic_write(p, text)
        paths.append(p)
    return paths


def table_accuracy(table, search: str = "auto") -> dict:
    """What the header states about accuracy: the largest error the protocol found, and e_bound if certified.

    ``e_found_mm``: ``fpsom evaluate``'s default protocol (samples, exact code errors of the worst
    and a local ascent: a largest error *found*, not a bound); ``e_bound_mm``: the certificate
    stored in the table file (None when the table has none).
    """
    from fixedpoint_som.kinds import kind_of
    st = kind_of(table).evaluate(table, search=search)   # the table's kind's protocol
    cert = table_certificate(table)
    return {"e_found_mm": float(st["e_max_mm"]), "protocol": "fpsom evaluate, default protocol",
            "e_bound_mm": None if cert is None else float(cert["e_bound_mm"]),
            "certificate": cert}


# ------------------------------------------------------------------------------- golden inputs

def golden_inputs(ctl: Controller, count: int = GOLDEN_DEFAULT, seed: int = 0) -> np.ndarray:
    """Deterministic golden inputs (llm): corners of the code cube, out of range, extremes, random."""
    X = (1 << ctl.layout.r_w) - 1
    imin, imax = -(1 << 31), (1 << 31) - 1
    vals = [0, X, X // 2, imin, imax, -1, X + 1]
    fixed = [[a, b, c] for a in vals for b in vals[:3] for c in vals[:3]]
    fixed += [[a, a, a] for a in vals]
    blocked = getattr(ctl.table, "blocked", None)
    if blocked is not None:     # a table built with obstacles: the prototypes of blocked and free neurons
        for flag in (True, False):
            c = np.flatnonzero(blocked == flag)
            fixed += [[int(v) for v in ctl.table.w[i]] for i in c[np.linspace(0, len(c) - 1, min(8, len(c))).astype(int)]]
    rng = np.random.default_rng(seed)
    n_rand = max(0, count - len(fixed))
    rand = rng.integers(-(X // 8) - 1, X + X // 8 + 2, size=(n_rand, 3))
    out = np.concatenate([np.array(fixed, dtype=np.int64), rand.astype(np.int64)])[:count]
    return np.clip(out, imin, imax)


# -------------------------------------------------------------------------- the llm table's part

class LlmPart:
    """The llm table's part of the C export: image (:mod:`.memory`), range plan (:mod:`.ranges`), lookup.

    ``NAME_lookup`` is the text of :func:`firmware_model.controller.lookup_one`; its emulation,
    bit for bit, is :class:`firmware_model.controller.Controller` (``ctl``).
    """

    def __init__(self, table, layout: str = "bitpacked", word_bits: int = 32, search: str = "auto",
                 acc_bits: int = 64, index_shift: int | None = None):
        self.table = table
        self.ctl = Controller(table, layout, word_bits, search, acc_bits, index_shift)
        self.image: Image = self.ctl.image
        self.lay = self.ctl.layout
        self.plan = self.ctl.plan
        self.index = self.plan.index

    layout = property(lambda self: self.lay.name)
    word_bits = property(lambda self: self.lay.word_bits)

    def lookup(self, x_raw):
        """Joint codes and status of raw codes: the emulated controller (fast path)."""
        return self.ctl.lookup(x_raw)

    def golden_inputs(self, count: int) -> np.ndarray:
        return golden_inputs(self.ctl, count)

    @property
    def image_bytes(self) -> int:
        return self.lay.nbytes

    @property
    def index_bytes(self) -> int:
        """Bytes of the static search index (0 unless exact search through the bucket index)."""
        return self.index.nbytes if self.index is not None else 0

    @property
    def blocked_bytes(self) -> int:
        """Bytes of the blocked bitmap (a table built with obstacles: 1 bit per neuron; else 0)."""
        return sum(b for _, _, b in self._blocked_array().values())

    def _blocked_array(self) -> dict:
        """``{"blocked": (ctype, values, bytes)}`` of a table with blocked neurons (the bitmap beside the image:
        neuron c in bit c % 8 of byte c / 8, :func:`firmware_model.controller.blocked_bitmap`), else {}."""
        if not self.ctl.view.blocked:
            return {}
        from .controller import blocked_bitmap
        b = blocked_bitmap(self.table.blocked)
        return {"blocked": ("uint8_t", b, len(b))}

    @property
    def formula_bits(self) -> int:
        return self.lay.formula_bits

    def digest_bytes(self) -> bytes:
        t = self.table
        return b"".join([np.ascontiguousarray(t.w).tobytes(), np.ascontiguousarray(t.theta).tobytes(),
                         np.ascontiguousarray(t.A).tobytes()])

    def describe_lines(self) -> list[str]:
        t, f = self.table, self.table.fmt
        return [" * Theta(x) = Theta_c + A_c (x - w_c), c the winner neuron (2.1, 4.1; Brause).",
                f" * lattice {t.shape[0]} x {t.shape[1]} x {t.shape[2]} (N = {t.N}), r_w = {f.r_w}, "
                f"r_theta = {f.r_theta}, r_A = {f.r_A}",
                f" * layout {self.lay.name}" + (f", {self.lay.word_bits}-bit words" if self.lay.word_bits else "")
                + f", search {self._search_note()}"]

    def _search_note(self) -> str:
        if self.plan.grid:
            return "grid"
        if self.index is None:
            return "brute (every neuron)"
        ix = self.index
        return (f"exact (bucket index 2^{ix.shift} codes, {ix.n_buckets} buckets, mean "
                f"{ix.mean_candidates:.2f} candidates, at most {ix.max_candidates}, {ix.nbytes} bytes)")

    def kind_defines(self, N: str) -> list[str]:
        t = self.table
        return [f"#define {N}_N1 {t.shape[0]}u", f"#define {N}_N2 {t.shape[1]}u", f"#define {N}_N3 {t.shape[2]}u",
                f"#define {N}_N {t.N}u  /* neurons */"]

    def size_defines(self, name: str) -> list[str]:
        N = name.upper()
        J = self.lay.joints
        out = [f"#define {N}_FORMULA_BITS {self.lay.formula_bits}u  /* N (3 r_w + {J} r_theta + {3 * J} r_A), (5.1) */",
               f"#define {N}_BITS_PER_NEURON {self.lay.bits_per_neuron}u"]
        out += [f"#define {N}_ARRAY_{s.name.upper()}_BYTES {s.nbytes}u  /* {name}_{s.name}: {s.n_elems} x {s.ctype} */"
                for s in self.lay.sections]
        out += [f"#define {N}_ARRAY_{k.upper()}_BYTES {b}u  /* {name}_{k}: {len(v)} x {ct} */"
                for k, (ct, v, b) in self._index_arrays().items()]
        out += [f"#define {N}_ARRAY_{k.upper()}_BYTES {b}u  /* {name}_{k}: {len(v)} x {ct}, 1 bit per neuron "
                f"(STATUS_BLOCKED) */" for k, (ct, v, b) in self._blocked_array().items()]
        return out

    def format_notes(self) -> list[str]:
        f = self.table.fmt
        notes = []
        for i in range(len(f.joints)):
            s = f.gain_shift[i]
            q = _fmt_q(f.r_A, True, s) if s >= 0 else f"Q{f.r_A}.0 * 2^{-s}"
            notes.append(f" * A row {i + 1}: signed {f.r_A}-bit, {q} in joint-{i + 1} LSB per position LSB "
                         f"({f.gain_scale(i):.9g} rad/m per code)")
        return notes

    def constants(self, N: str) -> list[str]:
        return [f"#define {N}_A{i + 1}_FRAC_BITS {s}" for i, s in enumerate(self.table.fmt.gain_shift)]

    def table_symbols(self, name: str) -> dict:
        out = {f"{name}_{s.name}": s.nbytes for s in self.lay.sections}
        out.update({f"{name}_{k}": v for k, (_, _, v) in self._index_arrays().items()})
        out.update({f"{name}_{k}": v for k, (_, _, v) in self._blocked_array().items()})
        return out

    def _index_arrays(self) -> dict:
        """Index array suffix -> (ctype, values, bytes)."""
        ix = self.index
        if ix is None:
            return {}
        out = {}
        for key, ct, vals in (("ix_start", ix.start_ctype, ix.start), ("ix_cand", ix.cand_ctype, ix.cand)):
            out[key] = (ct, vals, len(vals) * (2 if ct == "uint16_t" else 4))
        return out

    def cli_lines(self, name: str) -> list[str]:
        """What ``fpsom export-c`` prints about this part."""
        lay = self.lay
        out = [f"image: {self.image_bytes} bytes ({lay.describe()})"]
        if self.index is not None:
            ix = self.index
            out.append(f"search index: {self.index_bytes} bytes ({ix.n_buckets} buckets of 2^{ix.shift} codes, "
                       f"{ix.mean_candidates:.2f} candidates per bucket on average, at most {ix.max_candidates})")
            out.append(f"search index choice: {ix.rule}")
        else:
            out.append(f"search: {self.plan.search}, no index (0 bytes)")
        if self.blocked_bytes:
            nb = int(self.table.blocked.sum())
            out.append(f"blocked bitmap: {self.blocked_bytes} bytes ({nb} of {self.table.N} neurons blocked by "
                       f"obstacles: STATUS_BLOCKED)")
            out.append(f"flash (image + index + blocked bitmap): "
                       f"{self.image_bytes + self.index_bytes + self.blocked_bytes} bytes")
        else:
            out.append(f"flash (image + index): {self.image_bytes + self.index_bytes} bytes")
        out.append(f"formula (5.1): {lay.formula_bits} bits = {lay.formula_bits / 8:g} bytes; "
                   f"image / formula = {self.image_bytes / (lay.formula_bits / 8):.4f}")
        rows = ", ".join(f"row {i + 1}: int{r.bits}" for i, r in enumerate(self.plan.rows))
        out.append(f"accumulators: {rows} (|d| <= {self.plan.max_d} position LSB)")
        out += [f"int64 needed: {what}: {why}" for what, why in self.plan.wide]
        return out

    # -- the C text of NAME_lookup
    def _readers(self, n: str) -> str:
        lay = self.lay
        masks = {k: _u32((1 << r) - 1) for k, r in (("w", lay.r_w), ("theta", lay.r_theta), ("A", lay.r_A))}
        J = lay.joints
        if lay.name == "bitpacked":
            pre = lay.field_prefix()
            parts = [fragment("readers_bitpacked.c.in", name=n, NAME=n.upper(), bpn=lay.bits_per_neuron,
                              word_bits=lay.word_bits, p_w=pre[0], p_theta=pre[3], p_A=pre[3 + J], r_w=lay.r_w,
                              r_theta=lay.r_theta,
                              r_A=lay.r_A, mask_w=masks["w"], mask_theta=masks["theta"], mask_A=masks["A"])]
        elif lay.name == "words":
            parts = []
            for kind, fn, idx, args in (("w", "rd_w", "3u * c + a", "uint32_t c, uint32_t a"),
                                        ("theta", "rd_th", f"{J}u * c + i", "uint32_t c, uint32_t i"),
                                        ("A", "rd_a_bits", f"{3 * J}u * c + 3u * i + j",
                                         "uint32_t c, uint32_t i, uint32_t j")):
                s = lay.section(kind)
                parts.append(fragment("reader_words.c.in", fn=fn, args=args, element=idx, per_word=s.per_word,
                                      elem_bits=s.elem_bits, name=n, section=s.name, width=s.width,
                                      mask=masks[kind]))
        else:
            parts = [fragment("readers_native.c.in", name=n, J=J, J3=3 * J)]
        if lay.name != "native":
            S = _u32(1 << (lay.r_A - 1))
            if lay.r_A < 32:
                body = f"return (int32_t)(v ^ {S}) - (int32_t){S};"
            else:
                body = f"return (int32_t)((int64_t)(v ^ {S}) - (int64_t){S});"
            parts.append(fragment("rd_a_signed.c.in", body=body))
        return "\n".join(parts)

    def _winner(self, n: str) -> tuple[str, str]:
        """The winner search functions and the statement of NAME_lookup that calls them."""
        t, f, plan = self.table, self.table.fmt, self.plan
        if plan.grid:
            strides = (t.shape[1] * t.shape[2], t.shape[2], 1)
            axes = []
            for a in range(3):
                na = t.shape[a]
                if plan.start_bits[a] == 32:
                    start = f"(q * {na}u) >> {f.r_w}"
                else:
                    start = f"(uint32_t)(mul_u32(q, {na}u) >> {f.r_w})"
                axes.append(fragment("axis.c.in", a=a, start=start, stride=strides[a], last=na - 1))
            return (fragment("grid_winner.c.in", axes="\n".join(axes)),
                    fragment("call_grid.c.in", n2=t.shape[1], n3=t.shape[2]))
        if self.index is not None:
            ix = self.index
            if self.lay.name == "native":
                w = [f"(uint32_t){n}_w[3u * c + {a}u]" for a in range(3)]
            else:
                w = [f"rd_w(c, {a}u)" for a in range(3)]
            DT = f"uint{plan.dist_bits}_t"
            dist = fragment("dist2_wrap.c.in" if plan.dist_bits == 32 else "dist2_wide.c.in", DT=DT,
                            w0=w[0], w1=w[1], w2=w[2], absdiff=fragment("absdiff.c.in"), sq0=_square("e0_", 64),
                            sq1=_square("e1_", 64),
                            sq2=_square("e2_", 64))
            if plan.dist_bits == 64:
                dist = fragment("lt64.c.in") + "\n" + dist
            return (fragment("indexed_winner.c.in", DT=DT, dist=dist, less=_less("d", "bd", plan.dist_bits),
                             shift=ix.shift, B1=ix.dims[1],
                             B2=ix.dims[2], name=n, n_buckets=ix.n_buckets, n_cand=len(ix.cand),
                             mean_cand=f"{ix.mean_candidates:.2f}", max_cand=ix.max_candidates,
                             index_bytes=ix.nbytes, max_dist=ix.max_dist),
                    fragment("call_exact.c.in"))
        brute = fragment("exact_winner.c.in", DT=f"uint{plan.dist_bits}_t", N=t.N, absdiff=fragment("absdiff.c.in"),
                         sq0=_square("e0", plan.dist_bits),
                         sq1=_square("e1", plan.dist_bits), sq2=_square("e2", plan.dist_bits),
                         less=_less("dist", "bd", plan.dist_bits))
        return (fragment("lt64.c.in") + "\n" + brute if plan.dist_bits == 64 else brute), fragment("call_exact.c.in")

    def _joint(self, i: int, row, n: str) -> str:
        """Joint row i (4.1) with the widths the range plan chose."""
        AT, UT = f"int{row.bits}_t", f"uint{row.bits}_t"
        T = (1 << self.table.fmt.r_theta) - 1
        # A_ij d_j: in 32 bits the product of the row's type; in 64 bits mul_s32_s32 (SMULL, MUL + MULH; on
        # ARMv6-M through mul_u32 without a branch: no __aeabi_lmul), cast to the unsigned type for u's sum
        if row.bits == 64:
            cast = f"({UT})" if row.shift > 0 else ""
            p = {f"p{j}": f"{cast}mul_s32_s32(rd_a(c, {i}u, {j}u), d{j})" for j in range(3)}
        elif row.shift > 0:
            p = {f"p{j}": f"({UT})rd_a(c, {i}u, {j}u) * ({UT})d{j}" for j in range(3)}
        else:
            p = {f"p{j}": f"({AT})rd_a(c, {i}u, {j}u) * d{j}" for j in range(3)}
        if row.shift > 0:
            h = f"{row.half_bias}u" if row.bits == 32 else f"UINT64_C({row.half_bias})"
            delta = fragment("joint_biased.c.in", bits=row.bits, u_lo=row.half_bias - row.acc_bound,
                             u_hi=row.half_bias + row.acc_bound, UT=UT, AT=AT, h=h, shift=row.shift,
                             bias_q=row.bias_q, **p)
        else:
            delta = fragment("joint_plain.c.in", AT=AT, delta="acc" if row.shift == 0 else f"acc * {1 << -row.shift}",
                             **p)
        saturate = "    (void)st;   /* t cannot leave [0, THETA_CODE_MAX]: no status to set */"
        if row.t_lo < 0 or row.t_hi > T:
            saturate = fragment("joint_saturate.c.in", UT=UT, tmax=T, NAME=n.upper())
        return fragment("joint.c.in", i=i, acc_bound=row.acc_bound, delta_lo=row.delta_lo, delta_hi=row.delta_hi,
                        delta=delta, AT=AT, saturate=saturate)

    def _multipliers(self) -> str:
        """The product helpers the lookup uses (an unused static function would fail -Werror): ``mul_u32``
        (32 x 32 -> 64, the grid start's, the wide distances' and the unit conversions'), and ``mul_s32_s32``
        where a joint row is 64-bit; on ARMv6-M both branch-free and without a libgcc helper."""
        out = [fragment("mul_u32.c.in")]
        if any(r.bits == 64 for r in self.plan.rows):
            out.append(fragment("mul_s32_s32.c.in"))
        return "\n\n".join(out)

    def source(self, n: str, banner: str, conversions: str) -> str:
        """``NAME.c``: the image (and index) arrays, the readers, the winner search, the joint rows, NAME_lookup."""
        lay, plan = self.lay, self.plan
        per_line = {8: 16, 16: 12, 32: 8}
        arrays = [fragment("array.c.in", ctype=s.ctype, name=n, NAME=n.upper(), section=s.name, n_elems=s.n_elems,
                           values=_array_lines(self.image.arrays[s.name], s.ctype, per_line[s.elem_bits]))
                  for s in lay.sections]
        arrays += [fragment("array.c.in", ctype=ct, name=n, NAME=n.upper(), section=k, n_elems=len(v),
                            values=_array_lines(v, ct, per_line[16 if ct == "uint16_t" else 32]))
                   for k, (ct, v, _) in self._index_arrays().items()]
        arrays += [fragment("array.c.in", ctype=ct, name=n, NAME=n.upper(), section=k, n_elems=len(v),
                            values=_array_lines(v, ct, per_line[8]))
                   for k, (ct, v, _) in self._blocked_array().items()]
        blocked = "" if not self.blocked_bytes else (
            f"    if (((uint32_t){n}_blocked[c >> 3] >> (c & 7u)) & 1u)   /* the winner's cell lets a link meet an obstacle */\n"
            f"        st |= {n.upper()}_STATUS_BLOCKED;")
        winner, call = self._winner(n)
        return fill("lookup.c.in", banner=banner, name=n, NAME=n.upper(), arrays="\n".join(arrays),
                    readers=self._readers(n), xmax=(1 << lay.r_w) - 1, winner=winner,
                    joints="\n".join(self._joint(i, row, n) for i, row in enumerate(plan.rows)),
                    joint_calls="\n".join(f"    theta_raw[{i}] = joint{i}(c, d0, d1, d2, &st);"
                                          for i in range(len(plan.rows))),
                    winner_call=call, blocked_check=blocked, max_d=plan.max_d, mul=self._multipliers(),
                    conversions=conversions)



def _less(a: str, b: str, bits: int) -> str:
    """``a < b`` of two squared distances in ``bits`` (64: ``LT64``, branch-free where a core compares word by word)."""
    return f"{a} < {b}" if bits == 32 else f"LT64({a}, {b})"


def _square(e: str, bits: int) -> str:
    """The square of the uint32 ``e`` in ``bits`` (32: modulo 2^32; 64: exact, through ``mul_u32``)."""
    return f"(uint32_t){e} * {e}" if bits == 32 else f"mul_u32({e}, {e})"


_STATUS_BLOCKED_TEXT = """/* BLOCKED   (a table built with obstacles, docs/redundancy.md) the winner neuron's cell lets a link
 *           of the arm meet an obstacle: the angles are the table's, NOT a collision-free answer
 *           (fpsom lookup's status bit 3).  Never drive the arm to angles returned with BLOCKED. */
#define NAME_STATUS_BLOCKED 8"""


# ------------------------------------------------------------------- the export, every kind

class Export:
    """The generated files of one table of any kind (text in memory; :meth:`write` puts them on disk).

    ``layout`` (default: the kind's first, ``bitpacked``) must be one the kind's C reads
    (ParameterError otherwise); ``search`` and ``index_shift`` are the llm table's winner search.
    The kind's part (``part``: image, range plan, ``NAME_lookup``) comes from
    :func:`firmware_model.kinds.firmware_kind`; its attributes (``ctl``, ``lay``, ``plan``,
    ``index`` of an llm table; ``plan`` of a vertex table) are reachable on the export.
    """

    GOLDEN_MAIN = "golden_main.c.in"

    def __init__(self, table, name: str, layout: str | None = None, word_bits: int = 32,
                 search: str = "auto", acc_bits: int = 64, golden: int = GOLDEN_DEFAULT,
                 index_shift: int | None = None, accuracy: dict | None = None, pose=None,
                 pose_golden: int | None = None):
        from .kinds import firmware_kind
        self.name = check_name(name)
        self.table = table
        self.kind = firmware_kind(table)
        layout = self.kind.check_layout(layout or self.kind.layouts[0])
        self.part = self.kind.part(table, layout, word_bits, search, acc_bits, index_shift)
        self.image = self.part.image
        self.accuracy = dict(accuracy or {})
        f = table.fmt
        self.um_axes = tuple(cv.um_axis(p.offset, p.scale, f.r_w) for p in f.positions)
        self.urad_joints = tuple(cv.urad_joint(j.offset, j.scale, f.r_theta) for j in f.joints)
        self.golden_in = self.part.golden_inputs(golden)
        self.golden_out, self.golden_status = self.part.lookup(self.golden_in)
        n_phys = max(8, min(golden, 64))
        self.golden_um_in = um_targets(table, 27 + n_phys)
        self.golden_um_out, self.golden_um_status = self.lookup_um(self.golden_um_in)
        self.golden_f_in = metre_targets(table, np.float32, 65 + n_phys)
        self.golden_f_out, self.golden_f_status = self.lookup_metres(self.golden_f_in, "float")
        self.golden_d_in = metre_targets(table, np.float64, 65 + n_phys, seed=1)
        self.golden_d_out, self.golden_d_status = self.lookup_metres(self.golden_d_in, "double")
        self.pose = None
        if pose is not None:         # the pose entries (NAME_pose_lookup): firmware_model.pose_export
            from .pose_export import PosePart
            if pose.table is not table:
                raise ParameterError("the pose table must be built on the exported table", "pose")
            self.pose = PosePart(pose, name, golden=pose_golden or max(32, min(golden, 256)))
        self.files = {f"{name}.h": self._header(), f"{name}.c": self._source(),
                      f"{name}_golden.h": self._golden(), f"{name}_test.c": self._test()}
        if self.pose is not None:
            self.files[f"{name}_pose_main.h"] = self.pose.main_checks() + "\n"

    def __getattr__(self, key):
        part = self.__dict__.get("part")
        if part is None or key.startswith("__"):
            raise AttributeError(key)
        return getattr(part, key)

    # -- the C entries, emulated bit for bit
    def lookup(self, x_raw) -> tuple[np.ndarray, np.ndarray]:
        """``NAME_lookup``: joint codes (M, J) int64 and status (M,) uint8 of int32 raw codes."""
        return self.part.lookup(x_raw)

    def lookup_um(self, x_um) -> tuple[np.ndarray, np.ndarray]:
        """``NAME_lookup_um``: µrad (M, J) of int32 µm targets, and the status (OUTSIDE|CLAMPED outside)."""
        q, st = cv.codes_from_um(x_um, self.um_axes, self.table.fmt.r_w)
        codes, st2 = self.part.lookup(q)
        return cv.urad_from_codes(codes, self.urad_joints), st | st2

    def lookup_metres(self, x_m, precision: str = "float") -> tuple[np.ndarray, np.ndarray]:
        """``NAME_lookup_f`` ('float') or ``NAME_lookup_d`` ('double'): radians and status, bit for bit."""
        dt = {"float": np.float32, "double": np.float64}[precision]
        f = self.table.fmt
        q, st = cv.codes_from_metres(x_m, [p.offset for p in f.positions], f.positions[0].scale, f.r_w, dt)
        codes, st2 = self.part.lookup(q)
        return cv.angles_from_codes(codes, f.joints, dt), st | st2

    def set_accuracy(self, accuracy: dict) -> None:
        """State ``accuracy`` (``e_found_mm``, optional ``e_bound_mm``, ``protocol``) in the header."""
        self.accuracy = dict(accuracy or {})
        self.files[f"{self.name}.h"] = self._header()

    # -- summary used by the CLI
    @property
    def golden_total(self) -> int:
        """Golden vectors the test programs check by default: raw, µm and float (see golden_total_with)."""
        return self.golden_total_with()

    def golden_total_with(self, float_entry: bool = True, double_entry: bool = False) -> int:
        """Golden vectors checked by a build with (or without) the float and double entries."""
        pose = 0 if self.pose is None else self.pose.golden_count + (self.pose.golden_f_count if float_entry else 0)
        return (len(self.golden_in) + len(self.golden_um_in) + (len(self.golden_f_in) if float_entry else 0)
                + (len(self.golden_d_in) if double_entry else 0) + pose)

    @property
    def image_bytes(self) -> int:
        return self.part.image_bytes

    @property
    def index_bytes(self) -> int:
        return self.part.index_bytes

    @property
    def blocked_bytes(self) -> int:
        """The blocked bitmap's bytes (a table built with obstacles; else 0)."""
        return getattr(self.part, "blocked_bytes", 0)

    @property
    def flash_bytes(self) -> int:
        """Image plus index (plus the blocked bitmap): the table's constant data in flash."""
        return self.image_bytes + self.index_bytes + self.blocked_bytes

    @property
    def formula_bytes(self) -> float:
        return self.part.formula_bits / 8

    @property
    def table_symbols(self) -> dict:
        """Array symbol name -> bytes (what the target's ``nm --size`` must show), index included."""
        return self.part.table_symbols(self.name)

    def cli_lines(self) -> list[str]:
        """What ``fpsom export-c`` prints about the export (image, index, flash, (5.1), integer types)."""
        return self.part.cli_lines(self.name)

    def write(self, directory) -> list[str]:
        return write_files(directory, self.files)

    # -- text (the C is in firmware_model/templates/, see firmware_model.ctemplates)
    def _banner(self, what: str) -> str:
        t = self.table
        digest = hashlib.sha256(self.part.digest_bytes()).hexdigest()
        return fragment("banner.in", name=self.name, what=what, arm=_arm_name(t.workspace), kind=self.kind.name,
                        description="\n".join(self.part.describe_lines()), digest=digest)

    def _header(self) -> str:
        n, f, t = self.name, self.table.fmt, self.table
        N = n.upper()
        px = f.positions[0]
        notes = [f" * positions x, y, z: unsigned {f.r_w}-bit code ({_fmt_q(f.r_w, False, 0)} integer), metres;",
                 f" *   scale {px.scale:.17g} m, offsets {', '.join(f'{p.offset:.17g}' for p in f.positions)} m"]
        for i, j in enumerate(f.joints):
            notes.append(f" * theta{i + 1}: unsigned {f.r_theta}-bit code ({_fmt_q(f.r_theta, False, 0)} integer), "
                         f"radians; scale {j.scale:.17g}, offset {j.offset:.17g}")
        notes += self.part.format_notes()

        def const(tag, v, unit):
            num, k = _rational(v)
            return fragment("rational.h.in", NAME=N, tag=tag, num=num, log2den=k, hexfloat=_hexfloat(v),
                            value=f"{v:.17g}", unit=unit)
        consts = [const("POS_SCALE", px.scale, "m")]
        consts += [const(f"{a}_OFFSET", p.offset, "m") for a, p in zip("XYZ", f.positions)]
        for i, j in enumerate(f.joints):
            consts += [const(f"THETA{i + 1}_SCALE", j.scale, "rad"), const(f"THETA{i + 1}_OFFSET", j.offset, "rad")]
        consts += self.part.constants(N)
        ws = t.workspace
        lo = [float(p.offset) for p in f.positions]                 # code 0 and code X of each axis
        hi = [float(p.offset) + float(p.scale) * ((1 << f.r_w) - 1) for p in f.positions]
        cube = {}
        for a, ax in enumerate("xyz"):
            cube[f"{ax}_lo"], cube[f"{ax}_hi"] = f"{lo[a]:.9g}", f"{hi[a]:.9g}"
            cube[f"{ax}_lo_hex"], cube[f"{ax}_hi_hex"] = _hexfloat(lo[a]), _hexfloat(hi[a])
        acc_text, acc_defs = self._accuracy_text(N)
        theta_to_rad = "\n".join(f"#define {N}_THETA{i}_TO_RAD(q) ({N}_THETA{i}_OFFSET + {N}_THETA{i}_SCALE * (double)(q))"
                                 for i in range(1, len(f.joints) + 1))
        return fill("header.h.in", banner=self._banner(".h"), name=n, NAME=N, kind=self.kind.name,
                    joints=len(f.joints), theta_to_rad=theta_to_rad,
                    redundancy=_redundancy_text(t),
                    kind_defines="\n".join(self.part.kind_defines(N)), r_w=f.r_w, r_theta=f.r_theta, r_A=f.r_A,
                    xmax=(1 << f.r_w) - 1, tmax=(1 << f.r_theta) - 1, image_bytes=self.image_bytes,
                    index_bytes=self.index_bytes, flash_bytes=self.flash_bytes,
                    flash_note="IMAGE_BYTES + INDEX_BYTES" + (" + BLOCKED_BYTES" if self.blocked_bytes else ""),
                    blocked_bytes="" if not self.blocked_bytes else
                    f"#define {N}_BLOCKED_BYTES {self.blocked_bytes}u  /* the blocked bitmap {n}_blocked: 1 bit per "
                    f"neuron */",
                    status_blocked="" if not self.blocked_bytes else _STATUS_BLOCKED_TEXT.replace("NAME", N),
                    size_defines="\n".join(self.part.size_defines(n)),
                    format_notes="\n".join(notes), constants="\n".join(consts), arm=_arm_name(ws),
                    config=f"{ws.config} (arm right/left - elbow up/down)" if ws.fast else ws.branch,
                    frame=_frame_text(ws), angles=_angles_text(ws),
                    edge=f"{float(ws.edge):.9g}", accuracy=acc_text, accuracy_defines=acc_defs,
                    pose_api="" if self.pose is None else self.pose.header(), **cube)

    def _accuracy_text(self, N: str) -> tuple[str, str]:
        """The header's accuracy line and defines: the largest error found, and e_bound when certified."""
        a = self.accuracy
        if "e_found_mm" not in a:
            text = "largest error not measured for this export (fpsom export-c measures it)"
            defs = [f"/* {N}_E_FOUND_M: not measured */"]
        else:
            text = (f"e_found = {a['e_found_mm']:.6g} mm (the largest Cartesian error found by "
                    f"{a.get('protocol', 'fpsom evaluate')}: a measurement, not a bound)")
            defs = [f"#define {N}_E_FOUND_M {_hexfloat(a['e_found_mm'] * 1e-3)}  "
                    f"/* {a['e_found_mm']:.6g} mm: largest error found, not a bound */"]
        if a.get("e_bound_mm") is not None:
            c = a.get("certificate") or {}
            how = ", ".join(str(c[k]) for k in ("method",) if c.get(k)) or "certified"
            text += f"; e_bound = {a['e_bound_mm']:.6g} mm (certified bound over the whole cube, {how})"
            defs.append(f"#define {N}_E_BOUND_M {_hexfloat(a['e_bound_mm'] * 1e-3)}  "
                        f"/* {a['e_bound_mm']:.6g} mm certified: no target in the cube is answered worse */")
            if c.get("e_joint_bound_deg") is not None and np.isfinite(c["e_joint_bound_deg"]):
                defs.append(f"#define {N}_E_JOINT_BOUND_RAD {_hexfloat(np.radians(c['e_joint_bound_deg']))}  "
                            f"/* {c['e_joint_bound_deg']:.6g} deg certified joint-space bound */")
        else:
            text += f"; e_bound: {NO_CERTIFICATE}"
            defs.append(f"/* {N}_E_BOUND_M: {NO_CERTIFICATE} */")
        return text, "\n".join(defs)

    def _source(self) -> str:
        text = self.part.source(self.name, self._banner(".c"), self._conversions())
        return text if self.pose is None else text + self.pose.source() + "\n"

    def _conversions(self) -> str:
        """The entries in physical units: µm/µrad (integers), float and (opt-in) double metres/radians."""
        n, N, f = self.name, self.name.upper(), self.table.fmt
        X = (1 << f.r_w) - 1
        um = self.um_axes
        assert len({(a.M, a.F) for a in um}) == 1      # one scale for the three axes
        um_codes = "\n".join(f"    q[{a}] = (int32_t)code_um(x_um[{a}], {_signed_literal(ax.LO, 32)}, "
                             f"{_signed_literal(ax.HI, 32)}, {ax.C0}u, &st);" for a, ax in enumerate(um))
        urad = "\n".join(f"    theta_urad[{i}] = URAD(t[{i}], {j.TM}u, UINT64_C({j.TK}), {j.TF}, {j.TB});"
                          for i, j in enumerate(self.urad_joints))
        reals = []
        for guard, real, sfx in ((f"ifndef {N}_NO_FLOAT", "float", "f"), (f"ifdef {N}_WITH_DOUBLE", "double", "d")):
            lit = (lambda v: float(np.float32(v)).hex() + "f") if real == "float" else (lambda v: float(v).hex())
            codes = "\n".join(f"    q[{a}] = (int32_t)code_{sfx}(x_m[{a}], {lit(p.offset)}, {lit(p.scale)}, &st);"
                               for a, p in enumerate(f.positions))
            outs = "\n".join(f"    theta_rad[{i}] = {lit(j.offset)} + {lit(j.scale)} * ({real})t[{i}];"
                              for i, j in enumerate(f.joints))
            reals.append(fragment("convert_real.c.in", guard=guard, REAL=real, sfx=sfx, name=n, NAME=N, xmax=X,
                                  zero="0.0f" if real == "float" else "0.0",
                                  half="0.5f" if real == "float" else "0.5",
                                  xp1=lit(float(1 << f.r_w)), codes=codes, outputs=outs))
        return fragment("convert.c.in", NAME=N, name=n, xmax=X, um_M=um[0].M, um_F=um[0].F, um_codes=um_codes,
                        urad_outputs=urad, real_entries="\n".join(reals))

    def _golden(self) -> str:
        n = self.name

        def rows(a, fmt):
            return "\n".join("    {%s}," % ", ".join(fmt(v) for v in r) for r in np.asarray(a).tolist())

        def status(st):
            st = [int(v) for v in st]
            return "\n".join("    " + ", ".join(str(v) for v in st[i:i + 32]) + "," for i in range(0, len(st), 32))
        i32 = lambda v: _signed_literal(int(v), 32)           # noqa: E731
        u32 = lambda v: _u32(int(v))                            # noqa: E731
        u64 = lambda v: f"UINT64_C(0x{int(v):016X})"            # noqa: E731
        return fill("golden.h.in", banner=self._banner("_golden.h"), name=n, NAME=n.upper(), M=len(self.golden_in),
                    inputs=rows(self.golden_in, i32), outputs=rows(self.golden_out, lambda v: str(int(v))),
                    status=status(self.golden_status),
                    M_um=len(self.golden_um_in), um_inputs=rows(self.golden_um_in, i32),
                    um_outputs=rows(self.golden_um_out, i32), um_status=status(self.golden_um_status),
                    M_f=len(self.golden_f_in), f_inputs=rows(self.golden_f_in.view(np.uint32), u32),
                    f_outputs=rows(self.golden_f_out.view(np.uint32), u32), f_status=status(self.golden_f_status),
                    M_d=len(self.golden_d_in), d_inputs=rows(self.golden_d_in.view(np.uint64), u64),
                    d_outputs=rows(self.golden_d_out.view(np.uint64), u64), d_status=status(self.golden_d_status),
                    pose_golden="" if self.pose is None else self.pose.golden())

    def _test(self) -> str:
        n = self.name
        return fill("test.c.in", banner=self._banner("_test.c"), name=n, NAME=n.upper(),
                    pose_checks="" if self.pose is None else self.pose.test_checks())


def export_c(table, directory, name: str, **kw) -> Export:
    """Generate and write the C files of ``table`` (any kind); returns the :class:`Export`."""
    ex = Export(table, name, **kw)
    ex.write(directory)
    return ex
