"""The contract every registered table kind keeps (tests/table/test_kind_contract.py runs it over ``KINDS``).

In the manner of scikit-learn's ``parametrize_with_checks``: each check is a function
``check(kind, ws, tmp_path)`` of one :class:`fixedpoint_som.kinds.TableKind`, registered with
:func:`kind_check` in :data:`KIND_CHECKS`; the test module runs every check on every kind.
The target side (bit-exact C on the host and in qemu, the image bytes against what the C object
holds) extends :data:`KIND_CHECKS` with its own checks the same way.
"""
from __future__ import annotations

import functools
import tracemalloc

import numpy as np

KIND_CHECKS: list = []
"""The checks of the kind contract, in order: functions ``check(kind, ws, tmp_path)`` (add with :func:`kind_check`)."""

SMALL = (3, 8, 10, 8)     # n, r_w, r_theta, r_A of the table most checks use (every code can be enumerated)


def kind_check(fn):
    """Register ``fn`` in :data:`KIND_CHECKS`."""
    KIND_CHECKS.append(fn)
    return fn


@functools.lru_cache(maxsize=None)
def small_table(kind, ws):
    return kind.build(ws, *SMALL)


def _codes(tb, m, seed=0):
    X = (1 << tb.fmt.r_w) - 1
    return np.random.default_rng(seed).integers(0, X + 1, size=(m, 3))


@kind_check
def check_file_round_trip(kind, ws, tmp_path):
    """save -> load gives a table of the same kind, the same arrays, the same answers and the same bytes."""
    from fixedpoint_som.kinds import kind_of
    from fixedpoint_som.table import load_table, save_table, table_bytes
    tb = small_table(kind, ws)
    p = tmp_path / f"{kind.name}.npz"
    save_table(tb, p)
    t2 = load_table(p)
    assert t2.kind == kind.name and kind_of(t2) is kind and type(t2) is type(tb)
    for a in ("w", "theta", "A"):
        assert np.array_equal(getattr(t2, a), getattr(tb, a)) and getattr(t2, a).dtype == getattr(tb, a).dtype
    q = _codes(tb, 200)
    c1, s1 = kind.lookup_codes(tb, q)
    c2, s2 = kind.lookup_codes(t2, q)
    assert np.array_equal(c1, c2) and np.array_equal(s1, s2)
    assert table_bytes(t2) == p.read_bytes()


@kind_check
def check_lookup_against_float_reference(kind, ws, tmp_path):
    """At 16-bit codes the integer lookup answers as the float reference does, to the codes' resolution.

    Tolerance per joint: 4 joint LSB plus 3 x the kind's position step (a position code, or a vertex
    kind's cell fraction 2^-F of a cell) times the largest gain |d theta / d x| there; at least 99 %
    of random interior points (the paper's table may answer a point within a position step of a
    winner boundary with the neighbour, whose local model differs).  A wrong interpolation, weight
    or vertex is off by a cell's worth of angle: hundreds of times this.
    """
    n = 4
    ft = kind.build_float(ws, n)
    tb = kind.quantise(ft, 16, 16, 16)
    rng = np.random.default_rng(1)
    x = ws.origin + ws.edge * (0.01 + 0.98 * rng.random((4000, 3)))
    th, status = kind.lookup(tb, x)
    ref = kind.float_lookup(ft, x)
    assert th.shape == ref.shape == x.shape and not status.any()
    lsb = np.array([j.scale for j in tb.fmt.joints])
    gain = np.max(np.abs(ws.inverse_jacobian(ws.ik(x))), axis=(0, 2))
    tol = 4 * lsb + 3 * kind.position_step(tb) * gain
    ok = np.all(np.abs(th - ref) <= tol, axis=1)
    assert ok.mean() >= 0.99, f"{kind.name}: {ok.mean():.4f} of the points within the codes' resolution"


@kind_check
def check_certificate_bounds_every_error_found(kind, ws, tmp_path):
    """The certified bound is >= the protocol's e_max, the certificate's own find and every code's exact error."""
    tb = small_table(kind, ws)
    cert = kind.certify(tb)
    st = kind.evaluate(tb, n_random=2000, seed=0)
    assert np.isfinite(cert.bound) and cert.bound > 0
    assert st["e_max_mm"] <= cert.bound * 1e3 * (1 + 1e-12)
    assert cert.found <= cert.bound
    found = kind.code_errors(tb, np.asarray(cert.found_code)[None])[0]
    assert found == cert.found                       # the certificate's find is a real code's exact error
    X = (1 << tb.fmt.r_w) - 1
    g = np.arange(0, X + 1, 3)
    every = np.stack([a.ravel() for a in np.meshgrid(g, g, g, indexing="ij")], axis=1)   # every 3rd code per axis
    e = kind.code_errors(tb, every)
    assert e.max() <= cert.bound, f"{kind.name}: a code's exact error {e.max()} above the bound {cert.bound}"


@kind_check
def check_storage_formula_counts_the_stored_codes(kind, ws, tmp_path):
    """(5.1) or its counterpart equals the bits of the codes the table stores (each at its format's width)."""
    n, r_w, r_theta, r_A = (3, 4, 2), 12, 11, 9
    tb = kind.build(ws, n, r_w, r_theta, r_A)
    f = tb.fmt
    stored = tb.w.size * f.r_w + tb.theta.size * f.r_theta + tb.A.size * f.r_A
    assert kind.storage_bits(n, r_w, r_theta, r_A) == tb.storage_bits == stored
    assert kind.entries(n) == tb.N
    assert kind.entries(n) * kind.bits_per_entry(r_w, r_theta, r_A) == stored
    assert kind.image_bytes(n, r_w, r_theta, r_A) == -(-stored // 32) * 4


@kind_check
def check_memory_estimate_covers_the_build(kind, ws, tmp_path):
    """The build's estimate (the guard's) >= the peak it allocates (tracemalloc), and the guard uses it."""
    import pytest

    from fixedpoint_som.resources import MemoryRefused, set_memory_limit
    n = 16
    kind.build(ws, n, 12, 12, 10)          # caches and kernels warm: the peak measured is the build's own
    tracemalloc.start()
    try:
        kind.build(ws, n, 12, 12, 10)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    est = kind.memory_bytes(n)
    assert peak <= est, f"{kind.name}: build of n={n} peaked at {peak} B, estimated {est} B"
    set_memory_limit(est - 1)
    try:
        with pytest.raises(MemoryRefused):
            kind.build(ws, n, 12, 12, 10)
    finally:
        set_memory_limit(None)
