"""Lattice geometry, neighbourhood functions and learning-rate schedules (section 2).

Lattice
-------
An n1 x n2 x n3 lattice of neurons y = (i, j, k), 0 <= i < n1 etc.; 1-D chains
are (n, 1, 1) and 2-D sheets (n1, n2, 1).  Neuron (i, j, k) has the flat index
(i n2 + j) n3 + k, the same order as :mod:`fixedpoint_som.table`.

Neighbourhoods h(t, c, k) of (2.2)
----------------------------------
``gaussian`` (Ritter and Schulten)
    h = exp(-|y_c - y_k|^2 / (2 sigma(t)^2)) with the Euclidean lattice
    distance |y_c - y_k|, truncated to 0 where |y_c - y_k| > cutoff * sigma(t)
    (default cutoff 3, i.e. h < exp(-4.5) = 1.1 % is dropped).  Only the box
    window of half-width floor(cutoff * sigma) around y_c is visited, so a step
    costs O(window), not O(N).
``step`` (Kohonen)
    h = 1 if max_a |y_c,a - y_k,a| <= R(t) (the Chebyshev / L-infinity lattice
    metric: at R = 1 the winner and its 26 face-, edge- and corner-neighbours
    on a 3-D lattice), else 0; R(t) = sigma(t) of the width schedule, and the
    window is the box of half-width floor(R).

Schedules
---------
``harmonic``     v(t) = v0 / (1 + t / tau).  For the learning rate this
                 satisfies (2.3): v -> 0, sum v = inf (harmonic series),
                 sum v^2 < inf.  (MiniSom's ``asymptotic_decay`` with
                 tau = T / 2.)
``exponential``  v(t) = v_i (v_f / v_i)^(t / T) for t < T, v_f afterwards
                 (Ritter, Martinetz and Schulten).  It ends at v_f > 0, so
                 it satisfies (2.3) only if continued by a harmonic tail;
                 that is the user's choice and is said so in the README.
``constant``     v(t) = v0.

t counts steps from 0; the value used at step t (the (t+1)-th iteration
of (2.2)) is v(t).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SCHEDULE_KINDS = {"harmonic": 0, "exponential": 1, "constant": 2}
NEIGHBOURHOODS = {"gaussian": 0, "step": 1}


@dataclass(frozen=True)
class Lattice:
    """An n1 x n2 x n3 lattice (each n_a >= 1, at least 2 neurons)."""

    shape: tuple

    def __post_init__(self):
        s = tuple(int(v) for v in (self.shape if not isinstance(self.shape, (int, np.integer))
                                   else (self.shape,) * 3))
        if len(s) == 1:
            s = (s[0], 1, 1)
        elif len(s) == 2:
            s = (s[0], s[1], 1)
        if len(s) != 3 or any(v < 1 for v in s) or math.prod(s) < 2:
            raise ValueError(f"lattice must be n1 x n2 x n3 with every n >= 1 and at least 2 neurons, "
                             f"got {self.shape!r}")
        if math.prod(s) > 2 ** 31:
            raise ValueError(f"lattice {s} has more than 2^31 neurons")
        object.__setattr__(self, "shape", s)

    @property
    def N(self) -> int:
        return math.prod(self.shape)

    @property
    def dim(self) -> int:
        """Number of axes with more than one neuron."""
        return sum(1 for v in self.shape if v > 1)

    def coords(self) -> np.ndarray:
        """Lattice coordinates y_k (N, 3) int64 in flat-index order."""
        g = np.meshgrid(*[np.arange(n) for n in self.shape], indexing="ij")
        return np.stack([v.ravel() for v in g], axis=1).astype(np.int64)

    def index(self, i, j, k) -> int:
        return (int(i) * self.shape[1] + int(j)) * self.shape[2] + int(k)

    def neighbours(self, rule: int = 26) -> list:
        """Adjacency lists for the 6/18/26-neighbour rule (see :func:`neighbour_offsets`)."""
        offs = neighbour_offsets(rule)
        y = self.coords()
        shape = np.array(self.shape)
        out = []
        for yc in y:
            nb = yc + offs
            ok = np.all((nb >= 0) & (nb < shape), axis=1)
            out.append(sorted(self.index(*v) for v in nb[ok]))
        return out


def neighbour_offsets(rule: int) -> np.ndarray:
    """Lattice offsets counted as neighbours on a 3-D lattice.

    6: face neighbours (L1 distance 1); 18: face and edge neighbours (L-inf 1
    and L1 <= 2); 26: face, edge and corner neighbours (L-inf distance 1).
    """
    if rule not in (6, 18, 26):
        raise ValueError(f"neighbour rule must be 6, 18 or 26, got {rule!r}")
    offs = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)]
    lim = {6: 1, 18: 2, 26: 3}[rule]
    return np.array([o for o in offs if sum(abs(v) for v in o) <= lim], dtype=np.int64)


@dataclass(frozen=True)
class Schedule:
    """A scalar schedule v(t); see the module docstring."""

    kind: str = "exponential"
    start: float = 1.0        # v0 or v_i
    end: float = 0.01         # v_f (exponential)
    tau: float = 1000.0       # harmonic time constant (steps)
    steps: int = 1            # T of the exponential schedule

    def __post_init__(self):
        if self.kind not in SCHEDULE_KINDS:
            raise ValueError(f"unknown schedule {self.kind!r}; choose {', '.join(SCHEDULE_KINDS)}")
        for name in ("start", "end", "tau"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"schedule {name} must be a positive number, got {v!r}")
        if int(self.steps) < 1:
            raise ValueError(f"schedule steps must be >= 1, got {self.steps!r}")

    def value(self, t) -> np.ndarray:
        """v(t) in float64 (same formula as the kernels' ``sched_value``)."""
        from fixedpoint_som.learning._kernels import sched_value
        p = self.params()
        return np.array([sched_value(p, float(tt)) for tt in np.atleast_1d(t)])

    def params(self) -> np.ndarray:
        """[kind, start, end, tau, steps] as float64, the kernels' encoding."""
        return np.array([SCHEDULE_KINDS[self.kind], self.start, self.end, self.tau, self.steps],
                        dtype=np.float64)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "start": self.start, "end": self.end, "tau": self.tau,
                "steps": int(self.steps)}

    def satisfies_2_3(self) -> bool:
        """True for the harmonic schedule (the only one of the three that meets (2.3))."""
        return self.kind == "harmonic"


@dataclass(frozen=True)
class Neighbourhood:
    """Neighbourhood function with its width schedule sigma(t) (or radius R(t) for ``step``)."""

    kind: str = "gaussian"
    width: Schedule = field(default_factory=lambda: Schedule("exponential", 3.0, 0.5, steps=1))
    cutoff: float = 3.0

    def __post_init__(self):
        if self.kind not in NEIGHBOURHOODS:
            raise ValueError(f"unknown neighbourhood {self.kind!r}; choose gaussian or step")
        c = float(self.cutoff)
        if not (math.isfinite(c) and c > 0):
            raise ValueError(f"cutoff must be positive, got {self.cutoff!r}")

    def params(self) -> np.ndarray:
        """[kind, cutoff] float64 for the kernels."""
        return np.array([NEIGHBOURHOODS[self.kind], float(self.cutoff)], dtype=np.float64)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "cutoff": self.cutoff, "width": self.width.to_dict()}

    def weights(self, lattice: Lattice, c: int, t: float) -> np.ndarray:
        """h(t, c, k) for every k (N,) -- the slow reference of the kernels' window."""
        y = lattice.coords()
        d = y - y[c]
        sig = float(self.width.value(t)[0])
        if self.kind == "step":
            return (np.max(np.abs(d), axis=1) <= math.floor(sig)).astype(np.float64)
        d2 = np.sum(d * d, axis=1)
        h = np.exp(-d2 / (2.0 * sig * sig))
        h[d2 > (self.cutoff * sig) ** 2] = 0.0
        return h


SCHEDULE_SYNTAX = ("exp:START:END[:STEPS] (exponential, STEPS default the run length), "
                   "harm:START:TAU (START/(1+t/TAU), satisfies 2.3) or const:VALUE")


class ScheduleSyntaxError(ValueError):
    """A schedule text that is none of the forms of :data:`SCHEDULE_SYNTAX`; ``text`` is what was given."""

    def __init__(self, text):
        super().__init__(f"expected {SCHEDULE_SYNTAX}; got {text!r}")
        self.text = text


def parse_schedule(text: str, default_steps: int) -> Schedule:
    """A :class:`Schedule` from 'exp:a:b[:T]', 'harm:a:tau' or 'const:v' (T defaults to ``default_steps``).

    Raises :class:`ScheduleSyntaxError` for another form, ValueError (from
    :class:`Schedule`) for values a schedule cannot take.
    """
    parts = str(text).split(":")
    try:
        nums = [float(p) for p in parts[1:]]
    except ValueError:
        raise ScheduleSyntaxError(text) from None
    kind = parts[0].strip().lower()
    if kind in ("exp", "exponential") and len(nums) in (2, 3):
        T = int(nums[2]) if len(nums) == 3 else default_steps
        return Schedule("exponential", nums[0], nums[1], steps=max(1, T))
    if kind in ("harm", "harmonic") and len(nums) == 2:
        return Schedule("harmonic", nums[0], tau=nums[1])
    if kind in ("const", "constant") and len(nums) == 1:
        return Schedule("constant", nums[0])
    raise ScheduleSyntaxError(text)
