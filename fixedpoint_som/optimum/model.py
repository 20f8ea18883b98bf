"""The error model e^MAX(n, r_w, r_theta, r_A) = e^LA(n) + e^RES(n, r_w, r_theta, r_A) (5.2).

Derivation (from the lookup's arithmetic and the arm's Jacobian J)
-------------------------------------------------------------------
The integer lookup differs from the unquantised one (4.1) by

    dTheta = A (dx - dw) + dTheta_c + dA (x - w) + rounding of the output,

with dx, dw the position quantisation (|dx_j|, |dw_j| <= q_x / 2, q_x = E/(2^r_w - 1)),
dTheta_c and the output rounding each <= q_theta / 2 per joint (q_theta ~ span 2^-r_theta),
and dA <= q_A / 2 per coefficient (q_A ~ 2 A_max 2^-r_A, by the gain format) multiplied by
|x - w| <= half a cell diagonal, proportional to E / n.  The Cartesian error is
J dTheta; J A = 1, so the first term maps back to |dx - dw| ~ q_x.  Hence

    e^RES  ~  k_w 2^-r_w  +  k_theta 2^-r_theta  +  k_A 2^-r_A / n          (mm)

and, with (4.4), e^MAX ~ C n^b + e^RES.  The constants are fitted from measurements
that isolate each source: the maximum Cartesian distance between the robot positions
reached with the integer and with the unquantised table, with one resolution varied and
the other two at 30 bits (where their contribution is below 10^-6 mm).  The sum of
maxima is a bound for the maximum of the sum, so the model errs on the safe side.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from fixedpoint_som.lookup import linear_float_batch, lookup, winners
from fixedpoint_som.measure import DEFAULT_SEED, fit_power_law, measure_la, test_points
from fixedpoint_som.table import FloatTable, build_converged, quantise_table
from fixedpoint_som.robot import Workspace

EXACT_BITS = 30


def integer_winners(tb, x) -> np.ndarray:
    """Flat index of the integer lookup's winner (2.1) for points ``x`` (M, 3) m: :func:`lookup.winners`."""
    return winners(tb, x)


def resolution_error(ft: FloatTable, r_w: int, r_theta: int, r_A: int, ts, quantise=quantise_table) -> float:
    """e^RES measured: max |FK(Theta_fixed(x)) - FK(Theta_float,c(x))| over the test points, mm.

    Theta_float,c is (4.1) with the float entries of the *same* winner c the integer
    lookup chose, so the difference is the resolution error alone (a different winner at a
    cell boundary would add the jump between two neighbours' linearisations, an e^LA effect).
    ``quantise(ft, r_w, r_theta, r_A)`` stores the table (a kind's ``quantise``); the table's k joints reach the
    point by the arm's ``table_fk``.
    """
    tb = quantise(ft, r_w, r_theta, r_A)
    th_q, _ = lookup(tb, ts.points)
    c = integer_winners(tb, ts.points)
    th_f = linear_float_batch(ft, c, ts.points)
    arm = ft.workspace.arm
    fk = arm.fk if arm.k == 3 else arm.table_fk
    return float(np.linalg.norm(fk(th_q) - fk(th_f), axis=1).max() * 1000.0)


@dataclass(frozen=True)
class ErrorModel:
    """e^MAX = C n^b + k_w 2^-r_w + k_theta 2^-r_theta + k_A 2^-r_A / n, in mm."""

    C: float
    b: float
    k_w: float
    k_theta: float
    k_A: float
    b_se: float = 0.0
    spread: dict | None = None   # per source: max/min ratio of the fitted points to the fit
    k: int = 3                   # the table's joints: (5.1) counts 3 r_w + k r_theta + 3k r_A bits per neuron

    def __post_init__(self):
        # one key order (w, theta, A) however the model was made: fitted, or read back from the
        # model cache (a JSON file) -- the same inputs give the same output bytes
        if self.spread is not None:
            order = {s: i for i, s in enumerate(("w", "theta", "A"))}
            object.__setattr__(self, "spread", dict(sorted(self.spread.items(), key=lambda kv: order.get(kv[0], 3))))

    def e_la(self, n) -> float:
        return self.C * np.power(n, self.b)

    def e_res(self, n, r_w, r_theta, r_A):
        return (self.k_w * np.exp2(-np.asarray(r_w, float)) + self.k_theta * np.exp2(-np.asarray(r_theta, float))
                + self.k_A * np.exp2(-np.asarray(r_A, float)) / np.asarray(n, float))

    def e_max(self, n, r_w, r_theta, r_A):
        """Predicted maximum Cartesian error (mm), eq. (5.2)."""
        return self.e_la(n) + self.e_res(n, r_w, r_theta, r_A)

    def to_dict(self) -> dict:
        """The fields (``k`` only for a table of more joints than three: a three-joint model's fields as ever)."""
        d = asdict(self)
        if self.k == 3:
            del d["k"]
        return d


def fit_error_model(ws: Workspace, ns=(8, 16, 32), bits=(8, 10, 12, 14, 16), la_ns=(6, 8, 11, 16, 23, 32, 45),
                    n_random: int = 20_000, seed: int = DEFAULT_SEED, progress=None,
                    kind=None) -> tuple[ErrorModel, list[dict]]:
    """Fit the model's constants from isolating measurements; returns (model, measurement rows).

    ``kind``: a :class:`fixedpoint_som.kinds.TableKind` of the paper's table whose ``build_float`` and ``quantise``
    make the tables (a redundant arm's k-joint table of one criterion: (5.1) over k); default the converged table.

    e^LA: (4.3) fitted over ``la_ns``.  Each resolution term: e^RES measured at every n in
    ``ns`` and r in ``bits`` for that source, the other two at EXACT_BITS; the constant is
    the geometric mean of e 2^r (times n for A), i.e. a least-squares fit of log e with the
    slope fixed at one octave per bit.
    """
    la = measure_la(ws, la_ns, n_random, seed, kind=kind)
    fit = fit_power_law([r["n"] for r in la], [r["e_la_max_mm"] for r in la])
    rows = []
    logs = {"w": [], "theta": [], "A": []}
    for n in ns:
        ft = build_converged(ws, n) if kind is None else kind.build_float(ws, n)
        ts = test_points(ws, ft.shape, n_random, seed)
        for src in ("w", "theta", "A"):
            for r in bits:
                res = {"w": EXACT_BITS, "theta": EXACT_BITS, "A": EXACT_BITS}
                res[src] = r
                e = resolution_error(ft, res["w"], res["theta"], res["A"], ts,
                                     quantise_table if kind is None else kind.quantise)
                rows.append({"source": src, "n": n, "r": r, "e_res_mm": e})
                logs[src].append(math.log(e) + r * math.log(2) + (math.log(n) if src == "A" else 0.0))
                if progress:
                    progress(1)
    k = {s: math.exp(float(np.mean(v))) for s, v in logs.items()}
    spread = {s: math.exp(float(np.max(v) - np.min(v))) for s, v in logs.items()}
    model = ErrorModel(C=fit["C"], b=fit["b"], k_w=k["w"], k_theta=k["theta"], k_A=k["A"],
                       b_se=fit["b_se"], spread=spread, k=ft.k)
    return model, rows


def validate_model(model: ErrorModel, sweep_rows) -> dict:
    """Predicted / measured e_max over sweep rows: median, min and max ratio."""
    ratios = np.array([model.e_max(r["n"], r["r_w"], r["r_theta"], r["r_A"]) / r["e_max_mm"]
                       for r in sweep_rows])
    return {"rows": len(ratios), "median_ratio": float(np.median(ratios)),
            "min_ratio": float(ratios.min()), "max_ratio": float(ratios.max()),
            "worst_factor": float(max(ratios.max(), 1.0 / ratios.min()))}
