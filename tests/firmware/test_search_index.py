"""The static search index: every bucket's list holds the winner of every point of the bucket (brute force)."""
import numpy as np
import pytest

from firmware_model.search_index import build_index, default_shift, winners

from naive.firmware_tables import learned_like, scattered


def _reference_lists(w, r_w, k):
    """The two pruning rules written out plainly (numpy, per bucket, no sweep)."""
    X = (1 << r_w) - 1
    nb = -(-(X + 1) // (1 << k))
    out = []
    for i in range(nb):
        for j in range(nb):
            for m in range(nb):
                lo = np.array([i, j, m]) << k
                hi = np.minimum(lo + (1 << k) - 1, X)
                near = np.clip(w, lo, hi)
                dmin = ((w - near) ** 2).sum(1)
                dmax = (np.maximum(np.abs(w - lo), np.abs(w - hi)) ** 2).sum(1)
                S = np.flatnonzero(dmin <= dmax.min())
                ws = w[S]
                g = np.maximum((lo - ws[None]) ** 2 - (lo - ws[:, None]) ** 2,
                               (hi - ws[None]) ** 2 - (hi - ws[:, None]) ** 2).sum(-1)
                out.append(S[~(g < 0).any(1)])
    return out


@pytest.mark.parametrize("make,k", [(scattered, None), (scattered, 9), (learned_like, None)])
def test_index_lists_and_winners_are_brute_force(make, k):
    tb = make()
    w = tb.w.astype(np.int64)
    r_w = tb.fmt.r_w
    ix = build_index(w, r_w, k)
    ref = _reference_lists(w, r_w, ix.shift)
    got = [ix.cand[ix.start[b]:ix.start[b + 1]] for b in range(ix.n_buckets)]
    assert len(got) == len(ref) and all(np.array_equal(a, b) for a, b in zip(got, ref))
    X = (1 << r_w) - 1
    rng = np.random.default_rng(5)
    edges = np.unique(np.clip(np.concatenate([(np.arange(ix.dims[0] + 1) << ix.shift) + d for d in (-1, 0)]), 0, X))
    q = np.concatenate([rng.integers(0, X + 1, size=(4000, 3)), rng.choice(edges, size=(2000, 3)), w[:50]])
    d = ((q[:, None, :] - w[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(winners(ix, w, q), d.argmin(1))       # argmin: ties to the lowest index
    wd = w[d.argmin(1)]
    assert (np.abs(q - wd).max(axis=0) <= np.array(ix.max_offset)).all()
    assert int(d.min(1).max()) <= ix.max_dist


def test_default_shift_at_most_n_buckets():
    for N, r_w in ((1000, 16), (8000, 16), (60, 12), (1, 8)):
        k = default_shift(N, r_w)
        nb = -(-(1 << r_w) // (1 << k))
        assert nb ** 3 <= max(8, N) and (k == 0 or (-(-(1 << r_w) // (1 << (k - 1)))) ** 3 > max(8, N))


@pytest.mark.parametrize("make", [scattered, learned_like])
@pytest.mark.parametrize("cap", [1, 4, 16])
def test_choose_index_is_the_coarsest_within_the_cap(make, cap):
    """The default index: from default_shift down, the first (coarsest) edge whose longest list <= cap,
    else the finest tried within MAX_BUCKETS buckets; the rule says which."""
    from firmware_model.search_index import MAX_BUCKETS, choose_index, n_buckets
    tb = make()
    w = tb.w.astype(np.int64)
    r_w = tb.fmt.r_w
    ix = choose_index(w, r_w, max_candidates=cap)
    k0 = default_shift(len(w), r_w)
    assert ix.shift <= k0 and ix.rule
    for k in range(k0, ix.shift, -1):               # every coarser edge tried has a longer list
        assert build_index(w, r_w, k).max_candidates > cap
    if ix.max_candidates > cap:                     # not met: stopped at the bucket limit
        assert "not met" in ix.rule and (ix.shift == 0 or n_buckets(r_w, ix.shift - 1) > MAX_BUCKETS)
    else:
        assert "not met" not in ix.rule
    given = choose_index(w, r_w, shift=k0)
    assert given.shift == k0 and "given" in given.rule
    assert np.array_equal(given.cand, build_index(w, r_w, k0).cand)
