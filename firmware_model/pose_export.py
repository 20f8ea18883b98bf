"""The pose's part of the C export: ``NAME_pose_lookup`` (raw codes), ``_um`` (integers) and ``_f`` (float).

:class:`PosePart` is added to :class:`firmware_model.codegen.Export` when the export is given a
:class:`fixedpoint_som.pose.PoseTable` on the same table (``Export(table, name, pose=pt)``): the
same ``NAME.h`` / ``NAME.c`` / golden vectors / host and qemu test programs gain the pose entries,
and joints 1-3 come from the kind's own ``NAME_lookup`` of the wrist centre (any kind).

The C (``templates/pose.c.in``) is the text of ``fixedpoint_som.pose._kernels`` step for step
(the rounding rule once, a table and a polynomial for sin/cos, one division and a table quadratic for atan2); its emulation, bit for bit, is
:func:`fixedpoint_som.pose.pose_lookup_codes`.  The entries in physical units:

* ``NAME_pose_lookup_um``: tool point in int32 µm (the position entries' integer rounding,
  :mod:`firmware_model.convert`, over the tool point's signed format), the quaternion as raw
  codes, the six joints in µrad (µm for a prismatic joint);
* ``NAME_pose_lookup_f`` (not with ``NAME_NO_FLOAT``): metres and a float quaternion (each
  component rounded to its code, ties away from zero; a component outside [-1, 1] or NaN sets
  ORIENTATION), radians out.

Status bits are the pose stage's (CLAMPED 1, SATURATED 2, SINGULAR 4, LIMIT 8, ORIENTATION 16),
plus OUTSIDE 32 in the unit entries: the tool point was outside its format, NaN or infinite
(always with CLAMPED), decided before any clamping.  No pose the lookup cannot answer returns 0.
"""
from __future__ import annotations

import numpy as np

from fixedpoint_som.pose import (STATUS_CLAMPED, STATUS_ORIENTATION, STATUS_SINGULAR, ATAN_TAB, ATAN_F, ATAN_USH, ATAN_S1, ATAN_S2,
                                 SC_BITS, SC_TAB, SC_P, SC_K3, decode_pose_joints, encode_pose, flange_pose,
                                 pose_lookup_codes, pose_set,
                                 quaternion_from_matrix)

from . import convert as cv
from .ctemplates import fragment
from .errors import ParameterError

STATUS_OUTSIDE = 32      # unit entries only: the tool point outside its format, NaN or infinite (with CLAMPED)
POSE_GOLDEN_DEFAULT = 256
TURN = 1 << 32


def _i64(v: int) -> str:
    v = int(v)
    return "INT64_MIN" if v == -(1 << 63) else f"INT64_C({v})"


def _arr(ctype: str, name: str, vals, lit=str) -> str:
    return f"static const {ctype} {name}[{len(vals)}] = {{{', '.join(lit(v) for v in vals)}}};"


def _rows(ctype: str, name: str, rows, lit=str) -> str:
    body = ", ".join("{" + ", ".join(lit(x) for x in r) + "}" for r in rows)
    return f"static const {ctype} {name}[{len(rows)}][{len(rows[0])}] = {{{body}}};"


def _atan_c_tab() -> np.ndarray:
    """The C's ``pose_atan_tab``: ATAN_TAB with rows 0 and 3 (c0) less 2^(31-S1) and rows 1 and 4 (c1) less
    2^(31-S2), the offsets of pose_horner's unsigned roundings (the quadratic's values unchanged, modulo 2^32)."""
    tab = ATAN_TAB.copy()
    tab[[0, 3]] -= 1 << (31 - ATAN_S1)
    tab[[1, 4]] -= 1 << (31 - ATAN_S2)
    assert np.abs(tab).max() < 1 << 31
    return tab


def quat_text(N: str, up: int) -> str:
    """R (Q30, times |q|^2) and the orientation bit from the saturated quaternion codes qc[] (``_kernels.prepare``).

    With 2f <= 30 (up = 30 - 2f >= 0) the products and sums are formed modulo 2^32 (one 32-bit multiply each):
    on an unflagged pose every entry is within |q|^2 <= 17/16 2^30 < 2^31 and v9 = |q|^2 2^30 lies in [0, 2^32],
    so the int32 reading of each entry is exact and v9 - ONE + ONE/16 modulo 2^32 exceeds ONE/8 exactly when
    |v9 - ONE| > ONE/16 (the negative side wraps above 2^31; v9 = 2^32 reads as 0, off either way).  Else
    64-bit products, each entry rounded to Q30 (pose_rs).  The test is branch-free, and so is the choice of R = I
    for a flagged pose: each entry masked by keep (all ones on an orientation, 0 when flagged), the diagonal's
    ONE by its complement (no branch, the same instructions on every pose)."""
    one, one16, one8 = 1 << 30, 1 << 26, 1 << 27
    test = (f"    flag = (uint32_t)((UINT64_C({one8}) - (uint32_t)(v[9] - {one}u + {one16}u)) >> 63);\n"
            f"    st = (int)flag * {N}_POSE_STATUS_ORIENTATION;\n    keep = flag - 1u;")
    if up >= 0:
        prod = ("        uint32_t w = (uint32_t)qc[0], x = (uint32_t)qc[1], y = (uint32_t)qc[2], z = (uint32_t)qc[3];\n"
                "        uint32_t ww = w * w, xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z;\n"
                "        uint32_t wx = w * x, wy = w * y, wz = w * z;\n")
        two, typ = "2u", "uint32_t"
        to_q30 = f"    for (i = 0; i < 10; i++) v[i] <<= {up}u;\n" if up else ""
        read = "v[{k}]"
    else:
        prod = ("        int32_t w = qc[0], x = qc[1], y = qc[2], z = qc[3];\n"
                "        int64_t ww = pose_mul(w, w), xx = pose_mul(x, x), yy = pose_mul(y, y), zz = pose_mul(z, z);\n"
                "        int64_t xy = pose_mul(x, y), xz = pose_mul(x, z), yz = pose_mul(y, z);\n"
                "        int64_t wx = pose_mul(w, x), wy = pose_mul(w, y), wz = pose_mul(w, z);\n")
        two, typ = "2", "int64_t"
        to_q30 = f"    for (i = 0; i < 10; i++) v[i] = pose_rs(v[i], {-up}u);\n"
        read = "(uint32_t)v[{k}]"
        test = test.replace("(uint32_t)(v[9] - ", "(uint32_t)((uint64_t)v[9] - ")
    rot = "\n".join(f"    rot[{i}][{j}] = pose_i32(({read.format(k=3 * i + j)} & keep)"
                    + (f" | ({one}u & ~keep));" if i == j else ");") for i in range(3) for j in range(3))
    return (f"    {typ} v[10];\n    uint32_t flag, keep;\n    {{\n{prod}"
            f"        v[0] = ww + xx - yy - zz; v[1] = {two} * (xy - wz); v[2] = {two} * (xz + wy);\n"
            f"        v[3] = {two} * (xy + wz); v[4] = ww - xx + yy - zz; v[5] = {two} * (yz - wx);\n"
            f"        v[6] = {two} * (xz - wy); v[7] = {two} * (yz + wx); v[8] = ww - xx - yy + zz; v[9] = ww + xx + yy + zz;\n"
            f"    }}\n{to_q30}{test}\n{rot}")


def joints_text(v) -> str:
    """The body of the C's ``pose_joints`` for this arm (``_kernels.wrist_joints``, branch-free): per joint 4-6
    v = wrap(sign e + const) (modulo 2^32), in0/iu/id = v, v + TURN, v - TURN inside the limits (:func:`joint_intervals`),
    moved up where v is not inside and v + TURN is, else down where v - TURN is; inside unless one of the three."""
    iv, span = joint_intervals(v.lo, v.hi)
    lines = []

    def test(j, k):
        a, s = iv[j][k], span[j][k]
        if s < 0:
            return None
        if s == (1 << 32) - 1:
            return "1u"
        return f"pose_in(v{j}, {'INT32_MIN' if a == -(1 << 31) else a}, INT64_C({s}))"
    for j in range(3):
        c = int(v.const[j]) % TURN
        e = f"(uint32_t)e[{j}]" if int(v.sign[j]) > 0 else f"(0u - (uint32_t)e[{j}])"
        lines.append(f"    int32_t v{j} = pose_i32({e} + {c}u);")
    for j in range(3):
        i0, iu, idn = test(j, 0), test(j, 1), test(j, 2)
        if i0 == "1u":
            lines.append(f"    q[{j}] = v{j};")
            continue
        i0 = i0 or "0u"
        lines.append(f"    {{ uint32_t i0 = {i0};")
        if iu is None and idn is None:
            lines.append(f"      q[{j}] = v{j}; inside &= i0; }}")
            continue
        terms, moves = ["i0"], []
        if iu is not None:
            lines.append(f"      uint32_t iu = {iu};")
            terms.append("iu")
            moves.append(f"(int64_t)((1u - i0) & iu) * {_i64(TURN)}")
        if idn is not None:
            lines.append(f"      uint32_t id = {idn};")
            terms.append("id")
            not_up = " & (1u - iu)" if iu is not None else ""
            moves.append(f"- (int64_t)((1u - i0){not_up} & id) * {_i64(TURN)}")
        mv = " + ".join(moves).replace("+ -", "-")
        lines.append(f"      q[{j}] = (int64_t)v{j} + {mv}; inside &= {' | '.join(terms)}; }}")
    return "\n".join(lines)


def joint_intervals(lo, hi):
    """Per joint 4-6, the int32 intervals of the wrapped angle v in [-2^31, 2^31) for which v, v + TURN and
    v - TURN lie in [lo, hi] (``_kernels.wrist_joints``'s three tests): (starts, spans), the span -1 for an
    empty interval (``pose_in`` of the C is then never true)."""
    iv, span = [], []
    for l, h in zip((int(x) for x in lo), (int(x) for x in hi)):
        a_row, s_row = [], []
        for shift in (0, -TURN, TURN):
            a, b = max(l + shift, -(1 << 31)), min(h + shift, (1 << 31) - 1)
            a_row.append(a if a <= b else 0)
            s_row.append(b - a if a <= b else -1)
        iv.append(a_row)
        span.append(s_row)
    return iv, span


class PosePart:
    """The pose entries of one export (see the module docstring); ``pt`` a PoseTable on the export's table."""

    def __init__(self, pt, name: str, golden: int = POSE_GOLDEN_DEFAULT, seed: int = 0):
        self.pt = pt
        self.name = name
        v, f = pt.view, pt.fmt
        self.v = v
        pos = f.position
        self.pbits = pos[0].bits
        if self.pbits > 31:
            raise ParameterError(f"the tool point's code needs {self.pbits} bits: more than the C API's int32_t",
                                 "pose")
        if any(j.bits > 31 for j in f.joints) or int(np.max(v.kc)) >= (1 << 32):
            raise ParameterError("the wrist joints' codes do not fit the C API's int32_t", "pose")
        self.pbias = 1 << (self.pbits - 1)
        s = pos[0].scale
        self.um_axes = tuple(cv.um_axis(p.offset - self.pbias * s, s, self.pbits) for p in pos)
        th = tuple(pt.table.fmt.joints) + tuple(f.joints)
        self.joint_formats = th
        self.urad = tuple(cv.urad_joint(j.offset, j.scale, j.bits) for j in th)
        self.golden_in = self.golden_inputs(golden, seed)
        self.golden_out, self.golden_status = self.lookup(*self.golden_in)
        n_u = max(16, golden // 4)
        self.golden_um_in = self.um_inputs(n_u, seed + 1)
        self.golden_um_out, self.golden_um_status = self.lookup_um(*self.golden_um_in)
        self.golden_f_in = self.float_inputs(n_u, seed + 2)
        self.golden_f_out, self.golden_f_status = self.lookup_f(*self.golden_f_in)

    @property
    def golden_count(self) -> int:
        return len(self.golden_in[0]) + len(self.golden_um_in[0])

    @property
    def golden_f_count(self) -> int:
        return len(self.golden_f_in[0])

    # ------------------------------------------------------------------ emulation, bit for bit
    def lookup(self, p_raw, quat_raw):
        """``NAME_pose_lookup``: joint codes (M, 6) and status (M,) of int32 tool-point and quaternion codes."""
        return pose_lookup_codes(self.pt, np.asarray(p_raw, dtype=np.int64), np.asarray(quat_raw, dtype=np.int64))

    def _pose_codes_um(self, p_um):
        u, st = cv.codes_from_um(p_um, self.um_axes, self.pbits)
        return u - self.pbias, np.where(st != 0, STATUS_OUTSIDE | STATUS_CLAMPED, 0).astype(np.uint8)

    def lookup_um(self, p_um, quat_raw):
        """``NAME_pose_lookup_um``: µrad (M, 6) of int32 µm tool points and raw quaternion codes, and the status."""
        pc, st = self._pose_codes_um(p_um)
        codes, st2 = self.lookup(pc, quat_raw)
        return cv.urad_from_codes(codes, self.urad), st | st2

    def quat_codes_f(self, quat):
        """The float entry's quaternion codes (M, 4) and ORIENTATION where a component is outside [-1, 1] or NaN."""
        q = np.asarray(quat, dtype=np.float32)
        fq = self.pt.fmt.quat_frac
        one = np.float32(2.0 ** fq)
        with np.errstate(invalid="ignore"):
            bad = ~((q >= np.float32(-1.0)) & (q <= np.float32(1.0)))
            t = np.where(bad, np.float32(0.0), q) * one
            a = np.abs(t)
            f = a.astype(np.int64)
            f = f + ((a - f.astype(np.float32)) >= np.float32(0.5))
        qmax = (1 << fq) - 1
        c = np.where(t < 0, -np.minimum(f, qmax + 1), np.minimum(f, qmax))
        c = np.where(bad, 0, c).astype(np.int64)
        return c, np.where(bad.any(axis=1), STATUS_ORIENTATION, 0).astype(np.uint8)

    def lookup_f(self, p_m, quat):
        """``NAME_pose_lookup_f``: radians (M, 6) float32 of float32 metres and quaternions, and the status."""
        pos = self.pt.fmt.position
        s = pos[0].scale
        u, st = cv.codes_from_metres(np.asarray(p_m, dtype=np.float32), [p.offset - self.pbias * s for p in pos], s,
                                     self.pbits, np.float32)
        st = np.where(st != 0, STATUS_OUTSIDE | STATUS_CLAMPED, 0).astype(np.uint8)
        qc, st_q = self.quat_codes_f(quat)
        codes, st2 = self.lookup(u - self.pbias, qc)
        return cv.angles_from_codes(codes, self.joint_formats, np.float32), st | st_q | st2

    # ------------------------------------------------------------------ golden inputs
    def _poses(self, n: int, seed: int):
        """Poses of the set: half in the 30 deg cone about straight down, half over all rotations."""
        a = pose_set(self.pt, max(1, n - n // 2), seed, 30.0, (0.0, 0.0, -1.0))
        b = pose_set(self.pt, max(1, n // 2), seed + 100, kind="all")
        return np.concatenate([a.p, b.p]), np.concatenate([a.quat, b.quat])

    def golden_inputs(self, count: int, seed: int = 0):
        """Raw tool-point and quaternion codes: poses of the set, then the edges (out-of-range points,
        non-unit and extreme quaternion codes, a singular wrist)."""
        f = self.pt.fmt
        imin, imax = -(1 << 31), (1 << 31) - 1
        qone = 1 << f.quat_frac
        pmin, pmax = f.position[0].code_min, f.position[0].code_max
        p, q = self._poses(max(8, count - 16), seed)
        pc, qc, _ = encode_pose(self.pt, p, q)
        mid = pc[0]
        edge_p = [mid, [imin, mid[1], mid[2]], [mid[0], imax, mid[2]], [pmin - 1, pmax + 1, 0], [pmax, pmax, pmax],
                  [pmin, pmin, pmin], mid, mid, mid, mid, mid, mid, mid, mid, mid, mid]
        edge_q = [[qone - 1, 0, 0, 0], [0, qone - 1, 0, 0], [0, 0, qone - 1, 0], qc[1], qc[2], qc[3],
                  [0, 0, 0, 0], [imax, imax, imax, imax], [imin, 0, 0, 0], [qone // 2, qone // 2, qone // 2, qone // 2],
                  [qone // 2, 0, 0, 0], [0, 0, 0, qone - 1], [0, qone - 1, 0, 0], [imin, imin, imin, imin],
                  [qone * 3 // 4, qone // 2, 0, 0], [1, 1, 1, 1]]
        sp, sq = self._singular_poses(pc, qc)
        P = np.concatenate([np.array(edge_p, dtype=np.int64), sp, pc])[:count]
        Q = np.concatenate([np.array(edge_q, dtype=np.int64), sq, qc])[:count]
        return np.clip(P, imin, imax), np.clip(Q, imin, imax)

    def _singular_poses(self, pc, qc):
        """Up to two poses of the wrist's singular band: an answered pose's joints with joint 5 swept over
        its range until the lookup of the flange pose says SINGULAR."""
        codes, st = self.lookup(pc, qc)
        ok = np.flatnonzero(st == 0)[:4]
        out_p, out_q = [], []
        for i in ok:
            q6 = decode_pose_joints(self.pt, codes[i:i + 1])
            lo, hi = self.pt.wrist.limits[1]
            q6 = np.repeat(q6, 721, axis=0)
            q6[:, 4] = np.linspace(lo, hi, 721)
            p, R = flange_pose(self.pt, q6)
            c, s = encode_pose(self.pt, p, quaternion_from_matrix(R))[:2]
            _, st2 = self.lookup(c, s)
            hit = np.flatnonzero(st2 & STATUS_SINGULAR)
            if hit.size:
                out_p.append(c[hit[0]])
                out_q.append(s[hit[0]])
            if len(out_p) == 2:
                break
        return np.array(out_p, dtype=np.int64).reshape(-1, 3), np.array(out_q, dtype=np.int64).reshape(-1, 4)

    def um_inputs(self, n: int, seed: int):
        p, q = self._poses(n - 4, seed)
        _, qc, _ = encode_pose(self.pt, p, q)
        um = np.rint(p * 1e6).astype(np.int64)
        ax = self.um_axes
        extra = np.array([[ax[0].LO - 1, ax[1].LO, ax[2].LO], [ax[0].HI, ax[1].HI + 1, ax[2].HI],
                          [-(1 << 31), (1 << 31) - 1, 0], [ax[0].LO, ax[1].LO, ax[2].LO]], dtype=np.int64)
        return np.concatenate([extra, um]), np.concatenate([qc[:4], qc])

    def float_inputs(self, n: int, seed: int):
        p, q = self._poses(n - 5, seed)
        p32, q32 = p.astype(np.float32), q.astype(np.float32)
        nan, inf = np.float32(np.nan), np.float32(np.inf)
        extra_p = np.array([[nan, 0, 0], [inf, 0, 0], [-inf, 0, 0], p32[0], p32[1]], dtype=np.float32)
        extra_q = np.array([q32[0], q32[1], q32[2], [nan, 0, 0, 1], [1.5, 0, 0, 0]], dtype=np.float32)
        return np.concatenate([extra_p, p32]), np.concatenate([extra_q, q32])

    # ------------------------------------------------------------------ the C text
    def header(self) -> str:
        n, N = self.name, self.name.upper()
        f = self.pt.fmt
        lines = [f" *   {r['quantity']}: {r['format']} ({r['unit']})" for r in f.describe()]
        return fragment("pose.h.in", name=n, NAME=N, formats="\n".join(lines), r_R=f.r_R, pbits=self.pbits,
                        wrist_bits=f.joints[0].bits, branch="+1" if f.branch > 0 else "-1",
                        fallback="yes" if f.fallback else "no", singular=f"{f.singular_deg:g}",
                        arm=self.pt.arm.title)

    def source(self) -> str:
        n, N = self.name, self.name.upper()
        v, f = self.v, self.pt.fmt
        up = 30 - int(v.f2)
        one = 1 << 30
        consts = [
]
        codes = "\n".join(f"    q_raw[{3 + j}] = pose_code(q[{j}], {int(v.kc[j])}u, {_i64(v.kd[j])}, {int(v.gc[j])}u, "
                          f"{_i64(v.cmax[j])});" for j in range(3))
        band = int(v.band)
        # ab < band or 2^31 - ab < band, ab in [0, 2^31], 1 <= band < 2^31: each difference's top bit (no branch)
        singular = "0" if band == 0 else (f"(int)(((ab - {band}u) | (0x80000000u - ab - {band}u)) >> 31)"
                                          f" * {N}_POSE_STATUS_SINGULAR")
        qf = f.quat_frac
        ax = self.um_axes
        pum = "\n".join(f"    p[{a}] = pose_code_um(p_um[{a}], {cv_lit(x.LO)}, {cv_lit(x.HI)}, {x.C0}u, &st);"
                        for a, x in enumerate(ax))
        urad6 = "\n".join(f"    q_urad[{i}] = URAD(t[{i}], {j.TM}u, UINT64_C({j.TK}), {j.TF}, {j.TB});"
                          for i, j in enumerate(self.urad))
        s = f.position[0].scale
        flit = lambda x: float(np.float32(x)).hex() + "f"       # noqa: E731
        pf = "\n".join(f"    p[{a}] = pose_code_f(p_m[{a}], {flit(p.offset - self.pbias * s)}, {flit(s)}, &st);"
                       for a, p in enumerate(f.position))
        rad6 = "\n".join(f"    q_rad[{i}] = {flit(j.offset)} + {flit(j.scale)} * (float)t[{i}];"
                         for i, j in enumerate(self.joint_formats))
        assert len({(x.M, x.F) for x in ax}) == 1
        sc_rows = ["    {" + ", ".join(str(int(x)) for x in row) + "}" for row in SC_TAB]
        if any(int(k) for k in v.kt):
            consts.insert(0, _arr("int32_t", f"{n}_pose_kt", v.kt.tolist()))
            centre = (f"p - (int32_t)pose_rs(pose_mul(rot[i][0], {n}_pose_kt[0]) + pose_mul(rot[i][1], {n}_pose_kt[1])"
                      f"\n                                    + pose_mul(rot[i][2], {n}_pose_kt[2]), {30 + int(v.gt)}u)")
        else:                 # t = 0: rshift(R 0, s) = 0, the centre is the tool point
            centre = "p"
        return fragment("pose.c.in", name=n, NAME=N, sc_n=1 << SC_BITS, centre=centre, codes=codes, joints=joints_text(v),
                        sc_tab=",\n".join(sc_rows), sc_half=1 << (31 - SC_BITS), sc_shift=32 - SC_BITS,
                        sc_mask=(1 << (32 - SC_BITS)) - 1, sc_p=SC_P, sc_k3=SC_K3,
                        atan_n=ATAN_TAB.shape[1], atan_half=1 << (ATAN_USH - 1), atan_f=ATAN_F, atan_ush=ATAN_USH, atan_s1=ATAN_S1, atan_s2=ATAN_S2,
                        atan_b1=(1 << 31) + (1 << (ATAN_S1 - 1)), atan_b2=(1 << 31) + (1 << (ATAN_S2 - 1)),
                        atan_tab=",\n".join("    {" + ", ".join(str(int(x)) for x in row) + "}" for row in _atan_c_tab()),
                        constants="\n".join(consts),
                        r03=r03_text(v), euler_u=euler_u_text(v), euler_m3=euler_m3_text(v),
                        turn=_i64(TURN), qmin=-(1 << qf), qmax=(1 << qf) - 1, qneg=1 << qf, quat=quat_text(N, up), one=one,
                        pmin=int(v.pmin), pmax=int(v.pmax),
                        sb=int(v.sb), singular=singular, fallback=1 if bool(v.fallback) else 0,
                        pxmax=(1 << self.pbits) - 1, pbias=self.pbias, pum_M=ax[0].M, pum_F=ax[0].F,
                        pum_codes=pum, urad6=urad6, pxp1=flit(float(1 << self.pbits)), qone_f=flit(2.0 ** qf),
                        pf_codes=pf, rad6=rad6)

    def golden(self) -> str:
        n, N = self.name, self.name.upper()

        def rows(a, fmt):
            return "\n".join("    {%s}," % ", ".join(fmt(x) for x in r) for r in np.asarray(a).tolist())

        def status(st):
            st = [int(x) for x in st]
            return "\n".join("    " + ", ".join(str(x) for x in st[i:i + 32]) + "," for i in range(0, len(st), 32))
        i32 = lambda x: cv_lit(int(x))            # noqa: E731
        u32 = lambda x: f"0x{int(x):08X}u"        # noqa: E731
        (p, q), (pu, qu), (pf, qf) = self.golden_in, self.golden_um_in, self.golden_f_in
        return fragment("pose_golden.h.in", name=n, NAME=N, M=len(p), p_in=rows(p, i32), q_in=rows(q, i32),
                        out=rows(self.golden_out, i32), status=status(self.golden_status),
                        M_um=len(pu), um_p=rows(pu, i32), um_q=rows(qu, i32), um_out=rows(self.golden_um_out, i32),
                        um_status=status(self.golden_um_status),
                        M_f=len(pf), f_p=rows(pf.view(np.uint32), u32), f_q=rows(qf.view(np.uint32), u32),
                        f_out=rows(self.golden_f_out.view(np.uint32), u32), f_status=status(self.golden_f_status))

    def test_checks(self) -> str:
        return fragment("pose_test.c.in", name=self.name, NAME=self.name.upper())

    def main_checks(self) -> str:
        return fragment("pose_main.c.in", name=self.name, NAME=self.name.upper())


def cv_lit(v: int) -> str:
    return "INT32_MIN" if int(v) == -(1 << 31) else str(int(v))


# ---------------------------------------------------------------------- instruction counts on a target

def _bench_pose_inputs(path: str, pc, qc, pm, qm) -> str:
    from .toolchain import write_text
    lines = ["#include <stdint.h>", f"#define BENCH_COUNT {len(pc)}u",
             f"static const int32_t bench_p[{len(pc)}][3] = {{"]
    lines += ["    {%d, %d, %d}," % tuple(r) for r in np.asarray(pc).tolist()]
    lines += ["};", f"static const int32_t bench_q[{len(qc)}][4] = {{"]
    lines += ["    {%d, %d, %d, %d}," % tuple(r) for r in np.asarray(qc).tolist()]
    lines += ["};", "#ifdef REAL", f"static const REAL bench_pm[{len(pm)}][3] = {{"]
    lines += ["    {%s}," % ", ".join(repr(float(v)) for v in r) for r in np.asarray(pm).tolist()]
    lines += ["};", f"static const REAL bench_qm[{len(qm)}][4] = {{"]
    lines += ["    {%s}," % ", ".join(repr(float(v)) for v in r) for r in np.asarray(qm).tolist()]
    lines += ["};", "#endif"]
    return write_text(path, "\n".join(lines) + "\n")


def _c_list(a) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(a, dtype=np.float64).ravel())


def pose_instruction_counts(ex, src_dir: str, p_m, quat, build_dir: str, target: str = "cortex-m3") -> dict:
    """Instructions per call on ``target`` (qemu trace, firmware_model.targets) of the export's
    ``NAME_pose_lookup`` and, in the same run, of a closed-form six-joint IK in double (soft float on a core
    without FPU: ``float_ik.c.in`` for joints 1-3, ``float_ik6.c.in`` for the wrist) on the same poses
    ``p_m`` (M, 3) m, ``quat`` (M, 4).  The double IK's joints (µrad, printed by the target) are returned
    for checking.  The arm must have the PUMA-type closed form (``ws.arm.d1`` ...)."""
    import os
    from . import targets
    from .ctemplates import fill
    from .toolchain import write_text
    t = targets.get(target)
    pt, name = ex.pose.pt, ex.name
    pc, qc, _ = encode_pose(pt, p_m, quat)
    fixed, _, breakdown = pose_call_counts(ex, src_dir, pc, qc, build_dir, target, p_m, quat)
    markers = os.path.join(build_dir, "markers.c")
    # the double closed form
    from fixedpoint_som.robot import parse_config
    ws = pt.table.workspace
    robot = ws.arm
    arm, elbow = parse_config(ws.config)
    q = robot.qlim_array
    consts = {"D1": robot.d1, "A2": robot.a2, "D3": robot.d3, "A3": robot.a3, "D4": robot.d4,
              "Q00": q[0, 0], "Q01": q[0, 1], "Q10": q[1, 0], "Q11": q[1, 1], "Q20": q[2, 0], "Q21": q[2, 1]}
    w, v = pt.wrist, pt.view
    text = fill("float_ik.c.in", ARM=int(arm), ELBOW=int(elbow), **{k: repr(float(x)) for k, x in consts.items()})
    text += fill("float_ik6.c.in", pre=_c_list(w.pre), off=_c_list(w.offset),
                 rev=", ".join(str(int(bool(r))) for r in w.revolute), H=_c_list(w.H), sign=_c_list(w.sign),
                 const=_c_list(w.const), t=_c_list(w.t), wlim=_c_list(w.limits), sb=int(v.sb))
    ik = write_text(os.path.join(build_dir, "ik6_double.c"), text)
    dmain = write_text(os.path.join(build_dir, "bench_ik6_main.c"),
                       fill("bench_ik6_main.c.in", put_long=fragment("print_long.c.in")))
    delf = t.link(build_dir, [ik, markers, dmain], os.path.join(build_dir, "ik6_double_bench.elf"),
                  flags=("-I", build_dir, "-DREAL=double", *t.libc_flags), libs=("-lm", "-lc", "-lgcc"))
    dbl = t.count_instructions(delf, os.path.join(build_dir, "trace_ik6.log"))
    os.unlink(os.path.join(build_dir, "trace_ik6.log"))
    q6 = np.array(t.run(delf).split(), dtype=np.int64).reshape(-1, 6) * 1e-6
    return {"target": t.name, "calls": int(len(fixed)), "fixed": fixed, "double": dbl, "double_joints": q6,
            "median_by_function": breakdown}


def pose_call_counts(ex, src_dir: str, pc, qc, build_dir: str, target: str = "cortex-m3", p_m=None, quat=None,
                     every_call: bool = False):
    """Instructions of ``NAME_pose_lookup`` on ``target`` (qemu trace) for raw tool-point codes ``pc`` (M, 3) and
    quaternion codes ``qc`` (M, 4): (total (M,), the part inside ``NAME_lookup`` (M,), the median call by
    function; with ``every_call`` the list of every call's).  The lookup's part runs from its entry to the first instruction back in ``NAME_pose_lookup``
    (it is called once per pose, and calls nothing of the pose's)."""
    import bisect
    import os
    from . import targets
    from .ctemplates import fill
    from .toolchain import write_text
    t = targets.get(target)
    name = ex.name
    pc, qc = np.asarray(pc, dtype=np.int64), np.asarray(qc, dtype=np.int64)
    os.makedirs(build_dir, exist_ok=True)
    _bench_pose_inputs(os.path.join(build_dir, "bench_pose_inputs.h"), pc, qc,
                       np.zeros((len(pc), 3)) if p_m is None else p_m, np.zeros((len(pc), 4)) if quat is None else quat)
    markers = write_text(os.path.join(build_dir, "markers.c"), fill("bench_markers.c"))
    main = write_text(os.path.join(build_dir, "bench_pose_main.c"), fill("bench_pose_main.c.in", name=name))
    elf = t.link(build_dir, [os.path.join(src_dir, f"{name}.c"), markers, main],
                 os.path.join(build_dir, f"{name}_pose_bench.elf"),
                 flags=("-I", src_dir, "-I", build_dir, "-nostdlib", *t.no_float_flags(name)))
    trace = os.path.join(build_dir, "trace_pose.log")
    pcs = t.trace_pcs(elf, trace)
    os.unlink(trace)
    fixed = np.array([len(p) for p in pcs[1:]], dtype=np.int64) - len(pcs[0])
    syms = _symbols(t, elf)
    addrs = [a for a, _ in syms]
    where = {n: a for a, n in syms}
    entry, caller = where[f"{name}_lookup"], where[f"{name}_pose_lookup"]
    j = bisect.bisect_right(addrs, caller)
    lo, hi = caller, (addrs[j] if j < len(addrs) else 1 << 62)
    inner = []
    for call in pcs[1:]:
        i0 = call.index(entry)
        i1 = next(i for i in range(i0 + 1, len(call)) if lo <= call[i] < hi)
        inner.append(i1 - i0)
    if every_call:
        breakdown = [_by_function(t, elf, call, syms) for call in pcs[1:]]
    else:
        breakdown = _by_function(t, elf, pcs[1 + int(np.argsort(fixed)[len(fixed) // 2])], syms)
    return fixed, np.array(inner, dtype=np.int64), breakdown


def _symbols(t, elf: str) -> list:
    """(address, name) of the code symbols of ``elf`` (nm -n), Thumb bit cleared."""
    from .toolchain import run_tool
    syms = []
    for line in run_tool([t.tool("nm"), "-n", elf]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] in "tT":
            syms.append((int(parts[0], 16) & ~1, parts[2]))
    return syms


def _by_function(t, elf: str, pcs, syms=None) -> dict:
    """Instructions of one traced call per function of ``elf`` (nm's code symbols), largest first."""
    import bisect
    syms = _symbols(t, elf) if syms is None else syms
    addrs = [a for a, _ in syms]
    out: dict = {}
    for pc in pcs:
        k = bisect.bisect_right(addrs, pc) - 1
        name = syms[k][1] if k >= 0 else "?"
        out[name] = out.get(name, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


# ---------------------------------------------------------------------- the arm's R03 and H, written out

ONE = 1 << 30


def _rs30(v: int) -> int:
    """round(v / 2^30), half up (fixedpoint_som.pose.rshift) on a Python int: floor((v + 2^29) / 2^30)."""
    return (v + (1 << 29)) >> 30


class _Q30:
    """Straight-line C of Q30 products with the constants of one arm folded: an entry is an int (a constant)
    or a C expression of an int32 value; :meth:`dot` is fixedpoint_som.pose's rshift(sum of products, 30)."""

    def __init__(self, prefix: str):
        self.lines, self.k, self.prefix = [], 0, prefix

    def dot(self, terms) -> int | str:
        """rshift(sum of sign a b, 30) of terms (sign, a, b), bit for bit."""
        terms = [(g, a, b) for g, a, b in terms if not (a == 0 or b == 0)]
        if all(isinstance(a, int) and isinstance(b, int) for _, a, b in terms):
            return _rs30(sum(g * a * b for g, a, b in terms))
        if len(terms) == 1:
            g, a, b = terms[0]
            c, x = (a, b) if isinstance(a, int) else (b, a)
            if isinstance(c, int) and abs(c) == ONE:      # rshift(+-x 2^30, 30) = +-x exactly
                if g * c > 0:
                    return x
                return x[2:-1] if x.startswith("(-") and x.endswith(")") else f"(-{x})"
        parts = []
        for g, a, b in terms:
            parts.append(("- " if g < 0 else "+ ") + f"pose_mul({a}, {b})")
        text = " ".join(parts)
        text = text[2:] if text.startswith("+ ") else "-" + text[2:]
        name = f"{self.prefix}{self.k}"
        self.k += 1
        self.lines.append(f"    int32_t {name} = (int32_t)pose_rs({text}, 30u);")
        return name


def r03_text(v) -> str:
    """The body of pose_r03 for the arm of the pose view ``v`` (the text of _kernels.r03_int, unrolled)."""
    q = _Q30("r")
    lines = []
    act = [bool(v.revolute[k]) for k in range(3)]
    th = {}
    for k in range(3):
        if act[k]:
            th[k] = f"pose_rs(pose_mul64(INT64_C({int(v.ks[k])}), (uint32_t)code[{k}]) + INT64_C({int(v.ko[k])}), {int(v.gs)}u)"
    for k in range(2):
        if act[k] and act[k + 1] and bool(v.ident[k + 1]):
            th[k + 1] = f"{th[k + 1]} + th{k}"
            act[k] = False
    for k in range(3):
        if k in th:
            lines.append(f"    int64_t th{k} = {th[k]};")
    for k in range(3):
        if act[k]:
            lines.append(f"    int32_t c{k}, s{k};")
    for k in range(3):
        if act[k]:
            lines.append(f"    pose_sincos((uint32_t)(uint64_t)th{k}, &c{k}, &s{k});")
    R = [[int(v.pre[0, i, j]) for j in range(3)] for i in range(3)]
    for k in range(3):
        if act[k]:
            c, s = f"c{k}", f"s{k}"
            for i in range(3):
                r0, r1 = R[i][0], R[i][1]
                R[i][0] = q.dot([(1, r0, c), (1, r1, s)])
                R[i][1] = q.dot([(1, r1, c), (-1, r0, s)])
        if not bool(v.ident[k + 1]):
            P = [[int(v.pre[k + 1, i, j]) for j in range(3)] for i in range(3)]
            R = [[q.dot([(1, R[i][m], P[m][j]) for m in range(3)]) for j in range(3)] for i in range(3)]
    body = lines + q.lines + [f"    R[{i}][{j}] = {R[i][j]};" for i in range(3) for j in range(3)]
    if not any(k in th for k in range(3)):
        body.insert(0, "    (void)code;")
    return "\n".join(body)


def euler_u_text(v) -> str:
    """u = rot h (h = H's third row), written out (zero and unit constants folded)."""
    q = _Q30("h")
    u = [q.dot([(1, f"rot[{i}][{m}]", int(v.H[2, m])) for m in range(3)]) for i in range(3)]
    return "\n".join(q.lines + [f"    int32_t u{i} = {u[i]};" for i in range(3)])


def euler_m3_text(v) -> str:
    """(m31, m32) = the first two entries of H w, written out."""
    q = _Q30("g")
    m = [q.dot([(1, f"w{j}", int(v.H[r, j])) for j in range(3)]) for r in range(2)]
    return "\n".join(q.lines + [f"    m31 = {m[0]};", f"    m32 = {m[1]};"])
