"""Pose in, six joints out: the validating public API of the pose lookup (docs/pose.md).

A :class:`PoseTable` joins a position table (any kind, built for the wrist centre of a
six-joint arm with a spherical wrist) and the formats of the pose query and of joints
4-6 (:class:`PoseFormat`).  A query is the flange pose: the tool point p (m) and a unit
quaternion (w, x, y, z).  The integer lookup (:func:`pose_lookup_codes`, arithmetic in
``_kernels``, rounding in its docstring) computes

  (a) R from the quaternion codes and the wrist centre c = p - R t (position codes),
  (b) joints 1-3 = the position table's answer for c (``fixedpoint_som.lookup``, any kind),
  (c) R03(q1..q3) by table-and-polynomial sines and cosines, and the wrist's rotation R03^T R,
  (d) joints 4-6 by the integer atan2 (one division) on the chosen wrist branch,

and a status per pose: bit 0 the wrist centre was clamped onto the cube, bit 1 a joint 1-3
output saturated, bit 2 the wrist is singular (joint 5 within ``singular_deg`` of its aligned
position), bit 3 a joint 4-6 lies outside its limits, bit 4 the quaternion codes are not an
orientation.  A pose with any bit set is never an answer to use silently.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from fixedpoint_som.formats import FixedFormat, check_bits, kernel_input
from fixedpoint_som.robot import ArmModel, SphericalWrist, centre_offset, pose_fk, spherical_wrist
from fixedpoint_som.pose import _kernels as PK

STATUS_CLAMPED = PK.STATUS_CLAMPED
STATUS_SATURATED = PK.STATUS_SATURATED
STATUS_SINGULAR = PK.STATUS_SINGULAR
STATUS_LIMIT = PK.STATUS_LIMIT
STATUS_ORIENTATION = PK.STATUS_ORIENTATION
STATUS_BITS = {"clamped": STATUS_CLAMPED, "saturated": STATUS_SATURATED, "singular": STATUS_SINGULAR,
               "limit": STATUS_LIMIT, "orientation": STATUS_ORIENTATION}
BRANCHES = {"+": 1, "-": -1, 1: 1, -1: -1}
DEFAULT_R_R = 16
DEFAULT_SINGULAR_DEG = 1.0
MAX_R_R = 24          # 2 f <= 46: the quaternion products stay far inside int64
MAX_WRIST_BITS = 24
CENTRE_TOL = 1e-7     # m: the table's point must be the wrist centre to this
GS = 24               # fractional bits of the joint code -> binary angle constants
BAM = 2.0 ** 32 / (2.0 * math.pi)    # binary-angle units per radian


class PoseError(ValueError):
    """A pose table or query that cannot be answered (one line, the facts in the message)."""


@dataclass(frozen=True)
class PoseFormat:
    """The fixed-point formats of a pose query and of joints 4-6.

    ``position`` (3 FixedFormat): the tool point p in the position table's format (same offset and LSB
    as the table's r_w code), signed and wide enough for every tool point whose wrist centre lies in the
    cube.  ``r_R``: bits of each quaternion component, signed Q1.(r_R-1) (value = code 2^-(r_R-1); +1.0
    saturates to 2^(r_R-1) - 1).  ``joints`` (3 FixedFormat): joints 4-6, unsigned, spanning each joint's
    limits at ``wrist_bits`` bits.  ``branch`` +1/-1: the sign of sin of joint 5 from the wrist's aligned
    position (where axes 4 and 6 are parallel); ``fallback``: a pose whose branch leaves a joint 4-6 limit
    takes the other branch where that one is inside (the joints show which); ``singular_deg``: the singular band's half-width (deg).
    """

    position: tuple
    r_R: int
    joints: tuple
    branch: int
    fallback: bool
    singular_deg: float

    @property
    def quat_frac(self) -> int:
        return self.r_R - 1

    def describe(self) -> list[dict]:
        rows = [{"quantity": f"p_{a}", "format": f.describe(), "unit": "m"} for a, f in zip("xyz", self.position)]
        rows += [{"quantity": f"q{a}", "format": f"signed {self.r_R}-bit Q1.{self.r_R - 1}", "unit": "1"}
                 for a in "wxyz"]
        rows += [{"quantity": f"theta{4 + i}", "format": f.describe(), "unit": "rad"} for i, f in enumerate(self.joints)]
        return rows


class PoseView(NamedTuple):
    """The kernels' constants (built once per :class:`PoseTable`); every array int64."""

    f2: np.int64
    kt: np.ndarray
    gt: np.int64
    ks: np.ndarray
    ko: np.ndarray
    gs: np.int64
    revolute: np.ndarray
    ident: np.ndarray
    pre: np.ndarray
    H: np.ndarray
    sb: np.int64
    fallback: np.bool_
    band: np.int64
    sign: np.ndarray
    const: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    kc: np.ndarray
    kd: np.ndarray
    gc: np.ndarray
    cmax: np.ndarray
    pmin: np.int64
    pmax: np.int64


def _table_parts(table):
    """(workspace, position formats, joint formats) of a table of any kind."""
    try:
        return table.workspace, tuple(table.fmt.positions), tuple(table.fmt.joints)
    except AttributeError:
        raise PoseError(f"expected a position table (FixedTable or a vertex kind's table), got "
                        f"{type(table).__name__}") from None


@dataclass(frozen=True, eq=False)
class PoseTable:
    """A position table, its arm's spherical wrist and the pose formats (immutable; view cached)."""

    table: object
    wrist: SphericalWrist
    fmt: PoseFormat

    @property
    def arm(self) -> ArmModel:
        return self.table.workspace.arm

    @cached_property
    def view(self) -> PoseView:
        ws, pos, th = _table_parts(self.table)
        w, f = self.wrist, self.fmt
        s = pos[0].scale
        tmax = float(np.abs(w.t).max())
        gt = 0 if tmax == 0.0 else min(30, int(math.floor(28 - math.log2(tmax / s))))
        kt = np.array([round(v / s * 2.0 ** gt) for v in w.t], dtype=np.int64)
        ks = np.array([round(j.scale * BAM * 2 ** GS) for j in th], dtype=np.int64)
        ko = np.array([round((j.offset + o) * BAM * 2 ** GS) for j, o in zip(th, w.offset)], dtype=np.int64)
        kc, kd, gc = [], [], []
        for j in f.joints:
            kc0 = 1.0 / (BAM * j.scale)
            g = min(40, int(math.floor(27 - math.log2(kc0))))
            kc.append(round(kc0 * 2.0 ** g))
            kd.append(round(j.offset / j.scale * 2.0 ** g))
            gc.append(g)
        q = lambda a: np.ascontiguousarray(np.rint(np.asarray(a) * PK.ONE), dtype=np.int64)  # noqa: E731
        return PoseView(
            np.int64(2 * f.quat_frac), kt, np.int64(gt), ks, ko, np.int64(GS),
            np.array([1 if r else 0 for r in w.revolute], dtype=np.int64),
            np.array([np.array_equal(m, PK.ONE * np.eye(3, dtype=np.int64)) for m in q(w.pre)], dtype=np.bool_),
            q(w.pre), q(w.H),
            np.int64(f.branch * w.branch_sign), np.bool_(f.fallback), np.int64(round(math.radians(f.singular_deg) * BAM)),
            np.array(w.sign, dtype=np.int64), np.array([round(c * BAM) for c in w.const], dtype=np.int64),
            np.array([math.ceil(v * BAM) for v in w.limits[:, 0]], dtype=np.int64),
            np.array([math.floor(v * BAM) for v in w.limits[:, 1]], dtype=np.int64),
            np.array(kc, dtype=np.int64), np.array(kd, dtype=np.int64), np.array(gc, dtype=np.int64),
            np.array([j.code_max for j in f.joints], dtype=np.int64),
            np.int64(f.position[0].code_min), np.int64(f.position[0].code_max))


def pose_table(table, r_R: int = DEFAULT_R_R, wrist_bits: int | None = None, branch=1, fallback: bool = True,
               singular_deg: float = DEFAULT_SINGULAR_DEG) -> PoseTable:
    """The :class:`PoseTable` of a position ``table`` (any kind) built for a six-joint arm's wrist centre.

    ``r_R`` bits per quaternion component (4 .. 24), ``wrist_bits`` bits of joints 4-6 (default the
    table's r_theta, at most 24), ``branch`` +1 or -1 (or '+', '-'), ``fallback`` (the other branch where
    the chosen one leaves a limit), ``singular_deg`` the singular band
    (deg, 0 .. 45).  PoseError (or WristError, a one-line ArmError) when the arm has no spherical wrist
    or the table does not answer its wrist centre.
    """
    ws, pos, th = _table_parts(table)
    arm = ws.arm
    if not isinstance(arm, ArmModel):
        raise PoseError("the table has no arm model (a table learned from a log alone): a pose needs the arm")
    wrist = spherical_wrist(arm)
    off = centre_offset(arm)
    if off > CENTRE_TOL:
        raise PoseError(f"arm {arm.name!r}: the table's point is {off * 1e3:.4g} mm from the wrist centre; build "
                        f"the table for fixedpoint_som.robot.wrist_centre_arm(arm)")
    r_R = check_bits(r_R, "r_R (quaternion component bits)", lo=4, hi=MAX_R_R)
    bits = check_bits(min(table.fmt.r_theta, MAX_WRIST_BITS) if wrist_bits is None else wrist_bits,
                      "wrist joint bits", lo=4, hi=MAX_WRIST_BITS)
    if branch not in BRANCHES:
        raise PoseError(f"wrist branch must be +1 or -1 ('+' or '-'), got {branch!r}")
    sd = float(singular_deg)
    if not (math.isfinite(sd) and 0.0 <= sd <= 45.0):
        raise PoseError(f"the singular band must be between 0 and 45 deg, got {singular_deg!r}")
    s = pos[0].scale
    reach = (float(np.linalg.norm(wrist.t)) / s) + 2.0 ** table.fmt.r_w + 2.0
    pbits = max(table.fmt.r_w + 1, int(math.ceil(math.log2(reach))) + 1)
    if pbits > 40:
        raise PoseError(f"the tool point's code would need {pbits} bits (wrist-to-tool offset "
                        f"{np.linalg.norm(wrist.t):.4g} m at {s:.3g} m per code)")
    position = tuple(FixedFormat(pbits, True, f.scale, f.offset) for f in pos)
    joints = tuple(FixedFormat.spanning(float(lo), float(hi), bits) for lo, hi in wrist.limits)
    return PoseTable(table, wrist, PoseFormat(position, r_R, joints, BRANCHES[branch], bool(fallback), sd))


# ----------------------------------------------------------------------------------------- quaternions

def matrix_from_quaternion(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) (w, x, y, z), float64."""
    a = np.asarray(q, dtype=np.float64)
    w, x, y, z = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    R = np.empty(a.shape[:-1] + (3, 3))
    R[..., 0, 0] = w * w + x * x - y * y - z * z
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = w * w - x * x + y * y - z * z
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = w * w - x * x - y * y + z * z
    return R


def quaternion_from_matrix(R) -> np.ndarray:
    """Unit quaternions (..., 4) (w, x, y, z; w >= 0) of rotation matrices (..., 3, 3) (Shepperd's method)."""
    M = np.asarray(R, dtype=np.float64)
    flat = M.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    tr = np.trace(flat, axis1=1, axis2=2)
    diag = np.stack([tr, flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]], axis=1)
    k = np.argmax(diag, axis=1)
    for i in range(flat.shape[0]):
        m = flat[i]
        if k[i] == 0:
            s = 2.0 * math.sqrt(max(1.0 + tr[i], 0.0))
            q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
        elif k[i] == 1:
            s = 2.0 * math.sqrt(max(1.0 + m[0, 0] - m[1, 1] - m[2, 2], 0.0))
            q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
        elif k[i] == 2:
            s = 2.0 * math.sqrt(max(1.0 + m[1, 1] - m[0, 0] - m[2, 2], 0.0))
            q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
        else:
            s = 2.0 * math.sqrt(max(1.0 + m[2, 2] - m[0, 0] - m[1, 1], 0.0))
            q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
        out[i] = q
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out[out[:, 0] < 0] *= -1.0
    return out.reshape(M.shape[:-2] + (4,))


def rotation_angle(Ra, Rb) -> np.ndarray:
    """The angle (rad) of Ra Rb^T for rotation matrices (..., 3, 3): 2 asin(|Ra - Rb|_F / sqrt 8)."""
    d = np.linalg.norm(np.asarray(Ra) - np.asarray(Rb), axis=(-2, -1)) / math.sqrt(8.0)
    return 2.0 * np.arcsin(np.minimum(d, 1.0))


# ----------------------------------------------------------------------------------------- the lookup

def _array(x, cols: int, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != cols:
        raise PoseError(f"{what} must have shape (M, {cols}), got {np.shape(x)}")
    if not np.isfinite(a).all():
        raise PoseError(f"{what} contain NaN or infinite values")
    return a


def _codes(x, cols: int, what: str) -> np.ndarray:
    a = np.asarray(x)
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != cols:
        raise PoseError(f"raw {what} must have shape (M, {cols}), got {np.shape(x)}")
    if a.dtype.kind not in "iu":
        if a.dtype.kind == "f" and np.isfinite(a).all() and np.all(a == np.round(a)):
            a = a.astype(np.int64)
        else:
            raise PoseError(f"raw {what} must be integers")
    return kernel_input(a, np.int64)


def encode_pose(pt: PoseTable, p, quat, unit_tol: float = 1e-6):
    """Codes of poses: tool-point codes (M, 3) int64, quaternion codes (M, 4) int64, and a clamped flag (M,)
    where a tool point lay outside its format (saturated; its wrist centre is then outside the cube).

    ``p`` (M, 3) m, ``quat`` (M, 4) (w, x, y, z), unit to ``unit_tol`` (else PoseError); normalised, then
    rounded to nearest (ties away from zero) and saturated to the signed r_R-bit range.
    """
    x = _array(p, 3, "tool points")
    q = _array(quat, 4, "quaternions")
    if x.shape[0] != q.shape[0]:
        raise PoseError(f"{x.shape[0]} tool points but {q.shape[0]} quaternions")
    n = np.linalg.norm(q, axis=1)
    bad = np.abs(n - 1.0) > unit_tol
    if bad.any():
        i = int(np.argmax(bad))
        raise PoseError(f"quaternion {i} has norm {n[i]:.9g}: not a unit quaternion (to {unit_tol:g})")
    q = q / n[:, None]
    f = pt.fmt
    pos = f.position
    pc = np.empty(x.shape, dtype=np.int64)
    clamped = np.zeros(x.shape[0], dtype=bool)
    for i in range(3):
        t = (x[:, i] - pos[i].offset) / pos[i].scale
        c = np.sign(t) * np.floor(np.abs(t) + 0.5)
        clamped |= (c < pos[i].code_min) | (c > pos[i].code_max)
        pc[:, i] = np.clip(c, pos[i].code_min, pos[i].code_max).astype(np.int64)
    one = 2.0 ** f.quat_frac
    t = q * one
    qc = np.clip(np.sign(t) * np.floor(np.abs(t) + 0.5), -one, one - 1).astype(np.int64)
    return pc, qc, clamped


def pose_lookup_codes(pt: PoseTable, p_codes, quat_codes, search: str = "auto"):
    """The integer pose lookup of raw codes: joint codes (M, 6) int64 (1-3 in the table's formats, 4-6 in
    ``pt.fmt.joints``) and the status (M,) uint8 (module docstring).  ``p_codes`` (M, 3) tool-point codes in
    ``pt.fmt.position`` (saturated into it, bit 0 when one was out), ``quat_codes`` (M, 4) (w, x, y, z) in
    signed Q1.(r_R - 1) (saturated into it)."""
    v = pt.view
    pc = _codes(p_codes, 3, "tool-point codes")
    qc = _codes(quat_codes, 4, "quaternion codes")
    if pc.shape[0] != qc.shape[0]:
        raise PoseError(f"{pc.shape[0]} tool points but {qc.shape[0]} quaternions")
    M = pc.shape[0]
    rot = np.empty((M, 3, 3), dtype=np.int64)
    centre = np.empty((M, 3), dtype=np.int64)
    st0 = np.empty(M, dtype=np.uint8)
    PK.prepare(pc, qc, v.f2, v.pmin, v.pmax, v.kt, v.gt, rot, centre, st0)
    q123, st1 = table_joint_codes(pt.table, centre, search)
    status = st0 | st1
    w = np.empty((M, 3), dtype=np.int64)
    st = np.empty(M, dtype=np.uint8)
    PK.wrist_lookup(q123, status, rot, v.ks, v.ko, v.gs, v.revolute, v.ident, v.pre, v.H, v.sb, v.fallback, v.band, v.sign, v.const,
                    v.lo, v.hi, v.kc, v.kd, v.gc, v.cmax, PK.ATAN_TAB, w, st)
    return np.concatenate([q123, w], axis=1), st


def table_joint_codes(table, centre, search: str = "auto"):
    """Joint codes (M, 3) and status (M,) of the position table for wrist-centre codes (M, 3) (any kind)."""
    from fixedpoint_som.table import FixedTable, FixedView
    c = np.ascontiguousarray(centre, dtype=np.int64)
    if isinstance(table, (FixedTable, FixedView)):
        from fixedpoint_som.lookup import lookup_codes_into
        out = np.empty(c.shape, dtype=np.int64)
        status = np.empty(c.shape[0], dtype=np.uint8)
        lookup_codes_into(table, c, out, status, search)
        return out, status
    from fixedpoint_som.kinds import kind_of
    return kind_of(table).lookup_codes(table, c, search)


def decode_pose_joints(pt: PoseTable, codes) -> np.ndarray:
    """Joint values (M, 6) (rad; m for a prismatic joint) of pose joint codes (M, 6)."""
    c = _codes(codes, 6, "joint codes")
    _, _, th = _table_parts(pt.table)
    fs = th + pt.fmt.joints
    return np.stack([fs[i].offset + fs[i].scale * c[:, i].astype(np.float64) for i in range(6)], axis=1)


def pose_lookup(pt: PoseTable, p, quat, search: str = "auto"):
    """Six joint values (M, 6) (rad, or m for a prismatic joint) for flange poses (tool points ``p`` (M, 3) m,
    unit quaternions ``quat`` (M, 4) w, x, y, z) and the status (M,) uint8 of each (module docstring)."""
    pc, qc, clamped = encode_pose(pt, p, quat)
    codes, status = pose_lookup_codes(pt, pc, qc, search)
    return decode_pose_joints(pt, codes), status | clamped.astype(np.uint8)


def status_counts(status) -> dict:
    """Poses per status bit name, and ``ok`` (no bit set)."""
    s = np.asarray(status)
    d = {name: int(np.count_nonzero(s & bit)) for name, bit in STATUS_BITS.items()}
    d["ok"] = int(np.count_nonzero(s == 0))
    return d


def flange_pose(pt: PoseTable, q6) -> tuple[np.ndarray, np.ndarray]:
    """(tool points (M, 3) m, rotations (M, 3, 3)) of six joint values by the arm's forward kinematics."""
    T = pose_fk(pt.arm, q6)
    return T[..., :3, 3], T[..., :3, :3]
