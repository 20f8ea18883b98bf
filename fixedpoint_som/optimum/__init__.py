"""Optimal information distribution (section 5): the error model (5.2) and the optimum (5.3)."""
from .model import (EXACT_BITS, integer_winners, resolution_error, ErrorModel, fit_error_model, validate_model)  # noqa: F401
from .optimise import (N_CAP, parse_bytes, parse_length_mm, storage_bits, optimal_resolutions, continuous_optimum, equal_resolution_optimum, rounded, integer_candidates, measure_configs, pareto_front, candidate_table, optimise_budget, budget_ladder, optimise_tolerance, write_table, QUICK_MODEL_GRID, model_fit_ticks, fit_model, Optimum, find_optimum)  # noqa: F401
from .optimise import certified_bound_mm  # noqa: F401,E402  (issue 10)
from .optimise import budget_candidates, optimum_steps, tolerance_ladder  # noqa: F401,E402
