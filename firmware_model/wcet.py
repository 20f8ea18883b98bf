"""Instructions per lookup on each target: median, mean and a worst case over every input code.

(This docstring describes the winner-search (llm) lookup; the vertex kinds, which index their cell
directly, have their own features and maximum in :class:`VertexFeatures`, fitted and checked the same
way by :func:`certify`.)

The lookup's path through the compiled code is decided by a few structural quantities of
its input code, all computable in Python from the table and the clamped code q:

* ``clamped`` and, per axis, ``neg_a`` / ``over_a``: the clamp of an out-of-range input;
* the winner search:
  - grid: per axis the walk's direction (``down_a``: q < W_a[start]) and its steps
    (``dsteps_a``, ``usteps_a``);
  - exact through the bucket index: ``cand`` = L - 1, the candidates after the first in q's
    bucket, and ``upd``, the strict improvements of the scan (``if (d < bd)``);
  - brute force: ``upd`` over all N prototypes;
* per joint row that can leave the code range, ``sat_lo_i`` / ``sat_hi_i``;
* a table built with obstacles: ``blocked``, the winner is a blocked neuron (``st |= BLOCKED``; the
  bitmap's test itself is on every path); its worst case adds the branch's cost when some neuron
  is blocked (a table whose neurons are all or none blocked takes one path: no feature).

The native and words layouts read a field in a fixed number of instructions; the bitpacked
layout's ``get_bits`` loops once per further image word a field straddles, a number fixed by
the field's bit position: ``xs`` (the search's reads of w), ``xw``, ``xt``, ``xa`` (the winner's
reads of w, Theta, A) count those passes; one that is the same for every neuron is part of
the fixed path.  The worst of the winner's reads is taken over every neuron.  When the
measured calls do not determine every cost (a rank-deficient fit) the worst case is not
certified.

Everything else is straight-line code, so the count is ``F + sum_k c_k f_k(q)`` with integer
costs.  :func:`certify` measures the count of every call in qemu on random in-range inputs,
every clamp path and adversarial inputs, fits the integer costs and checks the model is exact
on *every* measured call (``exact_fit``; a cost that no measured call exercises is reported
in ``unexercised`` and leaves the worst case uncertified).

Why the maximum over every input code is computed exactly (and where it is a bound): the
model is a sum of parts, and each part's maximum is found by enumeration, not sampling --

* the grid walk: its features depend on one axis's code only, so the search part is a sum of
  three per-axis functions; each is evaluated on *every* code 0 .. X of its axis and the
  three maxima are attained together (the axes are independent), so their sum is the exact
  maximum of the search part;
* the indexed search: the bucket of q fixes its candidate list, and a scan of L candidates
  takes ``cand = L - 1`` passes and ``upd <= L - 1`` improvements (``if (d < bd)`` at most once
  per pass); the part is maximised over *every* bucket with ``upd = cand``.  The longest list
  is exact; ``upd = cand`` is attained when some q of that bucket meets its candidates in
  decreasing distance, else it is an upper bound by at most ``upd``'s cost per candidate;
* brute force: ``upd <= N - 1``, the same bound;
* the clamp: the worst of the 26 clamp paths; per joint row, the worse of its saturation paths
  the table's data can take (grid search: decided exactly from every winner's box corners,
  :meth:`Features.saturation`, which also gives inputs taking them; else both sides, their costs
  measured on :func:`saturating_twin` where the table's own inputs do not saturate); bitpacked, the
  worst of the winner's reads over every neuron.

Adding the parts' maxima bounds the whole from above (a clamp puts q at 0 or X, which the walk's
enumeration covers; a saturation depends on the winner): the result is a worst case over
every input code.  It is checked against the largest count measured on the adversarial
inputs (the worst walk per axis; the longest buckets' points with the most improvements,
:func:`adversarial_inputs`) and on every other measured call: a model maximum below any
measured count leaves the worst case uncertified (it never happens when the fit is exact;
the check guards the maximisation itself).  ``adversarial_max`` is reported beside it.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import asdict, dataclass, field

import numpy as np

from . import targets
from .controller import STATUS_SATURATED, controller_view, joint
from .vectors import in_range_inputs


@dataclass
class LookupCost:
    """Instructions of ``NAME_lookup`` on one target."""

    target: str
    search: str
    calls: int                  # random in-range inputs measured
    median: float
    mean: float
    min: int
    max_random: int             # largest count on the random inputs
    wcet: int | None            # worst case over every input code (None: not certified)
    adversarial_max: int        # largest count measured on the adversarial inputs
    fixed: int                  # F: the in-range, unsaturated path without the search's variable part
    costs: dict                 # feature -> instructions
    exact_fit: bool             # the model reproduces every measured call
    unexercised: list = field(default_factory=list)   # features the code has but no call exercised
    max_candidates: int | None = None
    index_bytes: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


# ------------------------------------------------------------------ the structural features

def _axis_codes(table, a: int) -> np.ndarray:
    n = table.shape
    w = table.w.astype(np.int64).reshape(n[0], n[1], n[2], 3)
    idx = [0, 0, 0]
    idx[a] = slice(None)
    return w[tuple(idx)][:, a]


def _walk(W: np.ndarray, r_w: int, q: np.ndarray):
    """Direction, steps and end of the grid walk (``axis.c.in``) for every code in ``q``: (down,
    down steps, up steps, ended at the lattice's end: the loop's bound test, not its comparison)."""
    n = len(W)
    k = (q * n) >> r_w
    wk = W[k]
    down = q < wk
    ds = np.zeros(len(q), dtype=np.int64)
    us = np.zeros(len(q), dtype=np.int64)
    kk, ww = k.copy(), wk.copy()
    live = down & (kk > 0)
    while live.any():
        wn = W[np.maximum(kk - 1, 0)]
        go = live & (2 * q <= wn + ww)
        kk = np.where(go, kk - 1, kk)
        ww = np.where(go, wn, ww)
        ds += go
        live = go & (kk > 0)
    kk, ww = k.copy(), wk.copy()
    live = ~down & (kk < n - 1)
    while live.any():
        wn = W[np.minimum(kk + 1, n - 1)]
        go = live & (2 * q > wn + ww)
        kk = np.where(go, kk + 1, kk)
        ww = np.where(go, wn, ww)
        us += go
        live = go & (kk < n - 1)
    dend = down & (k - ds == 0)
    uend = ~down & (k + us == n - 1)
    return down.astype(np.int64), ds, us, dend.astype(np.int64), uend.astype(np.int64)


WALK = ("down", "dsteps", "usteps", "dend", "uend")


def _scan(w: np.ndarray, cand: np.ndarray, q: np.ndarray) -> int:
    """Strict improvements of the scan of ``cand`` (increasing order) for code ``q``."""
    d = ((w[cand] - q) ** 2).sum(-1)
    best = np.minimum.accumulate(d)
    return int((d[1:] < best[:-1]).sum())


class Features:
    """The structural features of the exported lookup ``ex`` (a :class:`~firmware_model.codegen.Export`)."""

    def __init__(self, ex):
        self.ex = ex
        tb = ex.table
        self.r_w = tb.fmt.r_w
        self.X = (1 << self.r_w) - 1
        self.w = tb.w.astype(np.int64)
        self.search = ex.plan.search
        self.grid = bool(ex.plan.grid)
        self.index = ex.index
        self.T = (1 << tb.fmt.r_theta) - 1
        self.rows = ex.plan.rows
        self.can_sat = [r.t_lo < 0 or r.t_hi > self.T for r in self.rows]
        self.view = controller_view(ex.image, ex.plan, fast=False)
        names = ["clamped"] + [f"{s}_{a}" for a in range(3) for s in ("neg", "over")]
        if self.grid:
            self.W = [_axis_codes(tb, a) for a in range(3)]
            names += [f"{s}_{a}" for a in range(3) for s in WALK]
        else:
            # the candidate count is a feature unless every bucket's list has the same length (then it is fixed)
            varied = self.index is not None and np.ptp(np.diff(self.index.start)) > 0
            names += ["cand", "upd"] if varied else ["upd"]
        J = len(self.rows)              # the joints the table answers
        names += [f"sat_{s}_{i}" for i in range(J) if self.can_sat[i] for s in ("lo", "hi")]
        # a table built with obstacles: the bitmap test is on the fixed path, ``st |= BLOCKED`` runs when the winner
        # is blocked -- a feature unless every neuron is blocked or none is (then it is fixed)
        blk = getattr(tb, "blocked", None)
        self.blocked = blk if blk is not None and 0 < int(blk.sum()) < len(blk) else None
        if self.blocked is not None:
            names.append("blocked")
        self.bp = None
        if ex.lay.name == "bitpacked":      # get_bits: one loop pass per further word a field straddles
            lay = ex.lay
            pre = lay.field_prefix()
            self.bp = (lay.bits_per_neuron, lay.word_bits, pre[0], pre[3], pre[3 + J], lay.r_w, lay.r_theta, lay.r_A)
            N = len(self.w)
            c = np.arange(N, dtype=np.int64)
            bpn, _, pw, pt, pa, rw, rt, ra = self.bp
            self.mw = [self._passes(c * bpn + pw + a * rw, rw) for a in range(3)]      # per axis, per neuron
            self.mw_all = sum(self.mw)
            self.mt = sum(self._passes(c * bpn + pt + i * rt, rt) for i in range(J))
            self.ma = sum(self._passes(c * bpn + pa + j * ra, ra) for j in range(3 * J))
            # a count that is the same for every neuron is part of the fixed path: no feature
            varies = {"xw": np.ptp(self.mw_all) > 0, "xs": np.ptp(self.mw_all) > 0 and self.index is not None,
                      "xt": np.ptp(self.mt) > 0, "xa": np.ptp(self.ma) > 0}
            if self.grid:
                n = tb.shape
                for a in range(3):
                    stride = (n[1] * n[2], n[2], 1)[a]
                    varies[f"xs_{a}"] = np.ptp(self.mw[a][np.arange(n[a]) * stride]) > 0
                varies["xw"] = varies["xs"] = False      # the walk returns the winner's w: no further reads
            # a per-neuron count that is an affine function of the others on every neuron (e.g. Theta's and A's
            # passes summing to a constant when their fields fill whole words) is no feature of its own: its
            # cost is carried by the intercept and the others, exactly, on every neuron
            kept = [np.ones(N)]
            for k, per in (("xw", self.mw_all), ("xt", self.mt), ("xa", self.ma)):
                if varies[k]:
                    if np.linalg.matrix_rank(np.column_stack(kept + [per])) > len(kept):
                        kept.append(per)
                    else:
                        varies[k] = False
            names += [k for k in ("xs", "xs_0", "xs_1", "xs_2", "xw", "xt", "xa") if varies.get(k)]
        self.names = names

    def _passes(self, bit, r):
        """Loop passes of ``get_bits`` for an r-bit field at stream bit ``bit``."""
        wb = self.bp[1]
        got = wb - bit % wb
        return np.where(got >= r, 0, -(-(r - got) // wb))

    def _walk_passes(self, a: int, q: np.ndarray) -> np.ndarray:
        """get_bits passes of the grid walk's reads along axis a: the start, every step, and the
        comparison read that ends a walk not stopped by the lattice's end."""
        n = self.ex.table.shape
        stride = (n[1] * n[2], n[2], 1)[a]
        per_k = self.mw[a][np.arange(n[a]) * stride]
        dn, ds, us, de, ue = _walk(self.W[a], self.r_w, q)
        k0 = (q * n[a]) >> self.r_w
        tot = per_k[k0].copy()
        for s in range(1, int(max(ds.max(initial=0), us.max(initial=0))) + 2):
            kd = k0 - s
            ku = k0 + s
            dmask = (dn == 1) & ((s <= ds) | ((s == ds + 1) & (de == 0))) & (kd >= 0)
            umask = (dn == 0) & ((s <= us) | ((s == us + 1) & (ue == 0))) & (ku < n[a])
            tot += np.where(dmask, per_k[np.clip(kd, 0, n[a] - 1)], 0)
            tot += np.where(umask, per_k[np.clip(ku, 0, n[a] - 1)], 0)
        return tot

    def clamp(self, x):
        x = np.asarray(x, dtype=np.int64)
        return np.clip(x, 0, self.X)

    def bucket(self, q) -> int:
        ix = self.index
        k = ix.shift
        return int(((q[0] >> k) * ix.dims[1] + (q[1] >> k)) * ix.dims[2] + (q[2] >> k))

    def _winner(self, q) -> int:
        if self.grid:
            n = self.ex.table.shape
            ks = []
            for a in range(3):
                W = self.W[a]
                d = np.abs(W - q[a])
                ks.append(int(np.argmin(2 * d)))     # nearest axis code, ties to the lower (as the walk)
            return (ks[0] * n[1] + ks[1]) * n[2] + ks[2]
        if self.index is not None:
            ix = self.index
            b = self.bucket(q)
            c = ix.cand[ix.start[b]:ix.start[b + 1]]
        else:
            c = np.arange(len(self.w))
        d = ((self.w[c] - q) ** 2).sum(-1)
        return int(c[int(np.argmin(d))])

    def matrix(self, x_raw) -> np.ndarray:
        x = np.asarray(x_raw, dtype=np.int64)
        q = self.clamp(x)
        out = np.zeros((len(x), len(self.names)), dtype=np.int64)
        col = {n: i for i, n in enumerate(self.names)}
        out[:, col["clamped"]] = ((x < 0) | (x > self.X)).any(axis=1)
        for a in range(3):
            out[:, col[f"neg_{a}"]] = x[:, a] < 0
            out[:, col[f"over_{a}"]] = x[:, a] > self.X
        if self.grid:
            for a in range(3):
                for s, v in zip(WALK, _walk(self.W[a], self.r_w, q[:, a])):
                    out[:, col[f"{s}_{a}"]] = v
        elif self.index is not None:
            ix = self.index
            for m in range(len(q)):
                b = self.bucket(q[m])
                c = ix.cand[ix.start[b]:ix.start[b + 1]]
                if "cand" in col:
                    out[m, col["cand"]] = len(c) - 1
                out[m, col["upd"]] = _scan(self.w, c, q[m])
        else:
            allc = np.arange(len(self.w))
            for m in range(len(q)):
                out[m, col["upd"]] = _scan(self.w, allc, q[m])
        wins = [self._winner(qq) for qq in q] if (any(self.can_sat) or self.bp or self.blocked is not None) else None
        if self.blocked is not None:
            out[:, col["blocked"]] = self.blocked[np.array(wins, dtype=np.int64)]
        if self.bp:
            wv = np.array(wins, dtype=np.int64)
            for k, per in (("xt", self.mt), ("xa", self.ma), ("xw", self.mw_all)):
                if k in col:
                    out[:, col[k]] = per[wv]
            if self.grid:
                for a in range(3):
                    if f"xs_{a}" in col:
                        out[:, col[f"xs_{a}"]] = self._walk_passes(a, q[:, a])
            elif "xs" in col:
                ix = self.index
                for m in range(len(q)):
                    b = self.bucket(q[m])
                    out[m, col["xs"]] = self.mw_all[ix.cand[ix.start[b]:ix.start[b + 1]]].sum()
        if any(self.can_sat):
            for m, (qq, c) in enumerate(zip(q, wins)):
                d = [int(qq[a]) - int(self.w[c, a]) for a in range(3)]
                for i in range(len(self.rows)):
                    if not self.can_sat[i]:
                        continue
                    t, f = joint(self.view, c, i, *d)
                    if f:
                        out[m, col[f"sat_{'lo' if t == 0 else 'hi'}_{i}"]] = 1
        return out

    # -- the model's maximum over every input code
    def search_worst(self, costs: dict) -> tuple[int, list]:
        """Largest search part over every code, and the input codes (per axis / a bucket) attaining it."""
        if self.grid:
            tot, where = 0, []
            qs = np.arange(self.X + 1, dtype=np.int64)
            for a in range(3):
                v = sum(costs[f"{s}_{a}"] * f for s, f in zip(WALK,
                                                                _walk(self.W[a], self.r_w, qs)))
                if self.bp and f"xs_{a}" in costs:
                    v = v + costs[f"xs_{a}"] * self._walk_passes(a, qs)
                tot += int(v.max())
                where.append(int(qs[int(np.argmax(v))]))
            return tot, where
        per = costs.get("cand", 0) if self.index is not None else 0
        upd = max(0, costs["upd"])                           # at most one improvement per candidate
        if self.index is not None:
            L1 = np.diff(self.index.start) - 1
            v = (per + upd) * L1
            if self.bp and "xs" in costs:
                ix = self.index
                v = v + costs["xs"] * np.add.reduceat(self.mw_all[ix.cand], ix.start[:-1])
            return int(v.max()), [int(np.argmax(v))]
        return upd * (len(self.w) - 1), []

    def reads_worst(self, costs: dict) -> int:
        """Bitpacked: the winner's own reads (w, Theta, A), the worst over every neuron."""
        if not self.bp:
            return 0
        v = (costs.get("xt", 0) * self.mt + costs.get("xa", 0) * self.ma + costs.get("xw", 0) * self.mw_all)
        return int(np.max(v))

    def clamp_worst(self, costs: dict) -> int:
        best = 0
        for combo in np.ndindex(3, 3, 3):                    # per axis: in range, below 0, above X
            if combo == (0, 0, 0):
                continue
            v = costs["clamped"]
            for a, p in enumerate(combo):
                v += (0, costs[f"neg_{a}"], costs[f"over_{a}"])[p]
            best = max(best, v)
        return best

    def blocked_worst(self, costs: dict) -> int:
        """The blocked branch (``st |= BLOCKED``): its cost when a blocked neuron wins (some do), else 0."""
        return max(0, costs["blocked"]) if self.blocked is not None else 0

    def sat_worst(self, costs: dict, possible: dict | None = None) -> int:
        """Per row that can saturate, its worse saturation path (of the sides ``possible`` allows: default both)."""
        return sum(max([0] + [costs[f"sat_{s}_{i}"] for s in ("lo", "hi")
                              if possible is None or possible.get(f"sat_{s}_{i}")])
                   for i in range(len(self.rows)) if self.can_sat[i])

    def saturation(self, keep: int = 4):
        """Grid search: per row side (``sat_lo_i`` / ``sat_hi_i``) whether this table's data can take the saturation
        path, and up to ``keep`` inputs per side that take it; ``(None, no inputs)`` for the other searches.

        The walk returns the nearest axis code per axis (ties to the lower), so neuron c wins exactly the box of
        codes between the midpoints to its neighbouring axis codes (0 and X at the ends): d = q - w_c ranges over
        that box less w_c, independently per axis.  acc = sum_a A_ia d_a is linear in d and t = Theta_i + delta is
        non-decreasing in acc (round half up of acc / 2^s, or acc 2^-s), so the row's largest (smallest) t over
        c's box is at the corner d_a = hi_a - w_a or lo_a - w_a by the sign of A_ia.  The lookup's own row
        (:func:`firmware_model.controller.joint`) evaluated at both corners of every neuron decides exactly
        whether the row saturates high (low) for some input code; the corners that do are such inputs."""
        J = len(self.rows)
        if not self.grid:
            return None, np.zeros((0, 3), dtype=np.int64)
        tb = self.ex.table
        k = np.stack(np.unravel_index(np.arange(tb.N), tuple(tb.shape)), axis=1)          # (N, 3) axis indices
        wc, dlo, dhi = [], [], []
        for a in range(3):
            W = self.W[a]
            mid = (W[:-1] + W[1:]) >> 1                     # 2q <= W_k + W_k+1: q goes to k (ties to the lower)
            lo = np.concatenate([[0], mid + 1])[k[:, a]]
            hi = np.concatenate([mid, [self.X]])[k[:, a]]
            wc.append(W[k[:, a]])
            dlo.append(lo - W[k[:, a]])
            dhi.append(hi - W[k[:, a]])
        wc, dlo, dhi = (np.stack(v, axis=1) for v in (wc, dlo, dhi))
        A = tb.A.astype(np.int64).reshape(tb.N, J, 3)
        possible, found = {}, []
        for i in range(J):
            if not self.can_sat[i]:
                continue
            for side, sign in (("lo", -1), ("hi", 1)):
                d = np.where(sign * A[:, i, :] >= 0, dhi, dlo)      # the corner of the largest (smallest) acc
                hits = []
                for c in range(tb.N):
                    t, sat = joint(self.view, c, i, *(int(v) for v in d[c]))
                    if sat and (t == 0) == (side == "lo"):
                        hits.append(c)
                possible[f"sat_{side}_{i}"] = bool(hits)
                found += [wc[c] + d[c] for c in hits[:keep]]
        return possible, np.array(found, dtype=np.int64).reshape(-1, 3)


# ------------------------------------------------------------------ the vertex kinds' lookup

# libgcc helpers whose instruction count depends on their operands: the divisions, and on ARMv6-M the 64-bit
# multiply (__aeabi_lmul branches on a carry of its partial products)
VARIABLE_HELPERS = ("__aeabi_uidiv", "__aeabi_uidivmod", "__udivsi3", "__umodsi3", "__aeabi_uldivmod", "__udivdi3",
                    "__aeabi_lmul", "__muldi3")


def _read_passes(bit, r: int, wb: int):
    """Loop passes of ``get_bits`` (bitpacked layouts) for an r-bit field at stream bit ``bit`` of wb-bit words."""
    got = wb - np.asarray(bit) % wb
    return np.where(got >= r, 0, -(-(r - got) // wb))


class VertexFeatures:
    """The structural features of a vertex kind's exported ``NAME_lookup`` (``kinds_vertex.c.in``).

    Its branches: the clamp block (``clamped``, per axis ``neg_a`` / ``over_a``), CELL's last-cell step
    (``edge_a``: the clamped code q_a is X; arithmetic in the text, kept as a feature in case a compiler branches), the sign test of ``mul_s32`` where the code multiplies a correction
    term E_a through it (``eneg_j_a``: E_a < 0 in joint row j), and, where the code saturates its output (its text names
    ``NAME_STATUS_SATURATED``), per joint row ``sat_lo_j`` (u < 0) / ``sat_hi_j`` (t > THETA_CODE_MAX).  The
    bitpacked layout's ``get_bits`` loops once per further word a field straddles: ``xt`` / ``xg`` count those
    passes over the Theta / gradient reads of the cell, a number fixed by the cell (the reads are those the
    code text makes, ``TH(o, j)`` / ``GR(o, j, a)``); one that is the same for every cell is part of the fixed
    path.  Everything else is straight-line code."""

    def __init__(self, ex):
        tb = ex.table
        f = tb.fmt
        self.ex, self.table = ex, tb
        self.X = (1 << f.r_w) - 1
        self.n = np.array(tb.shape, dtype=np.int64)
        self.s1 = int(self.n[2] + 1)
        self.s0 = int((self.n[1] + 1) * self.s1)
        self.tmax = np.array([j.code_max for j in f.joints], dtype=np.int64)
        code = _code_text(ex.files[f"{ex.name}.c"])
        self.saturates = f"{ex.name.upper()}_STATUS_SATURATED" in code
        names = ["clamped"] + [f"{s}_{a}" for a in range(3) for s in ("neg", "over")] + [f"edge_{a}" for a in range(3)]
        if self.saturates:
            names += [f"sat_{s}_{j}" for j in range(3) for s in ("lo", "hi")]
        import re
        signed = [int(a) for a in re.findall(r"\bmul_s32\(e(\d), ", code)]   # its `a < 0 ?`: E_a's sign
        per = len(signed) // 3
        self.signs = [(j, a) for j in range(3) for a in signed[j * per:(j + 1) * per]]
        names += [f"eneg_{j}_{a}" for j, a in self.signs]
        i = np.indices(tuple(tb.shape)).reshape(3, -1).T.astype(np.int64)     # every cell, C order
        self.cell_base = i[:, 0] * self.s0 + i[:, 1] * self.s1 + i[:, 2]
        self.passes = {}
        if ex.image.layout == "bitpacked":
            wb, bpv = ex.image.word_bits, f.bits_per_vertex
            th = sorted({(int(o), int(j)) for o, j in re.findall(r"\bTH\((\d+)u, (\d+)u\)", code)})
            gr = sorted({(int(o), int(j), int(a)) for o, j, a in re.findall(r"\bGR\((\d+)u, (\d+)u, (\d+)u\)", code)})
            b = self.cell_base
            self.passes["xt"] = sum(_read_passes((b + o) * bpv + j * f.r_theta, f.r_theta, wb) for o, j in th)
            if gr:
                self.passes["xg"] = sum(_read_passes((b + o) * bpv + 3 * f.r_theta + (3 * j + a) * f.r_A, f.r_A, wb)
                                        for o, j, a in gr)
            self.passes = {k: np.asarray(v, dtype=np.int64) for k, v in self.passes.items() if np.ptp(v) > 0}
            names += list(self.passes)
        self.names = names

    def cells(self, q) -> np.ndarray:
        """Cell number (C order) of clamped codes q (M, 3), as CELL computes it."""
        i = np.minimum((np.asarray(q, dtype=np.int64) * self.n) // self.X, self.n - 1)
        return (i[:, 0] * self.n[1] + i[:, 1]) * self.n[2] + i[:, 2]

    def cell_inputs(self, cells, rng, per: int) -> np.ndarray:
        """``per`` random in-range codes in each of ``cells``."""
        out = []
        for c in np.atleast_1d(cells):
            i = np.array(np.unravel_index(int(c), tuple(self.table.shape)), dtype=np.int64)
            lo = -(-(i * self.X) // self.n)                  # smallest q with floor(q n / X) = i
            hi = np.where(i == self.n - 1, self.X, -(-((i + 1) * self.X) // self.n) - 1)
            out.append(lo + (rng.random((per, 3)) * (hi - lo + 1)).astype(np.int64))
        return np.vstack(out) if out else np.zeros((0, 3), dtype=np.int64)

    def unsaturated(self, x_raw) -> np.ndarray:
        from fixedpoint_som.lookup import vertex_unsaturated_codes
        return vertex_unsaturated_codes(self.table, x_raw)

    def sat_flags(self, x_raw):
        """(M, 3) bool pairs: the row saturated low (u < 0) / high (t > THETA_CODE_MAX), from the pre-saturation codes."""
        t = self.unsaturated(x_raw)
        return t < 0, t > self.tmax

    def sat_possible(self) -> dict:
        """Per joint row and side, whether some cell's data can saturate it: a per-cell bound of the total.

        Over a cell, c >= min Theta 2^3F and <= max Theta 2^3F (the weights sum to 2^3F); |E_a| <= 2^2F 2 max|G_.,j,a|
        over the cell's vertices (a bilinear combination of stored values or their differences); f_a g_a <= 2^(2F-2).
        The row saturates low only if c 2^(F+1+s_r) - 2^s_l sum_a 2^(2F-2) |E_a| + 2^(K-1) < 0, high only if the
        largest total reaches (THETA_CODE_MAX + 1) 2^K."""
        if not self.saturates:
            return {}
        tb, f = self.table, self.table.fmt
        F = f.frac_bits
        offs = np.array([0, 1, self.s1, self.s1 + 1, self.s0, self.s0 + 1, self.s0 + self.s1, self.s0 + self.s1 + 1])
        vert = self.cell_base[:, None] + offs[None, :]                    # (cells, 8)
        th = tb.theta.astype(np.int64)[vert]                               # (cells, 8, 3)
        G = np.abs(tb.A.astype(np.int64))[vert]                            # (cells, 8, 3, 3)
        out = {}
        for j, s in enumerate(f.grad_shift):
            sr, sl = max(s, 0), max(-s, 0)
            K = 4 * F + 1 + sr
            cb = sum(((1 << (2 * F - 2)) * (2 << (2 * F))) * G[:, :, j, a].max(axis=1) for a in range(3)) << sl
            lo = (th[:, :, j].min(axis=1) << (4 * F + 1 + sr)) - cb + (1 << (K - 1))
            hi = (th[:, :, j].max(axis=1) << (4 * F + 1 + sr)) + cb + (1 << (K - 1))
            out[f"sat_lo_{j}"] = bool((lo < 0).any())
            out[f"sat_hi_{j}"] = bool((hi >= (int(self.tmax[j]) + 1) << K).any())
            out[f"cells_{j}"] = np.flatnonzero((lo < 0) | (hi >= (int(self.tmax[j]) + 1) << K))
        return out

    def matrix(self, x_raw) -> np.ndarray:
        x = np.asarray(x_raw, dtype=np.int64)
        q = np.clip(x, 0, self.X)
        col = {n: i for i, n in enumerate(self.names)}
        out = np.zeros((len(x), len(self.names)), dtype=np.int64)
        out[:, col["clamped"]] = ((x < 0) | (x > self.X)).any(axis=1)
        for a in range(3):
            out[:, col[f"neg_{a}"]] = x[:, a] < 0
            out[:, col[f"over_{a}"]] = x[:, a] > self.X
            out[:, col[f"edge_{a}"]] = q[:, a] == self.X
        if self.saturates:
            lo, hi = self.sat_flags(x)
            for j in range(3):
                out[:, col[f"sat_lo_{j}"]] = lo[:, j]
                out[:, col[f"sat_hi_{j}"]] = hi[:, j]
        if self.signs:
            from fixedpoint_som.lookup import vertex_correction_terms
            e = vertex_correction_terms(self.table, x)
            for j, a in self.signs:
                out[:, col[f"eneg_{j}_{a}"]] = e[:, j, a] < 0
        if self.passes:
            c = self.cells(q)
            for k, v in self.passes.items():
                out[:, col[k]] = v[c]
        return out

    def worst(self, fixed: int, costs: dict, possible: dict) -> int:
        """The model's maximum over every input code: the worst clamp path, each edge and sign test, per row the
        worse possible saturation path, the worst cell's reads (each part maximised exactly; their sum bounds the whole)."""
        clamp = 0
        for combo in np.ndindex(3, 3, 3):
            if combo != (0, 0, 0):
                clamp = max(clamp, costs["clamped"] + sum((0, costs[f"neg_{a}"], costs[f"over_{a}"])[p]
                                                          for a, p in enumerate(combo)))
        edge = sum(max(0, costs[f"edge_{a}"]) for a in range(3))
        sat = sum(max([0] + [costs[f"sat_{s}_{j}"] for s in ("lo", "hi") if possible.get(f"sat_{s}_{j}")])
                  for j in range(3)) if self.saturates else 0
        reads = int(np.max(sum(costs[k] * v for k, v in self.passes.items()))) if self.passes else 0
        signs = sum(max(0, costs[f"eneg_{j}_{a}"]) for j, a in self.signs)
        return int(fixed + clamp + edge + sat + signs + max(0, reads))

    def adversarial_inputs(self, rng, sat: dict) -> np.ndarray:
        """The cells with the most get_bits passes, every axis at X, and inputs that saturate each row (own data)."""
        X = self.X
        rows = [[X, X, X], [X, 0, 0], [0, X, 0], [0, 0, X], [0, 0, 0]]
        out = [np.array(rows, dtype=np.int64)]
        for v in self.passes.values():
            out.append(self.cell_inputs(np.argsort(-v, kind="stable")[:3], rng, 2))
        if self.saturates:
            for j in range(3):
                cells = sat.get(f"cells_{j}", np.zeros(0, dtype=np.int64))
                if not len(cells):
                    continue
                cand = self.cell_inputs(cells[rng.permutation(len(cells))[:64]], rng, 400)
                lo, hi = self.sat_flags(cand)
                for m in (lo[:, j], hi[:, j]):
                    out.append(cand[np.flatnonzero(m)[:6]])
        return np.vstack(out)


def vertex_saturating_twins(ex, seed: int = 0) -> list:
    """Exports of the same code (comments and array data aside) whose data saturate every row low (Theta 0 at every
    vertex) and high (THETA_CODE_MAX), with random stored corrections over their whole range; those whose
    ``NAME.c`` is not the same code are left out."""
    tb = ex.table
    rng = np.random.default_rng(seed + 7)
    r = tb.fmt.r_A
    out = []
    for level in (0, 1):
        th = np.zeros_like(tb.theta) + (np.array([j.code_max for j in tb.fmt.joints], dtype=tb.theta.dtype) * level)
        A = rng.integers(-(1 << (r - 1)), 1 << (r - 1), size=tb.A.shape).astype(tb.A.dtype)
        try:
            twin = _export_like(ex, type(tb)(tb.workspace, tb.shape, tb.fmt, th, A, dict(tb.meta)))
        except ValueError:
            continue
        if _code_text(twin.files[f"{ex.name}.c"]) == _code_text(ex.files[f"{ex.name}.c"]):
            out.append(twin)
    return out


def _export_like(ex, table):
    """An export of ``table`` with ``ex``'s options (layout, word bits; an llm table's search, accumulator limit and
    index edge; the pose's formats when ``ex`` has the pose): the same code as ``ex``'s where the data allow it.
    ValueError (ParameterError, RangeError, PoseError) when the export refuses it."""
    from .codegen import Export
    kw = {}
    if ex.pose is not None:
        from fixedpoint_som.pose import pose_table
        f = ex.pose.pt.fmt
        kw["pose"] = pose_table(table, r_R=f.r_R, wrist_bits=f.joints[0].bits, branch=f.branch, fallback=f.fallback,
                                singular_deg=f.singular_deg)
    if hasattr(ex.plan, "search"):          # a SOM table: its winner search's options
        kw.update(layout=ex.lay.name, word_bits=getattr(ex.lay, "word_bits", 0) or 32, search=ex.plan.search,
                  acc_bits=ex.plan.acc_limit, index_shift=ex.index.shift if ex.index is not None else None)
    else:
        kw.update(layout=ex.image.layout, word_bits=ex.image.word_bits or 32)
    return Export(table, ex.name, golden=1, **kw)


def _lookup_variable_helpers(t, ex, d) -> list:
    """The ``VARIABLE_HELPERS`` the integer object (NAME_NO_FLOAT: ``NAME_lookup`` and the static helpers it
    calls) references on target t.  The generated text needs none (CELL divides by
    ``kinds_export.mersenne_quotient``, the 64-bit products go through ``mul_s64_u32``): a guard that reports a
    lookup calling one as not certified."""
    ex.write(d)
    rep = t.object(d, ex.name, t.no_float_flags(ex.name))
    return [h for h in VARIABLE_HELPERS if h in rep.undefined]


def _certify_vertex(ex, t, count: int, seed: int) -> LookupCost:
    """:func:`certify` of a vertex kind's lookup (:class:`VertexFeatures`): the same fit, check and maximisation."""
    rng = np.random.default_rng(seed)
    feat = VertexFeatures(ex)
    sat = feat.sat_possible()
    rand = in_range_inputs(ex.table, count, seed=seed)
    adv = feat.adversarial_inputs(rng, sat)
    x = np.vstack([rand, adv, clamp_inputs(feat.X, rng)]).astype(np.int64)
    Fm = feat.matrix(x)
    with tempfile.TemporaryDirectory() as tmp:
        variable = _lookup_variable_helpers(t, ex, os.path.join(tmp, "obj"))
        c = _count(t, ex, x, os.path.join(tmp, "table"))
        if feat.saturates:            # the same code on saturating data: the saturation paths' costs
            for k, twin in enumerate(vertex_saturating_twins(ex, seed)):
                tf = VertexFeatures(twin)
                cand = in_range_inputs(twin.table, 4000, seed=seed + 1 + k)
                lo, hi = tf.sat_flags(cand)
                pick = np.unique(np.concatenate([np.flatnonzero(lo[:, j])[:8] for j in range(3)]
                                                + [np.flatnonzero(hi[:, j])[:8] for j in range(3)]))
                xt = np.vstack([rand[:20], cand[pick]])
                Fm = np.vstack([Fm, tf.matrix(xt)])
                c = np.concatenate([c, _count(t, twin, xt, os.path.join(tmp, f"twin{k}"))])
    fixed, costs, exact, unexercised = fit_costs(Fm, c, feat.names)
    # a saturation the table's data cannot reach (the per-cell bound) is not a possible path
    missing = [n for n in unexercised if not (n.startswith("sat_") and not sat.get(n))]
    missing += [f"{h} (a libgcc helper: an operand-dependent count)" for h in variable]
    wcet = None
    measured = int(c[:len(x)].max())
    if exact and not missing:
        wcet = feat.worst(fixed, costs, sat)
        if wcet < measured:
            missing.append(f"model maximum {wcet} below a measured count {measured}")
            wcet = None
    r = c[:len(rand)]
    return LookupCost(t.name, "none", len(r), float(np.median(r)), float(r.mean()), int(r.min()), int(r.max()),
                      wcet, int(c[len(rand):len(x)].max()), fixed, costs, exact, sorted(missing), None, 0)


# ------------------------------------------------------------------ inputs

def clamp_inputs(X: int, rng) -> np.ndarray:
    """One input per clamp path: each of the 26 combinations of (in range, < 0, > X) per axis."""
    rows = []
    for combo in np.ndindex(3, 3, 3):
        if combo == (0, 0, 0):
            continue
        r = []
        for p in combo:
            r.append(int(rng.integers(0, X + 1)) if p == 0 else (-int(rng.integers(1, 1 << 20)) if p == 1
                                                                else X + int(rng.integers(1, 1 << 20))))
        rows.append(r)
    rows += [[-(1 << 31), -(1 << 31), -(1 << 31)], [(1 << 31) - 1] * 3]
    return np.array(rows, dtype=np.int64)


def adversarial_inputs(feat: Features, rng, per_bucket: int = 3000, buckets: int = 4) -> np.ndarray:
    """Inputs that drive the search to its worst: the worst walk per axis (grid); points of the
    longest buckets with the most scan improvements (indexed); for brute force, points far from
    the prototypes' order."""
    X = feat.X
    if feat.grid:
        qs = np.arange(X + 1, dtype=np.int64)
        picks, still = [], []
        for a in range(3):
            dn, ds, us, de, ue = _walk(feat.W[a], feat.r_w, qs)
            picks.append([int(qs[int(np.argmax(ds * 4 + de))]), int(qs[int(np.argmax(us * 4 + ue))]),
                          int(qs[int(np.argmax(ds + us))])])
            still.append(int(qs[int(np.argmin(ds + us))]))      # a code whose walk takes no step
        both = [[picks[0][i], picks[1][j], picks[2][k]] for i in range(3) for j in range(3) for k in range(3)]
        # each axis's worst walks alone, the others still: the per-axis step costs are then determined even
        # when every axis's worst walk has the same number of steps
        alone = [[p if b == a else still[b] for b in range(3)] for a in range(3) for p in picks[a]]
        return np.array(both + alone, dtype=np.int64)
    if feat.index is None:
        pts = rng.integers(0, X + 1, size=(per_bucket // 10, 3))
        u = [_scan(feat.w, np.arange(len(feat.w)), p) for p in pts]
        return pts[np.argsort(u)[-4:]]
    ix = feat.index
    L = np.diff(ix.start)
    out = []
    for b in np.argsort(-L, kind="stable")[:buckets]:
        b0, r = divmod(int(b), ix.dims[1] * ix.dims[2])
        b1, b2 = divmod(r, ix.dims[2])
        lo = np.array([b0, b1, b2], dtype=np.int64) << ix.shift
        pts = np.minimum(lo + rng.integers(0, 1 << ix.shift, size=(per_bucket, 3)), X)
        c = ix.cand[ix.start[b]:ix.start[b + 1]]
        u = np.array([_scan(feat.w, c, p) for p in pts])
        out += list(pts[np.argsort(-u, kind="stable")[:3]])
    return np.array(out, dtype=np.int64)


def saturating_inputs(ex, rng, tries: int = 200_000, keep: int = 12) -> np.ndarray:
    """In-range inputs whose lookup saturates a joint (found by the controller on random codes)."""
    X = (1 << ex.table.fmt.r_w) - 1
    x = rng.integers(0, X + 1, size=(tries, 3))
    _, st = ex.ctl.lookup(x)
    hit = np.nonzero(st & STATUS_SATURATED)[0]
    return x[hit[:keep]]


def _code_text(c_source: str) -> str:
    """``NAME.c`` without its comments and array initialisers: the code the compiler sees."""
    import re
    t = re.sub(r"/\*.*?\*/", "", c_source, flags=re.S)
    t = re.sub(r"=\s*\{[^;]*?\};", "= {};", t, flags=re.S)
    return "\n".join(ln.rstrip() for ln in t.splitlines() if ln.strip())


def saturating_twin(ex):
    """An export of the same code whose data saturate every row that can saturate, or None.

    The twin keeps the prototypes and A and sets Theta to 0 and THETA_CODE_MAX on alternate
    neurons, so inputs away from a prototype leave the code range below and above.  It is used
    only when its ``NAME.c`` is the same code as ``ex``'s (comments and array data aside): then
    the saturation paths cost what they cost in ``ex``'s code.
    """
    from fixedpoint_som.table import FixedTable
    tb = ex.table
    th = tb.theta.copy()
    T = (1 << tb.fmt.r_theta) - 1
    th[0::2] = 0
    th[1::2] = T
    keep = {"blocked": tb.meta["blocked"]} if "blocked" in tb.meta else {}   # the same blocked branch and bitmap
    twin_tb = FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w.copy(), th.astype(tb.theta.dtype), tb.A.copy(), keep)
    try:
        twin = _export_like(ex, twin_tb)
    except ValueError:     # the export refuses the twin (ParameterError, RangeError): the paths stay unexercised
        return None
    same = _code_text(twin.files[f"{ex.name}.c"]) == _code_text(ex.files[f"{ex.name}.c"])
    return twin if same else None


# ------------------------------------------------------------------ fit and certify

def split_saturation_tests(rows, tmax: int) -> list:
    """Why the saturation test of a 64-bit row is not one path per side, or []: ``(uint64_t)t > THETA_CODE_MAX`` on a
    32-bit core tests the high word first (every t < 0 has it non-zero: one path), then the low word; a t of
    2^32 or more (the plan's t_hi) would take the high word's path to saturate high while t in (THETA_CODE_MAX,
    2^32) takes the low word's: two costs for one feature, so such a row is not certified."""
    return [f"row {i + 1}: t up to {r.t_hi} >= 2^32 (its saturation test has two high paths)"
            for i, r in enumerate(rows) if r.bits == 64 and r.t_hi > 0xFFFFFFFF and (r.t_lo < 0 or r.t_hi > tmax)]


def fit_costs(F: np.ndarray, counts: np.ndarray, names: list) -> tuple[int, dict, bool, list]:
    """Integer costs with ``counts == fixed + F @ costs`` on every call (exact_fit), and the
    features no call exercised (their cost is unknown; reported as 0)."""
    used = [j for j in range(F.shape[1]) if F[:, j].any()]
    A = np.c_[np.ones(len(F)), F[:, used]].astype(np.float64)
    full_rank = np.linalg.matrix_rank(A) == A.shape[1]   # else the costs are not determined: not exact
    sol, *_ = np.linalg.lstsq(A, counts.astype(np.float64), rcond=None)
    coef = np.rint(sol).astype(np.int64)
    pred = A.astype(np.int64) @ coef
    costs = {n: 0 for n in names}
    for j, cj in zip(used, coef[1:]):
        costs[names[j]] = int(cj)
    unexercised = [names[j] for j in range(F.shape[1]) if j not in used]
    return int(coef[0]), costs, bool(full_rank and np.array_equal(pred, counts)), unexercised


def _count(t, ex, x, d) -> np.ndarray:
    ex.write(os.path.join(d, "src"))
    bench = os.path.join(d, f"bench-{t.name}")
    elf = t.bench_lookup_elf(os.path.join(d, "src"), ex.name, x, bench)
    c = t.count_instructions(elf, os.path.join(bench, "trace.log"))
    os.unlink(os.path.join(bench, "trace.log"))
    return c


def certify(ex, target, count: int = 150, seed: int = 0) -> LookupCost:
    """Count ``NAME_lookup`` of export ``ex`` on ``target`` and certify its worst case (module docstring)."""
    t = targets.get(target)
    if not hasattr(ex.plan, "search"):       # a vertex kind: it indexes its cell directly (no winner search)
        return _certify_vertex(ex, t, count, seed)
    rng = np.random.default_rng(seed)
    feat = Features(ex)
    rand = in_range_inputs(ex.table, count, seed=seed)
    adv = adversarial_inputs(feat, rng)
    # which saturation paths the table's data can take (grid: exactly, with inputs taking each; else unknown)
    sat_ok, sat_x = feat.saturation() if any(feat.can_sat) else ({}, np.zeros((0, 3), dtype=np.int64))
    extra = np.vstack([clamp_inputs(feat.X, rng), saturating_inputs(ex, rng).reshape(-1, 3), sat_x])
    x = np.vstack([rand, adv, extra]).astype(np.int64)
    Fm = feat.matrix(x)
    with tempfile.TemporaryDirectory() as tmp:
        variable = _lookup_variable_helpers(t, ex, os.path.join(tmp, "obj"))
        c = _count(t, ex, x, os.path.join(tmp, "table"))
        twin = saturating_twin(ex) if any(feat.can_sat) and sat_ok is None else None
        if twin is not None:          # the same code on saturating data: the saturation paths' costs
            tf = Features(twin)
            xt = np.vstack([rand[:40], saturating_inputs(twin, rng, 20_000, 40).reshape(-1, 3)])
            Fm = np.vstack([Fm, tf.matrix(xt)])
            c = np.concatenate([c, _count(t, twin, xt, os.path.join(tmp, "twin"))])
    fixed, costs, exact, unexercised = fit_costs(Fm, c, feat.names)
    # a feature the code cannot take on this table (e.g. a walk direction never possible) is not missing
    possible = set(unexercised)
    if feat.grid:
        qs = np.arange(feat.X + 1, dtype=np.int64)
        for a in range(3):
            for s, v in zip(WALK, _walk(feat.W[a], feat.r_w, qs)):
                if not v.any():
                    possible.discard(f"{s}_{a}")
    if feat.index is not None and feat.index.max_candidates == 1:
        possible -= {"cand", "upd"}
    if sat_ok is not None:        # a saturation path the table's data cannot take is not missing
        possible -= {n for n, ok in sat_ok.items() if not ok}
    possible |= set(split_saturation_tests(ex.plan.rows, feat.T))
    possible |= {f"{h} (a libgcc helper: an operand-dependent count)" for h in variable}
    wcet = None
    na = len(rand) + len(adv)
    measured = int(c[:len(x)].max())              # every call on the table's own data (not the twin's)
    if exact and not possible:
        sw, _ = feat.search_worst(costs)
        wcet = (fixed + sw + feat.clamp_worst(costs) + feat.sat_worst(costs, sat_ok) + feat.reads_worst(costs)
                + feat.blocked_worst(costs))
        if wcet < measured:                       # the maximisation must bound every measured call
            possible.add(f"model maximum {wcet} below a measured count {measured}")
            wcet = None
    r = c[:len(rand)]
    return LookupCost(t.name, feat.search, len(r), float(np.median(r)), float(r.mean()), int(r.min()), int(r.max()),
                      wcet, int(c[len(rand):na].max()) if na > len(rand) else int(r.max()), fixed, costs, exact,
                      sorted(possible), ex.index.max_candidates if ex.index is not None else None, ex.index_bytes)


def certify_all(ex, names=None, count: int = 150, seed: int = 0, progress=None) -> list:
    """:func:`certify` on each of ``names`` (default: every registered target); ``progress(1)`` after each."""
    out = []
    for t in (names or targets.names()):
        out.append(certify(ex, t, count, seed))
        if progress is not None:
            progress(1)
    return out


def header_macro(name: str, target: str, what: str = "WCET") -> str:
    """The header macro of ``what`` (``WCET``, ``MEDIAN``, ``POSE_WCET``, ``POSE_MEDIAN``) on ``target``."""
    return f"{name.upper()}_{what}_INSTR_{target.upper().replace('-', '_')}"


def _insert_counts(ex, comment: list, results, prefix: str = "") -> None:
    """Write each result's certified worst case (or why there is none) and median into ``NAME.h`` as macros
    ``NAME_<prefix>WCET_INSTR_<TARGET>`` / ``NAME_<prefix>MEDIAN_INSTR_<TARGET>``, after ``comment``, before
    the include guard's end."""
    key = f"{ex.name}.h"
    text = ex.files[key]
    lines = [""] + comment
    for r in results:
        t = targets.get(r.target)
        m = header_macro(ex.name, t.name, prefix + "WCET")
        if r.wcet is None:
            lines.append(f"/* {m}: not certified ({', '.join(r.unexercised) or 'model not exact'}) */")
        else:
            lines.append(f"#define {m} {r.wcet}u   /* {t.title}, {t.board} */")
        lines.append(f"#define {header_macro(ex.name, t.name, prefix + 'MEDIAN')} {int(r.median)}u")
    guard = f"#endif /* {ex.name.upper()}_H */"
    if guard not in text:
        raise ValueError(f"{key} has no include guard end to insert before")
    ex.files[key] = text.replace(guard, "\n".join(lines) + "\n\n" + guard)


def annotate_header(ex, results) -> None:
    """Write the certified worst cases (and medians) into ``NAME.h`` as macros, before its guard's end."""
    _insert_counts(ex, [f"/* Instructions per {ex.name}_lookup call, counted in qemu (firmware_model.wcet): worst case over",
                        " * every input code (from the code's structure, checked on adversarial inputs), median of",
                        " * random in-range inputs. */"], results)


def describe(r: LookupCost) -> str:
    """One line for ``export-c``."""
    w = (f"worst {r.wcet}" if r.wcet is not None
         else f"worst not certified ({', '.join(r.unexercised) or 'the cost model is not exact on every measured call'})")
    ix = (f"; search index {r.index_bytes} bytes, longest candidate list {r.max_candidates}"
          if r.max_candidates is not None else "")
    return (f"{r.target}: {w} instructions (adversarial max {r.adversarial_max}), median {r.median:g}, "
            f"mean {r.mean:.1f} ({r.calls} random inputs){ix}")


# ------------------------------------------------------------------ the pose entry (NAME_pose_lookup)

@dataclass
class PoseCost:
    """Instructions of ``NAME_pose_lookup`` on one target: the position lookup's certified worst case plus
    the rest of the pose path's (module docstring of :func:`certify_pose`)."""

    target: str
    calls: int                  # measured pose calls (poses of the set, the export's edge inputs, fallbacks)
    median: float               # over the answered poses of the set
    max_measured: int
    wcet: int | None            # worst case over every input (None: not certified)
    lookup_wcet: int | None     # NAME_lookup's certified worst case (:func:`certify`)
    rest_worst: int | None      # the rest of the pose path's worst case
    fixed: int
    costs: dict
    exact_fit: bool
    unexercised: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def pose_inputs(ex, count: int = 300, seed: int = 0):
    """Raw (tool-point, quaternion) codes for :func:`certify_pose`: poses in a 30 deg cone about straight down and
    over all rotations (the latter leave limits on one or both branches), and the export's golden edge inputs
    (out-of-range points, saturating, zero and non-unit quaternion codes, the singular band)."""
    from fixedpoint_som.pose import STATUS_LIMIT, encode_pose, pose_lookup_codes, pose_set, pose_table
    pt = ex.pose.pt
    f = pt.fmt
    a = pose_set(pt, count, seed + 11, 30.0, (0.0, 0.0, -1.0))
    b = pose_set(pt, 20 * count, seed + 12, kind="all")
    pa, qa, _ = encode_pose(pt, a.p, a.quat)
    pb, qb, _ = encode_pose(pt, b.p, b.quat)
    # of the rotations, as many whose chosen branch leaves a limit (the fallback; half of them with the other
    # branch inside, half outside too) as others
    nf = pose_table(pt.table, r_R=f.r_R, wrist_bits=f.joints[0].bits, branch=f.branch, fallback=False,
                    singular_deg=f.singular_deg)
    _, st_nf = pose_lookup_codes(nf, pb, qb)
    _, st = pose_lookup_codes(pt, pb, qb)
    first = (st_nf & STATUS_LIMIT) != 0
    both = (st & STATUS_LIMIT) != 0
    pick = np.concatenate([np.flatnonzero(first & ~both)[:count // 2], np.flatnonzero(both)[:count // 2],
                           np.flatnonzero(~first)[:count]])
    pb, qb = pb[pick], qb[pick]
    ep, eq = ex.pose.golden_in
    # the wrist centre outside the cube on each axis, below and above, alone and together (the lookup's clamps)
    fp = f.position[0]
    cp = [np.where(np.arange(3) == k, v, pa[0]) for k in range(3) for v in (fp.code_min, fp.code_max)]
    cp += [np.full(3, fp.code_min), np.full(3, fp.code_max), np.array([fp.code_min, fp.code_max, fp.code_min])]
    cq = np.repeat(qa[:1], len(cp), axis=0)
    return np.concatenate([pa, pb, ep, cp]), np.concatenate([qa, qb, eq, cq]), len(pa)


def _pose_worst(fixed: int, c: dict, atan_features) -> int:
    """The model's maximum: each group of features at its largest count, with a positive cost only."""
    def pos(*names):
        return max([0] + [c.get(n, 0) for n in names])
    base = fixed + 4 * pos("qsat_lo", "qsat_hi") + pos("orientation") + 3 * pos("clamp_lo", "clamp_hi")
    per_atan = sum(pos(n) for n in atan_features)      # every call takes exactly three arctangents
    return int(base + 3 * per_atan + max(0, c.get("fallback", 0) + pos("other_inside")))


def certify_pose(ex, target, count: int = 300, seed: int = 0, lookup: LookupCost | None = None) -> PoseCost:
    """Count ``NAME_pose_lookup`` of export ``ex`` (an export with the pose) on ``target`` and certify its worst case.

    The call is ``NAME_lookup`` of the wrist centre (its own certified worst case, :func:`certify`, ``lookup``)
    plus the rest, counted on every call as the total less the instructions from ``NAME_lookup``'s entry back to
    the caller (``firmware_model.pose_export.pose_call_counts``).  The rest is straight-line code but for the
    branches :func:`fixedpoint_som.pose.wrist_path` names (quaternion saturation, the tool point's clamps, the
    three arctangents' octant folds, the fallback and whether the other branch is inside; the roundings, the
    orientation test and R = I of a flagged pose, the singular and limit tests, the codes' saturation and the
    ARMv6-M products' signs are branch-free), so its count is ``fixed + sum_k c_k f_k`` with integer costs,
    fitted and checked exact on every measured call; its maximum takes each group at its largest count (every
    input is a pose: no count exceeds it).  A feature no call exercised leaves the worst case uncertified."""
    import tempfile as _tf
    from fixedpoint_som.pose import ATAN_FEATURES, other_branch_inside_possible, pose_lookup_codes, wrist_path
    from .pose_export import pose_call_counts
    t = targets.get(target)
    pc, qc, n_set = pose_inputs(ex, count, seed)
    with _tf.TemporaryDirectory() as tmp:
        ex.write(os.path.join(tmp, "src"))
        tot, inner, _ = pose_call_counts(ex, os.path.join(tmp, "src"), pc, qc, os.path.join(tmp, "bench"), t.name)
    rest = tot - inner
    if lookup is None:                      # the lookup's own certificate, a SOM table's or a vertex kind's alike
        lookup = certify(ex, t.name, seed=seed)
    lookup_wcet, lk_missing = lookup.wcet, ([] if lookup.wcet is not None else ["lookup"])
    F = wrist_path(ex.pose.pt, pc, qc)
    names = list(F)
    fixed, costs, exact, unexercised = fit_costs(np.stack([F[n] for n in names], axis=1), rest, names)
    # a path no pose can take (the other branch inside where this one is not, on some arms) is not missing
    missing = [n for n in unexercised if not (n == "other_inside" and not other_branch_inside_possible(ex.pose.pt))]
    rest_worst = _pose_worst(fixed, costs, ATAN_FEATURES) if exact and not missing else None
    missing += lk_missing
    wcet = None if rest_worst is None or lookup_wcet is None else int(lookup_wcet + rest_worst)
    _, st = pose_lookup_codes(ex.pose.pt, pc[:n_set], qc[:n_set])
    ok = tot[:n_set][st == 0]
    return PoseCost(t.name, int(len(tot)), float(np.median(ok if ok.size else tot)), int(tot.max()), wcet,
                    lookup_wcet, rest_worst, fixed, costs, exact, sorted(missing))


def pose_header_macro(name: str, target: str) -> str:
    return header_macro(name, target, "POSE_WCET")


def annotate_pose_header(ex, results) -> None:
    """Write the pose entry's certified worst cases (and medians) into ``NAME.h``, before its guard's end."""
    _insert_counts(ex, [f"/* Instructions per {ex.name}_pose_lookup call, counted in qemu (firmware_model.wcet.certify_pose):",
                        f" * worst case over every input ({ex.name}_lookup's worst case plus the pose path's), median of answered",
                        " * poses of the set. */"], results, "POSE_")


def describe_pose(r: PoseCost) -> str:
    """One line for ``export-c --pose --wcet``."""
    w = f"worst {r.wcet}" if r.wcet is not None else f"worst not certified ({', '.join(r.unexercised) or 'model not exact'})"
    return f"{r.target}: {w} instructions (measured max {r.max_measured}), median {r.median:g} ({r.calls} calls)"
