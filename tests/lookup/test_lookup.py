"""The numba integer lookup against the slow reference, bit for bit."""
import numba
import numpy as np
import pytest

from fixedpoint_som.lookup import decode_joints, encode_positions, lookup, lookup_codes
from fixedpoint_som.table import FixedTable, build_converged, quantise_table
from fixedpoint_som.robot import Workspace

from naive.reference import ref_lookup_one

WS = Workspace()
CONFIGS = [(8, 8, 8), (10, 16, 6), (6, 24, 3), (16, 12, 20), (4, 32, 2), (32, 32, 32), (12, 2, 12)]


def adversarial_codes(table, rng, m):
    """Random codes, every cell boundary code +-1, faces, out of range on each side, int32 extremes."""
    top = (1 << table.fmt.r_w) - 1
    pts = [rng.integers(0, top + 1, (m, 3))]
    if table.axes is not None:
        for a, W in enumerate(table.axes):
            W = W.astype(np.int64)
            mids = (W[:-1] + W[1:]) // 2
            special = np.unique(np.concatenate([mids - 1, mids, mids + 1, (W[:-1] + W[1:] + 1) // 2, W,
                                                [0, 1, top - 1, top]]))
            special = special[(special >= 0) & (special <= top)]
            q = rng.integers(0, top + 1, (len(special), 3))
            q[:, a] = special
            pts.append(q)
    ext = np.array([-(2 ** 31), -1, top + 1, 2 ** 31 - 1])
    pts.append(np.array([[a, b, c] for a in ext for b in (0, top // 2) for c in (top, 0)]))
    pts.append(np.stack([ext, ext, ext], axis=1))
    return np.concatenate(pts).astype(np.int64)


@pytest.mark.parametrize("res", CONFIGS)
def test_kernel_matches_reference(res):
    n = 4 if res[0] != 4 else 3
    tb = quantise_table(build_converged(WS, n), *res)
    rng = np.random.default_rng(sum(res))
    xq = adversarial_codes(tb, rng, 400)
    for search in (["grid", "brute"] if tb.grid else ["brute"]):
        codes, status = lookup_codes(tb, xq, search)
        for m in range(len(xq)):
            want, st, _ = ref_lookup_one(tb, xq[m])
            assert codes[m].tolist() == want and status[m] == st, (search, xq[m])


def test_grid_search_equals_brute_force_on_bigger_table():
    tb = quantise_table(build_converged(WS, (9, 12, 7)), 9, 14, 12)
    assert tb.grid
    rng = np.random.default_rng(5)
    xq = adversarial_codes(tb, rng, 20000)
    a = lookup_codes(tb, xq, "grid")
    b = lookup_codes(tb, xq, "brute")
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_saturation_is_flagged_and_matches_reference():
    tb = quantise_table(build_converged(WS, 4), 10, 8, 10)
    th = tb.theta.copy()
    th[::3] = tb.fmt.joints[0].code_max
    th[1::3] = 0
    t2 = FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w, th, tb.A, tb.meta)
    xq = adversarial_codes(t2, np.random.default_rng(0), 500)
    codes, status = lookup_codes(t2, xq)
    assert (status & 2).any()
    for m in range(0, len(xq), 3):
        want, st, _ = ref_lookup_one(t2, xq[m])
        assert codes[m].tolist() == want and status[m] == st


def test_off_grid_prototypes_use_brute_force():
    tb = quantise_table(build_converged(WS, 4), 10, 12, 10)
    w = tb.w.copy()
    w[5, 0] += 3  # no longer a product lattice
    t2 = FixedTable(tb.workspace, tb.shape, tb.fmt, w, tb.theta, tb.A)
    assert not t2.grid
    with pytest.raises(ValueError, match="grid search"):
        lookup_codes(t2, [[1, 2, 3]], "grid")
    xq = adversarial_codes(tb, np.random.default_rng(1), 300)
    codes, status = lookup_codes(t2, xq)
    for m in range(len(xq)):
        want, st, _ = ref_lookup_one(t2, xq[m])
        assert codes[m].tolist() == want and status[m] == st


def test_metres_and_raw_agree_and_status():
    tb = quantise_table(build_converged(WS, 6), 14, 16, 14)
    rng = np.random.default_rng(2)
    x = WS.origin + WS.edge * rng.uniform(-0.05, 1.05, (5000, 3))
    th, st = lookup(tb, x)
    xq, clamped = encode_positions(tb, x)
    codes, st2 = lookup_codes(tb, xq)
    assert np.array_equal(th, decode_joints(tb, codes))
    assert np.array_equal(st, st2 | clamped)
    inside = WS.contains(x)
    assert np.all(st[~inside] & 1) and not np.any(st[inside] & 1)
    from fixedpoint_som.formats import quantise
    for a in range(3):
        assert np.array_equal(xq[:, a], quantise(np.clip(x[:, a], WS.origin[a], WS.upper[a]),
                                                   tb.fmt.positions[a]))


def test_results_identical_for_any_thread_count():
    tb = quantise_table(build_converged(WS, 10), 12, 14, 12)
    xq = np.random.default_rng(3).integers(-100, 4200, (100_000, 3))
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = lookup_codes(tb, xq)
        b = lookup_codes(tb, xq, "brute")
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        c = lookup_codes(tb, xq)
        d = lookup_codes(tb, xq, "brute")
    finally:
        numba.set_num_threads(old)
    for u, v in ((a, c), (b, d), (a, b)):
        assert np.array_equal(u[0], v[0]) and np.array_equal(u[1], v[1])


def test_bad_inputs():
    tb = quantise_table(build_converged(WS, 3), 8, 8, 8)
    with pytest.raises(ValueError, match="NaN"):
        lookup(tb, [[0.0, np.nan, 0.6]])
    with pytest.raises(ValueError, match="shape"):
        lookup(tb, [[0.0, 0.5]])
    with pytest.raises(ValueError, match="integers"):
        lookup_codes(tb, [[0.5, 1, 2]])


def _argmin_lowest(W, q):
    """Index of the code nearest to q, ties to the lower index: the obvious definition."""
    d = np.abs(np.asarray(W, dtype=np.int64) - q)
    return int(np.flatnonzero(d == d.min())[0])


@pytest.mark.parametrize("seed", range(6))
def test_axis_buckets_give_the_nearest_code_ties_low(seed):
    from fixedpoint_som.lookup import _kernels as LK
    from fixedpoint_som.lookup import axis_buckets
    rng = np.random.default_rng(seed)
    rw = int(rng.integers(3, 13))
    top = (1 << rw) - 1
    n = int(rng.integers(1, min(40, top + 1) + 1))
    W = np.sort(rng.choice(top + 1, n, replace=False)).astype(np.int64)  # uneven gaps, some of 1 code
    shift, base, thr = axis_buckets(W, rw)
    assert len(base) <= 4 << rw
    for q in range(top + 1):
        assert LK.bucket_axis_winner(np.int64(q), np.int64(shift), base, thr) == _argmin_lowest(W, q), (W, q)


def test_axis_buckets_refuse_too_many_buckets():
    from fixedpoint_som.lookup import MAX_BUCKETS, axis_buckets
    W = np.array([0, 1, 2], dtype=np.int64)  # thresholds 1 and 2: buckets of one code, 2^20 of them
    assert axis_buckets(W, 20) is None and (1 << 20) > MAX_BUCKETS


@pytest.mark.parametrize("m", [0, 1, 255, 256, 257, 1000])
def test_grid_kernel_blocks_and_walk_fallback_agree(m, monkeypatch):
    """Every block size (BLOCK = 256) and the walk used when buckets are refused: same bits as the reference."""
    from fixedpoint_som.lookup import api as L
    tb = quantise_table(build_converged(WS, (5, 7, 3)), 11, 13, 9)
    xq = adversarial_codes(tb, np.random.default_rng(m), 2000)[:m]
    fast = lookup_codes(tb, xq, "grid")
    monkeypatch.setattr(L, "MAX_BUCKETS", 0)
    t2 = FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w, tb.theta, tb.A, tb.meta)  # no cached buckets
    assert L._grid_index(t2) is None
    walk = lookup_codes(t2, xq, "grid")
    assert fast[0].shape == (m, 3) and fast[1].shape == (m,)
    assert np.array_equal(fast[0], walk[0]) and np.array_equal(fast[1], walk[1])
    for k in range(m):
        want, st, _ = ref_lookup_one(tb, xq[k])
        assert fast[0][k].tolist() == want and fast[1][k] == st
