"""Exact accelerated winner search == brute force (ties to the lowest index)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fixedpoint_som.lookup import api as L
from fixedpoint_som.lookup._kernels import brute_winner
from fixedpoint_som.lookup import winners_codes, winners_codes_static, winners_float
from fixedpoint_som.table import FixedTable, build_table
from fixedpoint_som.robot import Workspace


def both(w, rw, xq):
    """Winners by the dynamic (learning) and the static (lookup) layout; they must agree."""
    a = winners_codes(w, rw, xq)
    b = winners_codes_static(w, rw, xq)
    assert np.array_equal(a, b)
    return a


def brute_int(w, xq):
    w = w.astype(np.int64)
    out = []
    for i in range(0, len(xq), 512):
        d = ((xq[i:i + 512, None, :] - w[None, :, :]) ** 2).sum(-1)
        out.append(d.argmin(axis=1))   # argmin returns the first (lowest) index among ties
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


@pytest.mark.parametrize("rw", [3, 8, 12, 16])
def test_random_int(rw):
    rng = np.random.default_rng(rw)
    for N in (2, 7, 100, 1500):
        w = rng.integers(0, 1 << rw, (N, 3))
        xq = rng.integers(0, 1 << rw, (3000, 3))
        assert np.array_equal(both(w, rw, xq), brute_int(w, xq))


def test_ties_int():
    rw = 8
    rng = np.random.default_rng(0)
    # all equal prototypes
    w = np.full((50, 3), 77)
    xq = rng.integers(0, 256, (500, 3))
    assert np.all(both(w, rw, xq) == 0)
    # prototypes symmetric around queries: +-d along each axis, in different buckets
    q = np.array([[128, 128, 128], [64, 200, 31], [0, 0, 0], [255, 255, 255]])
    for d in (1, 5, 40, 100):
        ws = []
        for c in q:
            for a in range(3):
                for sgn in (1, -1):
                    v = c.copy()
                    v[a] = np.clip(v[a] + sgn * d, 0, 255)
                    ws.append(v)
        w = np.array(ws)[::-1]
        w = np.concatenate([w, w])          # duplicates at higher indices
        assert np.array_equal(both(w, rw, q), brute_int(w, q))
    # a dense lattice (many exact ties between bucket-boundary neighbours)
    g = np.stack(np.meshgrid(*[np.arange(0, 256, 16)] * 3, indexing="ij"), -1).reshape(-1, 3)
    xq = np.stack(np.meshgrid(*[np.arange(0, 256, 24)] * 3, indexing="ij"), -1).reshape(-1, 3)  # 0 and 8 mod 16: ties
    assert np.array_equal(both(g, rw, xq), brute_int(g, xq))
    perm = np.random.default_rng(1).permutation(len(g))
    assert np.array_equal(both(g[perm], rw, xq), brute_int(g[perm], xq))


def test_matches_core_brute_kernel():
    rng = np.random.default_rng(3)
    w = rng.integers(0, 1 << 10, (300, 3)).astype(np.uint16)
    xq = rng.integers(0, 1 << 10, (200, 3))
    core = [brute_winner(np.int64(a), np.int64(b), np.int64(c), w, False) for a, b, c in xq]
    assert np.array_equal(both(w, 10, xq), np.array(core))


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 60), st.integers(2, 9), st.integers(0, 2 ** 31))
def test_hypothesis_int(N, rw, seed):
    rng = np.random.default_rng(seed)
    w = rng.integers(0, 1 << rw, (N, 3))
    xq = rng.integers(0, 1 << rw, (64, 3))
    assert np.array_equal(both(w, rw, xq), brute_int(w, xq))


def test_float_random_and_ties():
    rng = np.random.default_rng(5)
    for N in (2, 50, 2000):
        w = rng.random((N, 3))
        x = rng.random((2000, 3))
        d = ((x[:, None] - w[None]) ** 2).sum(-1)
        assert np.array_equal(winners_float(w, x, [0, 0, 0], [1, 1, 1]), d.argmin(1))
    g = np.stack(np.meshgrid(*[np.arange(8) / 8.0] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = np.stack(np.meshgrid(*[np.arange(16) / 16.0] * 3, indexing="ij"), -1).reshape(-1, 3)
    d = ((x[:, None] - g[None]) ** 2).sum(-1)
    assert np.array_equal(winners_float(g, x, [0, 0, 0], [1, 1, 1]), d.argmin(1))


def test_lookup_exact_equals_brute_on_off_grid_table():
    ws = Workspace()
    tb = build_table(ws, 6, 12, 12, 12)
    rng = np.random.default_rng(2)
    w = np.clip(tb.w.astype(np.int64) + rng.integers(-40, 41, tb.w.shape), 0, 4095).astype(tb.w.dtype)
    off = FixedTable(ws, tb.shape, tb.fmt, w, tb.theta, tb.A, {"source": "test"})
    assert not off.grid
    xq = rng.integers(-10, 4106, (5000, 3))
    a = L.lookup_codes(off, xq, "exact")
    b = L.lookup_codes(off, xq, "brute")
    c = L.lookup_codes(off, xq)                 # auto
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and np.array_equal(c[0], b[0])
    # on a grid table exact agrees with the direct-index search too
    assert np.array_equal(L.lookup_codes(tb, xq, "exact")[0], L.lookup_codes(tb, xq, "grid")[0])
    with pytest.raises(ValueError, match="exact"):
        L.lookup_codes(off, xq, "fast")


# -- one search text: both arithmetics, both layouts, moves (the kernels of lookup._search_kernels) ------------

from fixedpoint_som.lookup._search_kernels import bucket_sort  # noqa: E402  (checked against argsort)
from fixedpoint_som.lookup import bucket_link, bucket_move, float_index, int_index, csr_index, winners_exact  # noqa: E402


def brute_float(w, x):
    return ((x[:, None] - w[None]) ** 2).sum(-1).argmin(1)


def static_float(w, origin, extent):
    """The lookup (contiguous runs) layout of a float index, built as csr_index builds the integer one."""
    w = np.array(w, dtype=np.float64)
    dyn = float_index(w, origin, extent)
    e = np.empty(0, dtype=np.int64)
    ix = dyn._replace(coords=np.empty_like(w), order=np.empty(len(w), dtype=np.int64), end=np.empty_like(dyn.head),
                      nxt=e, prv=e, bof=e)
    bucket_sort(w, ix)
    order = np.argsort(dyn.bof, kind="stable")
    assert np.array_equal(ix.order, order) and np.array_equal(ix.coords, w[order])
    return ix


def _run(ix, x):
    out = np.empty(len(x), dtype=np.int64)
    winners_exact(np.ascontiguousarray(x, dtype=ix.coords.dtype), ix, out)
    return out


def test_static_layout_is_contiguous_runs():
    rng = np.random.default_rng(11)
    w = rng.integers(0, 1 << 10, (500, 3))
    ix = csr_index(w, 10)
    assert np.array_equal(ix.coords, w[ix.order])
    assert ix.head[0] == 0 and np.array_equal(ix.head[1:], ix.end[:-1]) and ix.end[-1] == len(w)
    bof = int_index(ix.coords, 10).bof                  # bucket of each position
    for b in range(len(ix.head)):
        run = np.flatnonzero(bof == b)
        assert np.array_equal(run, np.arange(ix.head[b], ix.end[b]))
        assert np.all(np.diff(ix.order[run]) > 0)      # stable: by index inside a bucket


def test_float_both_layouts_ties_and_outside_points():
    rng = np.random.default_rng(12)
    o, ext = np.array([-0.5, 0.2, 1.0]), np.array([0.4, 0.4, 0.4])
    g = np.stack(np.meshgrid(*[np.arange(6) / 6.0] * 3, indexing="ij"), -1).reshape(-1, 3) * 0.4 + o
    for w in (o + ext * rng.random((700, 3)),                       # random
              np.concatenate([g[::-1], g]),                        # duplicates, exact ties
              o + ext * (1.6 * rng.random((300, 3)) - 0.3)):       # prototypes outside the box
        x = np.concatenate([o + ext * rng.random((1500, 3)), o + ext * (3 * rng.random((300, 3)) - 1),
                            np.stack(np.meshgrid(*[np.arange(13) / 12.0] * 3, indexing="ij"), -1).reshape(-1, 3)
                            * 0.4 + o])
        ref = brute_float(w, x)
        assert np.array_equal(_run(float_index(w, o, ext), x), ref)
        assert np.array_equal(_run(static_float(w, o, ext), x), ref)


def test_moves_keep_the_learning_layout_exact():
    """bucket_move after arbitrary prototype moves (as the learners do): winners still equal brute force."""
    rng = np.random.default_rng(13)
    wi = rng.integers(0, 1 << 9, (300, 3))
    ii = int_index(wi, 9)
    wf = rng.random((300, 3))
    fi = float_index(wf, [0, 0, 0], [1, 1, 1])
    for _ in range(5):
        for p in rng.choice(300, 120, replace=False):
            ii.coords[p] = rng.integers(0, 1 << 9, 3)
            bucket_move(ii, np.array([p]), 1)
            fi.coords[p] = rng.random(3) if p % 3 else fi.coords[(p + 1) % 300]   # some exact duplicates
            bucket_move(fi, np.array([p]), 1)
        xq = rng.integers(0, 1 << 9, (800, 3))
        assert np.array_equal(_run(ii, xq), brute_int(ii.coords, xq))
        x = rng.random((800, 3))
        assert np.array_equal(_run(fi, x), brute_float(fi.coords, x))
    # a rebuild gives lists in index order again, same winners
    bucket_link(ii)
    assert np.array_equal(_run(ii, xq), brute_int(ii.coords, xq))
