"""yourdfpy as the outside oracle of a six-joint URDF: its forward kinematics of the six joints the integer pose
lookup returns reaches the target pose within the certified bounds (fixedpoint_som.pose.pose_bound), on 10^5
random poses (cube x 30 deg cone about the natural approach).  Skipped where yourdfpy is not installed."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fixedpoint_som.pose import pose_bound, pose_lookup, pose_set, pose_table, rotation_angle
from fixedpoint_som.robot import Workspace, builtin, wrist_centre_arm
from fixedpoint_som.table import build_table

POSES = 100_000


@pytest.mark.slow
def test_yourdfpy_fk_of_the_six_joints_reaches_the_pose_within_the_certificate(tmp_path):
    yd = pytest.importorskip("yourdfpy")
    from fixedpoint_som.certify import certify
    from fixedpoint_som.robot.urdf import load_urdf, urdf_text
    irb = builtin("irb140")
    flange = dataclasses.replace(irb, tip_frame=6)      # a URDF to the flange, 65 mm past the centre
    u = tmp_path / "irb6.urdf"
    u.write_text(urdf_text(flange, "irb6"))
    arm = load_urdf(str(u), "tip")
    tb = build_table(Workspace.for_arm(wrist_centre_arm(arm), *irb.cube), 6, 14, 14, 12)   # the IRB 140's cube
    pt = pose_table(tb)
    b = pose_bound(pt, certify(tb).bound)
    ps = pose_set(pt, POSES, 2025, cone_deg=30.0)
    q6, st = pose_lookup(pt, ps.p, ps.quat)
    ok = np.flatnonzero(st == 0)
    assert ok.size >= 0.9 * POSES
    robot = yd.URDF.load(str(u))
    assert len(robot.actuated_joint_names) == 6
    T = np.empty((ok.size, 4, 4))
    for k, i in enumerate(ok):
        robot.update_cfg(q6[i])
        T[k] = robot.get_transform("link6", "link0")          # the flange: the last actuated joint's child link
    et = np.linalg.norm(T[:, :3, 3] - ps.p[ok], axis=1)
    eo = rotation_angle(T[:, :3, :3], ps.R[ok])
    assert eo.max() <= b["orient_rad"] and et.max() <= b["tool_m"], (eo.max(), b["orient_rad"], et.max(), b["tool_m"])
    print(f"irb6.urdf: {ok.size} poses answered of {POSES}; tool point max {et.max() * 1e3:.3f} mm (certified "
          f"{b['tool_mm']:.3f}), orientation max {math.degrees(eo.max()):.4f} deg (certified {b['orient_deg']:.4f}), "
          "yourdfpy FK")
