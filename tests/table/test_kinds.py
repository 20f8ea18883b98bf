"""Table kinds: the vertex kinds' integer kernels bit-exact against the Fraction references, file, protocol."""
from __future__ import annotations

import numpy as np
import pytest
from naive.kinds import vertex_lookup_ref

from fixedpoint_som.kinds import KINDS, KindError, build_kind_table, get_kind, kind_of, parse_kinds
from fixedpoint_som.lookup import resample_llm
from fixedpoint_som.lookup import vertex_float_lookup as float_lookup
from fixedpoint_som.lookup import vertex_lookup as lookup
from fixedpoint_som.measure import evaluate_vertex
from fixedpoint_som.table import TableFileError, load_table, save_table
from fixedpoint_som.table.kinds import VertexTable, vertex_storage_bits, vertices


def lookup_codes(tb, q):
    """Any kind's integer lookup, through its TableKind."""
    return kind_of(tb).lookup_codes(tb, q)


def _inputs(tb, m, seed=0):
    X = (1 << tb.fmt.r_w) - 1
    rng = np.random.default_rng(seed)
    q = rng.integers(-3, X + 4, size=(m, 3))
    spec = []
    for n in tb.shape:   # codes on and next to every cell border of an axis
        for i in range(n + 1):
            c = (i * X) // n
            spec += [c - 1, c, c + 1]
    spec = np.clip(np.array(spec), -1, X + 1)
    extra = np.stack([spec, np.roll(spec, 1), np.roll(spec, 2)], axis=1)
    return np.concatenate([q, extra, [[0, 0, 0], [X, X, X], [-(1 << 31), (1 << 31) - 1, X]]])


def _check_exact(tb, q):
    codes, status = lookup_codes(tb, q)
    f = tb.fmt
    G = tb.A.tolist() if tb.kind != "trilinear" else None
    th = tb.theta.tolist()
    for k in range(len(q)):
        ref, st = vertex_lookup_ref(tb.kind, tb.shape, f.r_w, f.r_theta, f.frac_bits, th, G, f.grad_shift, q[k])
        assert codes[k].tolist() == ref and int(status[k]) == st, (k, q[k], codes[k], ref, status[k], st)


@pytest.mark.parametrize("kind", ["trilinear", "blend", "curvature"])
@pytest.mark.parametrize("shape,r_w,r_theta,r_A", [((3, 4, 2), 8, 10, 6), (5, 12, 12, 8), (2, 16, 16, 12),
                                                   ((4, 3, 5), 20, 14, 10)])
def test_integer_kernel_matches_fraction_reference(ws, kind, shape, r_w, r_theta, r_A):
    tb = build_kind_table(ws, kind, shape, r_w, r_theta, r_A)
    _check_exact(tb, _inputs(tb, 150))


def test_blend_saturates_and_says_so(ws):
    """Codes pushed to the ends of the range: the blend correction leaves it, is saturated, and status says so."""
    tb = build_kind_table(ws, "blend", 3, 10, 6, 8)
    th = tb.theta.copy()
    th[:] = 0
    A = tb.A.copy()
    A[:] = 0
    i0 = np.arange(len(A)) // 16          # the vertex's index along x (4 x 4 vertices per x plane)
    A[:, :, 0] = np.where(i0 % 2 == 0, 120, -120)[:, None]
    t2 = VertexTable(tb.workspace, tb.shape, tb.fmt, th, A)
    q = _inputs(t2, 100)
    codes, status = lookup_codes(t2, q)
    assert (status & 2).any()
    _check_exact(t2, q)


def test_kind_registry_and_storage(ws):
    assert set(KINDS) == {"llm", "trilinear", "blend", "curvature"}
    assert [k.name for k in parse_kinds("llm, Trilinear,llm")] == ["llm", "trilinear"]
    with pytest.raises(KindError, match="unknown table kind 'cubic'"):
        get_kind("cubic")
    assert vertices((3, 4, 2)) == 4 * 5 * 3
    assert vertex_storage_bits("trilinear", 10, 12) == 11 ** 3 * 36
    assert vertex_storage_bits("blend", (3, 4, 2), 12, 8) == 60 * (36 + 72)
    tb = build_kind_table(ws, "trilinear", 6, 12, 10, 8)
    assert tb.storage_bits == 7 ** 3 * 30 and kind_of(tb).name == "trilinear"
    assert KINDS["llm"].storage_bits(10, 12, 12, 8) == 1000 * (36 + 36 + 72)


@pytest.mark.parametrize("kind", ["trilinear", "blend", "curvature"])
def test_table_file_round_trip_and_kind_field(ws, tmp_path, kind):
    tb = build_kind_table(ws, kind, (3, 4, 2), 12, 12, 8)
    p = tmp_path / "t.npz"
    save_table(tb, p)
    t2 = load_table(p)
    assert isinstance(t2, VertexTable) and t2.kind == kind and t2.fmt == tb.fmt
    assert np.array_equal(t2.theta, tb.theta) and np.array_equal(t2.A, tb.A)
    q = _inputs(tb, 50)
    assert np.array_equal(lookup_codes(t2, q)[0], lookup_codes(tb, q)[0])
    a = p.read_bytes()
    save_table(t2, p)
    assert p.read_bytes() == a          # same table, same bytes


def test_table_file_without_kind_is_llm_and_bad_kind_refused(fixed_table, tmp_path):
    import io
    import json
    import zipfile

    from fixedpoint_som.table import fileformat as FF
    tb = fixed_table(4, 10, 10, 8)
    p = tmp_path / "llm.npz"
    save_table(tb, p)
    assert "kind" not in FF.table_metadata(tb) and kind_of(load_table(p)).name == "llm"
    # a file claiming an unknown kind (with a valid checksum) is refused in one line
    with zipfile.ZipFile(p) as zf:
        meta = json.loads(bytes(np.load(io.BytesIO(zf.read("meta.npy")))).decode())
    meta["kind"] = "spline"
    arrays = {k: np.asarray(getattr(tb, k)) for k in ("w", "theta", "A")}
    meta["checksum"] = FF._checksum(meta, arrays)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, arr in [("meta", np.frombuffer(json.dumps(meta).encode(), np.uint8)), *arrays.items()]:
            ab = io.BytesIO()
            np.lib.format.write_array(ab, arr)
            zf.writestr(f"{name}.npy", ab.getvalue())
    bad = tmp_path / "bad.npz"
    bad.write_bytes(buf.getvalue())
    with pytest.raises(TableFileError, match="unknown table kind 'spline'"):
        load_table(bad)


@pytest.mark.parametrize("kind", ["trilinear", "blend", "curvature"])
def test_protocol_and_float_reference(ws, kind):
    tb = build_kind_table(ws, kind, 6, 14, 14, 10)
    fl = tb.dequantised()
    st, sf = evaluate_vertex(tb, n_random=3000), evaluate_vertex(fl, n_random=3000)
    assert 0 < sf["e_la_max_mm"] <= st["e_max_mm"] + 0.05
    # the float reference interpolates the vertices exactly at the vertices
    from fixedpoint_som.table.kinds import vertex_points
    p = vertex_points(ws, tb.shape)
    assert np.allclose(float_lookup(fl, p), fl.theta, atol=1e-12)
    # the integer lookup of metres is close to the float reference (a few joint LSB)
    x = ws.origin + ws.edge * np.random.default_rng(1).random((500, 3))
    th, status = lookup(tb, x)
    lsb = np.array([j.scale for j in tb.fmt.joints])
    assert (status == 0).all() and (np.abs(th - float_lookup(fl, x)) <= 3 * lsb).all()


def test_blend_is_exact_for_quadratics(ws):
    """The blend rule reproduces any quadratic (float reference): its error is O(h^3)."""
    from fixedpoint_som.table.kinds import VertexFloat, vertex_points
    shape = (3, 2, 4)
    p = vertex_points(ws, shape)
    rng = np.random.default_rng(0)
    Q = rng.normal(size=(3, 3, 3))
    b = rng.normal(size=(3, 3))

    def f(x):
        return np.einsum("mi,jik,mk->mj", x, Q, x) + x @ b.T

    def grad(x):
        return np.einsum("jik,mk->mji", Q + np.transpose(Q, (0, 2, 1)), x) + b[None]
    vf = VertexFloat(ws, "blend", shape, f(p), grad(p))
    x = ws.origin + ws.edge * rng.random((400, 3))
    assert np.allclose(float_lookup(vf, x), f(x), atol=1e-12)
    cv = VertexFloat(ws, "curvature", shape, f(p), grad(p))      # D from the gradients: the same rule
    assert np.allclose(float_lookup(cv, x), f(x), atol=1e-12)
    tri = VertexFloat(ws, "trilinear", shape, f(p), grad(p))
    assert not np.allclose(float_lookup(tri, x), f(x), atol=1e-6)


def test_continuity_across_cell_borders(ws):
    """Walk a line through many cells one position code at a time: every jump <= 1 joint LSB.

    r_w = 16 (a code step moves theta by far less than one joint LSB at r_theta = 12), so any
    jump over one LSB is a discontinuity; the llm table on the same lattice jumps by many.
    """
    from fixedpoint_som.lookup import lookup_codes as llm_codes
    from fixedpoint_som.table import build_table
    X = (1 << 16) - 1
    s = np.arange(0, X + 1, dtype=np.int64)
    line = np.stack([s, (s * 7) // 10 + X // 10, X - (s * 9) // 10], axis=1)
    for kind in ("trilinear", "blend", "curvature"):
        tb = build_kind_table(ws, kind, 12, 16, 12, 10)
        codes, status = lookup_codes(tb, line)
        assert (status == 0).all()
        jumps = np.abs(np.diff(codes, axis=0))
        assert jumps.max() <= 1, (kind, jumps.max())
    llm = build_table(ws, 12, 16, 12, 10)
    codes, _ = llm_codes(llm, line)
    assert np.abs(np.diff(codes, axis=0)).max() > 5


def test_resample_llm_into_vertex_kinds(fixed_table):
    tb = fixed_table(6, 12, 12, 10)
    for kind in ("trilinear", "blend", "curvature"):
        v = resample_llm(tb, kind, 6)
        assert v.kind == kind and v.meta["source"].startswith("resampled")
        assert evaluate_vertex(v, n_random=2000)["e_max_mm"] < 20


def _rewrite(tmp_path, src, edit):
    """A copy of table file ``src`` with its metadata edited by ``edit(meta)`` and a valid checksum."""
    import io
    import json
    import zipfile

    from fixedpoint_som.table import fileformat as FF
    with zipfile.ZipFile(src) as zf:
        arrays = {k: np.load(io.BytesIO(zf.read(f"{k}.npy"))) for k in ("meta", "w", "theta", "A")}
    meta = json.loads(bytes(arrays.pop("meta")).decode())
    edit(meta)
    meta["checksum"] = FF._checksum(meta, arrays)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, arr in [("meta", np.frombuffer(json.dumps(meta).encode(), np.uint8)), *arrays.items()]:
            ab = io.BytesIO()
            np.lib.format.write_array(ab, arr)
            zf.writestr(f"{name}.npy", ab.getvalue())
    out = tmp_path / "edited.npz"
    out.write_bytes(buf.getvalue())
    return out


@pytest.mark.parametrize("edit,needle", [
    (lambda m: m["formats"].update(frac_bits=m["formats"]["frac_bits"] + 1), "formats do not match"),
    (lambda m: m.update(kind="blend"), "formats do not match"),
    (lambda m: m.update(kind=7), "unknown table kind 7"),
    (lambda m: m.update(shape=[3, 3, 3]), "array shapes do not match"),
    (lambda m: m["formats"].pop("grad_shift"), "invalid metadata"),
])
def test_vertex_file_metadata_validated(ws, tmp_path, edit, needle):
    tb = build_kind_table(ws, "trilinear", (3, 4, 2), 12, 10, 8)
    p = tmp_path / "t.npz"
    save_table(tb, p)
    with pytest.raises(TableFileError, match=needle):
        load_table(_rewrite(tmp_path, p, edit))


@pytest.mark.parametrize("kind", ["blend", "curvature"])
@pytest.mark.parametrize("code", [31, -32, 32, -33, 100])
def test_vertex_file_gradient_codes_range_checked(ws, tmp_path, kind, code):
    """Checksum-valid vertex tables whose stored gradient codes leave r_A = 6 bits are refused (issue 15)."""
    from naive.hostile import edited
    tb = build_kind_table(ws, kind, (3, 3, 3), 12, 10, 6)
    assert np.iinfo(tb.A.dtype).max >= 100          # the dtype holds codes the format does not

    def poke(arrays):
        arrays["A"] = np.array(arrays["A"])
        arrays["A"].flat[5] = code
    p = edited(tb, tmp_path / "t.npz", arrays_edit=poke)
    if -32 <= code <= 31:
        assert load_table(p).A.flat[5] == code
    else:
        with pytest.raises(TableFileError, match="gradient codes outside -32 .. 31"):
            load_table(p)
