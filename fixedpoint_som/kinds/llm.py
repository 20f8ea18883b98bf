"""The paper's table (kind ``llm``): w, Theta, A per neuron, the nearest neuron's local linear model (4.1)."""
from __future__ import annotations

from .base import TableKind


class LLMKind(TableKind):
    """The kind ``llm``: every member is the paper's table's own function of its stage."""

    name = "llm"
    label = "llm (the paper's table)"
    summary = "the paper's table: w, Theta, A per neuron, nearest neuron's local linear model (4.1)"
    uses_r_A = True
    uses_r_w_storage = True
    has_search = True
    entry = "neuron"
    kind_column = False
    chip_mapping = ("one neuron per chip unit: the prototype w (3 components of r_w bits) and its answer Theta, A "
                    "(the unit's category); the chip's winner is the nearest prototype (docs/chip.md)")
    no_chip = None
    pareto_grid = {"n": (6, 8, 10, 14, 20, 28, 40), "r_w": (12, 14), "r_theta": (10, 12, 14), "r_A": (8, 10, 12)}

    def entries(self, n) -> int:
        from fixedpoint_som.table import neurons
        return neurons(n)

    def bits_per_entry(self, r_w, r_theta, r_A):
        from fixedpoint_som.table import bits_per_neuron
        return bits_per_neuron(r_w, r_theta, r_A)

    def storage_bits(self, n, r_w, r_theta, r_A):
        from fixedpoint_som.table import storage_bits
        return storage_bits(n, r_w, r_theta, r_A)

    def memory_bytes(self, n) -> int:
        from fixedpoint_som.table import built_table_bytes
        return built_table_bytes(n)

    def build_float(self, ws, n):
        from fixedpoint_som.table import build_converged
        return build_converged(ws, n)

    def quantise(self, ft, r_w, r_theta, r_A):
        from fixedpoint_som.table import quantise_table
        return quantise_table(ft, r_w, r_theta, r_A)

    def lookup_codes(self, table, xq, search="auto"):
        from fixedpoint_som.lookup import lookup_codes
        return lookup_codes(table, xq, search)

    def lookup(self, table, x, search="auto"):
        from fixedpoint_som.lookup import lookup
        return lookup(table, x, search)

    def float_lookup(self, ft, x):
        from fixedpoint_som.lookup import float_lookup
        return float_lookup(ft, x)

    def errors(self, table, points, true_theta, search="auto"):
        from fixedpoint_som.lookup import evaluate_points
        return evaluate_points(table, points, true_theta, search)

    def evaluate(self, table, ts=None, n_random=None, seed=None, search="auto", bound=False, progress=None):
        from fixedpoint_som.measure import DEFAULT_RANDOM, DEFAULT_SEED, evaluate
        return evaluate(table, ts, DEFAULT_RANDOM if n_random is None else n_random,
                        DEFAULT_SEED if seed is None else seed, search=search, bound=bound, progress=progress)

    def certify(self, table, gap=None, progress=None, joint=True):
        from fixedpoint_som.certify import DEFAULT_GAP, certify
        return certify(table, DEFAULT_GAP if gap is None else gap, progress=progress, joint=joint)

    def certificate_report(self, table, cert, cells=False, worst=10):
        from fixedpoint_som.certify import certificate_report
        return certificate_report(table, cert, cells, worst)

    def code_errors(self, table, codes):
        from fixedpoint_som.certify import code_errors
        return code_errors(table, codes)

    def sweep_into_store(self, store, ws, configs, n_random, seed, progress=None, **executor):
        from fixedpoint_som.sweep import run_into_store
        return run_into_store(store, ws, configs, n_random, seed, progress=progress, **executor)

    def optimise(self, ws, budget_bytes=None, tolerance_mm=None, n_random=100_000, seed=0, model=None,
                 quick_model=False, progress=None, max_bytes=None):
        from fixedpoint_som.optimum.kinds import llm_choice
        return llm_choice(ws, self, budget_bytes, tolerance_mm, n_random, seed, quick_model, progress, model,
                          max_bytes)

    def tolerance_floor(self, ws, tolerance_mm, n_random=100_000, seed=0, model=None, quick_model=False):
        from fixedpoint_som.optimum.optimise import fit_model, tolerance_ladder
        model = model or fit_model(ws, n_random, seed, quick_model)
        ladder = tolerance_ladder(model, tolerance_mm)
        return model, min((self.image_bytes(*c) for c in ladder), default=1 << 62)

    def describe_build(self, table, label) -> str:
        f = table.fmt
        return (f"n={label} (N={table.N}), r_w={f.r_w} r_theta={f.r_theta} r_A={f.r_A}, {f.bits_per_neuron} bits/neuron, "
                f"{table.storage_bits} bits by (5.1), accumulator {table.accumulator_bits} bits")
