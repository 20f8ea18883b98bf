"""Vertex tables: joint angles (and for ``blend`` their gradients) at the (n1+1)(n2+1)(n3+1) cell corners.

Grid and formats
----------------
The cube (origin o, edge E) is cut into n_a cells per axis a; vertex (i, j, k) sits at
o + (i E/n1, j E/n2, k E/n3) and has flat index v = (i (n2+1) + j)(n3+1) + k.  Positions and
joint angles use exactly the formats of the ``llm`` table at the same (r_w, r_theta)
(:class:`fixedpoint_som.table.TableFormat`), so every kind answers the same input codes with
codes of the same joint formats.

Cell and fraction (one axis, integer, X = 2^r_w - 1, code q clamped to [0, X])::

    u = q n_a;   i = min(u div X, n_a - 1);   r = u - i X          (0 <= r <= X)
    f = (r 2^(F+1) + X) div (2 X)       round half up of 2^F r / X,  0 <= f <= 2^F;   g = 2^F - f

``F`` (:func:`frac_bits`) is the smallest width with 2^F n_a >= X (one fraction step is at
most one position code), capped so that every intermediate below fits its integer.

``trilinear`` (3 r_theta bits per vertex): the exact weighted mean of the 8 corner codes,
rounded once, half up::

    c = sum_v Theta_v w_v,   w_v = prod_a (f_a if v_a = 1 else g_a)      (units 2^-3F)
    t = (c + 2^(3F-1)) >> 3F              always in [0, 2^r_theta - 1]: no saturation

``blend`` (3 r_theta + 9 r_A bits per vertex): trilinear plus half the trilinear blend of the
8 vertex local-linear models' first-order terms -- exact for every quadratic, error O(h^3)::

    Theta(x) = sum_v w_v (Theta_v + 1/2 G_v (x - x_v))
             = trilinear + 1/2 sum_a t_a (1 - t_a) bilinear_{b,c != a}(G_a|v_a=0 - G_a|v_a=1)

with G_{v,i,a} = d theta_i / d x_a at vertex v in joint-i LSB per cell edge along a, stored as a
signed r_A-bit code with s_i fraction bits (like A of (4.1)).

``curvature`` (3 r_theta + 9 r_A bits per vertex): the same rule, storing instead of G the
differences along each cell edge D_{v,i,a} = G_{v,i,a} - G_{v+e_a,i,a} (0 on the upper face along
a), which are all that enters -- smaller numbers (finer codes for the same bits) and half the
loads.  In integers, per joint i (for curvature E_a sums w_b w_c D_code of the 4 edges along a)::

    E_a = sum over the 4 vertex pairs along a of w_b w_c (G_code(v_a=0) - G_code(v_a=1))   (2^-2F)
    total = c 2^(F + 1 + s_r) + (f_0 g_0 E_0 + f_1 g_1 E_1 + f_2 g_2 E_2) 2^s_l,  K = 4F + 1 + s_r
    t = floor((total + 2^(K-1)) / 2^K), saturated to [0, 2^r_theta - 1]

with s_r = max(s_i, 0), s_l = max(-s_i, 0).  The kernels are in ``_kernels``; the slow
Fraction references in ``tests/naive/kinds.py``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from fixedpoint_som.formats import FixedFormat, quantise, smallest_dtype
from fixedpoint_som.robot import Workspace

from ..core import GAIN_MARGIN, TableFormat, _cached_ranges, _freeze, parse_shape

VERTEX_KINDS = ("trilinear", "blend", "curvature")
CORRECTED = ("blend", "curvature")   # the kinds that store 9 r_A-bit numbers per vertex besides Theta
MAX_FRAC_BITS = 16


def vertices(shape) -> int:
    """Vertices (n1+1)(n2+1)(n3+1) of a grid of n1 x n2 x n3 cells."""
    shape = parse_shape(shape)
    return math.prod(v + 1 for v in shape)


def bits_per_vertex(kind: str, r_theta, r_A=0):
    """(5.1)'s counterpart per vertex: 3 r_theta (trilinear) or 3 r_theta + 9 r_A (blend) bits."""
    if kind == "trilinear":
        return 3 * r_theta
    if kind in CORRECTED:
        return 3 * r_theta + 9 * r_A
    raise ValueError(f"unknown vertex kind {kind!r}; choose {', '.join(VERTEX_KINDS)}")


def vertex_storage_bits(kind: str, n, r_theta, r_A=0):
    """(5.1)'s counterpart of a vertex kind: s = (n1+1)(n2+1)(n3+1) x bits per vertex.

    ``n`` a lattice (n1, n2, n3), an integer n ((n+1)^3 vertices) or a real n (continuous).
    """
    if isinstance(n, (tuple, list)):
        V = math.prod(int(v) + 1 for v in n)
    elif isinstance(n, (int, np.integer)):
        V = (int(n) + 1) ** 3
    else:
        V = (float(n) + 1.0) ** 3
    return V * bits_per_vertex(kind, r_theta, r_A)


def frac_bits(kind: str, shape, r_w: int, r_theta: int, r_A: int, grad_shift=(0, 0, 0)) -> int:
    """F: the smallest F >= 1 with 2^F n_a >= 2^r_w - 1 on every axis, capped (module docstring).

    Caps: r_w + F <= 30 (the fraction's numerator r 2^(F+1) + X in uint32), r_theta + 3F <= 63
    (trilinear sum in int64), and for ``blend`` r_theta + 4F + 2 + s_r <= 62 and
    r_A + 4F + 2 + s_l <= 62 (the blended total in int64); at most ``MAX_FRAC_BITS``.
    """
    X = (1 << r_w) - 1
    F = 1
    while (min(shape) << F) < X:
        F += 1
    caps = [30 - r_w, (63 - r_theta) // 3, MAX_FRAC_BITS]
    if kind in CORRECTED:
        sr = max(max(grad_shift), 0)
        sl = max(-min(grad_shift), 0)
        caps += [(60 - r_theta - sr) // 4, (60 - r_A - sl) // 4]
    F = min([F] + caps)
    if F < 1:
        raise ValueError(f"r_w={r_w}, r_theta={r_theta}, r_A={r_A}: no fraction width fits the "
                         f"{kind} lookup's 64-bit intermediates")
    return F


@dataclass(frozen=True)
class VertexFormat:
    """The formats of a vertex table: the ``llm`` formats at (r_w, r_theta, r_A), F, gradient shifts."""

    base: TableFormat
    kind: str
    frac_bits: int
    grad_shift: tuple       # 3 ints s_i (blend), () for trilinear

    @classmethod
    def for_workspace(cls, ws: Workspace, kind: str, shape, r_w: int, r_theta: int, r_A: int) -> VertexFormat:
        if kind not in VERTEX_KINDS:
            raise ValueError(f"unknown vertex kind {kind!r}; choose {', '.join(VERTEX_KINDS)}")
        shape = parse_shape(shape)
        base = TableFormat.for_workspace(ws, r_w, r_theta, r_A)
        shifts = ()
        gmax = (1 << (r_A - 1)) - 1
        if kind == "blend":
            gain = _cached_ranges(ws)["gain"]
            h = ws.edge / min(shape)
            shifts = tuple(int(math.floor(math.log2(gmax / (gain[i] * GAIN_MARGIN * h / base.joints[i].scale))))
                           for i in range(3))
        elif kind == "curvature":
            dmax = _curvature_bounds(ws, shape)          # rad, per joint
            shifts = tuple(int(math.floor(math.log2(gmax / max(dmax[i] * GAIN_MARGIN / base.joints[i].scale,
                                                                1e-300)))) for i in range(3))
        F = frac_bits(kind, shape, base.r_w, base.r_theta, base.r_A, shifts or (0, 0, 0))
        return cls(base, kind, F, shifts)

    # the llm format's attributes, so that code reading a table's formats reads either
    r_w = property(lambda self: self.base.r_w)
    r_theta = property(lambda self: self.base.r_theta)
    r_A = property(lambda self: self.base.r_A)
    positions = property(lambda self: self.base.positions)
    joints = property(lambda self: self.base.joints)
    w_dtype = property(lambda self: self.base.w_dtype)
    theta_dtype = property(lambda self: self.base.theta_dtype)

    @property
    def bits_per_vertex(self) -> int:
        return bits_per_vertex(self.kind, self.r_theta, self.r_A)

    bits_per_neuron = bits_per_vertex   # the per-entry bits column of the CLI

    def grad_scale(self, i: int, h: float) -> float:   # blend
        """rad/m per gradient code of joint i: 2^-s_i scale_theta_i / h (h the cell edge, m)."""
        return 2.0 ** -self.grad_shift[i] * self.joints[i].scale / h

    @property
    def A_dtype(self):
        r = self.r_A
        return smallest_dtype(-(1 << (r - 1)), (1 << (r - 1)) - 1)

    def to_dict(self) -> dict:
        d = self.base.to_dict()
        d.update({"frac_bits": self.frac_bits, "grad_shift": list(self.grad_shift)})
        return d

    @classmethod
    def from_dict(cls, kind: str, d: dict) -> VertexFormat:
        return cls(TableFormat.from_dict(d), kind, int(d["frac_bits"]), tuple(int(s) for s in d["grad_shift"]))

    def describe(self) -> list[str]:
        lines = [ln for ln in self.base.describe() if not ln.startswith("A row")]
        lines.append(f"cell fraction: {self.frac_bits} bits (2^-{self.frac_bits} of a cell edge)")
        for i, s in enumerate(self.grad_shift):
            lines.append(f"gradient row {i + 1}: signed {self.r_A}-bit, {s} fraction bits of joint-LSB per cell edge")
        return lines


@dataclass(frozen=True, eq=False)
class VertexFloat:
    """Unquantised vertex values: theta (V,3) rad, G (V,3,3) rad/m (G[v, i, a] = d theta_i / d x_a)."""

    workspace: Workspace
    kind: str
    shape: tuple
    theta: np.ndarray
    G: np.ndarray
    D: np.ndarray | None = None   # curvature: (V,3,3) rad, D[v,i,a] = (G_ia(v) - G_ia(v + e_a)) h_a

    def __post_init__(self):
        if self.kind == "curvature" and self.D is None:
            object.__setattr__(self, "D", edge_differences(self.G, self.shape, self.cell))
        _freeze(self.theta, self.G, *(() if self.D is None else (self.D,)))

    @property
    def cell(self) -> np.ndarray:
        return self.workspace.edge / np.array(self.shape, dtype=np.float64)


def edge_differences(G: np.ndarray, shape, h) -> np.ndarray:
    """D[v, i, a] = (G[v, i, a] - G[v + e_a, i, a]) h_a (rad): along each cell edge, 0 on the upper face along a."""
    n0, n1, n2 = parse_shape(shape)
    g = np.asarray(G, dtype=np.float64).reshape(n0 + 1, n1 + 1, n2 + 1, 3, 3)
    D = np.zeros_like(g)
    D[:-1, :, :, :, 0] = (g[:-1, :, :, :, 0] - g[1:, :, :, :, 0]) * h[0]
    D[:, :-1, :, :, 1] = (g[:, :-1, :, :, 1] - g[:, 1:, :, :, 1]) * h[1]
    D[:, :, :-1, :, 2] = (g[:, :, :-1, :, 2] - g[:, :, 1:, :, 2]) * h[2]
    return np.ascontiguousarray(D.reshape(-1, 3, 3))


_CURV_CACHE: dict = {}


def _curvature_bounds(ws: Workspace, shape) -> np.ndarray:
    """(3,) max |D| (rad) per joint over the grid's edges, from the exact IK and Jacobian at the vertices."""
    import json
    key = (json.dumps(ws.to_dict(), sort_keys=True), tuple(shape))
    if key not in _CURV_CACHE:
        p = vertex_points(ws, shape)
        G = ws.inverse_jacobian(ws.ik(p))
        D = edge_differences(G, shape, ws.edge / np.array(shape, dtype=np.float64))
        _CURV_CACHE[key] = np.abs(D).max(axis=(0, 2))
    return _CURV_CACHE[key]


def vertex_points(ws: Workspace, shape) -> np.ndarray:
    """The vertices o + (i, j, k) E / n of the grid, (V, 3) m, upper faces exactly on the cube."""
    shape = parse_shape(shape)
    axes = [ws.origin[a] + np.arange(shape[a] + 1) * ws.edge / shape[a] for a in range(3)]
    for a in range(3):
        axes[a][-1] = ws.upper[a]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([v.ravel() for v in g], axis=1)


def build_vertex_float(ws: Workspace, kind: str, n, theta=None, G=None) -> VertexFloat:
    """Theta = IK and G = d theta / d x (analytic inverse Jacobian) at every vertex.

    ``theta``/``G`` given (V,3)/(V,3,3) instead: values from another source (a learned map
    resampled at the vertices, :func:`fixedpoint_som.table.kinds.resample_llm`).
    """
    shape = parse_shape(n)
    if theta is None:
        p = vertex_points(ws, shape)
        theta = ws.ik(p)
        G = ws.inverse_jacobian(theta) if kind in CORRECTED else np.zeros((len(p), 3, 3))
    return VertexFloat(ws, kind, shape, np.ascontiguousarray(theta, dtype=np.float64),
                       np.ascontiguousarray(G, dtype=np.float64))


@dataclass(frozen=True, eq=False)
class VertexTable:
    """Integer vertex table: joint codes ``theta`` (V,3) and, for blend, gradient codes ``A`` (V,3,3).

    ``w`` is an empty (0, 3) array (a vertex table stores no prototypes: the vertex of a
    code is computed); ``shape`` are the cells per axis.  Immutable like FixedTable.
    """

    workspace: Workspace
    shape: tuple
    fmt: VertexFormat
    theta: np.ndarray
    A: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        V = vertices(self.shape)
        if self.theta.shape != (V, 3):
            raise ValueError(f"a {self.kind} table on {self.shape} cells needs theta of shape ({V}, 3)")
        nA = V if self.kind in CORRECTED else 0
        if self.A.shape != (nA, 3, 3):
            raise ValueError(f"a {self.kind} table on {self.shape} cells needs gradients of shape ({nA}, 3, 3)")
        object.__setattr__(self, "w", np.zeros((0, 3), dtype=self.fmt.w_dtype))
        _freeze(self.theta, self.A, self.w)
        m = dict(self.meta)
        m["kind"] = self.kind
        object.__setattr__(self, "meta", m)

    @property
    def kind(self) -> str:
        return self.fmt.kind

    @property
    def V(self) -> int:
        return int(self.theta.shape[0])

    N = V   # entries of the table (the CLI's N column)

    @property
    def storage_bits(self) -> int:
        """(5.1)'s counterpart: :func:`vertex_storage_bits`."""
        return vertex_storage_bits(self.kind, self.shape, self.fmt.r_theta, self.fmt.r_A)

    @property
    def cell_codes(self) -> float:
        return ((1 << self.fmt.r_w) - 1) / max(self.shape)

    @functools.cached_property
    def kernel_view(self):
        """The arrays the integer kernels take: (shape, theta int64 (V,3), G int64 (V,3,3) or (1,3,3), ...)."""
        from ._kernels import VertexView
        f = self.fmt
        G = self.A.astype(np.int64) if self.kind in CORRECTED else np.zeros((1, 3, 3), np.int64)
        gs = np.array(f.grad_shift or (0, 0, 0), dtype=np.int64)
        v = VertexView(np.array(self.shape, dtype=np.int64), np.int64((1 << f.r_w) - 1), np.int64(f.frac_bits),
                       np.ascontiguousarray(self.theta, dtype=np.int64), np.ascontiguousarray(G),
                       gs, np.int64(VERTEX_KINDS.index(self.kind)),
                       np.array([j.code_max for j in f.joints], dtype=np.int64),
                       np.array([p.offset for p in f.positions], dtype=np.float64), float(f.positions[0].scale),
                       np.array([j.offset for j in f.joints], dtype=np.float64),
                       np.array([j.scale for j in f.joints], dtype=np.float64))
        _freeze(*(a for a in v if isinstance(a, np.ndarray)))
        return v

    def dequantised(self) -> VertexFloat:
        f = self.fmt
        th = np.stack([f.joints[i].dequantise(self.theta[:, i]) for i in range(3)], axis=1)
        if self.kind == "blend":
            h = self.workspace.edge / np.array(self.shape, dtype=np.float64)
            G = np.stack([self.A[:, i, :].astype(np.float64) * 2.0 ** -f.grad_shift[i] * f.joints[i].scale / h
                          for i in range(3)], axis=1)
        elif self.kind == "curvature":   # the stored edge differences, rad (no gradients)
            D = np.stack([self.A[:, i, :].astype(np.float64) * 2.0 ** -f.grad_shift[i] * f.joints[i].scale
                          for i in range(3)], axis=1)
            return VertexFloat(self.workspace, self.kind, self.shape, th, np.zeros((self.V, 3, 3)), D)
        else:
            G = np.zeros((self.V, 3, 3))
        return VertexFloat(self.workspace, self.kind, self.shape, th, G)


def quantise_vertex(vf: VertexFloat, r_w: int, r_theta: int, r_A: int, meta: dict | None = None,
                    fmt: VertexFormat | None = None) -> VertexTable:
    """Store vertex values at (r_w, r_theta, r_A): round to nearest (ties up), saturate.

    Refuses r_w with fewer codes than cells per axis (two vertices would share a code).
    """
    fmt = fmt or VertexFormat.for_workspace(vf.workspace, vf.kind, vf.shape, r_w, r_theta, r_A)
    if (1 << fmt.r_w) <= max(vf.shape):
        raise ValueError(f"r_w={fmt.r_w} gives {1 << fmt.r_w} position codes per axis, not more than "
                         f"the {max(vf.shape)} cells per axis: vertices would share codes")
    th = np.stack([quantise(vf.theta[:, i], fmt.joints[i]) for i in range(3)], axis=1).astype(fmt.theta_dtype)
    if vf.kind == "blend":
        h = vf.workspace.edge / np.array(vf.shape, dtype=np.float64)
        G = np.empty(vf.G.shape, dtype=fmt.A_dtype)
        for i in range(3):
            for a in range(3):
                G[:, i, a] = quantise(vf.G[:, i, a],
                                      FixedFormat(fmt.r_A, True, 2.0 ** -fmt.grad_shift[i] * fmt.joints[i].scale
                                                  / h[a]))
    elif vf.kind == "curvature":
        G = np.empty(vf.D.shape, dtype=fmt.A_dtype)
        for i in range(3):
            G[:, i, :] = quantise(vf.D[:, i, :], FixedFormat(fmt.r_A, True, 2.0 ** -fmt.grad_shift[i]
                                                            * fmt.joints[i].scale))
    else:
        G = np.zeros((0, 3, 3), dtype=fmt.A_dtype)
    m = {"source": "converged"}
    m.update(meta or {})
    return VertexTable(vf.workspace, tuple(vf.shape), fmt, np.ascontiguousarray(th), np.ascontiguousarray(G), m)


def build_vertex_table(ws: Workspace, kind: str, n, r_w: int, r_theta: int, r_A: int) -> VertexTable:
    """A vertex table of ``kind`` on n cells per axis from the exact IK, stored at the given resolutions."""
    return quantise_vertex(build_vertex_float(ws, kind, n), r_w, r_theta, r_A)
