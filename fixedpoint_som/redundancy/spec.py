"""A criterion from text (``--prefer NAME[:ARGS]``) and obstacles from a file (``--obstacle FILE``), into the registry.

``NAME[:KEY=VALUE;KEY=VALUE...]``, NAME a key of :data:`fixedpoint_som.redundancy.CRITERIA`; a VALUE is a
number or a comma-separated list of numbers, each bare (radians; metres for a length; kg for a mass) or with
the unit ``deg``, ``rad``, ``mm`` or ``m``, and ``nan`` for a free joint.  Per criterion:

``posture``   JOINT=VALUE per joint the criterion expects (the chain's joint names, e.g. ``shoulder=0``; the
              other joints free), or ``expected=V1,...,Vk``; ``weights=W1,...,Wk`` (default 1);
``limits``    none;
``margin``    ``beta=B`` (1/rad, default 50);
``energy``    ``masses=M1,...,Mk`` (kg, one per link segment, at its middle), ``up=X,Y,Z``;
``clearance`` from ``--obstacle FILE`` (:func:`load_obstacles`).

The obstacle file is JSON: a list of obstacles ``{"kind": "box", "centre": [x, y, z], "half": [hx, hy, hz]}``,
``{"kind": "sphere", "centre": [...], "radius": r}``, ``{"kind": "capsule", "a": [...], "b": [...], "radius": r}``
(m, base frame), or an object ``{"obstacles": [...], "radii": r, "influence": d0, "weight": w}`` (the link
capsules' radius, m; the influence distance, m; the clearance term's weight beside a ``--prefer`` criterion,
default 1).  :func:`preference` gives the one criterion of both.  Every malformed text raises ValueError
(one line).
"""
from __future__ import annotations

import json
import math
import re

import numpy as np

from .criteria import CRITERIA, OBSTACLE_KINDS, Weighted, criterion, obstacles_from_dicts

UNITS = {"": 1.0, "rad": 1.0, "deg": math.pi / 180.0, "m": 1.0, "mm": 1e-3, "kg": 1.0}
MAX_OBSTACLES = 1000


def _number(text: str, what: str) -> float:
    t = text.strip().lower()
    if t == "nan":
        return math.nan
    m = re.fullmatch(r"([-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?)\s*([a-z]*)", t)
    if not m or m.group(2) not in UNITS:
        raise ValueError(f"{what}: {text.strip()!r} is not a number (bare, or with {', '.join(u for u in UNITS if u)})")
    return float(m.group(1)) * UNITS[m.group(2)]


def _values(text: str, what: str) -> list:
    return [_number(v, what) for v in text.split(",")]


def parse_prefer(text: str, chain):
    """The criterion of ``NAME[:ARGS]`` (module docstring) for the chain ``chain`` (its joint names and k)."""
    name, _, rest = str(text).strip().partition(":")
    name = name.strip().lower()
    if name not in CRITERIA:
        raise ValueError(f"unknown criterion {name!r}; choose {', '.join(CRITERIA)}")
    if name == "clearance":
        raise ValueError("the clearance criterion's obstacles come from --obstacle FILE")
    args = {}
    for item in (rest.split(";") if rest.strip() else []):
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq or not key or not val.strip():
            raise ValueError(f"{name}: arguments are KEY=VALUE separated by ';', got {item.strip()!r}")
        if key in args:
            raise ValueError(f"{name}: {key} given twice")
        args[key] = val
    kw = {}
    if name == "posture":
        expected = [math.nan] * chain.k
        for key, val in args.items():
            if key == "expected":
                expected = _vector(val, "posture expected", chain.k)
            elif key == "weights":
                kw["weights"] = _vector(val, "posture weights", chain.k)
            elif key in chain.names:
                expected[chain.names.index(key)] = _number(val, f"posture {key}")
            else:
                raise ValueError(f"posture: unknown argument {key!r}; the chain's joints are {', '.join(chain.names)}, "
                                 f"or expected=, weights=")
        kw["expected"] = expected
    else:
        allowed = {"limits": (), "margin": ("beta",), "energy": ("masses", "up")}[name]
        for key, val in args.items():
            if key not in allowed:
                raise ValueError(f"{name}: unknown argument {key!r}" + (f"; it takes {', '.join(allowed)}" if allowed
                                                                        else "; it takes none"))
            if key == "beta":
                kw["beta"] = _number(val, "margin beta")
            elif key == "masses":
                kw["masses"] = _vector(val, "energy masses", chain.k)
            else:
                kw["up"] = tuple(_vector(val, "energy up", 3))
    return criterion(name, chain, **kw)


def _vector(text, what, n):
    v = _values(text, what)
    if len(v) != n:
        raise ValueError(f"{what}: {n} values, one per {'joint' if n != 3 else 'axis'}, got {len(v)}")
    return v


def load_obstacles(path) -> dict:
    """{"obstacles": tuple, "radii": float, "influence": float, "weight": float} of the obstacle file ``path``."""
    from fixedpoint_som.fileio import register_input
    register_input(path)
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(f"{c} is no number")))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (ValueError, RecursionError) as exc:
        raise ValueError(f"{path}: not a JSON obstacle file ({str(exc).splitlines()[0]})") from None
    spec = data if isinstance(data, dict) else {"obstacles": data}
    extra = sorted(set(spec) - {"obstacles", "radii", "influence", "weight"})
    if extra:
        raise ValueError(f"{path}: unknown field {extra[0]!r} (obstacles, radii, influence, weight)")
    items = spec.get("obstacles")
    if not isinstance(items, list) or not items or len(items) > MAX_OBSTACLES:
        raise ValueError(f"{path}: 'obstacles' must be a list of 1 to {MAX_OBSTACLES} obstacles")
    if not all(isinstance(d, dict) for d in items):
        raise ValueError(f"{path}: each obstacle is an object with its kind ({', '.join(OBSTACLE_KINDS)})")
    try:
        obs = obstacles_from_dicts(items)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None
    out = {"obstacles": obs}
    for key, default in (("radii", 0.02), ("influence", 0.05), ("weight", 1.0)):
        v = spec.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or \
                (key != "radii" and v == 0):
            raise ValueError(f"{path}: {key} must be a finite number {'>= 0' if key == 'radii' else '> 0'}")
        out[key] = float(v)
    for o in obs:
        vals = np.concatenate([np.ravel(np.asarray(getattr(o, f), dtype=np.float64)) for f in o.__dataclass_fields__])
        if not np.isfinite(vals).all():
            raise ValueError(f"{path}: obstacle values must be finite numbers")
    return out


def preference(chain, prefer: str | None = None, obstacle_file=None):
    """The criterion of ``--prefer`` text and an ``--obstacle`` file (either or both; both: their sum, the clearance
    term weighted by the file's ``weight``); ValueError if neither is given."""
    terms = []
    if prefer is not None:
        terms.append((1.0, parse_prefer(prefer, chain)))
    if obstacle_file is not None:
        o = load_obstacles(obstacle_file)
        terms.append((o["weight"], criterion("clearance", chain, obstacles=o["obstacles"], radii=o["radii"],
                                             influence=o["influence"])))
    if not terms:
        raise ValueError("a redundant table needs a criterion: --prefer NAME[:ARGS] or --obstacle FILE")
    if len(terms) == 1 and terms[0][0] == 1.0:
        return terms[0][1]
    return Weighted(tuple(terms), name="+".join(c.name for _, c in terms))
