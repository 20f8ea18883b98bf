"""Input densities p(x) over the workspace cube for learning (section 3).

Every density samples points inside the closed cube [origin, origin + E]^3
from a ``numpy.random.Generator`` (explicit seed), and can evaluate its
(unnormalised where stated) density for the magnification measurement.

``uniform``  p(x) = 1 / E^3 on the cube.
``hotspot``  p(x) = (1 - m) / E^3 + m * g(x): a Gaussian pick-up location g
             with centre ``c`` (m) and standard deviation ``s`` (m, isotropic)
             truncated to the cube (rejection: points outside are redrawn),
             mixed with weight m with the uniform density.
``samples``  rows x,y,z (m) read from a CSV file; each step draws a row
             uniformly with replacement.  Every row must lie inside the cube.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fixedpoint_som.robot import Workspace


class Density:
    """Base class: ``sample(rng, m) -> (m, 3)`` points in the cube (m)."""

    name = "density"

    def sample(self, rng: np.random.Generator, m: int) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def pdf(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def to_dict(self) -> dict:  # pragma: no cover
        raise NotImplementedError


@dataclass(frozen=True)
class Uniform(Density):
    origin: tuple
    edge: float
    name = "uniform"

    def sample(self, rng, m):
        return np.asarray(self.origin) + self.edge * rng.random((int(m), 3))

    def pdf(self, x):
        return np.full(len(x), 1.0 / self.edge ** 3)

    def to_dict(self):
        return {"density": "uniform"}


@dataclass(frozen=True)
class HotSpot(Density):
    """Gaussian hot spot (truncated to the cube) mixed with uniform; see the module docstring."""

    origin: tuple
    edge: float
    centre: tuple
    sigma: float
    weight: float
    name = "hotspot"

    def __post_init__(self):
        c = np.asarray(self.centre, dtype=np.float64)
        o = np.asarray(self.origin)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"hot-spot centre must be three finite numbers, got {self.centre!r}")
        if not np.all((c >= o) & (c <= o + self.edge)):
            raise ValueError("the hot-spot centre must lie inside the workspace cube")
        if not (math.isfinite(self.sigma) and self.sigma > 0):
            raise ValueError(f"hot-spot sigma must be a positive length in metres, got {self.sigma!r}")
        if not (0.0 <= self.weight <= 1.0):
            raise ValueError(f"hot-spot weight must be in [0, 1], got {self.weight!r}")

    def sample(self, rng, m):
        m = int(m)
        o = np.asarray(self.origin)
        out = o + self.edge * rng.random((m, 3))
        hot = rng.random(m) < self.weight
        k = int(hot.sum())
        pts = np.empty((0, 3))
        while len(pts) < k:
            g = rng.normal(np.asarray(self.centre), self.sigma, (max(2 * (k - len(pts)), 16), 3))
            g = g[np.all((g >= o) & (g <= o + self.edge), axis=1)]
            pts = np.concatenate([pts, g])
        out[hot] = pts[:k]
        return out

    def pdf(self, x):
        """Density (1/m^3) with the truncated Gaussian renormalised over the cube."""
        x = np.asarray(x, dtype=np.float64)
        o = np.asarray(self.origin)
        c = np.asarray(self.centre)
        mass = 1.0
        for a in range(3):
            lo = (o[a] - c[a]) / (self.sigma * math.sqrt(2))
            hi = (o[a] + self.edge - c[a]) / (self.sigma * math.sqrt(2))
            mass *= 0.5 * (math.erf(hi) - math.erf(lo))
        g = np.exp(-np.sum((x - c) ** 2, axis=-1) / (2 * self.sigma ** 2)) / ((2 * math.pi) ** 1.5 * self.sigma ** 3)
        return (1 - self.weight) / self.edge ** 3 + self.weight * g / mass

    def to_dict(self):
        return {"density": "hotspot", "centre": [float(v) for v in self.centre], "sigma": self.sigma,
                "weight": self.weight}


@dataclass(frozen=True)
class Samples(Density):
    """Rows of a CSV file (m), drawn uniformly with replacement."""

    points: np.ndarray
    source: str = ""
    name = "samples"

    def sample(self, rng, m):
        return self.points[rng.integers(0, len(self.points), int(m))]

    def pdf(self, x):
        raise ValueError("a sample file has no analytic density")

    def to_dict(self):
        return {"density": "samples", "file": self.source, "rows": int(len(self.points))}


def read_samples(path, ws: Workspace) -> Samples:
    """Read x,y,z rows (m) with :func:`fixedpoint_som.fileio.read_points`; every row inside the cube."""
    from fixedpoint_som.fileio import NoPoints, PointsError, read_points
    try:
        pts = read_points(path)
    except NoPoints:
        raise ValueError(f"{path}: no sample points") from None
    except PointsError as exc:
        raise ValueError(str(exc) if exc.line is None else f"{path}: {exc}") from None
    inside = ws.contains(pts)
    if not inside.all():
        bad = int(np.argmin(inside))
        raise ValueError(f"{path}: {int((~inside).sum())} sample(s) outside the workspace cube, first: "
                         f"({', '.join(f'{v:g}' for v in pts[bad])})")
    return Samples(np.ascontiguousarray(pts), str(path))


def make_density(ws: Workspace, kind: str = "uniform", centre=None, sigma: float = 0.03,
                 weight: float = 0.5, path=None) -> Density:
    """Construct a density by name (uniform, hotspot, samples) on the workspace ``ws``."""
    o = tuple(float(v) for v in ws.origin)
    if kind == "uniform":
        return Uniform(o, ws.edge)
    if kind == "hotspot":
        c = tuple(ws.centre) if centre is None else tuple(float(v) for v in centre)
        return HotSpot(o, ws.edge, c, float(sigma), float(weight))
    if kind == "samples":
        if path is None:
            raise ValueError("density 'samples' needs a CSV file of points")
        return read_samples(path, ws)
    raise ValueError(f"unknown density {kind!r}; choose uniform, hotspot or samples")
