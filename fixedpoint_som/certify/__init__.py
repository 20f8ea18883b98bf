"""The certified maximum error of a table over its whole cube, and the adversarial search (docs/certify.md)."""
from .bound import DEFAULT_GAP, Certificate, certificate_report, certify, exhaustive_cell_errors  # noqa: F401
from .chain import (ChainError, DHChain, SerialChain, arm_view, axis_distance_bounds, dh_chain, hessian_bounds,  # noqa: F401
                    joint_range, serial_chain, table_hessian_bounds, uncertifiable_reason)
from .search import (NEIGHBOURS, adversarial_max, answer_code_errors, cell_candidates, code_errors, corner_candidates,  # noqa: F401
                     grid_cell_boxes, hill_climb, pattern_climb, point_candidates, worst_candidates)
from .stored import certificate_record, certified_record, save_certified  # noqa: F401,E402
