"""The converged table, its formats, bounds, and the table file."""
import json
import zipfile

import numpy as np
import pytest

from fixedpoint_som.table import core as TC, fileformat as T
from fixedpoint_som.table import (FixedTable, TableFileError, TableFormat, accumulator_bits,
                                  build_converged, build_table, load_table, max_offset,
                                  quantise_table, save_table, table_bytes)
from fixedpoint_som.robot import Workspace

from naive.formats import ref_quantise
from fixedpoint_som.formats import Overflow, Rounding

WS = Workspace()


def test_converged_table_is_ik_and_inverse_jacobian_at_cell_centres():
    ft = build_converged(WS, (3, 4, 5))
    assert ft.N == 60 and ft.w.shape == (60, 3)
    i, j, k = 2, 1, 3
    c = (i * 4 + j) * 5 + k
    want = WS.origin + (np.array([i, j, k]) + 0.5) * WS.edge / np.array([3, 4, 5])
    assert np.allclose(ft.w[c], want)
    assert np.allclose(WS.arm.fk(ft.theta[c]), want, atol=1e-12)
    assert np.allclose(ft.A[c] @ WS.arm.jacobian(ft.theta[c]), np.eye(3), atol=1e-9)


def test_formats():
    fmt = TableFormat.for_workspace(WS, 12, 14, 10)
    assert len({p.scale for p in fmt.positions}) == 1
    assert np.allclose([p.offset for p in fmt.positions], WS.origin)
    assert abs(fmt.positions[0].value_max - (WS.origin[0] + WS.edge)) < 1e-12
    rng = WS.joint_ranges()
    for i, j in enumerate(fmt.joints):
        assert j.value_min < rng[i, 0] and j.value_max > rng[i, 1]
    assert fmt.bits_per_neuron == 3 * 12 + 3 * 14 + 9 * 10
    assert (fmt.w_dtype, fmt.theta_dtype, fmt.A_dtype) == (np.uint16, np.uint16, np.int16)
    assert TableFormat.for_workspace(WS, 8, 17, 8).theta_dtype == np.uint32
    assert TableFormat.from_dict(json.loads(json.dumps(fmt.to_dict()))) == fmt


@pytest.mark.parametrize("r_A", [3, 8, 16, 24])
def test_gain_shift_uses_the_code_range(r_A):
    tb = build_table(WS, 8, 12, 14, r_A)
    top = (1 << (r_A - 1)) - 1
    for i in range(3):
        m = np.abs(tb.A[:, i, :].astype(np.int64)).max()
        assert m <= top
        # the shift is maximal: one more fraction bit would overflow the workspace bound
        assert m * 2 * TC.GAIN_MARGIN > top * 0.9 or r_A <= 3


def test_quantised_codes_match_exact_reference():
    ft = build_converged(WS, 4)
    tb = quantise_table(ft, 11, 13, 9)
    f = tb.fmt
    for c in range(0, ft.N, 7):
        for a in range(3):
            assert tb.w[c, a] == ref_quantise(float(ft.w[c, a]), f.positions[a], Rounding.NEAREST, Overflow.SATURATE)
            assert tb.theta[c, a] == ref_quantise(float(ft.theta[c, a]), f.joints[a], Rounding.NEAREST, Overflow.SATURATE)
            for j in range(3):
                assert tb.A[c, a, j] == ref_quantise(float(ft.A[c, a, j]), f.gain_format[a],
                                                     Rounding.NEAREST, Overflow.SATURATE)
    deq = tb.dequantised()
    assert np.abs(deq.w - ft.w).max() <= f.positions[0].scale / 2 + 1e-15


def test_refusals():
    ft = build_converged(WS, 20)
    with pytest.raises(ValueError, match="fewer than"):
        quantise_table(ft, 4, 12, 12)
    for bad in (0, 1, 33, 40):
        with pytest.raises(ValueError, match="between 2 and 32"):
            TableFormat.for_workspace(WS, bad, 12, 12)
    with pytest.raises(ValueError, match="at least 2"):
        build_converged(WS, 1)
    # a table off the lattice at 32/32 bits: |d| can reach 2^32 and the products 2^65
    tb = build_table(WS, 3, 32, 16, 32)
    assert tb.grid and tb.accumulator_bits <= 64
    w = tb.w.copy()
    w[0, 0] += 1
    with pytest.raises(ValueError, match="64-bit"):
        FixedTable(WS, tb.shape, tb.fmt, w, tb.theta, tb.A)


def test_max_offset_is_exact_on_the_lattice():
    tb = build_table(WS, 5, 8, 8, 8)
    top = (1 << 8) - 1
    g = np.arange(top + 1)
    pts = np.stack(np.meshgrid(g, [0], [0], indexing="ij"), -1).reshape(-1, 3)
    best = 0
    from naive.reference import ref_lookup_one
    for p in pts:
        _, _, c = ref_lookup_one(tb, p)
        best = max(best, abs(int(p[0]) - int(tb.w[c, 0])))
    assert max_offset(tb) >= best
    assert max_offset(tb) == best or any(len(W) != 5 for W in tb.axes)
    assert accumulator_bits(tb) <= 32


def test_save_load_round_trip_and_deterministic_bytes(tmp_path):
    tb = build_table(WS, 5, 10, 12, 9)
    p = tmp_path / "t.npz"
    save_table(tb, p)
    t2 = load_table(p)
    for a in ("w", "theta", "A"):
        assert np.array_equal(getattr(tb, a), getattr(t2, a)) and getattr(tb, a).dtype == getattr(t2, a).dtype
    assert t2.fmt == tb.fmt and t2.shape == tb.shape and t2.workspace == tb.workspace
    assert table_bytes(t2) == p.read_bytes() == table_bytes(build_table(WS, 5, 10, 12, 9))
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".tmp")]


def test_loader_refuses_bad_files(tmp_path):
    tb = build_table(WS, 4, 10, 12, 9)
    good = table_bytes(tb)
    cases = {
        "missing.npz": None,
        "empty.npz": b"",
        "garbage.npz": bytes(range(256)) * 10,
        "truncated.npz": good[: len(good) // 2],
    }
    flipped = bytearray(good)
    idx = good.find(b"A.npy") + 200   # inside the stored A array data
    flipped[idx] ^= 0x40
    cases["flipped.npz"] = bytes(flipped)
    for name, data in cases.items():
        p = tmp_path / name
        if data is not None:
            p.write_bytes(data)
        with pytest.raises(TableFileError) as e:
            load_table(p)
        assert "\n" not in str(e.value)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.arange(3))
    with pytest.raises(TableFileError, match="not a fixedpoint_som table"):
        load_table(foreign)


def test_loader_refuses_other_versions(tmp_path, monkeypatch):
    tb = build_table(WS, 3, 8, 8, 8)
    monkeypatch.setattr(T, "FILE_VERSION", 99)
    data = table_bytes(tb)
    monkeypatch.setattr(T, "FILE_VERSION", 1)
    p = tmp_path / "v99.npz"
    p.write_bytes(data)
    with pytest.raises(TableFileError, match="version 99"):
        load_table(p)
    # edited metadata without a new checksum
    with zipfile.ZipFile(tmp_path / "ok.npz", "w") as z:
        src = zipfile.ZipFile(__import__("io").BytesIO(table_bytes(tb)))
        for info in src.infolist():
            blob = src.read(info)
            if info.filename == "meta.npy":
                blob = blob.replace(b'"seed": null', b'"seed": 1234')
            z.writestr(info, blob)
    with pytest.raises(TableFileError, match="checksum"):
        load_table(tmp_path / "ok.npz")
