"""Property tests of the integer lookup: outputs in range, metre and raw inputs agree, exact reference."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fixedpoint_som.lookup import STATUS_CLAMPED, decode_joints, encode_positions, lookup, \
    lookup_codes
from fixedpoint_som.table import build_converged, quantise_table
from fixedpoint_som.robot import Workspace

from naive.reference import ref_lookup_one

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# (r_w, r_theta, r_A) triples from narrow to 32 bits.  They are grouped so the tables' array dtypes
# take only three combinations (uint8/uint8/int8, uint16/uint16/int16, uint32/uint32/int32): each new
# combination costs a numba compilation of the lookup kernels (~20 s on a loaded 2-core machine).
BITS = st.sampled_from([(4, 4, 3), (6, 8, 6), (8, 8, 8), (5, 7, 4),
                        (12, 12, 12), (16, 16, 16), (10, 14, 12), (16, 9, 10),
                        (32, 32, 32), (24, 20, 32), (20, 32, 17)])


@functools.lru_cache(maxsize=None)
def _float_table(n):
    return build_converged(Workspace(), n)


@functools.lru_cache(maxsize=64)
def _table(n, rw, rth, ra):
    return quantise_table(_float_table(n), rw, rth, ra)


def _reference(tb, xq):
    """Slow obvious lookup (brute-force winner, ties to the lowest index): :func:`naive.reference.ref_lookup_one`."""
    got = [ref_lookup_one(tb, x) for x in xq]
    return [g[0] for g in got], [g[1] for g in got]


def _points_strategy(ws, spread):
    lo, hi = ws.origin - spread * ws.edge, ws.upper + spread * ws.edge
    return st.lists(st.tuples(*[st.floats(float(lo[a]), float(hi[a]), allow_nan=False) for a in range(3)]),
                    min_size=1, max_size=12)


WS = Workspace()


@SETTINGS
@given(n=st.sampled_from([2, 3, 4]), bits=BITS, pts=_points_strategy(WS, 0.2))
def test_outputs_in_range_and_metres_agree_with_raw(n, bits, pts):
    tb = _table(n, *bits)
    x = np.array(pts)
    theta, status = lookup(tb, x)
    xq, clamped = encode_positions(tb, x)
    codes, st_raw = lookup_codes(tb, xq)
    top = (1 << tb.fmt.r_w) - 1
    assert np.all((xq >= 0) & (xq <= top))
    assert not np.any(clamped & tb.workspace.contains(x))        # points inside the cube never clamp
    assert np.array_equal(status, st_raw | clamped.astype(np.uint8))
    assert np.array_equal(theta, decode_joints(tb, codes))
    for i, jf in enumerate(tb.fmt.joints):
        assert np.all((codes[:, i] >= 0) & (codes[:, i] <= jf.code_max))
        assert np.all((theta[:, i] >= jf.value_min - 1e-12) & (theta[:, i] <= jf.value_max + 1e-12))


@SETTINGS
@given(n=st.sampled_from([2, 3, 4]), bits=BITS,
       raw=st.lists(st.tuples(*[st.integers(-(2 ** 63), 2 ** 63 - 1)] * 3), min_size=1, max_size=8))
def test_raw_int64_inputs_never_crash_and_match_reference(n, bits, raw):
    tb = _table(n, *bits)
    xq = np.array(raw, dtype=np.int64)
    codes, status = lookup_codes(tb, xq, "brute")
    want, want_status = _reference(tb, xq)
    assert codes.tolist() == want
    assert status.tolist() == want_status
    g_codes, g_status = lookup_codes(tb, xq, "grid")
    assert np.array_equal(g_codes, codes) and np.array_equal(g_status, status)


@SETTINGS
@given(n=st.sampled_from([2, 3, 4]), bits=BITS, data=st.data())
def test_in_range_codes_match_reference(n, bits, data):
    tb = _table(n, *bits)
    top = (1 << tb.fmt.r_w) - 1
    xq = np.array(data.draw(st.lists(st.tuples(*[st.integers(0, top)] * 3), min_size=1, max_size=8)),
                  dtype=np.int64)
    codes, status = lookup_codes(tb, xq)
    want, want_status = _reference(tb, xq)
    assert codes.tolist() == want and status.tolist() == want_status
    assert not np.any(status & STATUS_CLAMPED)


def test_huge_coordinates_clamp_to_the_near_face():
    """Coordinates beyond 2**63 LSBs clamp to the near face (found by these tests; fixed in core)."""
    tb = _table(4, 12, 12, 12)
    xq, clamped = encode_positions(tb, [[1e300, -1e300, 1e19]])
    assert xq.tolist() == [[4095, 0, 4095]] and clamped.all()


def test_refuses_non_finite_points():
    tb = _table(2, 8, 8, 8)
    for bad in ([[math.nan, 0, 0]], [[0, math.inf, 0]]):
        with pytest.raises(ValueError):
            lookup(tb, bad)
