"""The arm and its workspace: kinematics (FK, IK, Jacobian, limits) and the validated Cartesian cube."""
from .arm import (ArmError, ArmModel, Check, CLOSED_FORMS, Joint, IK_TOL, LENGTH_UNITS, ANGLE_UNITS)  # noqa: F401
# one joint's transform T_j(q) = before M(q + offset) after, for other stages' chains (redundancy)
from .arm import _motion as joint_motion, _split as joint_split  # noqa: F401,E402
# a chain of chosen moving joints in numpy (the k-joint table's FK and Jacobian, the redundancy criteria)
from .chain import KChain  # noqa: F401,E402
# the three-joint arm of chosen joints, the others held (a three-joint table of a redundant arm; a k-joint table's
# held arm)
from .held import held_arm  # noqa: F401,E402
from .kinematics import (DEG, CONFIGS, parse_config, Puma560)  # noqa: F401
from .models import (ARM_FORMATS, ArmFormat, BUILTINS, PUMA560, arm_format, arm_rows, arms_summary, builtin,  # noqa: F401
                     load_arm, register_arm_format, point_joints, redundancy_row)
from .dhfile import parse_dh, load_dh, dh_text  # noqa: F401
from .workspace import (DEFAULT_CENTRE, DEFAULT_EDGE, DEFAULT_CONFIG, DEFAULT_KAPPA, WorkspaceError, Check, Workspace, cube_passes, largest_edge, largest_cube, ray_edge, search_workspace, workspace_report)  # noqa: F401
# jitted building blocks for other stages' kernels: fk_scalar(arm, q1, q2, q3) -> (x, y, z) m, where
# arm is an ArmModel's kernel_view (ArmView); jac_scalar(arm, q1, q2, q3, J) fills the 3x3 J (m/rad)
# fk_vec(arm, q) -> (x, y, z) m of K joint values q (K,), jac_vec(arm, q, J) fills the 3 x K J: arm an
# ArmModel's table_kernel_view (any K; for K = 3 the same bits as fk_scalar / jac_scalar)
from ._kernels import ArmView, fk_scalar, fk_vec, jac_scalar, jac_vec  # noqa: F401,E402
# the spherical wrist of a six-joint arm (the pose stage): detection, t, the wrist's Euler form, flange FK
from .wrist import (SPHERICAL_TOL, WristError, SphericalWrist, spherical_wrist, pose_fk, wrist_centre_arm, centre_offset)  # noqa: F401,E402
