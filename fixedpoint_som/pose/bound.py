"""The certified error of the pose lookup over every unflagged pose (docs/pose.md section 6).

For a pose whose status is 0 (wrist centre in the cube, no saturation, outside the singular band,
inside the limits, a unit quaternion quantised by :func:`fixedpoint_som.pose.encode_pose`), the
orientation reached by the six returned joints differs from the target by at most
``orient`` rad and the tool point by at most ``tool`` m, where ``position_bound`` (m) is the
position table's certified error over its cube (``fixedpoint_som.certify.certify(table).bound``).
Every term is a worst case of one step of ``_kernels`` (the derivation, term by term, is in
docs/pose.md section 6); the result lists the terms.
"""
from __future__ import annotations

import math

import numpy as np

from . import _kernels as PK
from .core import PoseTable

LSB = 2.0 ** -PK.ONE_BITS          # one Q30 unit
BAM_RAD = 2.0 * math.pi / PK.TURN  # rad per binary-angle unit


DIV_T = 1.0001 * 2.0 ** -PK.ATAN_F   # |t / 2^15 - y / x| after the division (docs/pose.md (P5))
G_SLOPE = 0.7072                     # d sqrt(1 + t^2) / dt = t / sqrt(1 + t^2) on [0, 1 + 2^-14]


def _rs(v, s):
    """rshift over an int64 array: round(v / 2^s), half up (``_kernels.rshift``): floor((v + 2^(s-1)) / 2^s)."""
    return (v + (1 << (s - 1))) >> s


def _polynomial_errors():
    """(atan rad, sqrt(1 + t^2) relative): the largest error of atan2m's two quadratics over EVERY quotient
    t = 0 .. 2^15 + 1 the division can give, against float64 atan and sqrt (1e-12 added for their rounding)."""
    t = np.arange((1 << PK.ATAN_F) + 2, dtype=np.int64)
    j = (t + (1 << (PK.ATAN_USH - 1))) >> PK.ATAN_USH
    u = t - (j << PK.ATAN_USH)
    tab = PK.ATAN_TAB

    def horner(k):
        return tab[k, j] + _rs(u * (tab[k + 1, j] + _rs(u * tab[k + 2, j], PK.ATAN_S2)), PK.ATAN_S1)
    tf = t / float(1 << PK.ATAN_F)
    ea = np.abs(horner(0) * BAM_RAD - np.arctan(tf)).max()
    eg = np.abs(horner(3) * LSB - np.sqrt(1.0 + tf * tf)).max()
    return float(ea) + 1e-12, float(eg) + 1e-12


def atan_residual() -> float:
    """The angle (rad) atan2m's answer can differ from the exact atan2 of its integer inputs: the division's
    DIV_T (atan's slope <= 1) plus the quadratic's largest error over every quotient (the octant fold, the
    normalisation and the unfolding are exact)."""
    return DIV_T + _polynomial_errors()[0]


def magnitude_residual() -> float:
    """|mag - |(x, y)|| <= |(x, y)| magnitude_residual() + 1/2: the quadratic's error over every quotient plus
    the division's DIV_T times the slope of sqrt(1 + t^2); the 1/2 is the final rounding."""
    return _polynomial_errors()[1] + G_SLOPE * DIV_T


def pose_bound(pt: PoseTable, position_bound: float) -> dict:
    """Certified bounds (rad, m) of the orientation and tool-point errors of every unflagged pose; see the module."""
    v, f, w = pt.view, pt.fmt, pt.wrist
    rho = atan_residual()
    rel = magnitude_residual()
    fq = f.quat_frac
    # (a) the quaternion: each code within 1/2 LSB (+1.0 saturated: 1 LSB) -> |Q - q*| <= sqrt(1 + 3/4) 2^-f
    dq = math.sqrt(1.75) * 2.0 ** -fq
    theta_in = 4.0 * math.asin(min(1.0, dq))          # rotation angle = 2 x the angle between unit quaternions
    eta = 2.0 * dq + dq * dq                           # | |Q|^2 - 1 |
    e_rot = 0.0 if 2 * fq <= PK.ONE_BITS else 0.5 * LSB   # R's rounding to Q30 (exact for r_R <= 16)
    # (c) sines and cosines: the angle's error (code -> BAM rounding and constants) plus sincos's own error
    # (SINCOS_LSB, docs/pose.md (P4): the table's and the polynomial's roundings and truncation)
    ks_err = max(0.5 + (2.0 ** j.bits) * 0.5 / 2 ** int(v.gs) + 0.5 / 2 ** int(v.gs)
                 for j in pt.table.fmt.joints) * BAM_RAD * 2      # two angles summed where axes are parallel
    e_cs = ks_err + PK.SINCOS_LSB * LSB
    n_rz = int(sum(1 for k in range(3) if v.revolute[k]))
    pre_q = np.abs(np.rint(w.pre * PK.ONE) / PK.ONE - w.pre).max() > 0
    n_mul = int(sum(1 for k in range(1, 4) if not v.ident[k])) + n_rz
    e_r03 = 1.01 * (n_rz * 2.0 * e_cs + n_mul * 1.5 * LSB + (4 * 1.5 * LSB if pre_q else 0.0))
    h_q = np.abs(np.rint(w.H * PK.ONE) / PK.ONE - w.H).max() > 0
    # M's entries: R03's error times |R h| <= 1 + eta, two roundings, H's quantisation
    e_m = (1.0 + eta) * (e_r03 + 3 * e_rot) + 2 * 0.5 * LSB + (1.5 * LSB if h_q else 0.0) + 0.5 * LSB
    # (d) b = atan2(r, m33) over a vector of length n2 >= 1 - eta; r the first arctangent's magnitude
    # r = atan2m's magnitude of (m13, m23): sqrt(2) e_m from M's error, rel of its own length, 1/2 LSB rounding
    e_r = math.sqrt(2.0) * e_m + (1.0 + eta + math.sqrt(2.0) * e_m) * rel + 0.5 * LSB
    db = math.asin(min(1.0, (e_r + e_m) / (1.0 - eta))) + rho
    band = float(v.band) * BAM_RAD
    r_min = (1.0 - eta) * math.sin(max(band - 2.0 * db, 0.0))   # the band is tested on either branch's b
    if r_min <= 0.0:
        raise ValueError("the singular band is too narrow for a certified bound (it must exceed b's own error)")
    da = math.asin(min(1.0, math.sqrt(2.0) * e_m / r_min)) + rho
    dc = da
    # the output codes: 1/2 code plus the BAM -> code constants' rounding, per joint (rad)
    out = []
    for j, jf in enumerate(f.joints):
        g = int(v.gc[j])
        qmax = 2.0 ** 33
        out.append(jf.scale * (0.5 + (qmax * 0.5 + 0.5 + 0.5) / 2.0 ** g) + 0.5 * BAM_RAD)   # + const's rounding
    d_wrist = da + db + dc + sum(out)
    orient = theta_in + d_wrist
    # the tool point: the wrist centre code (rounding, kt's quantisation, R's scale and error) and the table
    s = pt.table.fmt.positions[0].scale
    t = float(np.linalg.norm(w.t))
    kt_err = 0.0 if t == 0.0 else 3 * 1.07 * 0.5 * 2.0 ** -int(v.gt)
    centre_code = math.sqrt(3.0) * s * (0.5 + 0.5 + kt_err)
    centre = centre_code + t * (eta + theta_in + 3 * e_rot)
    tool = float(position_bound) + centre + t * orient
    return {"orient_rad": orient, "orient_deg": math.degrees(orient), "tool_m": tool, "tool_mm": tool * 1e3,
            "terms": {"quaternion_rad": theta_in, "wrist_a_rad": da, "wrist_b_rad": db, "wrist_c_rad": dc,
                      "wrist_codes_rad": sum(out), "position_bound_m": float(position_bound),
                      "centre_code_m": centre, "tool_lever_m": t * orient, "r_min": r_min}}
