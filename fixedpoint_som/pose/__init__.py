"""Pose in, six joints out: the flange pose (point and quaternion) to all six joints of a spherical-wrist arm.

The position table answers joints 1-3 for the wrist centre; the wrist's three angles follow from the
orientation in integer arithmetic (a table sine/cosine, atan2 by one division and a table polynomial; rounding stated once in ``_kernels``; docs/pose.md).
"""
from .core import (STATUS_CLAMPED, STATUS_SATURATED, STATUS_SINGULAR, STATUS_LIMIT, STATUS_ORIENTATION,  # noqa: F401
                   STATUS_BITS, BRANCHES, DEFAULT_R_R, DEFAULT_SINGULAR_DEG, PoseError, PoseFormat, PoseView,
                   PoseTable, pose_table, matrix_from_quaternion, quaternion_from_matrix, rotation_angle,
                   encode_pose, pose_lookup_codes, table_joint_codes, decode_pose_joints, pose_lookup,
                   status_counts, flange_pose)
from .measure import (DEFAULT_APPROACH, DEFAULT_CONE_DEG, DEFAULT_POSES, DEFAULT_SEED, ORIENTATIONS,  # noqa: F401
                      PoseSet, orientations, approach_candidates, natural_approach, pose_set, pose_errors, evaluate_pose)
# jitted building blocks (no validation; the rounding rule and formats in ._kernels' docstring)
from ._kernels import (rshift, sat, wrap, sincos, atan2m,  # noqa: F401,E402
                       prepare as prepare_pose, wrist_lookup, ATAN_TAB, ATAN_F, ATAN_USH, ATAN_S1, ATAN_S2,
                       SC_BITS, SC_TAB, SC_P, SC_K3, SINCOS_LSB)
from .bound import atan_residual, magnitude_residual, pose_bound  # noqa: F401,E402
from .path import (ATAN_FEATURES, JOINT_PATHS, joint_paths_possible, other_branch_inside_possible,  # noqa: F401,E402
                   wrist_path)
from .report import (MATRIX_COLUMNS, QUATERNION_COLUMNS, POSE_ROW_COLUMNS, POSE_BOUND_COLUMNS, lookup_poses,  # noqa: F401,E402
                     pose_accuracy, pose_figures, read_poses, with_pose_columns)  # noqa: F401,E402
from .optimum import pose_optimum  # noqa: F401,E402
