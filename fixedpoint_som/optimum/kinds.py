"""Choosing the table kind: per-kind error models from isolating measurements, and the measured choice.

For a vertex kind (``fixedpoint_som.table.kinds``) the error model is the counterpart of (5.2):

    e_max(n, r_theta, r_A) ~ e_LA(n) + e_RES(r_theta, r_A),   e_LA(n) = C n^b  (4.3, 4.4)

``e_LA`` is fitted (:func:`fixedpoint_som.measure.fit_power_law`) on the unquantised kind
(isolating the grid); ``e_RES`` = K_theta 2^-r_theta (+ K_A 2^-r_A for blend and curvature) from tables on a
fine grid at a few resolutions (isolating the codes), K the largest measured ratio.  The model
only proposes candidates: every configuration reported was measured under the protocol, and a
tolerance is met only by a measured e_max (never by the model).
"""
from __future__ import annotations

from dataclasses import dataclass

from fixedpoint_som.measure.fit import fit_power_law
from fixedpoint_som.table.kinds import (
    CORRECTED,
    VERTEX_KINDS,
    build_kind_table,
    build_vertex_float,
    evaluate_vertex,
    get_kind,
)

FIT_NS = (4, 6, 8, 12, 16)
RES_N = 16
RES_R = (7, 9, 11)
R_W = 16                       # the input format of a vertex kind (not stored: costs no flash)
R_THETA = tuple(range(6, 17))
R_A = tuple(range(4, 13))


@dataclass
class KindModel:
    kind: str
    C: float
    b: float
    K_theta: float
    K_A: float

    def e_la(self, n: float) -> float:
        return self.C * n ** self.b

    def e_max(self, n, r_theta, r_A=0) -> float:
        return self.e_la(n) + self.K_theta * 2.0 ** -r_theta + (self.K_A * 2.0 ** -r_A if self.kind in CORRECTED else 0)


def fit_kind_model(ws, kind: str, n_random: int = 20_000, seed: int = 0) -> KindModel:
    """The vertex kind's error model from isolating measurements (module docstring)."""
    if kind not in VERTEX_KINDS:
        raise ValueError(f"fit_kind_model takes a vertex kind ({', '.join(VERTEX_KINDS)}), not {kind!r}")
    e = [evaluate_vertex(build_vertex_float(ws, kind, n), n_random=n_random, seed=seed)["e_la_max_mm"]
         for n in FIT_NS]
    fit = fit_power_law(list(FIT_NS), e)
    la = evaluate_vertex(build_vertex_float(ws, kind, RES_N), n_random=n_random, seed=seed)["e_la_max_mm"]
    kt, ka = 0.0, 0.0
    for r in RES_R:   # r_theta varies with r_A fine (and the other way round): each isolates one width
        ex = evaluate_vertex(build_kind_table(ws, kind, RES_N, R_W, r, 14), n_random=n_random, seed=seed)
        kt = max(kt, (ex["e_max_mm"] - la) * 2.0 ** r)
        if kind in CORRECTED:
            ex = evaluate_vertex(build_kind_table(ws, kind, RES_N, R_W, 16, r), n_random=n_random, seed=seed)
            ka = max(ka, (ex["e_max_mm"] - la) * 2.0 ** r)
    return KindModel(kind, fit["C"], fit["b"], max(kt, 0.0), max(ka, 0.0))


def _image_bytes(kind, n, r_w, r_theta, r_A):
    """Bitpacked flash bytes: (5.1) or its counterpart rounded up to 32-bit words."""
    bits = get_kind(kind).storage_bits(n, r_w, r_theta, r_A)
    return -(-int(bits) // 32) * 4


def kind_tolerance(ws, kind: str, tolerance_mm: float, n_random: int = 100_000, seed: int = 0,
                   model: KindModel | None = None, n_cap: int = 64, certified: bool = True) -> dict:
    """The smallest vertex-kind table (bitpacked bytes) whose certified bound e_bound <= ``tolerance_mm``.

    The model proposes, per n near its smallest feasible n, the cheapest (r_theta, r_A); each is
    measured, r_theta (then r_A) is raised until the measured e_max meets the tolerance, then each
    width is lowered by one while the measured e_max still meets it.  The measured candidates that
    meet it are then certified in increasing bytes (:func:`_certified_choice`), as the llm table's
    tolerance is (:func:`fixedpoint_som.optimum.optimise_tolerance`); ``certified=False``: by the
    measured e_max alone.  Returns the best row and every measured row (``met`` False with the
    closest when none met it).
    """
    model = model or fit_kind_model(ws, kind, seed=seed)
    n0 = 2
    while n0 < n_cap and model.e_la(n0) > 0.85 * tolerance_mm:
        n0 += 1
    rows = []
    for n in range(max(2, n0 - 1), min(n_cap, n0 + 4) + 1):
        ras = R_A if kind in CORRECTED else (0,)
        best_cfg = None
        for r_A in ras:
            for r_theta in R_THETA:
                if model.e_max(n, r_theta, r_A) <= tolerance_mm:
                    cfg = (r_theta, r_A)
                    b = _image_bytes(kind, n, R_W, r_theta, r_A)
                    if best_cfg is None or b < best_cfg[0]:
                        best_cfg = (b, cfg)
                    break
        if best_cfg is None:
            continue
        r_theta, r_A = best_cfg[1]

        def measure(r_theta, r_A):
            tb = build_kind_table(ws, kind, n, R_W, r_theta, max(r_A, 2))
            e = evaluate_vertex(tb, n_random=n_random, seed=seed)["e_max_mm"]
            rows.append({"kind": kind, "n": n, "r_w": R_W, "r_theta": r_theta,
                         "r_A": r_A if kind in CORRECTED else None, "storage_bits": tb.storage_bits,
                         "image_bytes": _image_bytes(kind, n, R_W, r_theta, r_A), "e_max_mm": e,
                         "model_mm": model.e_max(n, r_theta, r_A)})
            return e
        while True:      # up until the measured error meets the tolerance
            e = measure(r_theta, r_A)
            if e <= tolerance_mm or r_theta >= R_THETA[-1]:
                break
            if kind in CORRECTED and r_A < r_theta - 2:
                r_A += 1
            else:
                r_theta += 1
        while e <= tolerance_mm:   # then down, one width at a time, while it still meets it (measured)
            if kind in CORRECTED and r_A > R_A[0] and measure(r_theta, r_A - 1) <= tolerance_mm:
                r_A -= 1
            elif r_theta > R_THETA[0] and measure(r_theta - 1, r_A) <= tolerance_mm:
                r_theta -= 1
            else:
                break
    best = _certified_choice(ws, kind, tolerance_mm, rows, n_random, seed, model) if certified else None
    met = [r for r in rows if r["e_max_mm"] <= tolerance_mm]
    if not certified and met:
        best = min(met, key=lambda r: (r["image_bytes"], r["e_max_mm"]))
    ok = best is not None
    if best is None:
        best = min(rows, key=lambda r: r["e_max_mm"]) if rows else None
    return {"kind": kind, "model": model, "best": best, "met": ok, "rows": rows}


CERTIFY_TRIES = 8    # certificates computed per kind and tolerance at most


def _certified_choice(ws, kind, tolerance_mm, rows, n_random, seed, model):
    """The fewest-bytes table whose *certified* bound meets the tolerance (docs/certify.md section 9), or None.

    Candidates in increasing bytes: every measured row whose e_max meets it (e_bound >= e_max, so
    only these can), and each with r_theta (r_A) one and two widths finer; each is measured and
    certified in turn (at most ``CERTIFY_TRIES`` certificates); the first whose bound meets it wins.
    """
    from fixedpoint_som.certify import certify
    seen = {(r["n"], r["r_theta"], r["r_A"]) for r in rows}
    cands = []
    for r in rows:
        if r["e_max_mm"] > tolerance_mm:
            continue
        cands.append(r)
        for d in (1, 2):
            for dt, da in ((d, 0), (0, d)) if kind in CORRECTED else ((d, 0),):
                key = (r["n"], min(r["r_theta"] + dt, R_THETA[-1]), None if r["r_A"] is None else r["r_A"] + da)
                if key not in seen:
                    seen.add(key)
                    cands.append({"kind": kind, "n": key[0], "r_w": R_W, "r_theta": key[1], "r_A": key[2],
                                  "image_bytes": _image_bytes(kind, key[0], R_W, key[1], key[2] or 0)})
    cands.sort(key=lambda r: (r["image_bytes"], r.get("e_max_mm", 0.0)))
    tries = 0
    for r in cands:
        if tries >= CERTIFY_TRIES:
            break
        tb = build_kind_table(ws, kind, r["n"], R_W, r["r_theta"], max(r["r_A"] or 0, 2))
        if "e_max_mm" not in r:        # a finer neighbour: measured first (only then certified)
            r.update({"storage_bits": tb.storage_bits, "e_max_mm": evaluate_vertex(tb, n_random=n_random,
                                                                                   seed=seed)["e_max_mm"],
                      "model_mm": model.e_max(r["n"], r["r_theta"], r["r_A"] or 0)})
            rows.append(r)
            if r["e_max_mm"] > tolerance_mm:
                continue
        tries += 1
        r["e_bound_mm"] = certify(tb).bound * 1000.0
        if r["e_bound_mm"] <= tolerance_mm:
            return r
    return None


def kind_budget(ws, kind: str, budget_bytes: float, n_random: int = 100_000, seed: int = 0,
                model: KindModel | None = None, n_cap: int = 64, certified: bool = True) -> dict:
    """The measured best e_max of a vertex kind within ``budget_bytes`` (bitpacked image bytes).

    Per n the model's best (r_theta, r_A) that fits the budget is measured; the smallest
    measured e_max wins, and its certified bound e_bound_mm is computed (``certified``).
    ``best`` is None when no table of the kind fits.
    """
    model = model or fit_kind_model(ws, kind, seed=seed)
    cands = []
    for n in range(2, n_cap + 1):
        best = None
        for r_A in (R_A if kind in CORRECTED else (0,)):
            for r_theta in R_THETA:
                b = _image_bytes(kind, n, R_W, r_theta, r_A)
                if b <= budget_bytes:
                    e = model.e_max(n, r_theta, r_A)
                    if best is None or e < best[0]:
                        best = (e, n, r_theta, r_A)
        if best is not None:
            cands.append(best)
    cands.sort()
    rows = []
    for _, n, r_theta, r_A in cands[:4]:
        tb = build_kind_table(ws, kind, n, R_W, r_theta, max(r_A, 2))
        e = evaluate_vertex(tb, n_random=n_random, seed=seed)["e_max_mm"]
        rows.append({"kind": kind, "n": n, "r_w": R_W, "r_theta": r_theta, "r_A": r_A if kind in CORRECTED else None,
                     "storage_bits": tb.storage_bits, "image_bytes": _image_bytes(kind, n, R_W, r_theta, r_A),
                     "e_max_mm": e, "model_mm": model.e_max(n, r_theta, r_A)})
    best = min(rows, key=lambda r: r["e_max_mm"]) if rows else None
    if best is not None and certified:   # the chosen table's certified bound beside its e_max (as for llm)
        from fixedpoint_som.certify import certify
        tb = build_kind_table(ws, kind, best["n"], R_W, best["r_theta"], max(best["r_A"] or 0, 2))
        best["e_bound_mm"] = certify(tb).bound * 1000.0
    return {"kind": kind, "model": model, "best": best, "met": best is not None, "rows": rows}


# ------------------------------------------------------------------- every kind on one set of axes

def llm_bitpacked_bytes(n, r_w, r_theta, r_A) -> int:
    """The llm table's bitpacked/32 image: (5.1) rounded up to 32-bit words."""
    return _image_bytes("llm", n, r_w, r_theta, r_A)


def _llm_choice(ws, budget_bytes, tolerance_mm, n_random, seed, quick_model, progress, model=None):
    from .optimise import find_optimum, fit_model
    model = model or fit_model(ws, n_random, seed, quick_model, progress=progress)
    opt = find_optimum(ws, model, budget_bytes, tolerance_mm, n_random, seed,
                       image_bytes=lambda c: llm_bitpacked_bytes(*c), progress=progress)
    n, r_w, r_theta, r_A = opt.best
    chosen = next(r for r in opt.rows if "CHOSEN" in r["note"])
    e = chosen["measured_e_max_mm"]
    rows = [{"kind": "llm", "n": r["n"], "r_w": r["r_w"], "r_theta": r["r_theta"], "r_A": r["r_A"],
             "storage_bits": int(r["bytes_5_1"] * 8), "image_bytes": llm_bitpacked_bytes(r["n"], r["r_w"],
                                                                                        r["r_theta"], r["r_A"]),
             "e_max_mm": r["measured_e_max_mm"]} for r in opt.rows if r.get("measured_e_max_mm") is not None]
    met = e is not None and (tolerance_mm is None or e <= tolerance_mm)
    best = {"kind": "llm", "n": n, "r_w": r_w, "r_theta": r_theta, "r_A": r_A,
            "storage_bits": int(chosen["bytes_5_1"] * 8), "image_bytes": llm_bitpacked_bytes(n, r_w, r_theta, r_A),
            "e_max_mm": e, "e_bound_mm": chosen.get("certified_e_bound_mm")}
    return {"kind": "llm", "model": model, "best": best, "met": met, "rows": rows, "optimum": opt}


def choose_kind(ws, kinds, budget_bytes: float | None = None, tolerance_mm: float | None = None,
                n_random: int = 100_000, seed: int = 0, quick_model: bool = False, instructions=None,
                progress=None, models: dict | None = None) -> dict:
    """The best kind and resolutions for a flash budget (smallest measured e_max) or a tolerance (fewest bytes).

    Each kind is optimised by its own model (llm: (5.2)/(5.3), :func:`fixedpoint_som.optimum.find_optimum`;
    vertex kinds: :func:`kind_tolerance` / :func:`kind_budget`); bytes are the bitpacked/32 image.
    ``instructions(table) -> int`` (e.g. the Cortex-M3 count of its C, native layout) fills a column.
    Returns {"rows": one per kind, "chosen": the winning row or None, "measured": every measured row}.
    ``progress(1)`` is called once per kind, when it is optimised.
    ``models`` (kind -> fitted model) is read and filled, so a second call reuses the fits.
    """
    models = {} if models is None else models
    if (budget_bytes is None) == (tolerance_mm is None):
        raise ValueError("give exactly one of a storage budget or an error tolerance")
    per = []
    for kind in kinds:
        if kind == "llm":
            res = _llm_choice(ws, budget_bytes, tolerance_mm, n_random, seed, quick_model, None,
                              models.get(kind))
        elif tolerance_mm is not None:
            res = kind_tolerance(ws, kind, tolerance_mm, n_random, seed, model=models.get(kind))
        else:
            res = kind_budget(ws, kind, budget_bytes, n_random, seed, model=models.get(kind))
        models[kind] = res["model"]
        if progress:
            progress(1)
        per.append(res)
    rows = []
    for res in per:
        b = res["best"]
        if b is None:
            rows.append({"kind": res["kind"], "met": False,
                         "note": "no table of this kind fits the budget" if budget_bytes is not None else
                         f"no candidate of this kind within its widths and n <= 64 reaches {tolerance_mm:g} mm"})
            continue
        row = dict(b)
        row["met"] = res["met"]
        if instructions is not None:
            tb = _build_any(ws, row)
            row["m3_instructions"] = instructions(tb)
        rows.append(row)
    ok = [r for r in rows if r.get("met") and r.get("e_max_mm") is not None]
    if tolerance_mm is not None:
        chosen = min(ok, key=lambda r: (r["image_bytes"], r["e_max_mm"])) if ok else None
    else:
        chosen = min(ok, key=lambda r: r["e_max_mm"]) if ok else None
    for r in rows:
        r["note"] = r.get("note", "") or ("CHOSEN" if r is chosen else ("" if r.get("met") else "does not meet it"))
    measured = [m for res in per for m in res["rows"]]
    return {"rows": rows, "chosen": chosen, "measured": measured, "per_kind": per}


def _build_any(ws, row):
    return build_kind_table(ws, row["kind"], row["n"], row["r_w"], row["r_theta"], row["r_A"] or 2)


# the grids of the Pareto plot (quick: fewer points)
PARETO_GRID = {
    "llm": {"n": (6, 8, 10, 14, 20, 28, 40), "r_w": (12, 14), "r_theta": (10, 12, 14), "r_A": (8, 10, 12)},
    "trilinear": {"n": (4, 6, 8, 10, 14, 20, 28, 40), "r_w": (16,), "r_theta": (10, 12, 14, 16), "r_A": (0,)},
    "blend": {"n": (2, 3, 4, 5, 6, 8, 10, 14), "r_w": (16,), "r_theta": (10, 12, 14, 16), "r_A": (6, 8, 10, 12)},
    "curvature": {"n": (2, 3, 4, 5, 6, 8, 10, 14), "r_w": (16,), "r_theta": (10, 12, 14, 16), "r_A": (4, 6, 8, 10)},
}


def kinds_pareto(ws, kinds=("llm", "trilinear", "blend", "curvature"), n_random: int = 20_000, seed: int = 0,
                 quick: bool = False) -> list[dict]:
    """Measured (bitpacked image bytes, e_max) of a grid of configurations per kind, with the Pareto flag."""
    rows = []
    for kind in kinds:
        g = PARETO_GRID[kind]
        ns = g["n"][::2] if quick else g["n"]
        for n in ns:
            for r_w in g["r_w"]:
                for r_theta in g["r_theta"]:
                    for r_A in g["r_A"]:
                        if kind == "llm" and (1 << r_w) < n:
                            continue
                        tb = build_kind_table(ws, kind, n, r_w, r_theta, r_A or 2)
                        from fixedpoint_som.measure import evaluate
                        e = evaluate(tb, n_random=n_random, seed=seed)["e_max_mm"]
                        rows.append({"kind": kind, "n": n, "r_w": r_w, "r_theta": r_theta,
                                     "r_A": r_A if get_kind(kind).uses_r_A else None,
                                     "image_bytes": _image_bytes(kind, n, r_w, r_theta, r_A), "e_max_mm": e})
    for kind in kinds:
        mine = sorted((r for r in rows if r["kind"] == kind), key=lambda r: (r["image_bytes"], r["e_max_mm"]))
        best = float("inf")
        for r in mine:
            r["pareto"] = r["e_max_mm"] < best
            best = min(best, r["e_max_mm"])
    return rows


def cheapest_meeting(rows, kind: str, tolerance_mm: float):
    """The row of ``kind`` with the fewest bytes whose measured e_max meets ``tolerance_mm`` (or None)."""
    ok = [r for r in rows if r["kind"] == kind and r["e_max_mm"] <= tolerance_mm]
    return min(ok, key=lambda r: (r["image_bytes"], r["e_max_mm"])) if ok else None
