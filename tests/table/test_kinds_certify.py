"""The certified bound of the vertex kinds (docs/certify.md section 9): sound against every code of small tables."""
from __future__ import annotations

import numpy as np
import pytest

from fixedpoint_som.certify import certify_vertex as certify
from fixedpoint_som.certify import uncertifiable_reason
from fixedpoint_som.certify import vertex_certificate_report as certificate_report
from fixedpoint_som.certify.vertex import (
    box_bounds,
    vertex_adversarial_max,
    vertex_cell_boxes,
    vertex_code_errors,
)
from fixedpoint_som.robot import Workspace
from fixedpoint_som.kinds import build_kind_table
from fixedpoint_som.measure import evaluate_vertex
from fixedpoint_som.table.kinds import VertexTable


@pytest.fixture(scope="module")
def ws():
    return Workspace()


def _every_code(tb):
    X = (1 << tb.fmt.r_w) - 1
    g = np.arange(X + 1)
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


def _cell_of(tb, q):
    X = (1 << tb.fmt.r_w) - 1
    n = tb.shape
    i = [np.minimum((q[:, a] * n[a]) // X, n[a] - 1) for a in range(3)]
    return (i[0] * n[1] + i[1]) * n[2] + i[2]


def _scrambled(tb, seed):
    """The same formats with random joint codes and random full-range correction codes (saturating)."""
    rng = np.random.default_rng(seed)
    tmax = (1 << tb.fmt.r_theta) - 1
    th = rng.integers(0, tmax + 1, tb.theta.shape).astype(tb.theta.dtype)
    A = tb.A
    if A.size:
        r = 1 << (tb.fmt.r_A - 1)
        A = rng.integers(-r, r, A.shape).astype(A.dtype)
    return VertexTable(tb.workspace, tb.shape, tb.fmt, th, A)


CASES = [("trilinear", (3, 3, 3), 6, 10, 2), ("trilinear", (2, 3, 4), 7, 8, 2), ("blend", (2, 2, 2), 6, 9, 6),
         ("curvature", (3, 2, 2), 6, 10, 6)]


@pytest.mark.parametrize("kind, shape, r_w, r_theta, r_A", CASES)
def test_certificate_bounds_every_code(ws, kind, shape, r_w, r_theta, r_A):
    """Every code's exact error (C.1) <= its cell's bound; the found error is a real code's; found <= max <= bound."""
    tb = build_kind_table(ws, kind, shape, r_w, r_theta, r_A)
    cert = certify(tb, gap=0.3)
    q = _every_code(tb)
    e = vertex_code_errors(tb, q)
    cell = _cell_of(tb, q)
    per = np.zeros(len(cert.cell_bound))
    np.maximum.at(per, cell, e)
    assert np.all(per <= cert.cell_bound)
    assert cert.found <= e.max() <= cert.bound
    assert vertex_code_errors(tb, cert.found_code[None])[0] == pytest.approx(cert.found, rel=0, abs=0)
    assert np.isfinite(cert.bound) and cert.bound < 3 * e.max()


@pytest.mark.parametrize("kind", ["trilinear", "blend", "curvature"])
def test_box_bounds_sound_on_scrambled_tables(ws, kind):
    """Random sub-boxes of random (saturating) tables: each box's bound >= the error of every code in it."""
    tb = _scrambled(build_kind_table(ws, kind, (2, 3, 2), 6, 8, 5), seed=len(kind))
    lo, hi, _ = vertex_cell_boxes(tb)
    rng = np.random.default_rng(1)
    blo, bhi = [], []
    for c in range(len(lo)):
        for _ in range(6):
            a = rng.integers(lo[c], hi[c] + 1)
            b = rng.integers(lo[c], hi[c] + 1)
            w = rng.integers(0, 3)          # some single codes and thin boxes
            x, y = np.minimum(a, b), np.maximum(a, b)
            if w == 0:
                y = x
            blo.append(x)
            bhi.append(y)
        blo.append(lo[c])
        bhi.append(hi[c])
    blo, bhi = np.array(blo), np.array(bhi)
    out = box_bounds(tb, blo, bhi)
    for m in range(len(blo)):
        axes = [np.arange(blo[m, a], bhi[m, a] + 1) for a in range(3)]
        q = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        assert vertex_code_errors(tb, q).max() <= out[m, 0], (kind, blo[m], bhi[m])
    X = (1 << tb.fmt.r_w) - 1                  # one interior code: the bound is its exact error (to the fp
    single = np.all(blo == bhi, axis=1) & np.all((blo > 0) & (blo < X), axis=1)   # margin; a face code's box is cut)
    e1 = vertex_code_errors(tb, blo[single])
    assert np.allclose(out[single, 0], e1, rtol=1e-8, atol=1e-11)


def test_trilinear_certificate_tight_and_joint_bound(ws):
    """A fine trilinear table: bound within 1.1x the adversarial maximum; the joint bound covers the protocol's."""
    tb = build_kind_table(ws, "trilinear", 6, 14, 12, 2)
    cert = certify(tb)
    found, _ = vertex_adversarial_max(tb, cert.found_code[None])
    assert found <= cert.bound <= 1.1 * found
    st = evaluate_vertex(tb, n_random=3000, seed=0)
    assert st["e_max_mm"] <= cert.bound * 1e3
    assert st["e_joint_max_deg"] <= np.degrees(cert.joint_bound)
    row, rows = certificate_report(tb, cert, worst=3)
    assert row["kind"] == "trilinear" and len(rows) == 3 and rows[0]["e_bound_mm"] == pytest.approx(cert.bound * 1e3)
    assert uncertifiable_reason(tb) is None


@pytest.mark.parametrize("kind, r_theta, r_A", [("trilinear", 13, 2), ("blend", 12, 8), ("curvature", 11, 6)])
def test_small_boxes_are_exact(ws, kind, r_theta, r_A):
    """(V.7): a box of a few cell-fraction runs per axis (at most 64 run triples) is bounded by its exact maximum,
    the largest code error (C.1) over every code in it (to the floating-point margin)."""
    tb = build_kind_table(ws, kind, 3, 16, r_theta, r_A)
    v = tb.kernel_view
    step = int(np.ceil(float(v.X) / (3 * 2.0 ** int(v.F))))     # codes per fraction code
    lo, hi, _ = vertex_cell_boxes(tb)
    rng = np.random.default_rng(3)
    blo, bhi = [], []
    for c in rng.choice(len(lo), 6, replace=False):
        for _ in range(3):
            w = rng.integers(1, 2 * step + 1, 3)
            x = np.array([rng.integers(lo[c, a], hi[c, a] - w[a] + 1) for a in range(3)])
            blo.append(x)
            bhi.append(x + w - 1)
    blo, bhi = np.array(blo), np.array(bhi)
    out = box_bounds(tb, blo, bhi)
    for m in range(len(blo)):
        axes = [np.arange(blo[m, a], bhi[m, a] + 1) for a in range(3)]
        e = vertex_code_errors(tb, np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)).max()
        assert e <= out[m, 0] <= e * (1 + 1e-8) + 1e-11, (kind, blo[m], bhi[m])
        assert out[m, 1] == out[m, 0]                  # nothing left for a split to remove
