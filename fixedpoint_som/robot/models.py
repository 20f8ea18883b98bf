"""The built-in arms (``fpsom arms``), each with the source of its values.

Every model lists all of its joints; the first three are the table's, the table's point
is the origin of ``tip_frame`` (the wrist centre of a wrist-partitioned arm, the foot of
a leg).  Values are in m and rad (angles written as degrees times pi/180, as the
Robotics Toolbox for Python writes them, so that the toolbox's models and these agree
to the last bit where they share a value).
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Callable

from .arm import ArmError, ArmModel, Joint, _motion, _split
from .kinematics import Puma560

D = math.pi / 180.0
INCH = 0.0254
RTB = "Robotics Toolbox for Python 1.5.0, roboticstoolbox.models.DH"


def _rev(name, a, alpha, d, lo, hi, theta=0.0):
    return Joint(name, "revolute", a=a, alpha=alpha, d=d, theta=theta, lower=lo, upper=hi)


def puma560() -> Puma560:
    return Puma560(
        "puma560", (
            _rev("waist", 0.0, math.pi / 2, 0.67183, -160 * D, 160 * D),
            _rev("shoulder", 0.4318, 0.0, 0.0, -45 * D, 225 * D),
            _rev("elbow", 0.0203, -math.pi / 2, 0.15005, -225 * D, 45 * D),
            _rev("wrist 1", 0.0, math.pi / 2, 0.4318, -110 * D, 170 * D),
            _rev("wrist 2", 0.0, -math.pi / 2, 0.0, -100 * D, 100 * D),
            _rev("wrist 3", 0.0, 0.0, 0.0, -266 * D, 266 * D)),
        tip_frame=4, posture=(-1.2, 0.9, -3.1), cube=((0.0, -0.55, 0.65), 0.35),
        source=f"{RTB}.Puma560 (Corke & Armstrong-Helouvry 1994; limits Wang & Chen 1991); "
               "wrist centre = origin of frame 4; closed-form fast path")


def stanford() -> ArmModel:
    return ArmModel(
        "stanford", (
            _rev("waist", 0.0, -math.pi / 2, 0.412, -170 * D, 170 * D),
            _rev("shoulder", 0.0, math.pi / 2, 0.154, -170 * D, 170 * D),
            Joint("boom", "prismatic", a=0.0203, alpha=0.0, d=0.0, theta=-math.pi / 2,
                  lower=12 * INCH, upper=(12 + 38) * INCH),
            _rev("wrist 1", 0.0, -math.pi / 2, 0.0, -170 * D, 170 * D),
            _rev("wrist 2", 0.0, math.pi / 2, 0.0, -90 * D, 90 * D),
            _rev("wrist 3", 0.0, 0.0, 0.0, -170 * D, 170 * D)),
        tip_frame=3, posture=(-1.6, 1.2, 0.75), cube=((0.35, -0.45, 0.40), 0.30),
        source=f"{RTB}.Stanford (Stanford AIM-177, Fig. 2.3); prismatic third joint (m); "
               "wrist centre = origin of frame 3")


def irb140() -> ArmModel:
    return ArmModel(
        "irb140", (
            _rev("axis 1", 0.070, -math.pi / 2, 0.352, -180 * D, 180 * D),
            _rev("axis 2", 0.360, 0.0, 0.0, -100 * D, 100 * D),
            _rev("axis 3", 0.0, -math.pi / 2, 0.0, -220 * D, 60 * D),
            _rev("axis 4", 0.0, math.pi / 2, 0.380, -200 * D, 200 * D),
            _rev("axis 5", 0.0, -math.pi / 2, 0.0, -120 * D, 120 * D),
            _rev("axis 6", 0.0, 0.0, 0.065, -400 * D, 400 * D)),
        tip_frame=4, posture=(0.3, -0.9, -0.8), cube=((-0.03, -0.48, 0.24), 0.30),
        source=f"{RTB}.IRB140 (ABB IRB 140 data sheet; ARTE parameters.m); "
               "wrist-partitioned, wrist centre = origin of frame 4")


def kr5() -> ArmModel:
    return ArmModel(
        "kr5", (
            _rev("A1", 0.18, -math.pi / 2, 0.4, -155 * D, 155 * D),
            _rev("A2", 0.6, 0.0, 0.0, -180 * D, 65 * D),
            _rev("A3", 0.12, math.pi / 2, 0.0, -15 * D, 158 * D),
            _rev("A4", 0.0, -math.pi / 2, -0.62, -350 * D, 350 * D),
            _rev("A5", 0.0, math.pi / 2, 0.0, -130 * D, 130 * D),
            _rev("A6", 0.0, math.pi, -0.115, -350 * D, 350 * D)),
        tip_frame=4, posture=(0.3, -0.9, 0.9), cube=((0.80, 0.20, 0.60), 0.35),
        source=f"{RTB}.KR5 (KUKA KR 5 arc; ARTE parameters.m); wrist-partitioned, "
               "wrist centre = origin of frame 4")


def leg3() -> ArmModel:
    return ArmModel(
        "leg3", (
            _rev("coxa", 0.052, math.pi / 2, 0.0, -81 * D, 81 * D),
            _rev("femur", 0.066, 0.0, 0.0, -105 * D, 99 * D),
            _rev("tibia", 0.130, 0.0, 0.0, -145 * D, 25.5 * D)),
        tip_frame=3, posture=(0.1, 0.3, -1.6), cube=((0.10, 0.0, -0.12), 0.06),
        source="PhantomX Mk-2 hexapod leg (Trossen Robotics): coxa 52 mm, femur 66 mm, tibia 130 mm and "
               "joint ranges as in hase111111/gait-generation-by-graph-search (HexapodParam); the coxa "
               "(vertical) and femur (horizontal) axes are 52 mm apart and do not intersect; foot = frame 3")


def nonortho75() -> ArmModel:
    return ArmModel(
        "nonortho75", (
            _rev("waist", 0.0, 75 * D, 0.60, -160 * D, 160 * D),
            _rev("shoulder", 0.40, 0.0, 0.10, -45 * D, 225 * D),
            _rev("elbow", 0.03, -math.pi / 2, 0.0, -225 * D, 45 * D),
            _rev("wrist 1", 0.0, math.pi / 2, 0.40, -170 * D, 170 * D)),
        tip_frame=4, posture=(-1.2, 0.9, -3.1), cube=((0.0, -0.50, 0.55), 0.25),
        source="defined for this tool after the paper's section 6 ('non-orthogonal segment axes'): a "
               "PUMA-like arm whose shoulder axis is twisted 75 deg (not 90) from the waist axis, with a "
               "0.10 m shoulder offset; no closed-form inverse in this tool (a general 3R position "
               "inverse is a quartic, Pieper 1968): solved numerically")


def px150() -> ArmModel:
    mm = 1e-3
    return ArmModel(
        "px150", (
            _rev("waist", 0.0, -math.pi / 2, 104.57 * mm, -math.pi + 1e-5, math.pi - 1e-5),
            _rev("shoulder", math.hypot(50.0, 150.0) * mm, 0.0, 0.0, -113 * D, 111 * D,
                 theta=-math.atan2(150.0, 50.0)),
            _rev("elbow", 150.0 * mm, 0.0, 0.0, -120 * D, 95 * D, theta=math.atan2(150.0, 50.0)),
            Joint("wrist_angle", "revolute", a=158.575 * mm, lower=-100 * D, upper=123 * D, hold=0.0)),
        tip_frame=4, posture=(0.0, 0.0, 0.0), cube=((0.25, 0.0, 0.15), 0.10),
        source="Trossen Robotics / Interbotix PincherX 150 (px150) to its gripper point (ee_gripper_link): joint "
               "origins, axes and limits of Interbotix's URDF (interbotix_ros_manipulators, "
               "interbotix_xsarm_descriptions/urdf/px150.urdf.xacro): shoulder 104.57 mm above the base, elbow "
               "50 mm forward and 150 mm above it, wrist 150 mm further, gripper point 158.575 mm beyond the wrist "
               "axis; every pitch axis +y at zero (Interbotix's signs); limits waist +-(180 deg - 1e-5 rad), "
               "shoulder -113/111, elbow -120/95, wrist angle -100/123 deg; the wrist held at 0 (4 joints move "
               "the point: one redundant)")


BUILTINS = {f.__name__: f for f in (puma560, stanford, irb140, kr5, leg3, nonortho75, px150)}


def builtin(name: str) -> ArmModel:
    """The built-in arm ``name`` (see :data:`BUILTINS`)."""
    try:
        return BUILTINS[str(name).strip().lower()]()
    except KeyError:
        raise ArmError(f"unknown arm {name!r}; built-ins: {', '.join(BUILTINS)}") from None


PUMA560 = puma560()
"""The built-in PUMA 560 (a :class:`Puma560`: the chain with its closed form)."""


# -- arm formats: how ``--arm NAME|FILE`` is read -----------------------------------------------------

@dataclass(frozen=True)
class ArmFormat:
    """One way to name an arm: ``load(spec, tip, hold)`` -> ArmModel, for a file with one of ``suffixes``
    (lower case, with the dot) or, for the format without suffixes, a built-in name."""

    name: str
    text: str
    suffixes: tuple
    load: Callable


def _load_builtin(s, tip, hold):
    if tip is not None:
        raise ArmError(f"--tip applies to a DH or URDF file, not to the built-in arm {s!r}")
    if hold:
        raise ArmError(f"--hold applies to a URDF file, not to the built-in arm {s!r}")
    return builtin(s)


def _load_urdf(s, tip, hold):
    from .urdf import load_urdf
    return load_urdf(s, tip, hold)


def _load_dh(s, tip, hold):
    if hold:
        raise ArmError("--hold applies to a URDF file; a DH file states each held joint's hold= value")
    from .dhfile import load_dh
    if tip is None:
        return load_dh(s)
    try:
        k = int(tip)
    except ValueError:
        raise ArmError(f"--tip for a DH file is a frame number, got {tip!r}") from None
    arm = load_dh(s)
    try:
        return dataclasses.replace(arm, tip_frame=k)
    except ArmError as exc:
        raise ArmError(f"{s}: {exc}") from None


ARM_FORMATS: dict = {}
"""name -> :class:`ArmFormat`: the built-in names, then the file formats by suffix; an existing file
whose suffix no format claims is read by :data:`DEFAULT_FILE_FORMAT`."""
DEFAULT_FILE_FORMAT = "dh"


def register_arm_format(fmt: ArmFormat) -> ArmFormat:
    """Add (or replace) an arm format: :func:`load_arm` and its error's list of choices take it."""
    ARM_FORMATS[fmt.name] = fmt
    return fmt


register_arm_format(ArmFormat("builtin", "a built-in arm (fpsom arms)", (), _load_builtin))
register_arm_format(ArmFormat("dh", "a DH file (docs/arms.md; any file no other format claims)", (".dh",), _load_dh))
register_arm_format(ArmFormat("urdf", "a URDF file (with --tip LINK, --hold NAME=VALUE)", (".urdf",), _load_urdf))


def arm_format(spec) -> ArmFormat:
    """The :class:`ArmFormat` that reads ``spec``; ArmError listing the choices if none does."""
    s = str(spec).strip()
    if s.lower() in BUILTINS and not os.path.exists(s):
        return ARM_FORMATS["builtin"]
    if not os.path.exists(s):
        files = "; ".join(f"{'/'.join(f.suffixes)}: {f.text}" for f in ARM_FORMATS.values() if f.suffixes)
        raise ArmError(f"unknown arm {s!r}: neither a built-in ({', '.join(BUILTINS)}) nor an existing file "
                       f"({files})")
    suffix = os.path.splitext(s)[1].lower()
    for f in ARM_FORMATS.values():
        if suffix in f.suffixes:
            return f
    return ARM_FORMATS[DEFAULT_FILE_FORMAT]


def load_arm(spec, tip: str | None = None, hold: dict | None = None) -> ArmModel:
    """The arm of ``--arm NAME|FILE`` read by its :func:`arm_format`: a built-in name, a DH file, or a URDF
    file (``.urdf``, with ``tip`` the link whose origin is the table's point and ``hold`` the values (rad or
    m) of further joints by name; for a DH file ``tip`` may give the tip frame, its holds are in the file)."""
    s = str(spec).strip()
    return arm_format(s).load(s, tip, hold)


def point_joints(arm: ArmModel, samples: int = 8, seed: int = 0) -> tuple:
    """The joints (0-based) up to the tip frame that move the table's point: those whose column of the point's
    Jacobian over all of them is nonzero (central differences, step 1e-6, > 1e-9 m/rad) at any of ``samples``
    random postures within the limits.  The PUMA's joint 4 does not move its wrist centre; the PincherX 150's
    wrist angle moves its gripper point (four joints for a three-dimensional point: one redundant)."""
    import numpy as np
    k = arm.tip_frame
    lim = np.array([[j.lower, j.upper] for j in arm.joints[:k]])
    parts = [_split(j, arm.convention) for j in arm.joints[:k]]

    def point(q):
        T = np.array(arm.base, dtype=np.float64)
        for i, (j, (b, off, a)) in enumerate(zip(arm.joints[:k], parts)):
            T = T @ b @ _motion(j.prismatic, q[i] + off) @ a
        return (T @ np.array([*arm.tool, 1.0]))[:3]
    moves = np.zeros(k, bool)
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        q = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * rng.random(k)
        for i in range(k):
            e = np.zeros(k)
            e[i] = 1e-6
            moves[i] |= np.linalg.norm(point(q + e) - point(q - e)) / 2e-6 > 1e-9
    return tuple(int(i) for i in np.flatnonzero(moves))


def redundancy_row(arm: ArmModel) -> dict:
    """``point_joints``: how many joints up to the tip frame move the table's point; ``redundant``: how many more
    than the three a point needs (``fpsom arms``)."""
    k = len(point_joints(arm))
    return {"point_joints": k, "redundant": k - 3}


def arms_summary() -> list[dict]:
    """One row per built-in arm (``fpsom arms``), with :func:`redundancy_row`'s ``redundant`` before the source (its
    ``point_joints`` is ``redundant`` + 3; ``fpsom arms ARM`` marks each joint that moves the point)."""
    rows = []
    for name in BUILTINS:
        arm = builtin(name)
        r = arm.summary()
        src = r.pop("source")
        rows.append(r | {"redundant": redundancy_row(arm)["redundant"]} | {"source": src})
    return rows


def arm_rows(arm: ArmModel) -> list[dict]:
    """One row per joint of ``arm`` in m and deg (``fpsom arms ARM``): the table's three joints first,
    then the held ones up to the tip frame; ``moves_point``: whether the joint moves the table's point
    (:func:`point_joints`)."""
    deg = 180.0 / math.pi
    rows = []
    moving = point_joints(arm)
    for i, j in enumerate(arm.joints[:arm.tip_frame]):
        q = 1.0 if j.prismatic else deg
        rows.append({"joint": i + 1, "name": j.name, "kind": j.kind, "a_m": j.a, "alpha_deg": round(j.alpha * deg, 9),
                     "d_m": j.d, "theta_deg": round(j.theta * deg, 9), "min": round(j.lower * q, 9),
                     "max": round(j.upper * q, 9), "unit": "m" if j.prismatic else "deg",
                     "role": "table" if i < 3 else f"held at {(j.hold or 0.0) * q:g}",
                     "moves_point": i in moving})
    return rows
