"""Memory images of a fixed-point table, laid out as a microcontroller's flash holds it.

Every neuron c of a table answering J joints (J = 3: the paper's table) has 3 + 4 J fields
(formula 5.1's storage elements), in this order (15 fields for J = 3)::

    k = 0..2           w_c,k          unsigned r_w-bit     (prototype, position codes)
    k = 3..J+2         Theta_c,k-3    unsigned r_theta-bit (joint codes)
    k = J+3..4J+2      A_c,i,j        signed r_A-bit, two's complement, i = (k-J-3) // 3, j = (k-J-3) % 3

Layouts
-------
``bitpacked``  (one array ``image`` of ``word_bits``-bit words)
    The fields of neuron 0, then neuron 1, ... back to back, least significant
    bit first: field (c, k) starts at bit ``c * B + P_k`` of the little-endian bit
    stream, B = 3 r_w + J r_theta + 3 J r_A (bits per neuron) and P_k the sum of the
    widths before k.  Bit b lives in word ``b // word_bits`` at bit ``b % word_bits``;
    a field may straddle words.  Size: ceil(N B / word_bits) words -- formula (5.1)
    rounded up to whole words and nothing more.
``words``  (three arrays ``w``, ``theta``, ``A`` of ``word_bits``-bit words)
    Each kind of field in its own array, ``p = word_bits // r`` fields per word,
    never straddling a word: element j of an array (j = 3c + k for w, J c + k for theta,
    3 J c + 3i + j for A) is in word ``j // p`` at bit ``(j % p) r``.  This is Table 5a's
    "3 SE = 4 byte" (r = 10, 32-bit words).  Size: ceil(3N/p_w) + ceil(J N/p_theta)
    + ceil(3 J N/p_A) words.  Refused when a field is wider than a word.
``native``  (three arrays ``w``, ``theta``, ``A`` of C integer types)
    One field per element of the smallest of uint8/16/32 (w, theta) and
    int8/16/32 (A) that holds it.  ``word_bits`` is ignored.

Arrays are stored little-endian; :meth:`Image.to_bytes` concatenates them in the
order listed.  The same table gives the same bytes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.table import bits_per_neuron, packed_bytes

from .errors import ParameterError

LAYOUTS = ("bitpacked", "words", "native")
WORD_BITS = (8, 16, 32)
FIELDS_PER_NEURON = 15     # of the paper's three-joint table: 3 + 4 J for J joints (Layout.fields_per_neuron)
_UINT = {8: np.uint8, 16: np.uint16, 32: np.uint32}
_CTYPE_U = {8: "uint8_t", 16: "uint16_t", 32: "uint32_t"}
_CTYPE_S = {8: "int8_t", 16: "int16_t", 32: "int32_t"}


def field_widths(r_w: int, r_theta: int, r_A: int, joints: int = 3) -> tuple:
    """Bit width of each of the 3 + 4 J fields of a neuron answering J = ``joints`` joints, in field order."""
    return (r_w,) * 3 + (r_theta,) * joints + (r_A,) * (3 * joints)


def native_bits(r: int) -> int:
    """Bits of the smallest of the 8/16/32-bit C integer types holding an ``r``-bit field (the native layout)."""
    for b in (8, 16, 32):
        if r <= b:
            return b
    raise ValueError(f"a {r}-bit field does not fit a 32-bit integer")


@dataclass(frozen=True)
class Section:
    """One array of the image.

    ``name`` is the C array suffix; ``kind`` 'all' (bitpacked), 'w', 'theta' or 'A';
    ``count`` fields of ``width`` bits (width 0 for the mixed bitpacked stream);
    ``elem_bits`` bits per array element; ``per_word`` fields per element (words layout);
    ``n_elems`` elements; ``signed`` for native A; ``ctype`` its C element type.
    """

    name: str
    kind: str
    count: int
    width: int
    elem_bits: int
    per_word: int
    n_elems: int
    signed: bool
    ctype: str

    @property
    def nbytes(self) -> int:
        return self.n_elems * self.elem_bits // 8

    @property
    def dtype(self) -> np.dtype:
        if self.signed:
            return np.dtype({8: np.int8, 16: np.int16, 32: np.int32}[self.elem_bits])
        return np.dtype(_UINT[self.elem_bits])


@dataclass(frozen=True)
class Layout:
    """Where every field of an N-neuron table lives; see the module docstring."""

    name: str
    word_bits: int
    N: int
    r_w: int
    r_theta: int
    r_A: int
    sections: tuple
    joints: int = 3       # J, the joints each neuron answers

    @classmethod
    def make(cls, name: str, N: int, r_w: int, r_theta: int, r_A: int, word_bits: int = 32,
             joints: int = 3) -> "Layout":
        if name not in LAYOUTS:
            raise ValueError(f"unknown layout {name!r}; choose {', '.join(LAYOUTS)}")
        if word_bits not in WORD_BITS:
            raise ValueError(f"word size must be 8, 16 or 32 bits, got {word_bits}")
        N = int(N)
        if N < 1:
            raise ValueError("a table needs at least one neuron")
        widths = {"w": r_w, "theta": r_theta, "A": r_A}
        J = int(joints)
        counts = {"w": 3 * N, "theta": J * N, "A": 3 * J * N}
        secs = []
        if name == "bitpacked":
            total = N * bits_per_neuron(r_w, r_theta, r_A, J)
            secs.append(Section("image", "all", (3 + 4 * J) * N, 0, word_bits, 0, -(-total // word_bits), False,
                                _CTYPE_U[word_bits]))
        elif name == "words":
            for kind in ("w", "theta", "A"):
                r = widths[kind]
                if r > word_bits:
                    raise ParameterError(f"layout words: a {r}-bit {kind} field does not fit a {word_bits}-bit "
                                         f"word (fields never straddle words); a wider word or the bitpacked "
                                         f"layout holds it", "word_bits")
                p = word_bits // r
                secs.append(Section(kind, kind, counts[kind], r, word_bits, p, -(-counts[kind] // p), False,
                                    _CTYPE_U[word_bits]))
        else:
            for kind in ("w", "theta", "A"):
                r = widths[kind]
                b = native_bits(r)
                signed = kind == "A"
                secs.append(Section(kind, kind, counts[kind], r, b, 1, counts[kind], signed,
                                    (_CTYPE_S if signed else _CTYPE_U)[b]))
            word_bits = 0
        return cls(name, word_bits, N, r_w, r_theta, r_A, tuple(secs), J)

    @classmethod
    def for_table(cls, table, name: str, word_bits: int = 32) -> "Layout":
        f = table.fmt
        return cls.make(name, table.N, f.r_w, f.r_theta, f.r_A, word_bits, len(f.joints))

    @property
    def bits_per_neuron(self) -> int:
        """Formula (5.1) for one neuron (``fixedpoint_som.table.bits_per_neuron``)."""
        return bits_per_neuron(self.r_w, self.r_theta, self.r_A, self.joints)

    @property
    def fields_per_neuron(self) -> int:
        """3 + 4 J fields: w (3), Theta (J), A (3 J)."""
        return 3 + 4 * self.joints

    @property
    def formula_bits(self) -> int:
        """Formula (5.1): N (3 r_w + J r_theta + 3 J r_A)."""
        return self.N * self.bits_per_neuron

    @property
    def nbytes(self) -> int:
        """Exact size of the image in bytes."""
        return sum(s.nbytes for s in self.sections)

    def section(self, kind: str) -> Section:
        for s in self.sections:
            if s.kind == kind or s.kind == "all":
                return s
        raise KeyError(kind)

    def field_prefix(self) -> tuple:
        """Bit offset P_k of field k inside a neuron (bitpacked)."""
        w = field_widths(self.r_w, self.r_theta, self.r_A, self.joints)
        return tuple(int(v) for v in np.concatenate([[0], np.cumsum(w)[:-1]]))

    def describe(self) -> str:
        parts = [f"{s.name}: {s.n_elems} x {s.ctype}" + (f" ({s.per_word} per word)" if self.name == "words"
                                                         else "") for s in self.sections]
        return f"layout {self.name}" + (f", {self.word_bits}-bit words" if self.word_bits else "") + \
            f": {self.nbytes} bytes ({'; '.join(parts)})"


def layout_bytes(N: int, r_w: int, r_theta: int, r_A: int, layout: str, word_bits: int = 32,
                 joints: int = 3) -> int:
    """Image bytes of an N-neuron table in ``layout`` (exact; :func:`image_bytes` of the llm fields)."""
    return image_bytes(llm_field_groups(r_w, r_theta, r_A, joints), N, layout, word_bits)


def llm_field_groups(r_w: int, r_theta: int, r_A: int, joints: int = 3) -> tuple:
    """The llm neuron's field groups (array name, fields per entry, width, signed) for :func:`image_bytes`."""
    return (("w", 3, r_w, False), ("theta", joints, r_theta, False), ("A", 3 * joints, r_A, True))


def image_bytes(groups, entries: int, layout: str, word_bits: int = 32) -> int:
    """The one image-bytes rule of every table kind: bytes of ``entries`` entries of field ``groups``.

    ``groups``: (array name, fields per entry, width in bits, signed) per group, in image order
    (each kind's in :mod:`firmware_model.kinds`).  ``bitpacked``: every entry's fields back to back,
    ceil(entries B / word_bits) words (B = bits per entry: (5.1) or its counterpart rounded up to a
    word); ``words``: per group ceil(count / (word_bits // width)) words (ParameterError if a field
    is wider than a word); ``native``: per group count elements of the smallest of 8/16/32 bits.
    """
    if layout not in LAYOUTS:
        raise ParameterError(f"unknown layout {layout!r}; choose {', '.join(LAYOUTS)}", "layout")
    if word_bits not in WORD_BITS:
        raise ParameterError(f"word size must be 8, 16 or 32 bits, got {word_bits}", "word_bits")
    entries = int(entries)
    if layout == "bitpacked":
        B = sum(per * width for _, per, width, _ in groups)
        return packed_bytes(entries * B, word_bits)
    total = 0
    for name, per, width, _ in groups:
        count = entries * per
        if layout == "native":
            total += count * native_bits(width) // 8
            continue
        if width > word_bits:
            raise ParameterError(f"layout words: a {width}-bit {name} field does not fit a {word_bits}-bit "
                                 f"word (fields never straddle words); a wider word or the bitpacked "
                                 f"layout holds it", "word_bits")
        total += -(-count // (word_bits // width)) * word_bits // 8
    return total


# -- the fields of a table as integers ------------------------------------------------------

def table_fields(table) -> dict:
    """Per kind the flat field values in array order: w (3N,), theta (J N,), A (3 J N,) int64."""
    return {"w": np.ascontiguousarray(table.w, dtype=np.int64).reshape(-1),
            "theta": np.ascontiguousarray(table.theta, dtype=np.int64).reshape(-1),
            "A": np.ascontiguousarray(table.A, dtype=np.int64).reshape(-1)}


def _check_ranges(fields: dict, lay: Layout):
    for kind, r, signed in (("w", lay.r_w, False), ("theta", lay.r_theta, False), ("A", lay.r_A, True)):
        v = fields[kind]
        lo, hi = (-(1 << (r - 1)), (1 << (r - 1)) - 1) if signed else (0, (1 << r) - 1)
        if v.size and (v.min() < lo or v.max() > hi):
            raise ValueError(f"{kind} codes outside the {r}-bit {'signed' if signed else 'unsigned'} range")


def _pack_stream(vals: np.ndarray, widths: np.ndarray, offs: np.ndarray, W: int, n_words: int) -> np.ndarray:
    """OR r-bit patterns ``vals`` (uint64) at bit offsets ``offs`` into ``n_words`` W-bit words."""
    out = np.zeros(n_words, dtype=np.uint64)
    wmask = np.uint64((1 << W) - 1)
    word = (offs // W).astype(np.int64)
    sh = (offs % W).astype(np.uint64)
    big = vals << sh                          # at most 31 + 32 = 63 bits
    span = (sh.astype(np.int64) + widths + W - 1) // W
    for j in range(int(span.max()) if span.size else 0):
        sel = span > j
        part = (big[sel] >> np.uint64(j * W)) & wmask
        np.bitwise_or.at(out, word[sel] + j, part)
    return out


def _unpack_stream(words: np.ndarray, widths: np.ndarray, offs: np.ndarray, W: int) -> np.ndarray:
    nj = (32 + W - 1 + W - 1) // W            # words a <= 32-bit field at bit shift < W can touch
    w64 = np.concatenate([words.astype(np.uint64), np.zeros(nj, dtype=np.uint64)])
    word = (offs // W).astype(np.int64)
    sh = (offs % W).astype(np.uint64)
    acc = np.zeros(offs.shape, dtype=np.uint64)
    for j in range(nj):                       # nj * W <= 64 + W: every shift j * W < 64
        acc |= w64[word + j] << np.uint64(j * W)
    return (acc >> sh) & ((np.uint64(1) << widths.astype(np.uint64)) - np.uint64(1))


def _patterns(v: np.ndarray, r: int) -> np.ndarray:
    """r-bit two's-complement pattern of int64 values (identity for non-negative)."""
    return (v & ((1 << r) - 1)).astype(np.uint64)


def _signed(p: np.ndarray, r: int) -> np.ndarray:
    p = p.astype(np.int64)
    return p - ((p >> (r - 1)) & 1) * (1 << r)


@dataclass
class Image:
    """A table's memory image: the layout and one numpy array per section."""

    layout: Layout
    arrays: dict

    def to_bytes(self) -> bytes:
        """Little-endian bytes of every section, in the layout's order."""
        return b"".join(self.arrays[s.name].astype(s.dtype.newbyteorder("<")).tobytes()
                        for s in self.layout.sections)

    @property
    def nbytes(self) -> int:
        return len(self.to_bytes())

    # -- reading fields back (vectorised; the controller has the scalar C-style reader) --
    def fields(self) -> dict:
        """All fields decoded: w (N,3), theta (N,J), A (N,J,3) int64."""
        lay = self.layout
        N, J = lay.N, lay.joints
        out = {}
        if lay.name == "bitpacked":
            s = lay.sections[0]
            widths = np.array(field_widths(lay.r_w, lay.r_theta, lay.r_A, J), dtype=np.int64)
            prefix = np.array(lay.field_prefix(), dtype=np.int64)
            offs = (np.arange(N, dtype=np.int64)[:, None] * lay.bits_per_neuron + prefix[None, :]).reshape(-1)
            wid = np.tile(widths, N)
            vals = _unpack_stream(self.arrays[s.name], wid, offs, s.elem_bits).reshape(N, 3 + 4 * J)
            out["w"] = vals[:, 0:3].astype(np.int64)
            out["theta"] = vals[:, 3:3 + J].astype(np.int64)
            out["A"] = _signed(vals[:, 3 + J:], lay.r_A).reshape(N, J, 3)
            return out
        for s in lay.sections:
            a = self.arrays[s.name]
            if lay.name == "native":
                v = a.astype(np.int64)
            else:
                j = np.arange(s.count, dtype=np.int64)
                offs = (j // s.per_word) * s.elem_bits + (j % s.per_word) * s.width
                v = _unpack_stream(a, np.full(s.count, s.width, dtype=np.int64), offs, s.elem_bits)
                v = _signed(v, s.width) if s.kind == "A" else v.astype(np.int64)
            out[s.kind] = v.reshape({"w": (N, 3), "theta": (N, J), "A": (N, J, 3)}[s.kind])
        return out

    def field(self, c: int, k: int) -> int:
        """Field k (0 .. 3 + 4 J - 1, see the module docstring) of neuron c, read from the image."""
        lay = self.layout
        J = lay.joints
        if not (0 <= c < lay.N and 0 <= k < lay.fields_per_neuron):
            raise IndexError(f"field ({c}, {k}) outside a {lay.N}-neuron table")
        widths = field_widths(lay.r_w, lay.r_theta, lay.r_A, J)
        if lay.name == "bitpacked":
            s = lay.sections[0]
            off = np.array([c * lay.bits_per_neuron + lay.field_prefix()[k]], dtype=np.int64)
            v = int(_unpack_stream(self.arrays[s.name], np.array([widths[k]]), off, s.elem_bits)[0])
        else:
            kind, j = (("w", 3 * c + k) if k < 3 else (("theta", J * c + k - 3) if k < 3 + J
                                                       else ("A", 3 * J * c + k - 3 - J)))
            s = lay.section(kind)
            a = self.arrays[s.name]
            if lay.name == "native":
                return int(a[j])
            v = (int(a[j // s.per_word]) >> ((j % s.per_word) * s.width)) & ((1 << s.width) - 1)
        if k >= 3 + J and v >> (lay.r_A - 1):
            v -= 1 << lay.r_A
        return v


def build_image(table, layout: str = "bitpacked", word_bits: int = 32) -> Image:
    """The memory image of ``table`` (a :class:`fixedpoint_som.table.FixedTable`) in ``layout``."""
    lay = Layout.for_table(table, layout, word_bits)
    return image_from_fields(lay, table_fields(table))


def image_from_fields(lay: Layout, fields: dict) -> Image:
    """The image of flat field arrays (see :func:`table_fields`) in layout ``lay``."""
    _check_ranges(fields, lay)
    N, J = lay.N, lay.joints
    arrays = {}
    if lay.name == "bitpacked":
        s = lay.sections[0]
        per_neuron = np.concatenate([fields["w"].reshape(N, 3), fields["theta"].reshape(N, J),
                                     fields["A"].reshape(N, 3 * J) & ((1 << lay.r_A) - 1)], axis=1)
        widths = np.array(field_widths(lay.r_w, lay.r_theta, lay.r_A, J), dtype=np.int64)
        prefix = np.array(lay.field_prefix(), dtype=np.int64)
        offs = (np.arange(N, dtype=np.int64)[:, None] * lay.bits_per_neuron + prefix[None, :]).reshape(-1)
        words = _pack_stream(per_neuron.reshape(-1).astype(np.uint64), np.tile(widths, N), offs,
                             s.elem_bits, s.n_elems)
        arrays[s.name] = words.astype(s.dtype)
    else:
        for s in lay.sections:
            v = fields[s.kind]
            if lay.name == "native":
                arrays[s.name] = v.astype(s.dtype)
                continue
            j = np.arange(s.count, dtype=np.int64)
            offs = (j // s.per_word) * s.elem_bits + (j % s.per_word) * s.width
            words = _pack_stream(_patterns(v, s.width), np.full(s.count, s.width, dtype=np.int64), offs,
                                 s.elem_bits, s.n_elems)
            arrays[s.name] = words.astype(s.dtype)
    return Image(lay, arrays)


def formula_bytes(lay: Layout) -> float:
    """Formula (5.1) in bytes (bits / 8, not rounded)."""
    return lay.formula_bits / 8


def bitpacked_words(N: int, bits_per_neuron: int, word_bits: int) -> int:
    """ceil(N * bits_per_neuron / word_bits): the bitpacked image's word count."""
    return math.ceil(N * bits_per_neuron / word_bits)
