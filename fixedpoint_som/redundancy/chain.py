"""The k-joint chain of the redundancy stage: the robot stage's :class:`fixedpoint_som.robot.KChain` (one text of
a chain's numpy kinematics; its moving joints are an arm's table joints, or its first k), re-exported here with
the joint transforms it is built from."""
from __future__ import annotations

from fixedpoint_som.robot import KChain, joint_motion, joint_split  # noqa: F401
