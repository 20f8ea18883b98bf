"""URDF arms (yourdfpy): the chain to a tip link, fixed joints folded, held joints, refusals."""
import sys

import numpy as np
import pytest

from fixedpoint_som.robot import ArmError, builtin, load_arm
from fixedpoint_som.robot.urdf import load_urdf, urdf_text



@pytest.fixture(autouse=True, scope="module")
def yourdfpy():
    """yourdfpy (with trimesh and scipy) is imported when these tests run, not while the suite is collected."""
    return pytest.importorskip("yourdfpy")


def poses(arm, n, seed):
    lim = arm.qlim_array
    return lim[:, 0] + (lim[:, 1] - lim[:, 0]) * np.random.default_rng(seed).random((n, 3))


@pytest.mark.parametrize("name", ["nonortho75", "stanford", "puma560", "leg3"])
def test_urdf_of_a_dh_arm_has_the_same_fk_as_the_arm_and_as_yourdfpy(name, tmp_path, yourdfpy):
    arm = builtin(name).with_offset(2, 0.1)
    f = tmp_path / f"{name}.urdf"
    f.write_text(urdf_text(arm, name))
    u = load_arm(str(f), tip="tip")
    assert u.convention == "urdf" and u.tip_frame == arm.tip_frame
    q = poses(arm, 20, 0)
    assert np.abs(u.fk(q) - arm.fk(q)).max() < 1e-12
    J = u.jacobian(q)
    assert np.abs(J - arm.jacobian(q)).max() < 1e-12
    # yourdfpy's own forward kinematics of the file
    robot = yourdfpy.URDF.load(str(f), load_meshes=False)
    names = robot.actuated_joint_names
    for qq in q[:5]:
        robot.update_cfg(dict(zip(names, [*qq, *[0.0] * (len(names) - 3)])))
        assert np.abs(robot.get_transform("tip", "link0")[:3, 3] - arm.fk(qq)).max() < 1e-12


def test_held_joint_and_record(tmp_path):
    arm = builtin("puma560")
    f = tmp_path / "p.urdf"
    # a URDF of all six joints; the tip is the wrist-centre link: joints 4.. are not in its chain
    f.write_text(urdf_text(arm, "p"))
    u = load_urdf(str(f), "tip")
    assert [j.hold for j in u.joints] == [None, None, None, 0.0]
    u2 = load_urdf(str(f), "tip", hold={"wrist_1": 0.3})
    q = poses(arm, 5, 1)
    assert np.abs(u2.fk(q) - u.fk(q)).max() < 1e-12      # joint 4 does not move the wrist centre
    from fixedpoint_som.robot import ArmModel
    assert ArmModel.from_dict(u.to_dict()) == u
    with pytest.raises(ArmError, match="not among"):
        load_urdf(str(f), "tip", hold={"nonexistent": 1.0})
    with pytest.raises(ArmError, match="cannot be held"):
        load_urdf(str(f), "tip", hold={"waist": 1.0})


def test_urdf_refusals(tmp_path, monkeypatch):
    f = tmp_path / "a.urdf"
    f.write_text(urdf_text(builtin("leg3"), "leg"))
    with pytest.raises(ArmError, match="no link 'foot'"):
        load_urdf(str(f), "foot")
    with pytest.raises(ArmError, match="3 actuated joints|has 2 actuated"):
        load_urdf(str(f), "link2")
    bad = tmp_path / "b.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(ArmError, match="not a readable URDF"):
        load_urdf(str(bad), None)
    with pytest.raises(ArmError, match="no such URDF"):
        load_urdf(str(tmp_path / "none.urdf"), None)
    monkeypatch.setitem(sys.modules, "yourdfpy", None)
    with pytest.raises(ArmError, match=r"pip install 'fixedpoint_som\[urdf\]'"):
        load_urdf(str(f), "tip")
