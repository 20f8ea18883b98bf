"""Protocol version 3's extra points (issue 10, point 5): they find the worst code of the cube.

Against exhaustive enumeration of every position code on small tables (grid and off-grid), the
kernels against the batch API they replace, and the same bytes for 1 and 2 numba threads.
"""
from __future__ import annotations

import numba
import numpy as np
import pytest
from naive.firmware_tables import learned_like

from fixedpoint_som.certify import (
    code_errors,
    corner_candidates,
    grid_cell_boxes,
    pattern_climb,
    point_candidates,
)
from fixedpoint_som.lookup import encode_positions, winner_codes
from fixedpoint_som.measure import PROTOCOL_VERSION, errors_fixed, evaluate
from fixedpoint_som.measure import test_points as protocol_points
from fixedpoint_som.measure.protocol import worst_case_ascent


def all_codes(r_w):
    g = np.arange(1 << r_w)
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


def exhaustive_max(tb):
    return float(code_errors(tb, all_codes(tb.fmt.r_w)).max())


def protocol_max(tb, n_random=2000):
    ts = protocol_points(tb.workspace, tb.shape, n_random, 0)
    return evaluate(tb, ts)["e_max_mm"] / 1e3


def test_version_3():
    assert PROTOCOL_VERSION == 3      # the sweep store and the optimiser's cache key on it


@pytest.mark.parametrize("kind", ["grid", "off-grid"])
def test_reaches_the_exhaustive_maximum(fixed_table, kind):
    # every code of the cube (r_w = 7: 2^21 codes); the protocol's e_max is a real code's error,
    # so it is at most the exhaustive maximum, and here it is that maximum
    tb = fixed_table(6, 7, 7, 7) if kind == "grid" else learned_like(7, 8, 8, (6, 6, 6))
    ex = exhaustive_max(tb)
    got = protocol_max(tb)
    assert got <= ex * (1 + 1e-12)
    assert got == pytest.approx(ex, rel=1e-12)


@pytest.mark.slow
def test_close_to_the_exhaustive_maximum_at_8_bits(fixed_table):
    # r_w = 8 (2^24 codes): the grid table reaches the maximum; the jittered off-grid table was
    # measured at 0.985 of it (within the 3 % goal; by hand also 4x5x6 8/9/8 grid: 1.000, and
    # learned_like 5^3 8/10/10: 0.9975)
    for tb, want in ((fixed_table(6, 8, 8, 8), 1.0), (learned_like(8, 8, 8, (6, 6, 6)), 0.97)):
        ex = exhaustive_max(tb)
        got = protocol_max(tb)
        assert want * ex * (1 - 1e-12) <= got <= ex * (1 + 1e-12)


def test_corner_candidates_are_real_codes_of_their_cells(fixed_table):
    tb = fixed_table(6, 9, 9, 9)
    cells = np.array([5, 77, 140, 140, 211])
    codes, err = corner_candidates(tb, cells, picks=6, size=4)
    assert codes.shape == (6, 3) and err.shape == (6,)
    np.testing.assert_array_equal(err, code_errors(tb, codes))          # the exact code error
    assert set(winner_codes(tb, codes).tolist()) <= set(cells.tolist())  # inside the cells' winner boxes
    # the largest sub-box holds every code of the box: its worst code is the cell's maximum
    lo, hi = grid_cell_boxes(tb, [77])
    box = np.stack(np.meshgrid(*[np.arange(lo[0, a], hi[0, a] + 1) for a in range(3)], indexing="ij"), -1)
    _, e = corner_candidates(tb, [77], picks=1, size=1 << 9)
    assert e[0] == code_errors(tb, box.reshape(-1, 3)).max()
    with pytest.raises(ValueError):
        corner_candidates(tb, [tb.N])
    assert len(corner_candidates(tb, [], picks=4)[0]) == 0


def test_pattern_climb_ascends_exact_errors(fixed_table):
    for tb in (learned_like(10, 10, 10, (5, 5, 5)), fixed_table(5, 10, 10, 10)):
        starts = np.random.default_rng(1).integers(0, 1 << 10, (12, 3))
        codes, err = pattern_climb(tb, starts, 64)
        np.testing.assert_array_equal(err, code_errors(tb, codes))
        assert np.all(err >= code_errors(tb, starts))
    with pytest.raises(ValueError):
        pattern_climb(tb, starts, 0)


def test_point_candidates_match_the_batch_api(fixed_table):
    for tb in (fixed_table(5, 10, 10, 10), learned_like(10, 10, 10, (5, 5, 5))):
        pts = protocol_points(tb.workspace, tb.shape, 300, 4).points
        q, win, e = point_candidates(tb, pts)
        q0, _ = encode_positions(tb, pts)
        np.testing.assert_array_equal(q, q0)
        np.testing.assert_array_equal(win, winner_codes(tb, q0))
        np.testing.assert_array_equal(e, code_errors(tb, q0))


def test_same_bytes_for_one_and_two_threads(fixed_table):
    tables = (fixed_table(8, 11, 11, 11), learned_like(11, 11, 11, (6, 6, 6)))
    n = numba.get_num_threads()
    got = {}
    try:
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            for k, tb in enumerate(tables):
                ts = protocol_points(tb.workspace, tb.shape, 3000, 0)
                cart, _ = errors_fixed(tb, ts)
                got.setdefault(k, []).append(np.float64(worst_case_ascent(tb, ts, cart)).tobytes())
    finally:
        numba.set_num_threads(n)
    for runs in got.values():
        assert len(set(runs)) == 1
