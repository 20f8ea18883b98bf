"""Optimal information distribution (section 5): the best split of a storage budget.

Continuous optimum (the condition after (5.3))
----------------------------------------------
With the model e = C n^b + k_w 2^-r_w + k_theta 2^-r_theta + k_A 2^-r_A / n and the storage
s = n^3 (3 r_w + 3 r_theta + 9 r_A) bits (5.1), equal marginal error per stored bit across
r_w, r_theta and r_A gives

    k_w 2^-r_w = k_theta 2^-r_theta = mu,     k_A 2^-r_A / n = 3 mu,

so e = C n^b + 5 mu(n), with log2 mu fixed by the budget per neuron s / n^3; the remaining
condition (the same marginal error per bit for n) is the minimum of e over n, found by
golden-section search on log n.  The equal-resolution optimum sets r_w = r_theta = r_A =
s / (15 n^3) and minimises over n in the same way.

Integer configuration
---------------------
Integer neighbours of the continuous optimum that fit the budget (n +-3, each r +-2, and
the rounded continuous optimum itself) are ranked by the model; the best predicted are
*measured* with the error protocol and the one with the smallest measured e_max is chosen.
"""
from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass

from fixedpoint_som.optimum.model import ErrorModel, fit_error_model
from fixedpoint_som.sweep import run_sweep
from fixedpoint_som.sweep.kinds import kind_rows
from fixedpoint_som.table import bits_per_neuron, build_table, storage_bits
from fixedpoint_som.robot import Workspace

N_CAP = 128          # the largest n the tolerance search measures (2.1 10^6 neurons)


def parse_bytes(text) -> float:
    """Bytes from '1.9MB', '500kB', '2MiB', '1e6', '12Mbit' (decimal prefixes: kB = 1000 B)."""
    s = str(text).strip()
    m = re.fullmatch(r"([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([A-Za-z]*)", s)
    if not m:
        raise ValueError(f"cannot parse storage {text!r} (use e.g. 1.9MB, 512kB, 2MiB)")
    v = float(m.group(1))
    unit = m.group(2)
    units = {"": 1, "B": 1, "kB": 1e3, "KB": 1e3, "MB": 1e6, "GB": 1e9, "TB": 1e12, "PB": 1e15,
             "KiB": 1024, "kiB": 1024, "MiB": 1024 ** 2, "GiB": 1024 ** 3, "TiB": 1024 ** 4,
             "bit": 1 / 8, "kbit": 1e3 / 8, "Mbit": 1e6 / 8, "Gbit": 1e9 / 8}
    if unit not in units:
        raise ValueError(f"unknown storage unit {unit!r} in {text!r}; use one of "
                         + ", ".join(u for u in units if u) + " (kB = 1000 B, KiB = 1024 B)")
    b = v * units[unit]
    if not (math.isfinite(b) and b > 0):
        raise ValueError(f"storage must be positive, got {text!r}")
    return b


def parse_length_mm(text) -> float:
    """Millimetres from '0.2mm', '200um', '0.0002m', '0.02cm' or a plain number (mm)."""
    s = str(text).strip()
    m = re.fullmatch(r"([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([a-zµ]*)", s)
    if not m:
        raise ValueError(f"cannot parse tolerance {text!r} (use e.g. 0.2mm, 200um)")
    units = {"": 1.0, "mm": 1.0, "um": 1e-3, "µm": 1e-3, "cm": 10.0, "m": 1000.0}
    if m.group(2) not in units:
        raise ValueError(f"unknown length unit {m.group(2)!r} in {text!r}; use one of "
                         + ", ".join(u for u in units if u) + " (a plain number is mm)")
    v = float(m.group(1)) * units[m.group(2)]
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"tolerance must be positive, got {text!r}")
    return v


def _golden(f, lo, hi, iters=80):
    g = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def optimal_resolutions(model: ErrorModel, n: float, budget_bits: float) -> tuple[float, float, float]:
    """r_w, r_theta, r_A (continuous) with equal marginal error per bit at lattice size n.

    A table of k joints (``model.k``) stores 3 r_w + k r_theta + 3k r_A bits per neuron (5.1); equal marginal error
    per stored bit gives k_w 2^-r_w = mu, k_theta 2^-r_theta = (k/3) mu, k_A 2^-r_A / n = k mu (k = 3: the module
    docstring's condition)."""
    k = model.k
    B = budget_bits / n ** 3
    l2th = math.log2(model.k_theta) + math.log2(3 / k)
    l2mu = (3 * math.log2(model.k_w) + k * l2th
            + 3 * k * math.log2(model.k_A / (k * n)) - B) / (3 + 4 * k)
    return (math.log2(model.k_w) - l2mu, l2th - l2mu,
            math.log2(model.k_A / (k * n)) - l2mu)


def continuous_optimum(model: ErrorModel, budget_bits: float) -> dict:
    """The optimal (n, r_w, r_theta, r_A) for a budget, all continuous; and its predicted e_max."""
    def e_of(logn):
        n = math.exp(logn)
        return float(model.e_max(n, *optimal_resolutions(model, n, budget_bits)))
    n_hi = (budget_bits / storage_bits(1, 2, 2, 2, model.k)) ** (1 / 3)          # every r >= 2 bits
    logn = _golden(e_of, math.log(2.0), math.log(max(n_hi, 2.0001)))
    n = math.exp(logn)
    rw, rth, ra = optimal_resolutions(model, n, budget_bits)
    return {"n": n, "r_w": rw, "r_theta": rth, "r_A": ra, "e_max_mm": e_of(logn),
            "bits": budget_bits}


def equal_resolution_optimum(model: ErrorModel, budget_bits: float) -> dict:
    """The best n with r_w = r_theta = r_A = r = s / (15 n^3); r continuous."""
    def e_of(logn):
        n = math.exp(logn)
        r = budget_bits / storage_bits(n, 1, 1, 1, model.k)
        return float(model.e_max(n, r, r, r))
    n_hi = (budget_bits / storage_bits(1, 2, 2, 2, model.k)) ** (1 / 3)
    logn = _golden(e_of, math.log(2.0), math.log(max(n_hi, 2.0001)))
    n = math.exp(logn)
    r = budget_bits / storage_bits(n, 1, 1, 1, model.k)
    return {"n": n, "r_w": r, "r_theta": r, "r_A": r, "e_max_mm": e_of(logn), "bits": budget_bits}


def _valid(n, rw, rth, ra) -> bool:
    return n >= 2 and all(2 <= r <= 32 for r in (rw, rth, ra)) and (1 << rw) >= n


def rounded(cfg: dict) -> tuple[int, int, int, int]:
    """The continuous optimum rounded to the nearest integers."""
    return (max(2, int(round(cfg["n"]))), *(min(32, max(2, int(round(cfg[k])))) for k in ("r_w", "r_theta", "r_A")))


def integer_candidates(model: ErrorModel, budget_bits: float, keep: int = 8, cost=None) -> list[tuple]:
    """Integer configurations near the continuous optimum that fit the budget, best predicted first.

    Always contains the rounded continuous optimum and the best equal-resolution integer
    configurations when they fit (``optimise_budget`` also measures and shows the rounded
    optimum when it does not, marked infeasible).  ``cost(config)``, when given, is the
    configuration's real size in bytes (the flash image: layout, index, code); a candidate
    fits when it is at most ``budget_bits / 8``, and the neighbourhoods of the continuous
    optima of smaller (5.1) budgets are searched too, down to a quarter, since a layout's
    image is larger than (5.1).
    """
    if cost is not None:
        fits = lambda c: cost(c) <= budget_bits / 8          # noqa: E731
        out = []
        for f in (1.0, 0.85, 0.7, 0.55, 0.4, 0.25):
            for c in integer_candidates(model, budget_bits * f, keep=keep):
                if fits(c) and c not in out:
                    out.append(c)
        out.sort(key=lambda c: (float(model.e_max(*c)), cost(c), c))
        return out[:keep]
    opt = continuous_optimum(model, budget_bits)
    n0, rw0, rth0, ra0 = rounded(opt)
    cands = set()
    for n, rw, rth, ra in itertools.product(range(n0 - 3, n0 + 4), range(rw0 - 2, rw0 + 3),
                                            range(rth0 - 2, rth0 + 3), range(ra0 - 2, ra0 + 3)):
        if _valid(n, rw, rth, ra) and storage_bits(n, rw, rth, ra, model.k) <= budget_bits:
            cands.add((n, rw, rth, ra))
    ranked = sorted(cands, key=lambda c: (float(model.e_max(*c)), storage_bits(*c, model.k), c))[:keep]
    extra = [rounded(opt)]
    eq = equal_resolution_optimum(model, budget_bits)
    ne = max(2, int(round(eq["n"])))
    for n in range(max(2, ne - 2), ne + 3):
        r = int(budget_bits // storage_bits(n, 1, 1, 1, model.k))
        if _valid(n, min(r, 32), min(r, 32), min(r, 32)):
            extra.append((n, min(r, 32), min(r, 32), min(r, 32)))
    for c in extra:
        if _valid(*c) and storage_bits(*c, model.k) <= budget_bits and c not in ranked:
            ranked.append(c)
    return ranked


def measure_configs(ws: Workspace, configs, n_random: int, seed: int, progress=None, kind=None) -> dict:
    """Measured sweep rows keyed by configuration (grouped by n so each n is built once); ``kind`` (a
    :class:`fixedpoint_som.kinds.TableKind` of the paper's table, e.g. a redundant arm's k-joint table of one
    criterion) builds them by :func:`fixedpoint_som.sweep.kind_rows`, default the converged table's sweep."""
    order = sorted(set(configs))
    rows = {}
    for row in (run_sweep(ws, order, n_random, seed, progress=progress) if kind is None else
                kind_rows(ws, kind, order, n_random, seed, progress=progress)):
        rows[(row["n"], row["r_w"], row["r_theta"], row["r_A"])] = row
    return rows


def pareto_front(points) -> set:
    """Indices of the (storage, error) points no other point beats in both (ties kept)."""
    front = set()
    for i, (s, e) in enumerate(points):
        if not any((s2 <= s and e2 <= e) and (s2 < s or e2 < e) for s2, e2 in points):
            front.add(i)
    return front


def _whole(v):
    return int(v) if math.isfinite(v) else "n/a"


def candidate_table(model, configs, measured, budget_bits=None, tolerance_mm=None, image_bytes=None,
                    cost=None) -> list[dict]:
    """Rows in the manner of a lookup-table optimizer: ID, configuration, storage, errors, feasibility.

    ``cost(config)`` (bytes), when given, is what the budget counts (column ``flash_bytes``);
    otherwise the (5.1) storage.
    """
    rows = []
    for c in configs:
        m = measured.get(c)
        bits = storage_bits(*c, model.k)
        feasible = True
        if budget_bits is not None:
            feasible &= (cost(c) <= budget_bits / 8) if cost is not None else bits <= budget_bits
        if tolerance_mm is not None and m is not None:   # by the certified bound where it was computed
            feasible &= m.get("e_bound_mm", m["e_max_mm"]) <= tolerance_mm
        rows.append({"n": c[0], "r_w": c[1], "r_theta": c[2], "r_A": c[3],
                     "bits_per_neuron": bits_per_neuron(*c[1:], model.k),
                     "bytes_5_1": (bits + 7) // 8,
                     "image_bytes": image_bytes(c) if image_bytes else (bits + 7) // 8,
                     "flash_bytes": _whole(cost(c)) if cost is not None else (bits + 7) // 8,
                     "predicted_e_max_mm": float(model.e_max(*c)),
                     "measured_e_max_mm": m["e_max_mm"] if m else float("nan"),
                     "certified_e_bound_mm": m.get("e_bound_mm", float("nan")) if m else float("nan"),
                     "feasible": bool(feasible)})
    rows.sort(key=lambda r: (r["bytes_5_1"], r["measured_e_max_mm"]))
    front = pareto_front([(r["bytes_5_1"], r["measured_e_max_mm"]) for r in rows])
    for i, r in enumerate(rows):
        r["ID"] = i + 1
        r["pareto"] = i in front
    return rows


def optimise_budget(ws: Workspace, model: ErrorModel, budget_bytes: float, n_random: int = 100_000,
                    seed: int = 0, progress=None, cost=None, kind=None) -> dict:
    """Continuous, equal-resolution and measured integer optimum for a storage budget.

    ``cost(config)``: the bytes the budget counts (default (5.1)); see :func:`integer_candidates`.
    """
    bits = budget_bytes * 8
    if continuous_optimum(model, bits)["n"] < 2 or bits < storage_bits(2, 2, 2, 2, model.k):
        raise ValueError(f"a budget of {budget_bytes:.0f} bytes cannot hold the smallest table "
                         f"(n = 2 at 2 bits: {storage_bits(2, 2, 2, 2, model.k) // 8} bytes)")
    cands, rnd, shown = budget_candidates(model, budget_bytes, cost)
    if not cands:
        raise ValueError(f"no integer configuration fits a budget of {budget_bytes:.0f} bytes"
                         + (" (counting the flash image)" if cost is not None else ""))
    measured = measure_configs(ws, shown, n_random, seed, progress, kind=kind)
    best = min(cands, key=lambda c: (measured[c]["e_max_mm"], storage_bits(*c, model.k)))
    measured[best]["e_bound_mm"] = certified_bound_mm(ws, best, kind)
    return {"continuous": continuous_optimum(model, bits), "equal": equal_resolution_optimum(model, bits),
            "rounded": rnd, "candidates": shown, "measured": measured, "best": best}


def budget_candidates(model: ErrorModel, budget_bytes: float, cost=None):
    """(integer candidates, rounded continuous optimum, every configuration measured) of a budget."""
    bits = budget_bytes * 8
    cands = integer_candidates(model, bits, cost=cost)
    rnd = rounded(continuous_optimum(model, bits))
    return cands, rnd, cands + ([rnd] if rnd not in cands and _valid(*rnd) else [])


def tolerance_ladder(model: ErrorModel, tolerance_mm: float, n_cap: int = N_CAP) -> list:
    """The configurations :func:`optimise_tolerance` measures, in order, until one meets the tolerance."""
    cap_bits = storage_bits(n_cap, 32, 32, 32, model.k)
    seen, ladder = set(), []
    for b in budget_ladder(1e3, cap_bits / 8):
        for c in integer_candidates(model, b * 8, keep=3):
            if c not in seen and c[0] <= n_cap:
                seen.add(c)
                ladder.append(c)
    ladder.sort(key=lambda c: (storage_bits(*c, model.k), float(model.e_max(*c))))
    return [c for c in ladder if float(model.e_max(*c)) <= 2.0 * tolerance_mm]


def optimum_steps(model: ErrorModel, budget_bytes: float | None = None, tolerance_mm: float | None = None,
                  n_cap: int = N_CAP, cost=None) -> int:
    """How many progress ticks :func:`find_optimum` reports at most: one per measured configuration (a
    tolerance search stops at the first that meets it)."""
    if budget_bytes is not None:
        if continuous_optimum(model, budget_bytes * 8)["n"] < 2 or budget_bytes * 8 < storage_bits(2, 2, 2, 2, model.k):
            return 0
        return len(set(budget_candidates(model, budget_bytes, cost)[2]))
    return len(tolerance_ladder(model, tolerance_mm, n_cap))


def budget_ladder(lo_bytes: float, hi_bytes: float, step: float = 1.15):
    b = lo_bytes
    while b <= hi_bytes:
        yield b
        b *= step


def optimise_tolerance(ws: Workspace, model: ErrorModel, tolerance_mm: float, n_random: int = 100_000,
                       seed: int = 0, n_cap: int = N_CAP, progress=None, max_bytes=None, image_bytes=None,
                       kind=None) -> dict:
    """The smallest storage whose *certified* bound e_bound meets the tolerance (docs/certify.md).

    Candidates: the model's best integer configuration for each budget of a 15 % ladder
    from 1 kB up to the cap (n <= ``n_cap``), in increasing storage; those the model says
    cannot meet the tolerance (predicted > 2x, beyond the model's worst measured
    overestimate) are skipped, the rest measured in order; one whose measured e_max meets the
    tolerance is certified (:func:`certified_bound_mm`) and chosen if its bound meets it too.
    ``max_bytes`` (with ``image_bytes(config)``): configurations with more image bytes are skipped, and
    ``best`` is None when none within it is certified (instead of the error).
    """
    cap_bits = storage_bits(n_cap, 32, 32, 32, model.k)
    tried, measured = [], {}
    for c in tolerance_ladder(model, tolerance_mm, n_cap):
        if max_bytes is not None and image_bytes(c) > max_bytes:
            continue
        measured.update(measure_configs(ws, [c], n_random, seed, kind=kind))
        tried.append(c)
        if progress:
            progress(1)
        if measured[c]["e_max_mm"] <= tolerance_mm:     # e_bound >= e_max: certify only these
            measured[c]["e_bound_mm"] = certified_bound_mm(ws, c, kind)
            if measured[c]["e_bound_mm"] <= tolerance_mm:
                return {"best": c, "candidates": tried, "measured": measured}
    if max_bytes is not None:
        return {"best": None, "candidates": tried, "measured": measured}
    from fixedpoint_som.table import si_bytes
    raise ValueError(f"no configuration up to n = {n_cap} ({si_bytes(cap_bits / 8)} at 32 bits) meets a "
                     f"tolerance of {tolerance_mm:g} mm")


def certified_bound_mm(ws: Workspace, cfg, kind=None) -> float:
    """The certified maximum error e_bound (mm) of configuration ``cfg`` = (n, r_w, r_theta, r_A), converged
    (``kind``: the table its ``build`` makes, as :func:`measure_configs`)."""
    from fixedpoint_som.certify import certify
    return certify(build_table(ws, *cfg) if kind is None else kind.build(ws, *cfg), joint=False).bound * 1000.0


def write_table(ws: Workspace, cfg, path) -> None:
    """Build and save the chosen configuration's converged table (for export-c)."""
    from fixedpoint_som.table import save_table
    save_table(build_table(ws, *cfg), path)


# -- the optimiser as one call, and its result ------------------------------------------------

QUICK_MODEL_GRID = dict(ns=(8, 16), bits=(8, 12, 16), la_ns=(6, 8, 11, 16, 23))
"""The smaller measurement grid of a quick error-model fit (faster, coarser constants)."""


def model_fit_ticks(quick: bool = False) -> int:
    """How many progress ticks :func:`fit_model` reports (one per resolution measurement)."""
    import inspect
    defaults = {k: v.default for k, v in inspect.signature(fit_error_model).parameters.items()}
    grid = {**defaults, **(QUICK_MODEL_GRID if quick else {})}
    return len(grid["ns"]) * 3 * len(grid["bits"])


def fit_model(ws: Workspace, n_random: int, seed: int, quick: bool = False, progress=None,
              cache: bool = True, kind=None) -> ErrorModel:
    """The error model (5.2) fitted on ``ws`` with at most 20 000 random test points (``quick``: a smaller grid).

    With ``cache`` the fit is read from / written to the on-disk cache
    (:mod:`fixedpoint_som.optimum.cache`: keyed by workspace, arm, protocol and grid, and ``kind``'s store
    context).  ``kind``: as :func:`fixedpoint_som.optimum.model.fit_error_model`.
    """
    from .cache import load_model, model_key, store_model
    key = model_key(ws, min(n_random, 20_000), seed, quick)
    if kind is not None and kind.store_context():     # e.g. a redundant arm's criterion: its own fit
        key = {**key, "kind": kind.name, **kind.store_context()}
    if cache:
        model = load_model(key)
        if model is not None:
            if progress:
                progress(model_fit_ticks(quick))
            return model
    model, _ = fit_error_model(ws, n_random=min(n_random, 20_000), seed=seed, progress=progress, kind=kind,
                               **(QUICK_MODEL_GRID if quick else {}))
    if cache:
        store_model(key, model)
    return model


@dataclass
class Optimum:
    """What :func:`find_optimum` found: the chosen configuration, the candidate rows and the summary.

    ``rows`` are :func:`candidate_table` rows with a ``note`` column (``CHOSEN``, ``rounded
    continuous optimum``); ``summary`` is one line describing the search (for a budget: the
    continuous and the equal-resolution optimum and their predicted errors).
    """

    model: ErrorModel
    best: tuple
    rows: list
    summary: str

    COLUMNS = ("ID", "n", "r_w", "r_theta", "r_A", "bits_per_neuron", "bytes_5_1", "image_bytes", "flash_bytes",
               "predicted_e_max_mm", "measured_e_max_mm", "certified_e_bound_mm", "feasible", "pareto", "note")

    def model_line(self) -> str:
        """The fitted model (5.2) with its constants, one line."""
        m = self.model
        return (f"model: e = {m.C:.4g} n^{m.b:.3f} + {m.k_w:.4g} 2^-r_w + "
                f"{m.k_theta:.4g} 2^-r_theta + {m.k_A:.4g} 2^-r_A / n  (mm)")

    def title(self) -> str:
        """Summary and model line: the heading of the candidate table."""
        return self.summary + "\n" + self.model_line()

    def to_dict(self) -> dict:
        return {"summary": self.summary, "model": self.model.to_dict(), "chosen": list(self.best),
                "candidates": self.rows}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1) + "\n"


def _budget_summary(budget_bytes: float, c: dict, e: dict) -> str:
    return (f"budget {budget_bytes:.6g} bytes: continuous optimum n={c['n']:.2f} r_w={c['r_w']:.2f} "
            f"r_theta={c['r_theta']:.2f} r_A={c['r_A']:.2f} (predicted {c['e_max_mm']:.4f} mm); "
            f"equal resolution n={e['n']:.2f} r={e['r_w']:.2f} (predicted {e['e_max_mm']:.4f} mm, "
            f"{e['e_max_mm'] / c['e_max_mm']:.3f}x)")


def find_optimum(ws: Workspace, model: ErrorModel, budget_bytes: float | None = None, tolerance_mm: float | None = None,
             n_random: int = 100_000, seed: int = 0, n_cap: int = N_CAP, image_bytes=None,
             progress=None, cost=None, max_bytes=None, kind=None) -> Optimum:
    """The best configuration for a storage budget, or the smallest one meeting a tolerance.

    Exactly one of ``budget_bytes`` (:func:`optimise_budget`) and ``tolerance_mm``
    (:func:`optimise_tolerance`) is given.  ``image_bytes(config)`` fills the image-bytes
    column (default: the (5.1) bytes); ``cost(config)``, bytes, is what a budget counts
    (default the (5.1) bytes; ``fpsom optimize`` passes the flash image:
    :class:`firmware_model.budget.FlashCost`), shown as ``flash_bytes``.  ``max_bytes`` (a tolerance, with
    ``image_bytes``): no configuration with more image bytes is measured; ``best`` is None if none within it
    is certified.
    """
    if (budget_bytes is None) == (tolerance_mm is None):
        raise ValueError("give exactly one of a storage budget or an error tolerance")
    notes = {}
    if budget_bytes is not None:
        res = optimise_budget(ws, model, budget_bytes, n_random, seed, progress=progress, cost=cost, kind=kind)
        rows = candidate_table(model, res["candidates"], res["measured"], budget_bits=budget_bytes * 8,
                               image_bytes=image_bytes, cost=cost)
        notes[res["rounded"]] = "rounded continuous optimum"
        summary = _budget_summary(budget_bytes, res["continuous"], res["equal"]) + (
            f"; chosen: measured e_max {res['measured'][res['best']]['e_max_mm']:.4f} mm, certified e_bound "
            f"{res['measured'][res['best']]['e_bound_mm']:.4f} mm")
    else:
        res = optimise_tolerance(ws, model, tolerance_mm, n_random, seed, n_cap=n_cap, progress=progress,
                                 max_bytes=max_bytes, image_bytes=image_bytes, kind=kind)
        rows = candidate_table(model, res["candidates"], res["measured"], tolerance_mm=tolerance_mm,
                               image_bytes=image_bytes, cost=cost)
        summary = (f"tolerance {tolerance_mm:g} mm: smallest configuration whose certified bound e_bound meets it "
                   f"(docs/certify.md)")
    best = res["best"]
    if best is not None:
        notes[best] = (notes.get(best, "") + "; " if best in notes else "") + "CHOSEN"
    for r in rows:
        r["note"] = notes.get((r["n"], r["r_w"], r["r_theta"], r["r_A"]), "")
    return Optimum(model, best, rows, summary)
