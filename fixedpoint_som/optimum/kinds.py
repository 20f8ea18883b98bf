"""Choosing the table kind: per-kind error models from isolating measurements, and the measured choice.

Every function takes table kinds as :class:`fixedpoint_som.kinds.TableKind` objects (their
members build, measure, certify and cost a table).  For a vertex kind the error model is the counterpart of (5.2):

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

FIT_NS = (4, 6, 8, 12, 16)
RES_N = 16
RES_R = (7, 9, 11)
R_W = 16                       # the input format of a vertex kind (not stored: costs no flash)
R_THETA = tuple(range(6, 17))
R_A = tuple(range(4, 13))


@dataclass
class KindModel:
    kind: object       # the TableKind
    C: float
    b: float
    K_theta: float
    K_A: float

    def e_la(self, n: float) -> float:
        return self.C * n ** self.b

    def e_max(self, n, r_theta, r_A=0) -> float:
        return self.e_la(n) + self.K_theta * 2.0 ** -r_theta + (self.K_A * 2.0 ** -r_A if self.kind.uses_r_A else 0)


def kind_model(ws, kind, n_random: int = 20_000, seed: int = 0, cache: bool = True) -> KindModel:
    """:func:`fit_kind_model`, read from / written to the on-disk cache of fitted models (with ``cache``;
    :mod:`fixedpoint_som.optimum.cache`: keyed by workspace, arm, protocol, kind and grid)."""
    from .cache import kind_model_key, load_fields, store_fields
    key = kind_model_key(ws, kind.name, n_random, seed, {"fit_ns": list(FIT_NS), "res_n": RES_N,
                                                         "res_r": list(RES_R), "r_w": R_W})
    d = load_fields(key) if cache else None
    if d is not None and set(d) == {"C", "b", "K_theta", "K_A"}:
        return KindModel(kind, **{k: float(v) for k, v in d.items()})
    m = fit_kind_model(ws, kind, n_random, seed)
    if cache:
        store_fields(key, {"C": m.C, "b": m.b, "K_theta": m.K_theta, "K_A": m.K_A})
    return m


def fit_kind_model(ws, kind, n_random: int = 20_000, seed: int = 0) -> KindModel:
    """A vertex kind's error model from isolating measurements (module docstring)."""
    e = [kind.evaluate(kind.build_float(ws, n), n_random=n_random, seed=seed)["e_la_max_mm"] for n in FIT_NS]
    fit = fit_power_law(list(FIT_NS), e)
    la = kind.evaluate(kind.build_float(ws, RES_N), n_random=n_random, seed=seed)["e_la_max_mm"]
    kt, ka = 0.0, 0.0
    for r in RES_R:   # r_theta varies with r_A fine (and the other way round): each isolates one width
        ex = kind.evaluate(kind.build(ws, RES_N, R_W, r, 14), n_random=n_random, seed=seed)
        kt = max(kt, (ex["e_max_mm"] - la) * 2.0 ** r)
        if kind.uses_r_A:
            ex = kind.evaluate(kind.build(ws, RES_N, R_W, 16, r), n_random=n_random, seed=seed)
            ka = max(ka, (ex["e_max_mm"] - la) * 2.0 ** r)
    return KindModel(kind, fit["C"], fit["b"], max(kt, 0.0), max(ka, 0.0))


def kind_tolerance(ws, kind, tolerance_mm: float, n_random: int = 100_000, seed: int = 0,
                   model: KindModel | None = None, n_cap: int = 64, certified: bool = True,
                   max_bytes: float | None = None) -> dict:
    """The smallest vertex-kind table (bitpacked bytes) whose certified bound e_bound <= ``tolerance_mm``.

    The model proposes, per n near its smallest feasible n, the cheapest (r_theta, r_A); each is
    measured, r_theta (then r_A) is raised until the measured e_max meets the tolerance, then each
    width is lowered by one while the measured e_max still meets it.  The measured candidates that
    meet it are then certified in increasing bytes (:func:`_certified_choice`), as the llm table's
    tolerance is (:func:`fixedpoint_som.optimum.optimise_tolerance`); ``certified=False``: by the
    measured e_max alone.  Returns the best row and every measured row (``met`` False with the
    closest when none met it).  ``max_bytes`` (another kind's certified table, :func:`choose_kind`): no
    candidate with more image bytes is certified, and no n whose every configuration has more is measured,
    so the result is the same whenever it has at most ``max_bytes`` (``best`` None otherwise).
    """
    model = model or kind_model(ws, kind, seed=seed)
    rows = []
    ras = R_A if kind.uses_r_A else (0,)
    for n in tolerance_ns(model, tolerance_mm, n_cap):
        if max_bytes is not None and kind.image_bytes(n, R_W, R_THETA[0], ras[0]) > max_bytes:
            continue           # every configuration of this n (widths >= the smallest) has more bytes
        best_cfg = None
        for r_A in ras:
            for r_theta in R_THETA:
                if model.e_max(n, r_theta, r_A) <= tolerance_mm:
                    cfg = (r_theta, r_A)
                    b = kind.image_bytes(n, R_W, r_theta, r_A)
                    if best_cfg is None or b < best_cfg[0]:
                        best_cfg = (b, cfg)
                    break
        if best_cfg is None:
            continue
        r_theta, r_A = best_cfg[1]

        def measure(r_theta, r_A):
            tb = kind.build(ws, n, R_W, r_theta, max(r_A, 2))
            e = kind.evaluate(tb, n_random=n_random, seed=seed)["e_max_mm"]
            rows.append({"kind": kind.name, "n": n, "r_w": R_W, "r_theta": r_theta,
                         "r_A": r_A if kind.uses_r_A else None, "storage_bits": tb.storage_bits,
                         "image_bytes": kind.image_bytes(n, R_W, r_theta, r_A), "e_max_mm": e,
                         "model_mm": model.e_max(n, r_theta, r_A)})
            return e
        while True:      # up until the measured error meets the tolerance
            e = measure(r_theta, r_A)
            if e <= tolerance_mm or r_theta >= R_THETA[-1]:
                break
            if kind.uses_r_A and r_A < r_theta - 2:
                r_A += 1
            else:
                r_theta += 1
        while e <= tolerance_mm:   # then down, one width at a time, while it still meets it (measured)
            if kind.uses_r_A and r_A > R_A[0] and measure(r_theta, r_A - 1) <= tolerance_mm:
                r_A -= 1
            elif r_theta > R_THETA[0] and measure(r_theta - 1, r_A) <= tolerance_mm:
                r_theta -= 1
            else:
                break
    best = _certified_choice(ws, kind, tolerance_mm, rows, n_random, seed, model, max_bytes) if certified else None
    met = [r for r in rows if r["e_max_mm"] <= tolerance_mm]
    if not certified and met:
        best = min(met, key=lambda r: (r["image_bytes"], r["e_max_mm"]))
    ok = best is not None
    if best is None and max_bytes is None:
        best = min(rows, key=lambda r: r["e_max_mm"]) if rows else None
    return {"kind": kind.name, "model": model, "best": best, "met": ok, "rows": rows}


def tolerance_ns(model: KindModel, tolerance_mm: float, n_cap: int = 64) -> range:
    """The grids :func:`kind_tolerance` searches: around the smallest n whose e_LA (model) is below 0.85 x the tolerance."""
    n0 = 2
    while n0 < n_cap and model.e_la(n0) > 0.85 * tolerance_mm:
        n0 += 1
    return range(max(2, n0 - 1), min(n_cap, n0 + 4) + 1)


def kind_tolerance_floor(kind, model: KindModel, tolerance_mm: float, n_cap: int = 64) -> int:
    """The fewest image bytes of the configurations the model proposes first for ``tolerance_mm`` (per n of
    :func:`tolerance_ns`, the cheapest widths it predicts meet it): the order :func:`choose_kind` tries kinds in."""
    best = None
    for n in tolerance_ns(model, tolerance_mm, n_cap):
        for r_A in (R_A if kind.uses_r_A else (0,)):
            for r_theta in R_THETA:
                if model.e_max(n, r_theta, r_A) <= tolerance_mm:
                    b = kind.image_bytes(n, R_W, r_theta, r_A)
                    best = b if best is None else min(best, b)
                    break
    return best if best is not None else 1 << 62


CERTIFY_TRIES = 8    # certificates computed per kind and tolerance at most


def _certified_choice(ws, kind, tolerance_mm, rows, n_random, seed, model, max_bytes=None):
    """The fewest-bytes table whose *certified* bound meets the tolerance (docs/certify.md section 9), or None.

    Candidates in increasing bytes: every measured row whose e_max meets it (e_bound >= e_max, so
    only these can), and each with r_theta (r_A) one and two widths finer; each is measured and
    certified in turn (at most ``CERTIFY_TRIES`` certificates); the first whose bound meets it wins.
    """
    seen = {(r["n"], r["r_theta"], r["r_A"]) for r in rows}
    cands = []
    for r in rows:
        if r["e_max_mm"] > tolerance_mm:
            continue
        cands.append(r)
        for d in (1, 2):
            for dt, da in ((d, 0), (0, d)) if kind.uses_r_A else ((d, 0),):
                key = (r["n"], min(r["r_theta"] + dt, R_THETA[-1]), None if r["r_A"] is None else r["r_A"] + da)
                if key not in seen:
                    seen.add(key)
                    cands.append({"kind": kind.name, "n": key[0], "r_w": R_W, "r_theta": key[1], "r_A": key[2],
                                  "image_bytes": kind.image_bytes(key[0], R_W, key[1], key[2] or 0)})
    cands.sort(key=lambda r: (r["image_bytes"], r.get("e_max_mm", 0.0)))
    tries = 0
    for r in cands:
        if tries >= CERTIFY_TRIES or (max_bytes is not None and r["image_bytes"] > max_bytes):
            break      # in increasing bytes: the rest cannot beat max_bytes either
        tb = kind.build(ws, r["n"], R_W, r["r_theta"], max(r["r_A"] or 0, 2))
        if "e_max_mm" not in r:        # a finer neighbour: measured first (only then certified)
            r.update({"storage_bits": tb.storage_bits, "e_max_mm": kind.evaluate(tb, n_random=n_random,
                                                                                   seed=seed)["e_max_mm"],
                      "model_mm": model.e_max(r["n"], r["r_theta"], r["r_A"] or 0)})
            rows.append(r)
            if r["e_max_mm"] > tolerance_mm:
                continue
        tries += 1
        r["e_bound_mm"] = kind.certify(tb, joint=False).bound * 1000.0
        if r["e_bound_mm"] <= tolerance_mm:
            return r
    return None


def kind_budget(ws, kind, budget_bytes: float, n_random: int = 100_000, seed: int = 0,
                model: KindModel | None = None, n_cap: int = 64, certified: bool = True) -> dict:
    """The measured best e_max of a vertex kind within ``budget_bytes`` (bitpacked image bytes).

    Per n the model's best (r_theta, r_A) that fits the budget is measured; the smallest
    measured e_max wins, and its certified bound e_bound_mm is computed (``certified``).
    ``best`` is None when no table of the kind fits.
    """
    model = model or kind_model(ws, kind, seed=seed)
    cands = []
    for n in range(2, n_cap + 1):
        best = None
        for r_A in (R_A if kind.uses_r_A else (0,)):
            for r_theta in R_THETA:
                b = kind.image_bytes(n, R_W, r_theta, r_A)
                if b <= budget_bytes:
                    e = model.e_max(n, r_theta, r_A)
                    if best is None or e < best[0]:
                        best = (e, n, r_theta, r_A)
        if best is not None:
            cands.append(best)
    cands.sort()
    rows = []
    for _, n, r_theta, r_A in cands[:4]:
        tb = kind.build(ws, n, R_W, r_theta, max(r_A, 2))
        e = kind.evaluate(tb, n_random=n_random, seed=seed)["e_max_mm"]
        rows.append({"kind": kind.name, "n": n, "r_w": R_W, "r_theta": r_theta, "r_A": r_A if kind.uses_r_A else None,
                     "storage_bits": tb.storage_bits, "image_bytes": kind.image_bytes(n, R_W, r_theta, r_A),
                     "e_max_mm": e, "model_mm": model.e_max(n, r_theta, r_A)})
    best = min(rows, key=lambda r: r["e_max_mm"]) if rows else None
    if best is not None and certified:   # the chosen table's certified bound beside its e_max (as for llm)
        tb = kind.build(ws, best["n"], R_W, best["r_theta"], max(best["r_A"] or 0, 2))
        best["e_bound_mm"] = kind.certify(tb, joint=False).bound * 1000.0
    return {"kind": kind.name, "model": model, "best": best, "met": best is not None, "rows": rows}


# ------------------------------------------------------------------- every kind on one set of axes

def llm_choice(ws, kind, budget_bytes, tolerance_mm, n_random, seed, quick_model, progress, model=None,
               max_bytes=None, builds: bool = False):
    """The paper's table's best configuration by its own model (5.2)/(5.3) (:func:`fixedpoint_som.optimum.find_optimum`),
    costed as ``kind.image_bytes`` (the bitpacked/32 image), in the rows of :func:`choose_kind`.  ``max_bytes``
    (a tolerance): as :func:`kind_tolerance`'s.  ``builds``: the tables are ``kind``'s own (its ``build_float``,
    ``quantise``, ``build``: e.g. a redundant arm's k-joint table of one criterion), not the converged table."""
    from .optimise import find_optimum, fit_model
    mine = kind if builds else None
    model = model or fit_model(ws, n_random, seed, quick_model, progress=progress, kind=mine)
    opt = find_optimum(ws, model, budget_bytes, tolerance_mm, n_random, seed,
                       image_bytes=lambda c: kind.image_bytes(*c), progress=progress,
                       max_bytes=max_bytes if tolerance_mm is not None else None, kind=mine)
    if opt.best is None:
        rows = [{"kind": kind.name, "n": r["n"], "r_w": r["r_w"], "r_theta": r["r_theta"], "r_A": r["r_A"],
                 "storage_bits": int(r["bytes_5_1"] * 8), "image_bytes": kind.image_bytes(r["n"], r["r_w"],
                                                                                         r["r_theta"], r["r_A"]),
                 "e_max_mm": r["measured_e_max_mm"]} for r in opt.rows if r.get("measured_e_max_mm") is not None]
        return {"kind": kind.name, "model": model, "best": None, "met": False, "rows": rows, "optimum": opt}
    n, r_w, r_theta, r_A = opt.best
    chosen = next(r for r in opt.rows if "CHOSEN" in r["note"])
    e = chosen["measured_e_max_mm"]
    rows = [{"kind": kind.name, "n": r["n"], "r_w": r["r_w"], "r_theta": r["r_theta"], "r_A": r["r_A"],
             "storage_bits": int(r["bytes_5_1"] * 8), "image_bytes": kind.image_bytes(r["n"], r["r_w"], r["r_theta"],
                                                                                     r["r_A"]),
             "e_max_mm": r["measured_e_max_mm"]} for r in opt.rows if r.get("measured_e_max_mm") is not None]
    met = e is not None and (tolerance_mm is None or e <= tolerance_mm)
    best = {"kind": kind.name, "n": n, "r_w": r_w, "r_theta": r_theta, "r_A": r_A,
            "storage_bits": int(chosen["bytes_5_1"] * 8), "image_bytes": kind.image_bytes(n, r_w, r_theta, r_A),
            "e_max_mm": e, "e_bound_mm": chosen.get("certified_e_bound_mm")}
    return {"kind": kind.name, "model": model, "best": best, "met": met, "rows": rows, "optimum": opt}


def choose_kind(ws, kinds, budget_bytes: float | None = None, tolerance_mm: float | None = None,
                n_random: int = 100_000, seed: int = 0, quick_model: bool = False, instructions=None,
                progress=None, models: dict | None = None, max_instructions: int | None = None,
                worst_instructions=None) -> dict:
    """The best kind and resolutions for a flash budget (smallest measured e_max) or a tolerance (fewest bytes).

    ``kinds``: :class:`fixedpoint_som.kinds.TableKind` objects.  Each is optimised by its own
    ``optimise`` (llm: (5.2)/(5.3), :func:`llm_choice`; vertex kinds: :func:`kind_tolerance` /
    :func:`kind_budget`); bytes are each kind's ``image_bytes`` (the bitpacked/32 image).
    ``instructions(table) -> int`` (e.g. a target's instruction count of its C, native layout) fills the
    ``target_instructions`` column.
    Returns {"rows": one per kind, the best of each, ranked (the chosen first; every other kind's
    best is its runner-up, its note says by how much it loses), "chosen": the winning row or None,
    "measured": every measured row}.  ``progress(1)`` is called once per kind, when it is optimised.
    ``models`` (kind name -> fitted model) is read and filled, so a second call reuses the fits.
    ``max_instructions`` K with ``worst_instructions(table) -> (count, certified)`` (instructions per lookup on
    the target: :func:`firmware_model.kinds.worst_instructions`) is a constraint: a kind whose best table
    needs more than K does not meet it (its row says so; the count fills ``instructions``, ``certified`` says
    whether it is a certified worst case); the kind's other tables are not searched for fewer instructions.
    A tolerance tries the kinds in the order of their model's cheapest proposal (``tolerance_floor``) and
    bounds each later kind's search by the fewest bytes certified so far (``optimise(max_bytes=...)``): a
    kind that cannot beat it is not measured, and its row says so.
    """
    models = {} if models is None else models
    if (budget_bytes is None) == (tolerance_mm is None):
        raise ValueError("give exactly one of a storage budget or an error tolerance")
    order = list(kinds)
    if tolerance_mm is not None:
        # the kinds in the order of their model's cheapest proposal; each after the first searches only tables
        # no larger than the smallest certified so far (the others cannot be chosen: the choice is the same)
        floor = {}
        for kind in kinds:
            models[kind.name], floor[kind.name] = kind.tolerance_floor(ws, tolerance_mm, n_random, seed,
                                                                       models.get(kind.name), quick_model)
        order.sort(key=lambda k: floor[k.name])
    per = {}
    incumbent = None
    for kind in order:
        res = kind.optimise(ws, budget_bytes, tolerance_mm, n_random, seed, model=models.get(kind.name),
                            quick_model=quick_model, progress=None, max_bytes=incumbent)   # one tick per kind, below
        models[kind.name] = res["model"]
        if progress:
            progress(1)
        if incumbent is not None and res["best"] is None:
            res["pruned"] = incumbent
        if max_instructions is not None and res["best"] is not None:
            b = res["best"]
            b["instructions"], b["certified"] = worst_instructions(kind.build(ws, b["n"], b["r_w"], b["r_theta"],
                                                                              b["r_A"] or 2))
            if b["instructions"] > max_instructions:
                res["met"], res["too_slow"] = False, True
        if tolerance_mm is not None and res["met"] and res["best"] is not None:
            b = res["best"]["image_bytes"]
            incumbent = b if incumbent is None else min(incumbent, b)
        per[kind.name] = (kind, res)
    per = [per[k.name] for k in kinds]
    rows = []
    for kind, res in per:
        b = res["best"]
        if b is None:
            note = ("no table of this kind fits the budget" if budget_bytes is not None else
                    f"no candidate of this kind within its widths and n <= 64 reaches {tolerance_mm:g} mm")
            if res.get("pruned") is not None:
                note = (f"not chosen: searched only up to {res['pruned']} bytes (the smallest table certified before "
                        f"it), where none meets {tolerance_mm:g} mm; its model's cheapest proposal has "
                        f"{floor[kind.name]} bytes")
            rows.append({"kind": kind.name, "met": False, "note": note})
            continue
        row = dict(b)
        row["met"] = res["met"]
        if instructions is not None:
            row["target_instructions"] = instructions(kind.build(ws, row["n"], row["r_w"], row["r_theta"],
                                                             row["r_A"] or 2))
        rows.append(row)
    ok = [r for r in rows if r.get("met") and r.get("e_max_mm") is not None]
    if tolerance_mm is not None:
        rank = sorted(ok, key=lambda r: (r["image_bytes"], r["e_max_mm"]))
    else:
        rank = sorted(ok, key=lambda r: (r["e_max_mm"], r["image_bytes"]))
    chosen = rank[0] if rank else None
    for r in rows:
        if r.get("note"):
            continue
        if r is chosen:
            r["note"] = "CHOSEN: " + ("fewest flash bytes" if tolerance_mm is not None else "smallest e_max")
        elif not r.get("met") and r.get("instructions", -1) > (max_instructions if max_instructions is not None
                                                                  else 1 << 62):
            r["note"] = (f"runner-up: {r['instructions']} instructions per lookup "
                         f"({'certified worst case' if r['certified'] else 'largest measured'}) > {max_instructions}")
        elif not r.get("met"):
            r["note"] = "runner-up: does not meet it"
        elif tolerance_mm is not None:
            r["note"] = f"runner-up: {r['image_bytes'] / chosen['image_bytes']:.3g}x the chosen's bytes"
        else:
            r["note"] = f"runner-up: {r['e_max_mm'] / chosen['e_max_mm']:.3g}x the chosen's e_max"
    rows = rank + [r for r in rows if r not in rank]
    measured = [m for _, res in per for m in res["rows"]]
    return {"rows": rows, "chosen": chosen, "measured": measured, "per_kind": [res for _, res in per]}


def kinds_pareto(ws, kinds, n_random: int = 20_000, seed: int = 0, quick: bool = False) -> list[dict]:
    """Measured (bitpacked image bytes, e_max) of each kind's ``pareto_grid`` of configurations, with the Pareto flag.

    ``kinds``: :class:`fixedpoint_som.kinds.TableKind` objects; ``quick``: every other n.  A
    configuration a kind refuses (e.g. fewer position codes than cells) is left out.
    """
    rows = []
    for kind in kinds:
        g = kind.pareto_grid
        ns = g["n"][::2] if quick else g["n"]
        for n in ns:
            for r_w in g["r_w"]:
                for r_theta in g["r_theta"]:
                    for r_A in g["r_A"]:
                        try:
                            tb = kind.build(ws, n, r_w, r_theta, r_A or 2)
                        except ValueError:
                            continue
                        e = kind.evaluate(tb, n_random=n_random, seed=seed)["e_max_mm"]
                        rows.append({"kind": kind.name, "n": n, "r_w": r_w, "r_theta": r_theta,
                                     "r_A": r_A if kind.uses_r_A else None,
                                     "image_bytes": kind.image_bytes(n, r_w, r_theta, r_A), "e_max_mm": e})
    for kind in kinds:
        mine = sorted((r for r in rows if r["kind"] == kind.name), key=lambda r: (r["image_bytes"], r["e_max_mm"]))
        best = float("inf")
        for r in mine:
            r["pareto"] = r["e_max_mm"] < best
            best = min(best, r["e_max_mm"])
    return rows


def cheapest_meeting(rows, kind: str, tolerance_mm: float):
    """The row of kind ``kind`` (a name) with the fewest bytes whose measured e_max meets ``tolerance_mm`` (or None)."""
    ok = [r for r in rows if r["kind"] == kind and r["e_max_mm"] <= tolerance_mm]
    return min(ok, key=lambda r: (r["image_bytes"], r["e_max_mm"])) if ok else None
