"""The C export of a table built with obstacles: the blocked bitmap beside the image (1 bit per neuron, counted in
the flash figures), NAME_STATUS_BLOCKED, the emulated controller's text (checked Python and numba) setting it
exactly where fixedpoint_som.lookup does, golden vectors at blocked neurons, the WCET feature; a table without
obstacles exports the same text as before (no bitmap, no BLOCKED)."""
import numpy as np
import pytest

from firmware_model.codegen import Export
from firmware_model.controller import STATUS_BLOCKED, blocked_bitmap
from firmware_model.wcet import Features
from fixedpoint_som.lookup import STATUS_BLOCKED as LOOKUP_BLOCKED, lookup_codes, winner_codes

from naive.firmware_tables import k_joints, k_joints_blocked


def test_the_bit_is_the_lookups_and_free():
    from firmware_model import convert
    assert STATUS_BLOCKED == LOOKUP_BLOCKED == 8
    assert STATUS_BLOCKED & (convert.STATUS_CLAMPED | convert.STATUS_SATURATED | convert.STATUS_OUTSIDE) == 0


@pytest.mark.parametrize("layout,bits,search", [("bitpacked", 32, "grid"), ("words", 16, "exact"),
                                                ("native", 32, "brute"), ("bitpacked", 8, "exact")])
def test_controller_sets_blocked_as_the_lookup(layout, bits, search):
    tb = k_joints_blocked(4, 11, 10, 9)
    ex = Export(tb, "kb", layout=layout, word_bits=bits, search=search, golden=64)
    x = np.random.default_rng(3).integers(-60, (1 << 11) + 60, size=(1500, 3))
    got, st = ex.ctl.lookup(x)
    ref, rst = ex.ctl.lookup_reference(x)
    want, wst = lookup_codes(tb, x, "brute" if search == "brute" else "auto")
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(st, rst)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)
    assert np.array_equal((st & STATUS_BLOCKED) != 0, tb.blocked[winner_codes(tb, x)])
    assert ((ex.golden_status & STATUS_BLOCKED) != 0).sum() >= 8 and ((ex.golden_status & STATUS_BLOCKED) == 0).any()


def test_bitmap_header_and_flash_figures():
    tb = k_joints_blocked(4)
    ex = Export(tb, "kb", layout="bitpacked", word_bits=32, search="grid", golden=16)
    bm = blocked_bitmap(tb.blocked)
    assert len(bm) == (tb.N + 7) // 8 == ex.blocked_bytes
    assert all(((bm[c // 8] >> (c % 8)) & 1) == tb.blocked[c] for c in range(tb.N))
    assert ex.flash_bytes == ex.image_bytes + ex.index_bytes + ex.blocked_bytes
    assert ex.table_symbols["kb_blocked"] == ex.blocked_bytes
    h, c = ex.files["kb.h"], ex.files["kb.c"]
    assert "#define KB_STATUS_BLOCKED 8" in h and "Never drive the arm to angles returned with BLOCKED" in h
    assert f"#define KB_BLOCKED_BYTES {ex.blocked_bytes}u" in h and f"KB_FLASH_TABLE_BYTES {ex.flash_bytes}u" in h
    assert "static const uint8_t kb_blocked[" in c and "st |= KB_STATUS_BLOCKED;" in c
    assert any("blocked bitmap" in line for line in ex.cli_lines())


def test_a_table_without_obstacles_exports_no_bitmap():
    plain = Export(k_joints(4), "kb", layout="bitpacked", word_bits=32, search="grid", golden=16)
    assert plain.blocked_bytes == 0 and "BLOCKED" not in plain.files["kb.h"] and "blocked" not in plain.files["kb.c"]
    assert "IMAGE_BYTES + INDEX_BYTES */" in plain.files["kb.h"]


def test_wcet_feature_is_the_winner_blocked():
    tb = k_joints_blocked(4)
    ex = Export(tb, "kb", layout="words", word_bits=16, search="exact", golden=16)
    f = Features(ex)
    assert "blocked" in f.names
    x = np.random.default_rng(5).integers(0, 1 << 12, size=(300, 3))
    col = f.matrix(x)[:, f.names.index("blocked")]
    np.testing.assert_array_equal(col, tb.blocked[winner_codes(tb, x)])
    assert f.blocked_worst({"blocked": 7}) == 7 and f.blocked_worst({"blocked": -2}) == 0
    assert "blocked" not in Features(Export(k_joints(4), "kb", layout="words", word_bits=16, search="exact",
                                            golden=16)).names
