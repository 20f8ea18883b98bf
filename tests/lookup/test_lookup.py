"""The numba integer lookup against the slow reference, bit for bit."""
import numba
import numpy as np
import pytest

from fixedpoint_som.lookup import decode_joints, encode_positions, lookup, lookup_codes
from fixedpoint_som.table import FixedTable, build_converged, build_table, quantise_table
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
    from fixedpoint_som.table import core as T
    tb = quantise_table(build_converged(WS, (5, 7, 3)), 11, 13, 9)
    xq = adversarial_codes(tb, np.random.default_rng(m), 2000)[:m]
    fast = lookup_codes(tb, xq, "grid")
    assert tb.kernel_view.buckets
    monkeypatch.setattr(T, "MAX_BUCKETS", 0)
    t2 = FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w, tb.theta, tb.A, tb.meta)  # a new view, no buckets
    assert t2.kernel_view.grid and not t2.kernel_view.buckets
    walk = lookup_codes(t2, xq, "grid")
    assert fast[0].shape == (m, 3) and fast[1].shape == (m,)
    assert np.array_equal(fast[0], walk[0]) and np.array_equal(fast[1], walk[1])
    for k in range(m):
        want, st, _ = ref_lookup_one(tb, xq[k])
        assert fast[0][k].tolist() == want and fast[1][k] == st


@pytest.mark.parametrize("seed", range(4))
def test_walk_is_the_nearest_value_ties_low_from_any_start(seed):
    """nearest_on_axis: one text for int codes and float metres; the start never changes the result."""
    from fixedpoint_som.lookup import nearest_on_axis
    rng = np.random.default_rng(seed)
    top = 1 << 10
    n = int(rng.integers(1, 30))
    W = np.sort(rng.choice(top, n, replace=False)).astype(np.int64)
    Wf = W.astype(np.float64) * 0.25 - 3.0           # the same lattice in "metres" (exact binary values)
    mids = (W[:-1] + W[1:]) // 2
    qs = np.unique(np.concatenate([rng.integers(-5, top + 5, 200), W, mids, mids + 1, [-(1 << 40), 1 << 40]]))
    for q in qs:
        want = _argmin_lowest(W, q)
        for start in (-3, 0, n // 2, n - 1, n + 4):
            assert nearest_on_axis(np.int64(q), W, start) == want, (W, q, start)
            assert nearest_on_axis(np.int64(q), W.astype(np.uint16), start) == want, (W, q, start)  # 2q vs sums in int64
            assert nearest_on_axis(float(q) * 0.25 - 3.0, Wf, start) == want, (W, q, start)
    # exact ties go to the lower index, in both arithmetics
    assert nearest_on_axis(np.int64(1), np.array([0, 2], dtype=np.int64), 1) == 0
    assert nearest_on_axis(0.5, np.array([0.0, 1.0]), 1) == 0
    assert nearest_on_axis(np.int64(3), np.array([0, 2, 4, 9], dtype=np.int64), 3) == 1


def test_table_is_immutable_and_its_view_is_built_once():
    import dataclasses
    tb = quantise_table(build_converged(WS, 4), 10, 12, 10)
    assert tb.kernel_view is tb.kernel_view and tb.records is tb.records
    assert tb.kernel_view.rec is tb.records
    for a in (tb.w, tb.theta, tb.A, tb.records, *tb.axes,
              *(x for x in tb.kernel_view if isinstance(x, np.ndarray))):
        assert not a.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        tb.w[0, 0] = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        tb.w = tb.w.copy()
    ft = build_converged(WS, 4)
    assert ft.kernel_view is ft.kernel_view and not ft.theta.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        ft.shape = (5, 5, 5)


def test_winners_are_the_lookups_winners():
    from fixedpoint_som.lookup import lookup_given_winners, winner_codes, winners
    tb = quantise_table(build_converged(WS, (4, 5, 3)), 10, 12, 10)
    xq = adversarial_codes(tb, np.random.default_rng(4), 300)
    w = tb.w.copy()
    w[7, 1] += 2
    off = FixedTable(tb.workspace, tb.shape, tb.fmt, w, tb.theta, tb.A)
    for t, searches in ((tb, ("auto", "grid", "brute", "exact")), (off, ("auto", "brute", "exact"))):
        for search in searches:
            c = winner_codes(t, xq, search)
            assert c.tolist() == [ref_lookup_one(t, q)[2] for q in xq], search
    x = WS.origin + WS.edge * np.random.default_rng(5).uniform(-0.05, 1.05, (400, 3))
    c = winners(tb, x)
    xq2, _ = encode_positions(tb, x)
    assert np.array_equal(c, winner_codes(tb, xq2))
    # the integer lookup with its own winners given is the lookup
    codes, st = lookup_given_winners(tb, x, c)
    codes2, st2 = lookup_codes(tb, xq2)
    _, st3 = lookup(tb, x)
    assert np.array_equal(codes, codes2) and np.array_equal(st, st3)
    with pytest.raises(ValueError, match="winners"):
        lookup_given_winners(tb, x, c[:-1])


def test_preallocated_lookup_and_float_linear_batch():
    from fixedpoint_som.lookup import linear_float_batch, lookup_codes_into
    ft = build_converged(WS, 5)
    tb = quantise_table(ft, 12, 12, 12)
    xq = adversarial_codes(tb, np.random.default_rng(6), 500)
    out = np.empty(xq.shape, np.int64)
    st = np.empty(len(xq), np.uint8)
    for search in ("grid", "brute", "exact"):
        lookup_codes_into(tb, xq, out, st, search)
        want = lookup_codes(tb, xq, search)
        assert np.array_equal(out, want[0]) and np.array_equal(st, want[1])
    with pytest.raises(ValueError, match="int64"):
        lookup_codes_into(tb, xq.astype(np.int32), out, st)
    with pytest.raises(ValueError, match="outputs"):
        lookup_codes_into(tb, xq, out[:-1], st)
    x = WS.origin + WS.edge * np.random.default_rng(7).random((300, 3))
    c = np.random.default_rng(8).integers(0, ft.N, 300)
    th = linear_float_batch(ft, c, x)
    assert np.allclose(th, ft.theta[c] + np.einsum("mij,mj->mi", ft.A[c], x - ft.w[c]), rtol=0, atol=1e-12)


def test_pickled_table_stays_read_only_and_rebuilds_its_view():
    import pickle
    tb = quantise_table(build_converged(WS, 4), 10, 12, 10)
    v = tb.kernel_view
    t2 = pickle.loads(pickle.dumps(tb))
    assert not t2.w.flags.writeable and not t2.axes[0].flags.writeable
    assert "kernel_view" not in t2.__dict__ and t2.kernel_view is not v
    xq = adversarial_codes(tb, np.random.default_rng(9), 200)
    assert all(np.array_equal(a, b) for a, b in zip(lookup_codes(tb, xq), lookup_codes(t2, xq)))
    ft = build_converged(WS, 3)
    f2 = pickle.loads(pickle.dumps(ft))
    assert not f2.A.flags.writeable and np.array_equal(f2.kernel_view.c0, ft.kernel_view.c0)


def test_exact_index_built_once_per_read_only_table():
    """The exact search's bucket index is cached per read-only prototype array, never for writeable ones."""
    from fixedpoint_som.lookup import api
    tb = build_table(Workspace(), 5, 10, 10, 10)
    rng = np.random.default_rng(3)
    w = rng.integers(0, 1 << 10, size=tb.w.shape).astype(tb.w.dtype)
    off = FixedTable(tb.workspace, tb.shape, tb.fmt, w, tb.theta.copy(), tb.A.copy())
    v = off.kernel_view
    assert api._csr(v) is api._csr(v)
    q = rng.integers(-5, (1 << 10) + 5, size=(500, 3))
    assert np.array_equal(lookup_codes(off, q, "exact")[0], lookup_codes(off, q, "brute")[0])
    wv = v._replace(w=v.w.copy())           # writeable: a fresh index every call
    assert wv.w.flags.writeable and api._csr(wv) is not api._csr(wv)
