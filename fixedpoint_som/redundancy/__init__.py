"""Redundant arms (k > 3 joints for a 3-D point): a k-joint chain, criteria that choose a posture within the
self-motion (posture / expected angle, joint-limit margin, potential energy, obstacle clearance, a user
function), and the self-motion resolution (R.1) over a lattice with continuation (docs/redundancy.md)."""
from .chain import KChain, joint_split  # noqa: F401
from .criteria import (G, CRITERIA, criterion, Posture, Limits, Margin, Masses, Energy, Sphere, Box, Capsule, OBSTACLE_KINDS,  # noqa: F401
                       obstacles_from_dicts, link_distances, min_clearance, Clearance, Weighted, UserCriterion)
from .selfmotion import (Resolution, damped_pinv, resolve_point, lattice_rings, resolve_lattice, neighbour_jump,  # noqa: F401
                         resolve_points)
from .table import (GAINS, DERIVATIVE_STEP, UnresolvedError, ResolvedTable, default_seed, build_resolved, build_resolved_table,  # noqa: F401
                    gain_matrices, posture_deviation, ResolvedKind, table_meta, criterion_obstacles, obstacle_dict,
                    table_blocked, quantise_resolved, keep_cells_within_limits)
from .blocked import DEPTH as BLOCKED_DEPTH, blocked_neurons, link_reach  # noqa: F401
from .spec import parse_prefer, load_obstacles, preference  # noqa: F401
from .learned import criterion_start, learning_criterion, learn_resolved  # noqa: F401,E402
