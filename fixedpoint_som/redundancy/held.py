"""The three-joint arm of a redundant arm with every other joint held: the robot stage's
:func:`fixedpoint_som.robot.held_arm` (its one construction; a k-joint table's held arm is built by it too),
re-exported here."""
from __future__ import annotations

from fixedpoint_som.robot import held_arm  # noqa: F401
