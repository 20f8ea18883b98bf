"""Answering a query: the winner search (2.1) and the linear output (4.1), integer and float."""
from .api import (STATUS_CLAMPED, STATUS_SATURATED, STATUS_BLOCKED, MAX_BUCKETS, SEARCHES, axis_buckets, encode_positions, lookup_codes, lookup_codes_into, winner_codes, winners, lookup_given_winners, linear_float_batch, evaluate_points, decode_joints, lookup, raw_codes, float_lookup)  # noqa: F401
from .search import (BucketIndex, buckets_per_axis, int_index, float_index, winners_codes, winners_float, csr_index, winners_codes_static)  # noqa: F401
# jitted building blocks for other stages' kernels (no validation: callers pass codes in range)
from ._kernels import (linear_float, linear_float_into, linear_int, joint_code, position_code, nearest_on_axis,  # noqa: F401,E402
                       winner_grid, brute_winner, point_errors, row_errors)
# a kernel text jitted per joint count k (K_JOINTS a compile-time constant: loops over the joints unrolled)
from ._kernels import K_JOINTS, for_joints  # noqa: F401,E402
# the grid kernel's blocking (benchmarks/lookup_speed.py compiles its C reference with the same)
from ._kernels import BLOCK as GRID_BLOCK, DIST as GRID_DIST  # noqa: F401,E402
# a software prefetch of a table row, for other stages' kernels (a cache hint: never changes a result)
from ._prefetch import prefetch_rows  # noqa: F401
# jitted exact winner search (2.1) and its bucket maintenance, over a BucketIndex view (see ._search_kernels)
from ._search_kernels import (winner_exact, winner_metric, winners_exact, bucket_of, bucket_move, bucket_link,  # noqa: F401,E402
                              eval_fixed_exact, eval_float_exact, two_nearest_float)
# the vertex kinds (trilinear, blend, curvature): integer lookup, float reference, per-point errors
from ._vertex_kernels import vertex_codes  # noqa: F401,E402  one code's integer answer (jitted): the certificate's exact enumeration
from .vertex import vertex_lookup_codes, vertex_unsaturated_codes, vertex_correction_terms, vertex_lookup, vertex_float_lookup, vertex_errors, resample_llm  # noqa: F401,E402
