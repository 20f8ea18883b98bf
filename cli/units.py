"""The command line's one unit grammar: a number with an optional unit, for every length, angle and memory option.

One rule for every option of a kind: **a bare number is in the SI unit of its kind** -- metres for
a length (``--edge``, ``--centre``, the margins, ``--hot-sigma``, ``--tolerance`` ...), radians for
an angle (``--rest-pose``, ``relearn --joint-offset``, ``--headroom``), bytes for a memory size
(``--budget``, ``--max-memory``).  With a unit: ``35cm``, ``350mm``, ``0.35m``, ``200um``,
``5deg``, ``50mrad``, ``1.9MB``, ``512KiB``, ``12Mbit`` (kB = 1000 B, KiB = 1024 B).

A vector option (``--centre``, ``--hot-centre``, ``--from``, ``--to``, ``--posture``,
``--rest-pose``) is one argument ``x,y,z``: three such numbers separated by commas, each with
its own unit or none (``0,-0.48,0.24`` or ``0mm,-480mm,240mm``).

Stdlib only: parsing an option never imports numpy or numba, so ``--help`` stays fast.
"""
from __future__ import annotations

import math
import re

import click

LENGTH = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "in": 0.0254}
ANGLE = {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180.0, "°": math.pi / 180.0}
MEMORY = {"B": 1, "kB": 1e3, "KB": 1e3, "MB": 1e6, "GB": 1e9, "TB": 1e12,
          "KiB": 1024, "MiB": 1024 ** 2, "GiB": 1024 ** 3, "TiB": 1024 ** 4,
          "bit": 1 / 8, "kbit": 1e3 / 8, "Mbit": 1e6 / 8, "Gbit": 1e9 / 8}
# memory units are also accepted in lower case (8gb, 512mib); bits are always spelled "bit"
_MEMORY_FOLDED = {u.lower(): f for u, f in MEMORY.items() if "bit" not in u}

KINDS = {"length": (LENGTH, "m", "metres", "35cm, 350mm, 0.35m"),
         "angle": (ANGLE, "rad", "radians", "5deg, 0.1rad, 50mrad"),
         "memory": (MEMORY, "B", "bytes", "1.9MB, 512KiB, 2MiB, 12Mbit")}

BARE = {"length": "a bare number is metres", "angle": "a bare number is radians",
        "memory": "a bare number is bytes; kB = 1000 B, KiB = 1024 B"}

_NUMBER = re.compile(r"\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)\s*([A-Za-zµ°]*)\s*")


def units_of(kind: str) -> str:
    """The units of ``kind`` as the help and errors list them."""
    return ", ".join(KINDS[kind][0])


def parse_quantity(text, kind: str, what: str | None = None) -> float:
    """The SI value (m, rad or B) of ``text`` (``'35cm'``, ``'5deg'``, ``'1.9MB'``, ``'0.35'``); ``ValueError`` names
    ``what``, the accepted units and what a bare number means."""
    table, _, _, examples = KINDS[kind]
    m = _NUMBER.fullmatch(str(text))
    unit = m.group(2) if m else None
    if m and kind == "memory" and unit not in table and unit in (unit.lower(), unit.upper()):
        unit = unit.lower() if unit.lower() in _MEMORY_FOLDED else unit   # 8gb, 8GIB; never Mb (bits or bytes?)
        table = {**table, **_MEMORY_FOLDED}
    if not m or (unit and unit not in table):
        noun = "memory size" if kind == "memory" else kind
        head = f"a {noun} is" if what is None else f"{what} is a {noun}:"
        raise ValueError(f"{head} a number with an optional unit ({units_of(kind)}; {BARE[kind]}), "
                         f"e.g. {examples}; got {str(text)!r}")
    v = float(m.group(1)) * (table[unit] if unit else 1.0)
    if not math.isfinite(v):
        raise ValueError(f"{what} must be finite, got {str(text)!r}")
    return v


def parse_joint_value(text, what: str = "the value") -> float:
    """A joint value: an angle (bare: rad) or, for a prismatic joint, a length (bare: m), in SI units."""
    s = str(text)
    m = _NUMBER.fullmatch(s)
    if m and m.group(2) in LENGTH:
        return parse_quantity(s, "length", what)
    try:
        return parse_quantity(s, "angle", what)
    except ValueError:
        raise ValueError(f"{what} is a joint value: a number with an angle unit ({units_of('angle')}) or, for a "
                         f"prismatic joint, a length unit ({units_of('length')}); a bare number is radians or "
                         f"metres; got {s!r}") from None


def parse_vector(text, kind: str, what: str, size: int = 3) -> tuple:
    """``size`` SI values from ``'x,y,z'`` (each with its own unit or bare); ``kind`` 'length', 'angle' or 'joint'."""
    parts = str(text).split(",")
    form = ",".join("xyz"[i] if size == 3 and kind == "length" else f"q{i + 1}" for i in range(size))
    if len(parts) != size:
        raise ValueError(f"{what} is {size} comma-separated numbers {form} in one argument (e.g. "
                         f"{what} {'0,-0.48,0.24' if kind == 'length' else '0,0.5,-1'}; {_bare(kind)}), "
                         f"got {str(text)!r}")
    each = f"each of {what}'s {form}"
    return tuple(parse_joint_value(p, each) if kind == "joint" else parse_quantity(p, kind, each) for p in parts)


def _bare(kind: str) -> str:
    return "a bare number is radians, or metres for a prismatic joint" if kind == "joint" else BARE[kind]


class Quantity(click.ParamType):
    """A click type: a length, angle or memory size with an optional unit, converted to m, rad or B."""

    def __init__(self, kind: str, minimum: float | None = None, positive: bool = False):
        self.kind, self.minimum, self.positive = kind, minimum, positive
        self.name = kind.upper()

    def get_metavar(self, param, ctx=None):
        return {"length": "LENGTH", "angle": "ANGLE", "memory": "SIZE"}[self.kind]

    def convert(self, value, param, ctx):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            v = float(value)
        else:
            try:
                v = parse_quantity(value, self.kind)
            except ValueError as exc:
                self.fail(str(exc), param, ctx)
        if self.positive and not v > 0:
            self.fail(f"must be positive, got {value!r}", param, ctx)
        if self.minimum is not None and v < self.minimum:
            self.fail(f"must be at least {self.minimum:g} {KINDS[self.kind][1]}, got {value!r}", param, ctx)
        return v


def length_help(text: str) -> str:
    """``text`` followed by the length grammar (what a bare number means)."""
    return f"{text} A length: 35cm, 350mm, 0.35m; a bare number is metres."


def angle_help(text: str) -> str:
    return f"{text} An angle: 5deg, 0.1rad; a bare number is radians."


def memory_help(text: str) -> str:
    return f"{text} A size: 1.9MB, 512kB, 2MiB, 12Mbit; a bare number is bytes (kB = 1000 B, KiB = 1024 B)."


def vector_help(text: str, kind: str = "length") -> str:
    """Help of a vector option: the x,y,z form and the bare-number rule."""
    if kind == "joint":
        return f"{text} One argument q1,q2,q3, each with a unit or bare (radians; metres for a prismatic joint)."
    return f"{text} One argument x,y,z, each with a unit or bare (metres), e.g. 0,-0.48,0.24 or 0mm,-480mm,240mm."
