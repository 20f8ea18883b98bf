"""The arm and its workspace: kinematics (FK, IK, Jacobian, limits) and the validated Cartesian cube."""
from .kinematics import (DEG, CONFIGS, parse_config, Puma560, PUMA560)  # noqa: F401
from .workspace import (DEFAULT_CENTRE, DEFAULT_EDGE, DEFAULT_CONFIG, WorkspaceError, Check, Workspace, cube_passes, largest_edge, largest_cube, workspace_report)  # noqa: F401
# jitted building blocks for other stages' kernels: fk_scalar(geom, t1, t2, t3) -> (x, y, z) m
from ._kernels import fk_scalar  # noqa: F401,E402
