"""Storage requirements: formula (5.1) and the paper's Table 5a."""
from __future__ import annotations

import math
import numbers

ELEMENTS_PER_NEURON = 15  # 3 (w) + 3 (Theta) + 9 (A): the paper's k = 3 (3 + 4k in general)


def bits_per_neuron(r_w, r_theta, r_A, k: int = 3):
    """Formula (5.1) per neuron: 3 r_w + k r_theta + 3k r_A bits (3 w, k Theta and 3k A codes).

    ``k`` is the number of joints the table answers (the paper's k = 3: 3 r_w + 3 r_theta + 9 r_A;
    a redundant arm's table stores k joint angles and a k x 3 gain).  Integer bit widths give an int;
    continuous ones (the optimiser's, section 5) a float.
    """
    return 3 * r_w + k * r_theta + 3 * k * r_A


def storage_bits(n, r_w, r_theta, r_A, k: int = 3):
    """Formula (5.1): s = N (3 r_w + k r_theta + 3k r_A) bits (:func:`bits_per_neuron`; k = 3 the paper's).

    ``n`` is a lattice (n1, n2, n3) (N = n1 n2 n3), an integer n (N = n^3), or a real n
    (N = n^3, continuous, as the optimiser of section 5 needs); the r's may be real too.
    """
    return neurons(n) * bits_per_neuron(r_w, r_theta, r_A, k)


def packed_bytes(bits: int, word_bits: int = 32) -> int:
    """Bytes of ``bits`` stored back to back in ``word_bits``-bit words: (5.1)'s bits rounded up to whole
    words (the bitpacked image; ``firmware_model.memory.image_bytes`` and every kind's flash bytes)."""
    return -(-int(bits) // word_bits) * word_bits // 8


def storage_elements(n, k: int = 3) -> int:
    """(3 + 4k) N storage elements (SE) (5.1): 3 prototype, k joint and 3k gain values per neuron (15 N for k = 3)."""
    return (3 + 4 * int(k)) * neurons(n)


def word_packed_bytes(n, per_word: int, word_bytes: int = 4) -> int:
    """Bytes when ``per_word`` storage elements share one ``word_bytes`` word (Table 5a's rows)."""
    return math.ceil(storage_elements(n) / per_word) * word_bytes


def neurons(n):
    """N of a lattice (n1, n2, n3), of an integer n (n^3) or of a real n (n^3, continuous)."""
    if isinstance(n, (tuple, list)):
        return math.prod(int(v) for v in n)
    if isinstance(n, numbers.Integral):
        return int(n) ** 3
    return float(n) ** 3


# The paper's printed Table 5a (Fig. 5a), as printed.
PAPER_TABLE_5A = {
    10: {"N": "10^3", "SE": "1.5 10^4", "10bit": "20kB", "12bit": "30kB"},
    50: {"N": "1.25 10^5", "SE": "1.87 10^6", "10bit": "2.5MB", "12bit": "3.74MB"},
    100: {"N": "10^6", "SE": "1.5 10^7", "10bit": "20MB", "12bit": "30MB"},
    1000: {"N": "10^9", "SE": "1.5 10^10", "10bit": "20GB", "12bit": "30GB"},
}
_PAPER_VALUES = {  # the printed figures as numbers (decimal prefixes)
    10: (1e3, 1.5e4, 20e3, 30e3), 50: (1.25e5, 1.87e6, 2.5e6, 3.74e6),
    100: (1e6, 1.5e7, 20e6, 30e6), 1000: (1e9, 1.5e10, 20e9, 30e9),
}


def si_bytes(b: float) -> str:
    """Bytes with a decimal prefix (kB = 1000 B), three significant digits."""
    for unit, f in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= f:
            return f"{b / f:.3g}{unit}"
    return f"{b:.0f}B"


def table_5a(ns=(10, 50, 100, 1000)) -> list[dict]:
    """Table 5a recomputed from (5.1), beside the printed figures, with disagreements noted.

    Rows: "3SE = 4 byte" packs three 10-bit elements in a 32-bit word; "2SE = 4 byte"
    two 12-bit elements.  Also the exact bit count of (5.1) at 10 and 12 bits, and the
    printed figures both as printed (strings) and as numbers (``paper_*_count/bytes``;
    None where the paper has no row).
    """
    rows = []
    for n in ns:
        N = n ** 3
        se = storage_elements(n)
        b10 = word_packed_bytes(n, 3)
        b12 = word_packed_bytes(n, 2)
        s10 = storage_bits(n, 10, 10, 10) / 8
        s12 = storage_bits(n, 12, 12, 12) / 8
        notes = []
        if n in _PAPER_VALUES:
            pN, pSE, p10, p12 = _PAPER_VALUES[n]
            for name, ours, theirs in (("N", N, pN), ("SE", se, pSE), ("3SE=4byte", b10, p10),
                                       ("2SE=4byte", b12, p12)):
                if abs(ours - theirs) > 1e-9 * theirs:
                    notes.append(f"{name}: formula {ours:.4g}, paper {theirs:.4g} "
                                 f"({'truncated' if ours > theirs else 'rounded up'} in print)")
        paper = PAPER_TABLE_5A.get(n, {})
        pvals = _PAPER_VALUES.get(n, (None,) * 4)
        rows.append({"n": n, "N": N, "SE": se,
                     "bytes_10bit_3per32": b10, "bytes_12bit_2per32": b12,
                     "formula_bytes_10bit": s10, "formula_bytes_12bit": s12,
                     "paper_SE": paper.get("SE", ""), "paper_10bit": paper.get("10bit", ""),
                     "paper_12bit": paper.get("12bit", ""),
                     "ours_10bit": si_bytes(b10), "ours_12bit": si_bytes(b12),
                     "paper_SE_count": pvals[1], "paper_10bit_bytes": pvals[2], "paper_12bit_bytes": pvals[3],
                     "disagreement": "; ".join(notes) or "none"})
    return rows
