"""The vertex kinds (``trilinear``, ``blend``, ``curvature``; docs/kinds.md): values at the cell corners.

Their data and formats are :mod:`fixedpoint_som.table.kinds`, their lookup
:mod:`fixedpoint_som.lookup.vertex`, their protocol :mod:`fixedpoint_som.measure.vertex`, their
certificate :mod:`fixedpoint_som.certify.vertex` (docs/certify.md section 9), their sweep rows
:mod:`fixedpoint_som.sweep.kinds` and their optimiser :mod:`fixedpoint_som.optimum.kinds`.
"""
from __future__ import annotations

from .base import TableKind

SUMMARIES = {
    "trilinear": "Theta at the cell corners, integer trilinear interpolation",
    "blend": "Theta and d theta/dx at the cell corners: trilinear + half the blend of the vertex models' linear "
             "terms (exact for quadratics)",
    "curvature": "Theta and the gradient differences along the cell edges at the cell corners: the blend rule "
                 "with what enters it stored (smaller codes, half the loads)",
}

# what the C header says the table stores besides Theta, and the correction field's name (None: none)
STORES = {
    "trilinear": ", integer trilinear interpolation",
    "blend": " and their gradients, trilinear + 1/2 the blend of the vertex models' linear terms",
    "curvature": " and the gradient differences along the cell edges, trilinear + curvature term",
}
CORRECTIONS = {"trilinear": None, "blend": "gradient", "curvature": "edge difference"}
CORRECTION_CODES = {"trilinear": 0, "blend": 2, "curvature": 1}   # stored codes whose difference is E_a's

# the optimiser's grids of the Pareto plot (quick: every other n)
PARETO_GRIDS = {
    "trilinear": {"n": (4, 6, 8, 10, 14, 20, 28, 40), "r_w": (16,), "r_theta": (10, 12, 14, 16), "r_A": (0,)},
    "blend": {"n": (2, 3, 4, 5, 6, 8, 10, 14), "r_w": (16,), "r_theta": (10, 12, 14, 16), "r_A": (6, 8, 10, 12)},
    "curvature": {"n": (2, 3, 4, 5, 6, 8, 10, 14), "r_w": (16,), "r_theta": (10, 12, 14, 16), "r_A": (4, 6, 8, 10)},
}


class VertexKind(TableKind):
    """One vertex kind, ``name`` in :data:`NAMES` (the arithmetic differs by the kernels' mode only)."""

    NAMES = ("trilinear", "blend", "curvature")
    chip_mapping = None
    no_chip = ("a vertex table has no prototypes to compare: its cell is indexed directly from the position code "
               "(a neuron chip holds the paper's table, docs/kinds.md)")
    uses_r_w_storage = False
    has_search = False
    entry = "vertex"
    kind_column = True

    def __init__(self, name: str):
        # no import of the vertex data here: the registry is built while `fpsom --help` runs (no numpy)
        if name not in self.NAMES:
            raise ValueError(f"unknown vertex kind {name!r}; choose {', '.join(self.NAMES)}")
        self.name = self.label = name
        self.summary = SUMMARIES[name]
        self.pareto_grid = PARETO_GRIDS[name]
        self.stores = STORES[name]
        self.correction = CORRECTIONS[name]
        self.correction_codes = CORRECTION_CODES[name]

    def correction_bound(self, r_A: int) -> int:
        """The largest |code difference| entering the correction E_a (V.1): of two signed r_A-bit gradient codes
        (blend: G(v_a = 0) - G(v_a = 1), at most 2^r_A - 1), or one stored edge difference (curvature: 2^(r_A-1));
        0 without a correction (trilinear)."""
        return {0: 0, 1: 1 << (r_A - 1), 2: (1 << r_A) - 1}[self.correction_codes]

    @property
    def uses_r_A(self) -> bool:
        """Whether the kind stores a corrected (gain) field at r_A bits (:data:`fixedpoint_som.table.kinds.CORRECTED`)."""
        from fixedpoint_som.table.kinds import CORRECTED
        return self.name in CORRECTED

    def entries(self, n) -> int:
        from fixedpoint_som.table.kinds import vertices
        return vertices(n)

    def bits_per_entry(self, r_w, r_theta, r_A):
        from fixedpoint_som.table.kinds import bits_per_vertex
        return bits_per_vertex(self.name, r_theta, r_A)

    def storage_bits(self, n, r_w, r_theta, r_A):
        from fixedpoint_som.table.kinds import vertex_storage_bits
        return vertex_storage_bits(self.name, n, r_theta, r_A)

    def memory_bytes(self, n) -> int:
        from fixedpoint_som.table.kinds import vertex_build_bytes
        return vertex_build_bytes(self.name, n)

    def build_float(self, ws, n):
        from fixedpoint_som.table.kinds import build_vertex_float
        return build_vertex_float(ws, self.name, n)

    def quantise(self, ft, r_w, r_theta, r_A):
        from fixedpoint_som.table.kinds import quantise_vertex
        return quantise_vertex(ft, r_w, r_theta, r_A)

    def lookup_codes(self, table, xq, search="auto"):
        from fixedpoint_som.lookup import vertex_lookup_codes
        return vertex_lookup_codes(table, xq)

    def lookup(self, table, x, search="auto"):
        from fixedpoint_som.lookup import vertex_lookup
        return vertex_lookup(table, x)

    def position_step(self, table) -> float:
        cell = float(max(table.workspace.edge / s for s in table.shape))
        return max(float(table.fmt.positions[0].scale), cell * 2.0 ** -table.fmt.frac_bits)

    def float_lookup(self, ft, x):
        from fixedpoint_som.lookup import vertex_float_lookup
        return vertex_float_lookup(ft, x)

    def errors(self, table, points, true_theta, search="auto"):
        from fixedpoint_som.lookup import vertex_errors
        return vertex_errors(table, points, true_theta)

    def evaluate(self, table, ts=None, n_random=None, seed=None, search="auto", bound=False, progress=None):
        from fixedpoint_som.measure import evaluate_vertex
        st = evaluate_vertex(table, ts, n_random, seed, bound=bound)
        if progress is not None:
            progress(1)                      # one stage (measure.evaluate_steps)
        return st

    def certify(self, table, gap=None, progress=None, joint=True):
        from fixedpoint_som.certify import DEFAULT_GAP, certify_vertex
        return certify_vertex(table, DEFAULT_GAP if gap is None else gap, progress=progress, joint=joint)

    def certificate_report(self, table, cert, cells=False, worst=10):
        from fixedpoint_som.certify import vertex_certificate_report
        return vertex_certificate_report(table, cert, cells, worst)

    def code_errors(self, table, codes):
        from fixedpoint_som.certify import vertex_code_errors
        return vertex_code_errors(table, codes)

    def sweep_into_store(self, store, ws, configs, n_random, seed, progress=None, **executor):
        from fixedpoint_som.sweep.kinds import kind_into_store   # computed in this process: no executor
        return kind_into_store(store, ws, self, configs, n_random, seed, progress=progress)

    def optimise(self, ws, budget_bytes=None, tolerance_mm=None, n_random=100_000, seed=0, model=None,
                 quick_model=False, progress=None, max_bytes=None):
        from fixedpoint_som.optimum.kinds import kind_budget, kind_tolerance
        if tolerance_mm is not None:
            return kind_tolerance(ws, self, tolerance_mm, n_random, seed, model=model, max_bytes=max_bytes)
        return kind_budget(ws, self, budget_bytes, n_random, seed, model=model)

    def tolerance_floor(self, ws, tolerance_mm, n_random=100_000, seed=0, model=None, quick_model=False):
        from fixedpoint_som.optimum.kinds import kind_model, kind_tolerance_floor
        model = model or kind_model(ws, self, seed=seed)
        return model, kind_tolerance_floor(self, model, tolerance_mm)

    def describe_build(self, table, label) -> str:
        f = table.fmt
        return (f"{self.name}, n={label} cells ({table.V} vertices), r_w={f.r_w} r_theta={f.r_theta}"
                + (f" r_A={f.r_A}" if self.uses_r_A else "") + f", {f.bits_per_vertex} bits/vertex, "
                f"{table.storage_bits} bits by (5.1)'s counterpart, {f.frac_bits} fraction bits")
