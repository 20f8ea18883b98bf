"""The three-joint arm of a redundant arm with every other joint held: what a three-joint table of it stores,
and the held arm whose cube, branch and checks a k-joint table shares (:attr:`ArmModel.held`).

A three-joint table answers three joints and holds the rest.  Which three is the arm's choice: for the
PincherX 150 the first three (waist, shoulder, elbow; the wrist held); for the first four joints of a
7-axis arm such as the Franka Panda, joints 1, 2 and 4 -- its axes 1, 2 and 3 meet at the shoulder, so
holding joint 4 (the elbow) leaves the wrist centre on a sphere about the shoulder (a singular three-joint
arm everywhere) and a three-joint table holds joint 3 (the upper arm's roll) instead.

:func:`held_arm` folds every joint up to the tip frame that is not one of the three, at its held value,
into the fixed transforms of a URDF-convention :class:`fixedpoint_som.robot.ArmModel` (origin and axis per
joint, docs/arms.md): the same point for the same joint values, to rounding.  A k-joint table names its held
arm's three joints (:meth:`ArmModel.with_table_joints`'s ``held``); :attr:`ArmModel.held` is this function's arm
of them when they are not the first three.
"""
from __future__ import annotations

import numpy as np

from fixedpoint_som.robot.arm import ArmModel, Joint, _motion as joint_motion, _split as joint_split


def held_arm(arm, table=(0, 1, 2), values=None, name: str | None = None, posture=None, cube=None) -> ArmModel:
    """The three-joint arm of ``arm`` answering the joints ``table`` (three 0-based indices below the tip frame,
    increasing), every other joint up to the tip frame held at ``values`` (dict index -> rad or m; default the
    joint's ``hold``, else 0).  ``posture`` (the three table joints' seed) and ``cube`` default to the arm's
    where its table joints are the same three."""
    idx = tuple(int(i) for i in table)
    k = arm.tip_frame
    if len(idx) != 3 or list(idx) != sorted(set(idx)) or idx[0] < 0 or idx[-1] >= k:
        raise ValueError(f"arm {arm.name!r}: a three-joint table answers three increasing joints below the tip "
                         f"frame {k}, got {[i + 1 for i in idx]}")
    values = dict(values or {})
    joints = []
    F = np.array(arm.base, dtype=np.float64)
    base = np.eye(4)
    for i, j in enumerate(arm.joints[:k]):
        before, off, after = joint_split(j, arm.convention)
        if i in idx:
            origin = F @ before @ joint_motion(j.prismatic, off)
            if not joints:              # the first table joint's fixed transform becomes the base
                base, origin = origin, np.eye(4)
            joints.append(Joint(j.name, j.kind, lower=j.lower, upper=j.upper,
                                origin=tuple(tuple(float(v) for v in r) for r in origin), axis=(0.0, 0.0, 1.0)))
            F = after
        else:
            v = values.get(i, j.hold if j.hold is not None else 0.0)
            if not j.lower <= v <= j.upper:
                raise ValueError(f"arm {arm.name!r}: joint {i + 1} ({j.name}) held at {v:g}, outside its limits "
                                 f"{j.lower:g} .. {j.upper:g}")
            F = F @ before @ joint_motion(j.prismatic, v + off) @ after
    tool = (F @ np.array([*arm.tool, 1.0]))[:3]
    same = idx == (0, 1, 2)
    held = ", ".join(f"joint {i + 1} at {values.get(i, arm.joints[i].hold or 0.0):g}"
                     for i in range(k) if i not in idx)
    return ArmModel(name or f"{arm.name}-held", tuple(joints), convention="urdf", tool=tuple(tool),
                    base=tuple(tuple(float(v) for v in r) for r in base),
                    posture=posture if posture is not None else (arm.posture if same else None),
                    cube=cube if cube is not None else (arm.cube if same else None),
                    source=f"{arm.name} with joints {', '.join(str(i + 1) for i in idx)} moving, {held} "
                           f"(robot.held_arm); {arm.source}")
