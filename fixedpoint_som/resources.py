"""Memory estimates, checked *before* a stage allocates by n, N, a point count or a range.

Work that cannot fit is refused before it starts, with the estimate in the message
(:class:`MemoryRefused`, a ValueError: one line and exit status 2 on the command line),
instead of a MemoryError half-way or the kernel's OOM killer.

The limit is, in this order: :func:`set_memory_limit` (``fpsom --max-memory SIZE``), the
environment variable ``FPSOM_MAX_MEMORY`` (a size such as ``8GB``, ``512MiB`` or a
number of bytes), else the memory available to this process now: the smallest of
``MemAvailable`` (/proc/meminfo), the cgroup's ``memory.max`` less its ``memory.current``
and ``RLIMIT_AS`` less the address space already mapped.

The estimates are per element of the work (measured peak RSS of the stages on the
development host, rounded up; see the constants), so they are upper bounds of the
order of magnitude, not exact figures.
"""
from __future__ import annotations

import os
import re

# Peak bytes per element, measured (``/usr/bin/time -f %M`` of ``fpsom build -n 40`` against
# ``-n 100``: 294 B per extra neuron; ``fpsom evaluate`` of the two tables: about 70 B per
# neuron or test point) and rounded up.
BYTES_PER_BUILT_NEURON = 320     # float table, IK, A, quantised codes, records, kernel view
# The vertex kinds: peak RSS of ``fpsom build --kind K -n n`` less that of n = 10, per vertex (trilinear
# n = 100: 76 B; curvature n = 60: 388 B, blend below it), rounded up; the kind contract
# (tests/kind_contract.py) checks each estimate against the build's traced peak.
BYTES_PER_BUILT_VERTEX = 200           # trilinear: vertex points, IK, theta, codes
BYTES_PER_BUILT_GRADIENT_VERTEX = 800  # blend, curvature: + Jacobians, G, D, their codes
BYTES_PER_TEST_POINT = 200       # test point, its exact angles, winner, output, errors
BYTES_PER_LEARNED_NEURON = 400   # float and integer state of the training, the table at the end
BYTES_PER_LOADED_NEURON = 256    # a loaded table: arrays, 64-byte records, derived views
BYTES_PER_OUTPUT_ROW = 1024      # a rendered result row (dict of Python objects and its text)

_UNITS = {"": 1, "b": 1, "k": 10 ** 3, "kb": 10 ** 3, "m": 10 ** 6, "mb": 10 ** 6, "g": 10 ** 9, "gb": 10 ** 9,
          "t": 10 ** 12, "tb": 10 ** 12, "kib": 2 ** 10, "mib": 2 ** 20, "gib": 2 ** 30, "tib": 2 ** 40}

_limit: int | None = None


class MemoryRefused(ValueError):
    """Work whose estimated memory (``estimate`` bytes) exceeds the ``limit``; ``what`` names the work."""

    def __init__(self, what: str, estimate: int, limit: int, source: str):
        super().__init__(f"{what} needs about {format_bytes(estimate)} of memory, more than the "
                         f"{format_bytes(limit)} {source}; refused before allocating")
        self.what, self.estimate, self.limit, self.source = what, int(estimate), int(limit), source


def parse_size(text) -> int:
    """Bytes of a size text: ``8GB``, ``512MiB``, ``1.5G``, ``100000`` (kB = 1000 B, KiB = 1024 B)."""
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([A-Za-z]*)\s*", str(text))
    unit = m.group(2).lower() if m else None
    if not m or unit not in _UNITS:
        raise ValueError(f"a memory size is a number with an optional unit (B, kB, MB, GB, TB, KiB, MiB, "
                         f"GiB, TiB), got {text!r}")
    v = int(float(m.group(1)) * _UNITS[unit])
    if v <= 0:
        raise ValueError(f"a memory size must be positive, got {text!r}")
    return v


def format_bytes(n: int) -> str:
    n = float(n)
    for unit, size in (("TiB", 2 ** 40), ("GiB", 2 ** 30), ("MiB", 2 ** 20), ("KiB", 2 ** 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def set_memory_limit(nbytes: int | None) -> None:
    """Set (or with None clear) the process-wide limit that overrides the available memory."""
    global _limit
    _limit = None if nbytes is None else int(nbytes)


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_available() -> int | None:
    try:
        with open("/proc/self/cgroup") as fh:
            rel = next((ln.strip().split(":", 2)[2] for ln in fh if ln.startswith("0::")), None)
        if rel is None:
            return None
        base = os.path.join("/sys/fs/cgroup", rel.lstrip("/"))
        with open(os.path.join(base, "memory.max")) as fh:
            mx = fh.read().strip()
        if mx == "max":
            return None
        with open(os.path.join(base, "memory.current")) as fh:
            cur = int(fh.read().strip())
        return max(0, int(mx) - cur)
    except (OSError, ValueError, StopIteration, IndexError):
        return None


def _rlimit_available() -> int | None:
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft == resource.RLIM_INFINITY:
            return None
        with open("/proc/self/statm") as fh:
            mapped = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        return max(0, soft - mapped)
    except (ImportError, OSError, ValueError, IndexError):
        return None


def available_memory() -> int | None:
    """Bytes this process can still allocate (None: unknown), see the module docstring."""
    vals = [v for v in (_meminfo_available(), _cgroup_available(), _rlimit_available()) if v is not None]
    return min(vals) if vals else None


def memory_limit() -> tuple[int | None, str]:
    """The limit in bytes and where it comes from (for the message)."""
    if _limit is not None:
        return _limit, "given by --max-memory"
    env = os.environ.get("FPSOM_MAX_MEMORY")
    if env:
        return parse_size(env), "given by FPSOM_MAX_MEMORY"
    return available_memory(), "available on this machine"


def require_memory(nbytes: int, what: str) -> None:
    """Refuse (:class:`MemoryRefused`) work estimated at ``nbytes`` that exceeds the limit."""
    limit, source = memory_limit()
    if limit is not None and int(nbytes) > limit:
        raise MemoryRefused(what, int(nbytes), limit, source)


def require_lattice(N: int, what: str, per_neuron: int = BYTES_PER_BUILT_NEURON, points: int = 0) -> None:
    """:func:`require_memory` for work on N neurons (``per_neuron`` bytes each) and ``points`` test points."""
    require_memory(int(N) * per_neuron + int(points) * BYTES_PER_TEST_POINT, what)
