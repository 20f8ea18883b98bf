"""Criteria that choose a redundant arm's posture within its self-motion, and their registry.

A criterion is a cost c(q) over postures q (N, k) of a :class:`fixedpoint_som.redundancy.KChain`
with its gradient in joint space: ``evaluate(chain, q) -> (c (N,), dc/dq (N, k))``.  The
self-motion resolution (:func:`fixedpoint_som.redundancy.resolve`) minimises it at each target.

Registry (:data:`CRITERIA`, :func:`criterion`; as MiniSom's ``distance_functions``: a name, or any
callable, and an unknown name's error lists the choices):

``posture``    the paper's "expected angle":  c = 1/2 sum_i w_i (q_i - q*_i)^2  (rad^2), per-joint
               weights w (0: the joint is free), expected values q*.
``limits``     joint-limit margin (Liegeois 1977):  c = 1/(2k) sum_i ((q_i - m_i) / (u_i - l_i))^2,
               m_i the middle of joint i's range [l_i, u_i]  (1).
``margin``     the smallest joint-limit margin, smoothed:  c = (1/beta) log sum_i exp(-beta m_i)  (rad),
               m_i the distance of joint i to its nearer limit, beta = 50 /rad by default (c is within
               log(k)/beta of -min_i m_i): maximises the worst joint's margin, where ``limits`` balances all.
``energy``     gravitational potential energy:  c = sum_b m_b g (e_up . c_b(q))  (J), point masses m_b
               at c_b fixed in body b (:class:`Masses`: stated, or a URDF's ``<inertial>``); g = 9.81 m/s^2.
``clearance``  clearance from obstacles (:class:`Sphere`, :class:`Box`, :class:`Capsule` in the base
               frame) of the links as capsules (segment s of ``KChain.segments``, radius r_s):
               c = sum_{links, obstacles} (max(0, d0 - d) / d0)^2  (1), d the signed distance between
               the link's capsule and the obstacle (m; negative when they overlap), d0 the influence
               distance (m).  :func:`min_clearance` reports min d itself.

Gradients are analytic: the posture and limit costs directly; the energy through each mass point's
Jacobian; the clearance through the Jacobian of the link's closest point, d d / d q = n^T J_c
(n the unit normal from the obstacle to the link at the closest pair; exact wherever that pair is
unique; where a link passes through a box the distance is a maximum of face distances and its gradient
one face's -- a subgradient).  A user callable may return (c, grad) or c alone (then the gradient is taken by central
differences, step 1e-6).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

G = 9.81
"""Standard gravity (m/s^2) of the energy criterion."""


# -- the criteria -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Posture:
    """Deviation from a preferred (expected) posture: c = 1/2 sum_i w_i (q_i - q*_i)^2 (module docstring)."""

    expected: tuple
    weights: tuple

    name = "posture"

    def evaluate(self, chain, q):
        d = (q - np.asarray(self.expected)) * np.asarray(self.weights)
        return 0.5 * np.sum(d * (q - np.asarray(self.expected)), axis=1), d


@dataclass(frozen=True)
class Limits:
    """Joint-limit margin, Liegeois' cost c = 1/(2k) sum_i ((q_i - m_i) / (u_i - l_i))^2 (module docstring)."""

    name = "limits"

    def evaluate(self, chain, q):
        lo, hi = chain.limits[:, 0], chain.limits[:, 1]
        r = (q - 0.5 * (lo + hi)) / (hi - lo)
        return np.sum(r * r, axis=1) / (2 * chain.k), r / ((hi - lo) * chain.k)


@dataclass(frozen=True)
class Margin:
    """The smallest joint-limit margin, made smooth: c = (1/beta) log sum_i exp(-beta m_i) (rad; about -min_i m_i,
    above it by at most log(k)/beta), m_i = (u_i - l_i)/2 - |q_i - (l_i + u_i)/2| the margin of joint i (rad or m)."""

    beta: float = 50.0

    name = "margin"

    def evaluate(self, chain, q):
        lo, hi = chain.limits[:, 0], chain.limits[:, 1]
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        m = half - np.abs(q - mid)
        b = float(self.beta)
        z = -b * m
        zmax = z.max(axis=1, keepdims=True)
        e = np.exp(z - zmax)
        val = (zmax[:, 0] + np.log(e.sum(axis=1))) / b
        w = e / e.sum(axis=1, keepdims=True)
        return val, w * np.sign(q - mid)


@dataclass(frozen=True)
class Masses:
    """Point masses of an arm: ``mass`` (B,) kg, each fixed in body ``body`` (B,) (0-based: the body after
    that joint) at ``point`` (B, 3) m in that body's frame, or at the fraction ``along`` (B,) of its link
    segment (a NaN row of ``point`` selects ``along``)."""

    mass: tuple
    body: tuple
    point: tuple
    along: tuple

    @classmethod
    def on_links(cls, masses, along: float = 0.5) -> "Masses":
        """One stated mass per link segment (kg, k values), at the fraction ``along`` of the segment (default its middle)."""
        m = tuple(float(v) for v in masses)
        return cls(m, tuple(range(len(m))), tuple((math.nan,) * 3 for _ in m), (float(along),) * len(m))

    @classmethod
    def from_urdf(cls, path, chain) -> "Masses":
        """The ``<inertial>`` mass and centre of mass of each link that a joint of ``chain`` moves (the joint's
        child link), from the URDF file ``path``; links without ``<inertial>`` are left out."""
        root = ET.parse(path).getroot()
        child = {j.get("name"): j.find("child").get("link") for j in root.iter("joint")}
        links = {ln.get("name"): ln for ln in root.iter("link")}
        m, b, pt = [], [], []
        for s, name in enumerate(chain.names):
            ln = links.get(child.get(name))
            inert = ln.find("inertial") if ln is not None else None
            if inert is None or inert.find("mass") is None:
                continue
            org = inert.find("origin")
            xyz = [float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()]
            m.append(float(inert.find("mass").get("value")))
            b.append(s)
            pt.append(tuple(xyz))
        if not m:
            raise ValueError(f"{path}: no link moved by the chain's joints has an <inertial> mass")
        return cls(tuple(m), tuple(b), tuple(pt), (0.5,) * len(m))

    def points(self, chain, o, p, T):
        """The mass points (N, B, 3) m in the base frame."""
        seg = chain.segments(o, p)
        out = []
        for i, (b, pt, a) in enumerate(zip(self.body, self.point, self.along)):
            if math.isnan(pt[0]):
                out.append(seg[:, b, 0] + a * (seg[:, b, 1] - seg[:, b, 0]))
            else:
                out.append((T[:, b] @ np.array([*pt, 1.0]))[:, :3])
        return np.stack(out, axis=1)


@dataclass(frozen=True)
class Energy:
    """Gravitational potential energy c = sum_b m_b g (up . c_b(q)) (J) of :class:`Masses`; ``up`` the unit
    vector against gravity in the base frame (default +z)."""

    masses: Masses
    up: tuple = (0.0, 0.0, 1.0)

    name = "energy"

    def evaluate(self, chain, q):
        p, o, z, T = chain.kinematics(q)
        pts = self.masses.points(chain, o, p, T)
        up = np.asarray(self.up) / np.linalg.norm(self.up)
        val = np.zeros(len(q))
        grad = np.zeros((len(q), chain.k))
        for i, (m, b) in enumerate(zip(self.masses.mass, self.masses.body)):
            val += m * G * (pts[:, i] @ up)
            grad += m * G * np.einsum("a,nak->nk", up, chain.point_jacobian(pts[:, i], b, o, z))
        return val, grad


# -- obstacles: the signed distance of a segment to each, with the closest pair ----------------------

def _closest_on_segment(a, b, c):
    """Parameter t in [0, 1] (N,) of the point of segment a->b nearest to c (all (N, 3))."""
    ab = b - a
    den = np.einsum("na,na->n", ab, ab)
    t = np.einsum("na,na->n", c - a, ab) / np.where(den > 0, den, 1.0)
    return np.clip(np.where(den > 0, t, 0.0), 0.0, 1.0)


def _gap_and_normal(s, p, radius):
    """(|s - p| - radius (N,), s, the unit normal from p towards s (N, 3)): segment point s, obstacle point p."""
    v = s - p
    r = np.linalg.norm(v, axis=1)
    return r - radius, s, v / np.where(r > 0, r, 1.0)[:, None]


@dataclass(frozen=True)
class Sphere:
    """A sphere obstacle: ``centre`` (3,) m, ``radius`` m."""

    centre: tuple
    radius: float

    def distance(self, a, b):
        """(signed distance (N,) m, closest point on the segment (N, 3), unit normal from the obstacle (N, 3))."""
        c = np.broadcast_to(np.asarray(self.centre, dtype=np.float64), a.shape)
        t = _closest_on_segment(a, b, c)
        return _gap_and_normal(a + t[:, None] * (b - a), c, self.radius)


@dataclass(frozen=True)
class Capsule:
    """A capsule obstacle: the segment ``a`` -> ``b`` (m) swept by a ball of ``radius`` m."""

    a: tuple
    b: tuple
    radius: float

    def distance(self, a, b):
        p0 = np.broadcast_to(np.asarray(self.a, dtype=np.float64), a.shape)
        p1 = np.broadcast_to(np.asarray(self.b, dtype=np.float64), a.shape)
        # closest points of two segments: alternate projections converge for segments; finish by the
        # exact clamped formula (Ericson, Real-Time Collision Detection 5.1.9)
        d1, d2, r = b - a, p1 - p0, a - p0
        A = np.einsum("na,na->n", d1, d1)
        E = np.einsum("na,na->n", d2, d2)
        F = np.einsum("na,na->n", d2, r)
        C = np.einsum("na,na->n", d1, r)
        B = np.einsum("na,na->n", d1, d2)
        den = A * E - B * B
        s = np.where(den > 1e-18, np.clip((B * F - C * E) / np.where(den > 1e-18, den, 1.0), 0, 1), 0.0)
        s = np.where(E > 0, s, np.clip(-C / np.where(A > 0, A, 1.0), 0, 1))     # a point obstacle segment
        s = np.where(A > 0, s, 0.0)
        t = np.where(E > 0, (B * s + F) / np.where(E > 0, E, 1.0), 0.0)
        t_c = np.clip(t, 0, 1)
        s = np.where(t != t_c, np.where(A > 0, np.clip((t_c * B - C) / np.where(A > 0, A, 1.0), 0, 1), 0.0), s)
        return _gap_and_normal(a + s[:, None] * d1, p0 + t_c[:, None] * d2, self.radius)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle (base frame): ``centre`` (3,) m, ``half`` extents (3,) m."""

    centre: tuple
    half: tuple

    def point_distance(self, s):
        """(signed distance (N,), unit normal (N, 3)) of points s (N, 3) to the box (negative inside)."""
        c, h = np.asarray(self.centre), np.asarray(self.half)
        d = s - c
        out = np.abs(d) - h                        # per axis: > 0 outside that slab
        outside = np.maximum(out, 0.0)
        r = np.linalg.norm(outside, axis=1)
        n_out = np.sign(d) * outside / np.where(r > 0, r, 1.0)[:, None]
        ax = np.argmax(out, axis=1)               # inside: the nearest face
        n_in = np.zeros_like(s)
        n_in[np.arange(len(s)), ax] = np.sign(d[np.arange(len(s)), ax])
        inside = r == 0
        return np.where(inside, out.max(axis=1), r), np.where(inside[:, None], n_in, n_out)

    def distance(self, a, b, iterations: int = 60):
        """Segment to box: the distance along the segment is convex in its parameter; golden-section search."""
        lo = np.zeros(len(a))
        hi = np.ones(len(a))
        g = (math.sqrt(5) - 1) / 2
        f = lambda t: self.point_distance(a + t[:, None] * (b - a))[0]  # noqa: E731
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1, f2 = f(x1), f(x2)
        for _ in range(iterations):
            left = f1 <= f2
            hi = np.where(left, x2, hi)
            lo = np.where(left, lo, x1)
            x2n = np.where(left, x1, lo + g * (hi - lo))
            x1n = np.where(left, hi - g * (hi - lo), x2)
            x1, x2 = x1n, x2n
            f1, f2 = f(x1), f(x2)
        t = 0.5 * (lo + hi)
        for end in (0.0, 1.0):                    # the ends, where the minimum may sit on a plateau's edge
            te = np.full(len(a), end)
            t = np.where(f(te) <= f(t), te, t)
        s = a + t[:, None] * (b - a)
        d, n = self.point_distance(s)
        return d, s, n


OBSTACLE_KINDS = {"sphere": Sphere, "box": Box, "capsule": Capsule}


def obstacles_from_dicts(items) -> tuple:
    """Obstacles from plain dicts: {"kind": "box", "centre": [..], "half": [..]}, {"kind": "sphere", "centre", "radius"},
    {"kind": "capsule", "a", "b", "radius"} (m).  An unknown kind's error lists the kinds."""
    out = []
    for i, d in enumerate(items):
        kind = d.get("kind")
        if kind not in OBSTACLE_KINDS:
            raise ValueError(f"obstacle {i + 1}: unknown kind {kind!r}; choose {', '.join(OBSTACLE_KINDS)}")
        args = {k: (tuple(float(u) for u in v) if isinstance(v, (list, tuple)) else float(v))
                for k, v in d.items() if k != "kind"}
        out.append(OBSTACLE_KINDS[kind](**args))
    return tuple(out)


def link_distances(chain, q, obstacles, radii):
    """Per link and obstacle: (d (N, k, O) m between the link capsule and the obstacle, closest link points
    (N, k, O, 3), normals (N, k, O, 3)), plus the kinematics (o, z) for the Jacobians."""
    p, o, z, _ = chain.kinematics(q)
    seg = chain.segments(o, p)
    r = np.broadcast_to(np.asarray(radii, dtype=np.float64), (chain.k,))
    N, O = len(q), len(obstacles)
    d = np.empty((N, chain.k, O))
    s = np.empty((N, chain.k, O, 3))
    n = np.empty((N, chain.k, O, 3))
    for li in range(chain.k):
        for oi, ob in enumerate(obstacles):
            dd, ss, nn = ob.distance(seg[:, li, 0], seg[:, li, 1])
            d[:, li, oi], s[:, li, oi], n[:, li, oi] = dd - r[li], ss, nn
    return d, s, n, o, z


def min_clearance(chain, q, obstacles, radii) -> np.ndarray:
    """The smallest signed distance (N,) m between any link capsule and any obstacle (< 0: they overlap)."""
    return link_distances(chain, q, obstacles, radii)[0].reshape(len(np.atleast_2d(q)), -1).min(axis=1)


@dataclass(frozen=True)
class Clearance:
    """Clearance from obstacles, c = sum (max(0, d0 - d) / d0)^2 over links and obstacles (module docstring);
    ``radii`` the link capsules' radii (m, one or k), ``influence`` d0 (m)."""

    obstacles: tuple
    radii: object = 0.02
    influence: float = 0.05

    name = "clearance"

    def evaluate(self, chain, q):
        d, s, n, o, z = link_distances(chain, q, self.obstacles, self.radii)
        N = len(q)
        val = np.zeros(N)
        grad = np.zeros((N, chain.k))
        d0 = float(self.influence)
        for li in range(chain.k):
            for oi in range(len(self.obstacles)):
                pen = np.maximum(0.0, d0 - d[:, li, oi]) / d0
                if not pen.any():
                    continue
                val += pen * pen
                Jc = chain.point_jacobian(s[:, li, oi], li, o, z)            # (N, 3, k)
                dd = np.einsum("na,nak->nk", n[:, li, oi], Jc)
                grad += (-2.0 * pen / d0)[:, None] * dd
        return val, grad


# -- combinations and user callables ---------------------------------------------------------------

@dataclass(frozen=True)
class Weighted:
    """A weighted sum of criteria: c = sum_i w_i c_i."""

    terms: tuple          # ((weight, criterion), ...)
    name: str = "sum"

    def evaluate(self, chain, q):
        val = np.zeros(len(q))
        grad = np.zeros((len(q), chain.k))
        for w, c in self.terms:
            v, g = c.evaluate(chain, q)
            val += w * v
            grad += w * g
        return val, grad


@dataclass(frozen=True)
class UserCriterion:
    """A user function f(q (N, k)) -> c (N,) or (c, dc/dq (N, k)); without a gradient, central differences."""

    func: object
    step: float = 1e-6
    name: str = field(default="user")

    def evaluate(self, chain, q):
        out = self.func(q)
        if isinstance(out, tuple):
            v, g = out
            return np.asarray(v, dtype=np.float64), np.asarray(g, dtype=np.float64)
        v = np.asarray(out, dtype=np.float64)
        g = np.empty((len(q), chain.k))
        for j in range(chain.k):
            e = np.zeros(chain.k)
            e[j] = self.step
            g[:, j] = (np.asarray(self.func(q + e)) - np.asarray(self.func(q - e))) / (2 * self.step)
        return v, g


def _posture(chain, expected=None, weights=None):
    if expected is None:
        raise ValueError("posture needs the expected joint values (rad; NaN or a weight 0 for a free joint)")
    e = np.asarray(expected, dtype=np.float64)
    w = np.ones(chain.k) if weights is None else np.asarray(weights, dtype=np.float64)
    if e.shape != (chain.k,) or w.shape != (chain.k,):
        raise ValueError(f"posture: expected values and weights need {chain.k} entries, one per joint")
    w = np.where(np.isnan(e), 0.0, w)
    if np.any(w < 0) or not np.any(w > 0):
        raise ValueError("posture: the weights must be >= 0 and one of them > 0")
    return Posture(tuple(np.nan_to_num(e)), tuple(w))


def _energy(chain, masses=None, up=(0.0, 0.0, 1.0)):
    if masses is None:
        raise ValueError("energy needs the link masses (Masses.on_links([...]) or Masses.from_urdf(path, chain))")
    return Energy(masses if isinstance(masses, Masses) else Masses.on_links(masses), tuple(up))


def _clearance(chain, obstacles=(), radii=0.02, influence=0.05):
    obs = tuple(obstacles)
    if obs and isinstance(obs[0], dict):
        obs = obstacles_from_dicts(obs)
    if not obs:
        raise ValueError("clearance needs at least one obstacle (Sphere, Box or Capsule)")
    return Clearance(obs, radii, float(influence))


CRITERIA = {"posture": _posture, "limits": lambda chain: Limits(), "margin": lambda chain, beta=50.0: Margin(float(beta)),
            "energy": _energy, "clearance": _clearance}
"""name -> factory(chain, **arguments) of a criterion (module docstring)."""


def criterion(spec, chain, **arguments):
    """The criterion named ``spec`` (a key of :data:`CRITERIA`) built for ``chain`` with ``arguments``, a criterion
    object (with ``evaluate``) as it is, or a user callable f(q) (:class:`UserCriterion`).  An unknown name
    raises ValueError listing the choices."""
    if hasattr(spec, "evaluate"):
        return spec
    if callable(spec):
        return UserCriterion(spec)
    if spec not in CRITERIA:
        raise ValueError(f"unknown criterion {spec!r}; choose {', '.join(CRITERIA)} or pass a callable f(q)")
    return CRITERIA[spec](chain, **arguments)
