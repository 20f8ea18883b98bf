"""The Robotics Toolbox for Python as the outside oracle: the toolbox's own model of each six-axis built-in
(roboticstoolbox.models.DH) computes the flange pose of the six joints the integer pose lookup returns, on
10^5 random poses per arm (cube x 30 deg cone about the natural approach), and the pose reached is the target
within the measured error.  Skipped where the toolbox is not installed."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fixedpoint_som.pose import atan_residual, pose_lookup, pose_set, pose_table, rotation_angle
from fixedpoint_som.robot import pose_fk

from tests.pose.test_pose import SIX_AXIS, table_of

TOOLBOX = {"puma560": "Puma560", "stanford": "Stanford", "irb140": "IRB140", "kr5": "KR5"}
POSES = 100_000


@pytest.mark.slow
@pytest.mark.parametrize("name", SIX_AXIS)
def test_toolbox_fk_of_the_six_joints_reaches_the_pose(name):
    rtb = pytest.importorskip("roboticstoolbox")
    robot = getattr(rtb.models.DH, TOOLBOX[name])()
    tb = table_of(name, n=6, bits=(14, 14, 12))
    pt = pose_table(tb)
    ps = pose_set(pt, POSES, 2024, cone_deg=30.0)
    q6, st = pose_lookup(pt, ps.p, ps.quat)
    ok = st == 0
    assert ok.sum() >= 0.95 * POSES
    T = np.asarray(robot.fkine(q6[ok]).A)                      # the toolbox's flange poses (N, 4, 4)
    ours = pose_fk(tb.workspace.arm, q6[ok])
    assert np.abs(T - ours).max() < 1e-9                       # the oracle and this tool's chain agree
    et = np.linalg.norm(T[:, :3, 3] - ps.p[ok], axis=1)
    eo = rotation_angle(T[:, :3, :3], ps.R[ok])
    # measured: the orientation error within the wrist's output LSBs and the quaternion's quantisation;
    # the tool point within the wrist centre's (the position table's) error plus |t| times the orientation error
    # (and the three arctangents' residual, fixedpoint_som.pose.atan_residual)
    tol = sum(f.scale for f in pt.fmt.joints) / 2 + 4 * 2.0 ** -pt.fmt.quat_frac + 3 * atan_residual() + 1e-6
    assert eo.max() < tol
    ec = np.linalg.norm(tb.workspace.arm.fk(q6[ok, :3]) - ps.centre[ok], axis=1)
    assert np.all(et <= ec + np.linalg.norm(pt.wrist.t) * eo + 1e-6)
    print(f"{name}: {ok.sum()} poses answered of {POSES}; tool-point error max {et.max() * 1e3:.3f} mm, "
          f"orientation error max {math.degrees(eo.max()):.4f} deg (toolbox FK)")
