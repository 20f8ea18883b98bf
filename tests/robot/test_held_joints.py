"""A k-joint table names its held arm's three joints (ArmModel.with_table_joints(joints, held=...)): the cube, branch
and checks are robot.held_arm's of those joints; the default (the first three) leaves every arm and record unchanged."""
import os

import numpy as np
import pytest

from fixedpoint_som.robot import ArmError, ArmModel, KChain, Workspace, builtin, held_arm, load_arm

PANDA4 = os.path.join(os.path.dirname(__file__), "..", "..", "fixedpoint_som", "robot", "arms", "panda4.dh")
CENTRE, EDGE = (0.45, 0.0, 0.45), 0.3


@pytest.fixture(scope="module")
def panda():
    return load_arm(PANDA4)


def test_default_held_is_the_first_three_and_the_record_unchanged():
    px = builtin("px150")
    a4 = px.with_table_joints((0, 1, 2, 3))
    assert a4 == px.with_table_joints((0, 1, 2, 3), held=(0, 1, 2))
    assert a4.held_indices is None and a4.held_joint_indices == (0, 1, 2) and "held_joints" not in a4.to_dict()
    assert a4.posture == px.posture and a4.held == px      # the held arm: the same arm, its table the first three
    assert px.with_table_joints((0, 1, 2)) is px


def test_the_held_arm_is_held_arm_of_those_joints(panda):
    k = panda.with_table_joints((0, 1, 2, 3), held=(0, 1, 3))
    ref = held_arm(panda, (0, 1, 3), {2: 0.0})
    assert k.held_joint_indices == (0, 1, 3) and k.to_dict()["held_joints"] == [0, 1, 3]
    # the arm's posture (0, -0.3, 0 on joints 1-3; joint 4 held at -2.2) read at joints 1, 2, 4
    assert k.posture == (0.0, -0.3, -2.2) and k.held.posture == k.posture
    q3 = np.random.default_rng(1).uniform(-1, 1, (50, 3)) + [0, 0, -1.5]
    assert np.abs(k.fk(q3) - ref.fk(q3)).max() < 1e-12           # the three-joint kinematics are the held arm's
    assert np.abs(k.held.fk(q3) - ref.fk(q3)).max() < 1e-12
    assert [j.name for j in k.table_joints] == ["A1", "A2", "A4"]
    q4 = k.table_chain.held_posture(q3)                          # the k-joint posture: joint 3 at 0
    assert np.array_equal(q4[:, [0, 1, 3]], q3) and np.all(q4[:, 2] == 0.0)
    assert np.abs(k.table_fk(q4) - ref.fk(q3)).max() < 1e-12
    assert ArmModel.from_dict(k.to_dict()) == k


def test_the_cube_is_the_held_arms(panda):
    with pytest.raises(ValueError):                               # joints 1-3 alone: singular everywhere
        Workspace.for_arm(panda.with_table_joints((0, 1, 2, 3)), centre=CENTRE, edge=EDGE)
    k = panda.with_table_joints((0, 1, 2, 3), held=(0, 1, 3))
    ws = Workspace.for_arm(k, centre=CENTRE, edge=EDGE)
    held = Workspace.for_arm(held_arm(panda, (0, 1, 3), posture=(0.0, -0.3, -2.2)), centre=CENTRE, edge=EDGE)
    assert ws.posture == held.posture
    x = np.asarray(ws.origin) + EDGE * np.random.default_rng(2).random((20, 3))
    assert np.abs(ws.ik(x) - held.ik(x)).max() < 1e-9
    # the workspace's own conversion: its posture read at the held arm's joints
    ws3 = Workspace._unchecked(centre=CENTRE, edge=EDGE, arm=panda, posture=(0.0, -0.3, 0.0))
    assert ws3.with_table_joints((0, 1, 2, 3), held=(0, 1, 3)).posture == (0.0, -0.3, -2.2)


@pytest.mark.parametrize("held, msg", [
    ((0, 1, 4), "three of the table's joints"),
    ((0, 3, 1), "increasing order"),
    ((0, 1), "three of the table's joints"),
    ((0, 1, 1), "three of the table's joints"),
])
def test_bad_held_joints_are_refused(panda, held, msg):
    with pytest.raises(ArmError, match=msg):
        panda.with_table_joints((0, 1, 2, 3), held=held)


def test_held_refusals_on_three_joints_and_limits(panda):
    with pytest.raises(ArmError, match="its own held arm"):
        panda.with_table_joints((0, 1, 2), held=(0, 1, 3))
    # the held joint A3 at 0 (it has no hold value), outside limits that exclude 0
    narrow = panda.with_joint(3, lower=0.1, upper=1.0)
    with pytest.raises(ArmError, match="outside its limits"):
        narrow.with_table_joints((0, 1, 2, 3), held=(0, 1, 3))


@pytest.mark.parametrize("value", [[0, 1, 9], "x", [0, 1], [0, 2, 2], [0, 1, 3, 2]])
def test_a_bad_held_record_is_refused_when_read(panda, value):
    rec = panda.with_table_joints((0, 1, 2, 3), held=(0, 1, 3)).to_dict()
    rec["held_joints"] = value
    with pytest.raises(ArmError):
        ArmModel.from_dict(rec)


def test_kchain_of_the_arm_itself_keeps_the_first_three(panda):
    ch = KChain(panda)
    q = ch.held_posture(np.array([[0.1, 0.2, 0.3]]))
    assert q.tolist() == [[0.1, 0.2, 0.3, -2.2]]
