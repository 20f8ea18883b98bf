"""The redundant arms the claims use: the PincherX 150 (built-in, against its URDF), the Panda's first four
joints and its first six (the shipped DH files, against the Robotics Toolbox's own Panda), the held three-joint arms,
point_joints."""
import json
import os

import numpy as np
import pytest

from fixedpoint_som.redundancy import KChain
from fixedpoint_som.redundancy.claims import PANDA4_FILE, PANDA6_FILE
from fixedpoint_som.redundancy.held import held_arm
from fixedpoint_som.robot import builtin, load_arm, point_joints

HERE = os.path.dirname(os.path.abspath(__file__))


def test_panda4_is_the_toolboxs_panda_to_the_origin_of_frame_5():
    ref = json.load(open(os.path.join(HERE, "panda_rtb_reference.json")))
    arm = load_arm(PANDA4_FILE)
    q = np.array(ref["q"])
    assert np.abs(KChain(arm).fk(q[:, :4]) - np.array(ref["p"])).max() < 1e-12
    lim = np.array(ref["qlim"])[:4]
    assert np.array_equal(np.array([[j.lower, j.upper] for j in arm.joints]), lim)


def test_panda4_against_the_live_toolbox():
    rtb = pytest.importorskip("roboticstoolbox")
    robot = rtb.models.DH.Panda()
    q = np.random.default_rng(3).uniform(-1.5, -0.1, (10, 7))
    p = np.array([robot.fkine_all(t)[5].t for t in q])
    assert np.abs(KChain(load_arm(PANDA4_FILE)).fk(q[:, :4]) - p).max() < 1e-12


def test_panda6_is_the_toolboxs_panda_to_its_tool_centre_point():
    ref = json.load(open(os.path.join(HERE, "panda_rtb_reference.json")))
    arm = load_arm(PANDA6_FILE)
    q = np.array(ref["q"])
    assert np.abs(KChain(arm).fk(q[:, :6]) - np.array(ref["tcp"])).max() < 1e-12
    assert np.array_equal(np.array([[j.lower, j.upper] for j in arm.joints]), np.array(ref["qlim"])[:6])
    assert point_joints(arm) == (0, 1, 2, 3, 4, 5)       # every one of the six moves the point


def test_panda6_against_the_live_toolbox():
    rtb = pytest.importorskip("roboticstoolbox")
    robot = rtb.models.DH.Panda()
    q = np.random.default_rng(4).uniform(-1.5, 1.5, (10, 7))
    p = np.array([robot.fkine(t).t for t in q])
    assert np.abs(KChain(load_arm(PANDA6_FILE)).fk(q[:, :6]) - p).max() < 1e-12


def test_px150_builtin_is_its_urdf():
    pytest.importorskip("yourdfpy")
    arm = builtin("px150")
    u = load_arm(os.path.join(HERE, "px150.urdf"), tip="ee_gripper_link", hold={"wrist_rotate": 0.0})
    q = np.random.default_rng(1).uniform(-1.5, 1.5, (200, 4))
    assert np.abs(KChain(arm).fk(q) - KChain(u, k=4).fk(q)).max() < 1e-12
    assert np.allclose([[j.lower, j.upper] for j in arm.joints], [[j.lower, j.upper] for j in u.joints[:4]], atol=1e-12)


@pytest.mark.parametrize("spec,table,values", [("px150", (0, 1, 2), None), (PANDA4_FILE, (0, 1, 3), {2: 0.3})])
def test_held_arm_places_the_same_point(spec, table, values):
    arm = builtin(spec) if spec == "px150" else load_arm(spec)
    h = held_arm(arm, table, values)
    lim = h.qlim_array
    q3 = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * np.random.default_rng(2).random((100, 3))
    full = np.empty((100, 4))
    held = [i for i in range(4) if i not in table][0]
    full[:, list(table)] = q3
    full[:, held] = (values or {}).get(held, arm.joints[held].hold or 0.0)
    assert np.abs(h.fk(q3) - KChain(arm).fk(full)).max() < 1e-12


def test_point_joints_finds_the_joints_that_move_the_point():
    assert point_joints(builtin("puma560")) == (0, 1, 2)          # joint 4 turns about the wrist centre
    assert point_joints(builtin("px150")) == (0, 1, 2, 3)
    assert point_joints(load_arm(PANDA4_FILE)) == (0, 1, 2, 3)
    with pytest.raises(ValueError, match="three increasing joints"):
        held_arm(builtin("px150"), (0, 2))
