"""Memory image layouts: exact sizes and every field read back, for random tables at odd widths."""
import math

import numpy as np
import pytest
from numba import njit

from firmware_model import controller as C
from firmware_model.memory import LAYOUTS, Layout, build_image, image_from_fields
from fixedpoint_som.table import FixedTable, TableFormat
from fixedpoint_som.robot import Workspace

WIDTHS = [(5, 11, 17), (11, 23, 5), (17, 5, 31), (23, 31, 11), (31, 17, 23), (31, 31, 31), (2, 2, 2),
          (32, 32, 24)]


def random_table(r_w, r_theta, r_A, shape=(3, 4, 5), seed=0):
    rng = np.random.default_rng(seed)
    fmt = TableFormat.for_workspace(Workspace(), r_w, r_theta, r_A)
    N = math.prod(shape)
    w = rng.integers(0, 1 << r_w, size=(N, 3), dtype=np.int64).astype(fmt.w_dtype)
    th = rng.integers(0, 1 << r_theta, size=(N, 3), dtype=np.int64).astype(fmt.theta_dtype)
    A = rng.integers(-(1 << (r_A - 1)), 1 << (r_A - 1), size=(N, 3, 3), dtype=np.int64)
    A[0, 0, 0] = -(1 << (r_A - 1))           # the extremes of the signed range
    A[0, 0, 1] = (1 << (r_A - 1)) - 1
    w[0, 0] = (1 << r_w) - 1
    return FixedTable(Workspace(), shape, fmt, w, th, A.astype(fmt.A_dtype))


def _layouts():
    for lay in LAYOUTS:
        for W in (8, 16, 32):
            if lay == "native" and W != 32:
                continue
            yield lay, W


@pytest.mark.parametrize("widths", WIDTHS)
@pytest.mark.parametrize("lay,W", list(_layouts()))
def test_round_trip_every_field(widths, lay, W):
    tb = random_table(*widths, seed=sum(widths) + W)
    r_w, r_theta, r_A = widths
    if lay == "words" and max(widths) > W:
        with pytest.raises(ValueError, match="does not fit"):
            build_image(tb, lay, W)
        return
    img = build_image(tb, lay, W)
    f = img.fields()
    np.testing.assert_array_equal(f["w"], tb.w)
    np.testing.assert_array_equal(f["theta"], tb.theta)
    np.testing.assert_array_equal(f["A"], tb.A)
    # scalar reader and the controller's C-style reader (Python ints and compiled), field by field
    ref = C.controller_view(img, fast=False)
    fast = np.empty((tb.N, 15), dtype=np.int64)
    _read_all(C.controller_view(img, fast=True), fast)
    for c in range(tb.N):
        for k in range(15):
            want = int(tb.w[c, k]) if k < 3 else (int(tb.theta[c, k - 3]) if k < 6
                                                  else int(tb.A[c, (k - 6) // 3, (k - 6) % 3]))
            assert img.field(c, k) == want
            assert fast[c, k] == want
        for a in range(3):
            assert C.read_w(ref, c, a) == tb.w[c, a]
            assert C.read_theta(ref, c, a) == tb.theta[c, a]
            for j in range(3):
                assert C.read_A(ref, c, a, j) == tb.A[c, a, j]


_read_w, _read_theta, _read_A = C.FAST.read_w, C.FAST.read_theta, C.FAST.read_A


@njit
def _read_all(v, out):
    """The controller's readers compiled: out[c, k] = field k of neuron c."""
    for c in range(v.N):
        for a in range(3):
            out[c, a] = _read_w(v, c, a)
            out[c, 3 + a] = _read_theta(v, c, a)
            for j in range(3):
                out[c, 6 + 3 * a + j] = _read_A(v, c, a, j)


@pytest.mark.parametrize("widths", WIDTHS)
@pytest.mark.parametrize("W", [8, 16, 32])
def test_exact_sizes(widths, W):
    r_w, r_theta, r_A = widths
    N = 60
    bits = N * (3 * r_w + 3 * r_theta + 9 * r_A)     # formula (5.1)
    bp = Layout.make("bitpacked", N, *widths, word_bits=W)
    assert bp.formula_bits == bits
    assert bp.nbytes == math.ceil(bits / W) * W // 8
    assert bp.nbytes * 8 - bits < W               # nothing more than the last partial word
    nat = Layout.make("native", N, *widths)
    nb = {r: (1 if r <= 8 else 2 if r <= 16 else 4) for r in widths}
    assert nat.nbytes == N * (3 * nb[r_w] + 3 * nb[r_theta] + 9 * nb[r_A])
    if max(widths) <= W:
        wd = Layout.make("words", N, *widths, word_bits=W)
        per = {r: W // r for r in widths}
        assert wd.nbytes == (math.ceil(3 * N / per[r_w]) + math.ceil(3 * N / per[r_theta])
                             + math.ceil(9 * N / per[r_A])) * W // 8


def test_table_5a_row():
    # Table 5a: 3 SE = 4 byte for 10-bit elements in 32-bit words
    lay = Layout.make("words", 1000, 10, 10, 10, word_bits=32)
    assert lay.nbytes == 4 * (1000 + 1000 + 3000)     # 15000 SE / 3 per word, 4 bytes each


def test_bytes_deterministic_and_sized():
    tb = random_table(11, 17, 23)
    for lay, W in _layouts():
        if lay == "words" and W < 23:
            continue
        a = build_image(tb, lay, W).to_bytes()
        b = build_image(random_table(11, 17, 23), lay, W).to_bytes()
        assert a == b
        assert len(a) == Layout.for_table(tb, lay, W).nbytes


def test_out_of_range_fields_refused():
    lay = Layout.make("bitpacked", 1, 5, 5, 5)
    fields = {"w": np.array([0, 0, 32]), "theta": np.zeros(3, dtype=np.int64), "A": np.zeros(9, dtype=np.int64)}
    with pytest.raises(ValueError, match="outside"):
        image_from_fields(lay, fields)
    with pytest.raises(ValueError, match="layout"):
        Layout.make("packed", 1, 5, 5, 5)
    with pytest.raises(ValueError, match="word size"):
        Layout.make("words", 1, 5, 5, 5, word_bits=12)
