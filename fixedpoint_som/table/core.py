"""The (w, Theta, A) table: float reference, fixed-point form, save and load.

Formats of a table (:class:`TableFormat`)
-----------------------------------------
``positions``  (the sensor input x and the prototypes w share it)
    per axis a an unsigned r_w-bit format spanning the cube's edge end to
    end: x_a = origin_a + q * E / (2**r_w - 1), metres.
``joint angles``  (Theta and the lookup's output; k joints, the paper's 3 or a redundant arm's k > 3)
    per joint i an unsigned r_theta-bit format spanning the joint's range over
    the workspace widened by 1 % of the span on each side, radians.
``gains``  (A)
    a signed r_A-bit two's-complement code G with s_i fraction bits, per
    joint row i, in units of *joint LSB per position LSB*:
    A_ij = G_ij * 2**-s_i * scale_theta_i / scale_x   (rad/m).
    s_i is the largest integer for which the workspace's largest
    |d theta_i / d x_j| (times a 10 % margin) fits the code range; so the
    lookup's product G * d needs only a shift by s_i to become joint LSBs.

Every format of a three-joint table depends only on the workspace and (r_w, r_theta, r_A): an
analytically built table and a learned one on the same workspace share them.  A table of k > 3
joints (a redundant arm's, :meth:`fixedpoint_som.robot.ArmModel.with_table_joints`) has no single
inverse to take the ranges from: its joint ranges and gain bounds are its own entries'
(:func:`entry_ranges`: the linear output over every cell), passed as ``ranges``.
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from fixedpoint_som.formats import FixedFormat, check_bits, quantise, smallest_dtype
from fixedpoint_som.robot import Workspace
from .storage import bits_per_neuron, storage_bits

GAIN_MARGIN = 1.10
THETA_PAD = 0.01
MIN_SPAN = 1e-3     # rad: the pad of a joint whose range is one value (a joint the table holds still)
MIN_GAIN = 1e-9     # rad/m: the gain bound of a joint row that never moves


class ShapeError(ValueError):
    """A lattice text in none of the forms n, n1xn2xn3, n1,n2,n3; ``text`` is what was given."""

    def __init__(self, text):
        super().__init__(f"a lattice is n, n1xn2xn3 or n1,n2,n3 (integers), got {text!r}")
        self.text = text


def parse_shape(n) -> tuple[int, int, int]:
    """(n1, n2, n3) from an int n (meaning n^3), a 3-sequence, or a text '10', '10x10x5', '10,10,5'.

    Each n_a >= 2 and N <= 2^31 (ValueError); a text in another form is a :class:`ShapeError`.
    """
    if isinstance(n, str):
        parts = n.strip().lower().replace("x", ",").split(",")
        try:
            vals = [int(p) for p in parts]
        except ValueError:
            raise ShapeError(n) from None
        if len(vals) not in (1, 3) or ("x" in n.lower() and "," in n):
            raise ShapeError(n)
        return parse_shape(vals[0] if len(vals) == 1 else tuple(vals))
    if isinstance(n, (int, np.integer)) and not isinstance(n, bool):
        shape = (int(n),) * 3
    else:
        shape = tuple(int(v) for v in n)
    if len(shape) != 3 or any(v < 2 for v in shape):
        raise ValueError(f"lattice size must be at least 2 neurons per axis, got {n!r}")
    if math.prod(shape) > 2 ** 31:
        raise ValueError(f"lattice {shape} has more than 2^31 neurons")
    return shape


@dataclass(frozen=True)
class TableFormat:
    """Formats of positions, joint angles and gains; see the module docstring."""

    r_w: int
    r_theta: int
    r_A: int
    positions: tuple      # 3 FixedFormat, one per axis (same scale)
    joints: tuple         # k FixedFormat, one per joint
    gain_shift: tuple     # k ints s_i

    @classmethod
    def for_workspace(cls, ws: Workspace, r_w: int, r_theta: int, r_A: int, ranges=None,
                      limits=None) -> "TableFormat":
        """The formats of (r_w, r_theta, r_A) on ``ws``: joint ranges and gain bounds the workspace's
        (``Workspace.joint_ranges``, ``gain_bounds``), or ``ranges`` = (theta (k, 2) rad, gain (k,) rad/m)
        for a table of k joints (:func:`entry_ranges`).  Each joint's range is widened by :data:`THETA_PAD`
        (rounding must not saturate an answer inside it) and then, with ``limits`` (k, 2) rad, clipped to the
        joint's limits: an answer past a limit saturates at the limit's code and the lookup flags it
        (``STATUS_SATURATED``, in Python and in C), never a posture the arm cannot take reported as an answer."""
        r_w = check_bits(r_w, "r_w")
        r_theta = check_bits(r_theta, "r_theta")
        r_A = check_bits(r_A, "r_A")
        scale_x = ws.edge / ((1 << r_w) - 1)
        pos = tuple(FixedFormat(r_w, False, scale_x, float(o)) for o in ws.origin)
        if ranges is None:
            rng = _cached_ranges(ws)
            theta, gain = rng["theta"], rng["gain"]
        else:
            theta, gain = (np.asarray(r, dtype=np.float64) for r in ranges)
            if theta.ndim != 2 or theta.shape[1] != 2 or gain.shape != (len(theta),) or len(theta) < 3 or \
                    not (np.isfinite(theta).all() and np.isfinite(gain).all()):
                raise ValueError("a table's ranges are finite joint ranges (k, 2) and gain bounds (k,), k >= 3")
        if limits is not None:
            limits = np.asarray(limits, dtype=np.float64)
            if limits.shape != theta.shape or not (limits[:, 0] < limits[:, 1]).all():
                raise ValueError("joint limits are (k, 2) lower < upper, one row per joint of the ranges")
        joints = []
        for i, (lo, hi) in enumerate(theta):
            pad = THETA_PAD * (hi - lo) if hi > lo else MIN_SPAN
            lo, hi = lo - pad, hi + pad
            if limits is not None:
                lo, hi = max(lo, limits[i, 0]), min(hi, limits[i, 1])
                if hi - lo < MIN_SPAN:
                    lo, hi = limits[i]
            joints.append(FixedFormat.spanning(lo, hi, r_theta))
        gmax_code = (1 << (r_A - 1)) - 1
        shifts = []
        for i in range(len(joints)):
            g = max(float(gain[i]), MIN_GAIN) * GAIN_MARGIN * pos[0].scale / joints[i].scale  # LSB per LSB
            shifts.append(int(math.floor(math.log2(gmax_code / g))))
        return cls(r_w, r_theta, r_A, pos, tuple(joints), tuple(shifts))

    @property
    def k(self) -> int:
        """The number of joints the table answers (the paper's 3)."""
        return len(self.joints)

    @property
    def bits_per_neuron(self) -> int:
        """Bits per neuron by (5.1): :func:`fixedpoint_som.table.storage.bits_per_neuron`."""
        return bits_per_neuron(self.r_w, self.r_theta, self.r_A, self.k)

    def gain_scale(self, i: int) -> float:
        """rad/m per gain code of joint row i: 2**-s_i * scale_theta_i / scale_x."""
        return 2.0 ** -self.gain_shift[i] * self.joints[i].scale / self.positions[0].scale

    @property
    def gain_format(self) -> tuple:
        """The gains as FixedFormats in rad/m (one per joint row)."""
        return tuple(FixedFormat(self.r_A, True, self.gain_scale(i)) for i in range(self.k))

    @property
    def w_dtype(self):
        return smallest_dtype(0, (1 << self.r_w) - 1)

    @property
    def theta_dtype(self):
        return smallest_dtype(0, (1 << self.r_theta) - 1)

    @property
    def A_dtype(self):
        return smallest_dtype(-(1 << (self.r_A - 1)), (1 << (self.r_A - 1)) - 1)

    def to_dict(self) -> dict:
        return {"r_w": self.r_w, "r_theta": self.r_theta, "r_A": self.r_A,
                "positions": [f.to_dict() for f in self.positions],
                "joints": [f.to_dict() for f in self.joints],
                "gain_shift": list(self.gain_shift)}

    @classmethod
    def from_dict(cls, d: dict) -> "TableFormat":
        return cls(int(d["r_w"]), int(d["r_theta"]), int(d["r_A"]),
                   tuple(FixedFormat.from_dict(f) for f in d["positions"]),
                   tuple(FixedFormat.from_dict(f) for f in d["joints"]),
                   tuple(int(s) for s in d["gain_shift"]))

    stores_A = True   # the gains are stored (r_A counts)

    def joint_rows(self) -> list[dict]:
        """One row per joint format (``fpsom info``): bits, signed, scale, offset, unit, dtype."""
        return [{"quantity": f"theta{i + 1}", "bits": j.bits, "signed": j.signed, "scale": j.scale,
                 "offset": j.offset, "unit": "rad", "dtype": str(self.theta_dtype)} for i, j in enumerate(self.joints)]

    def format_rows(self) -> list[dict]:
        """One row per stored quantity (w per axis, Theta per joint, A per joint row), for ``fpsom info``."""
        rows = [{"quantity": f"w_{ax}", "bits": p.bits, "signed": p.signed, "scale": p.scale, "offset": p.offset,
                 "unit": "m", "dtype": str(self.w_dtype)} for ax, p in zip("xyz", self.positions)]
        rows += self.joint_rows()
        rows += [{"quantity": f"A row {i + 1}", "bits": self.r_A, "signed": True, "scale": self.gain_scale(i),
                  "offset": 0.0, "unit": "rad/m", "dtype": str(self.A_dtype), "fraction_bits": self.gain_shift[i]}
                 for i in range(self.k)]
        return rows

    def describe(self) -> list[str]:
        lines = []
        for a, f in zip("xyz", self.positions):
            lines.append(f"position {a}: {f.describe()} [m]")
        for i, f in enumerate(self.joints):
            lines.append(f"theta{i + 1}: {f.describe()} [rad]")
        for i in range(self.k):
            lines.append(f"A row {i + 1}: signed {self.r_A}-bit, {self.gain_shift[i]} fraction bits of "
                         f"joint-LSB per position-LSB = {self.gain_scale(i):.6g} rad/m per code")
        return lines


_RANGE_CACHE: dict = {}


def _cached_ranges(ws: Workspace) -> dict:
    key = json.dumps(ws.to_dict(), sort_keys=True)
    if key not in _RANGE_CACHE:
        _RANGE_CACHE[key] = {"theta": ws.joint_ranges(), "gain": ws.gain_bounds()}
    return _RANGE_CACHE[key]


def _freeze(*arrays) -> None:
    """Make ``arrays`` read-only: a table owns the arrays it is built from."""
    for a in arrays:
        a.flags.writeable = False


class FloatView(NamedTuple):
    """What the float evaluation kernel reads of one :class:`FloatTable` (numba takes it as one argument).

    The lattice centres per axis are ``c0``, ``c1``, ``c2`` (m), computed once as
    origin_a + (k + 1/2) h_a with h_a = E / n_a; ``origin`` and ``h`` give the start
    cell of the walk; ``w``, ``theta``, ``A`` are the table's entries (m, rad, rad/m).
    """

    origin: np.ndarray    # (3,) float64, m
    h: np.ndarray         # (3,) float64, cell edge per axis, m
    shape: np.ndarray     # (3,) int64
    c0: np.ndarray        # (n1,) float64 cell centres along x, m
    c1: np.ndarray
    c2: np.ndarray
    w: np.ndarray         # (N, 3) float64, m
    theta: np.ndarray     # (N, k) float64, rad
    A: np.ndarray         # (N, k, 3) float64, rad/m


@dataclass(frozen=True, eq=False)
class FloatTable:
    """Unquantised table on a regular lattice: w (N,3) m, theta (N,k) rad, A (N,k,3) rad/m (k joints, the paper's 3).

    Neuron (i, j, k) -- i along x -- has flat index (i n2 + j) n3 + k.  Immutable:
    its arrays are made read-only, and :attr:`kernel_view` is built once.
    """

    workspace: Workspace
    shape: tuple
    w: np.ndarray
    theta: np.ndarray
    A: np.ndarray
    kind: ClassVar[str] = "llm"   # the table kind (fixedpoint_som.kinds): the paper's table

    def __post_init__(self):
        _freeze(self.w, self.theta, self.A)

    def __getstate__(self):   # pickles carry the entries, not the derived view
        return {k: v for k, v in self.__dict__.items() if k != "kernel_view"}

    def __setstate__(self, state):
        self.__dict__.update(state)
        _freeze(self.w, self.theta, self.A)

    @property
    def N(self) -> int:
        return int(self.w.shape[0])

    @property
    def k(self) -> int:
        """The number of joints the table answers."""
        return int(self.theta.shape[1])

    @property
    def cell(self) -> np.ndarray:
        """Cell edge lengths (m) per axis."""
        return self.workspace.edge / np.array(self.shape, dtype=np.float64)

    @functools.cached_property
    def kernel_view(self) -> FloatView:
        """The :class:`FloatView` of this table (built on first use, then the same object)."""
        o = np.ascontiguousarray(self.workspace.origin, dtype=np.float64)
        h = self.cell
        centres = [o[a] + (np.arange(self.shape[a]) + 0.5) * h[a] for a in range(3)]
        arrs = [np.ascontiguousarray(self.w, dtype=np.float64), np.ascontiguousarray(self.theta, dtype=np.float64),
                np.ascontiguousarray(self.A, dtype=np.float64)]
        v = FloatView(o.copy(), h, np.array(self.shape, dtype=np.int64), *centres, *arrs)
        _freeze(*(a for a in v if isinstance(a, np.ndarray)))
        return v


def lattice_centres(ws: Workspace, shape) -> np.ndarray:
    """Cell centres origin + (k + 1/2) E / n_a of the regular lattice, (N, 3) m."""
    shape = parse_shape(shape)
    axes = [ws.origin[a] + (np.arange(shape[a]) + 0.5) * ws.edge / shape[a] for a in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([v.ravel() for v in g], axis=1)


def converged_entries(ws: Workspace, w: np.ndarray, shape=None):
    """Theta_c = IK(w_c) and A_c = d theta / d x at w_c (analytic inverse Jacobian), section 4.

    IK is the workspace's branch (``Workspace.ik``; the PUMA's closed form, or a numerical
    inverse solved to 1e-10 m); with the lattice ``shape`` of ``w`` the numerical inverse is a
    continuation across the lattice (``Workspace.ik_lattice``), refused with the failing neuron.
    """
    theta = ws.ik(w) if shape is None else ws.ik_lattice(w, parse_shape(shape))
    A = ws.inverse_jacobian(theta)
    return theta, A


def built_table_bytes(n) -> int:
    """Estimated peak bytes of building and quantising the converged table on lattice ``n`` (resources.py)."""
    from fixedpoint_som.resources import BYTES_PER_BUILT_NEURON
    return math.prod(parse_shape(n)) * BYTES_PER_BUILT_NEURON


def build_converged(ws: Workspace, n) -> FloatTable:
    """The converged map of section 4: w at cell centres, exact Theta and A there."""
    from fixedpoint_som.resources import require_memory
    shape = parse_shape(n)
    if ws.arm is not None and ws.arm.k != 3:
        raise ValueError(f"arm {ws.arm.name!r}: its table answers {ws.arm.k} joints, a redundant arm's; the converged "
                         f"table of section 4 has one inverse to store (build it with fixedpoint_som.redundancy."
                         f"build_resolved and a criterion)")
    require_memory(built_table_bytes(shape), f"building the {'x'.join(map(str, shape))} table")
    w = lattice_centres(ws, shape)
    theta, A = converged_entries(ws, w, shape)
    return FloatTable(ws, shape, w, theta, A)


MAX_BUCKETS = 1 << 16   # per axis; a product lattice needing more uses the walk (lookup.nearest_on_axis)


def axis_buckets(W: np.ndarray, r_w: int):
    """Bucket table of one axis for the lookup's ``bucket_axis_winner`` (the grid winner (2.1)).

    ``W`` are the axis codes (strictly increasing).  T_k = floor((W_k + W_{k+1}) / 2) + 1
    is the first code nearer W_{k+1} than W_k (a tie stays with W_k, the lower index).
    The bucket width 2^shift is the largest power of two not above the smallest gap
    between thresholds, so a bucket holds at most one.  Returns (shift, base, thr), or
    None when more than ``MAX_BUCKETS`` buckets would be needed.
    """
    W = np.asarray(W, dtype=np.int64)
    T = (W[:-1] + W[1:]) // 2 + 1
    gap = int(np.diff(T).min()) if len(T) > 1 else 1 << r_w
    shift = min(gap.bit_length() - 1, r_w)
    nb = (((1 << r_w) - 1) >> shift) + 1
    if nb > MAX_BUCKETS:
        return None
    lo = np.arange(nb, dtype=np.int64) << shift
    base = np.searchsorted(T, lo, side="right").astype(np.int64)
    nxt = T[np.minimum(base, max(len(T) - 1, 0))] if len(T) else np.zeros(nb, np.int64)
    inside = (base < len(T)) & (nxt < lo + (1 << shift))
    thr = np.where(inside, nxt, np.int64(1) << 62).astype(np.int64)
    return shift, base, thr


class FixedView(NamedTuple):
    """What the integer lookup and evaluation kernels read of one table (numba takes it as one argument).

    Built by :func:`fixed_view` (for a :class:`FixedTable`: its cached
    :attr:`FixedTable.kernel_view`).  Unused parts are one-element placeholders:
    the axes when the prototypes are not a product lattice (``grid`` False), the
    bucket tables when an axis would need more than ``MAX_BUCKETS`` (``buckets`` False).
    """

    rw: np.int64            # r_w, position code bits
    code_max: np.int64      # 2^r_w - 1, the largest position code
    pos_offset: np.ndarray  # (3,) float64: position of code 0 per axis, m
    pos_scale: float        # m per position code (all axes)
    w: np.ndarray           # (N, 3) int64 prototype codes
    rec: np.ndarray         # (N, R) records [theta_0..k-1, A_00 .. A_(k-1)2, padding] (record_dtype, :func:`table_records`)
    shifts: np.ndarray      # (k,) int64 gain fraction bits s_i (k = the number of joints: every kernel's loop count)
    tmax: np.ndarray        # (k,) int64 largest joint code per joint
    th_offset: np.ndarray   # (k,) float64 joint angle of code 0, rad
    th_scale: np.ndarray    # (k,) float64 rad per joint code
    wide: bool              # r_w > 30: brute force compares exact 128-bit squared distances
    grid: bool              # prototypes on a product lattice (axes W0, W1, W2 valid)
    W0: np.ndarray          # (n1,) int64 axis codes
    W1: np.ndarray
    W2: np.ndarray
    recip: np.ndarray       # (3,) int64 floor(n_a 2^32 / (2^r_w - 1)): start cell of the walk
    buckets: bool           # bucket tables valid
    bshift: np.ndarray      # (3,) int64 bucket width 2^bshift_a codes
    base0: np.ndarray       # per-axis bucket tables (:func:`axis_buckets`)
    thr0: np.ndarray
    base1: np.ndarray
    thr1: np.ndarray
    base2: np.ndarray
    thr2: np.ndarray


def record_dtype(fmt: TableFormat) -> np.dtype:
    """The one integer type of the kernels' records (int32; int64 only for 32-bit joint codes, r_theta = 32).

    Not the smallest type per format: every kernel taking a table view is compiled for the types of
    its arrays, so one type for every table of ordinary widths compiles each kernel once.  The
    values, and every result (the kernels compute in int64), are the same in any type that holds them.
    """
    lo, hi = min(0, -(1 << (fmt.r_A - 1))), max((1 << fmt.r_theta) - 1, (1 << (fmt.r_A - 1)) - 1)
    return np.dtype(np.int32) if np.iinfo(np.int32).min <= lo and hi <= np.iinfo(np.int32).max else np.dtype(np.int64)


def record_width(k: int) -> int:
    """Entries per record of a k-joint table: k + 3k rounded up to a multiple of 16 (16 for k = 3 and 4)."""
    return 16 * -(-4 * int(k) // 16)


def table_records(fmt: TableFormat, theta: np.ndarray, A: np.ndarray) -> np.ndarray:
    """(N, R) per-neuron records [theta_0..k-1, A_00, A_01, ..., A_(k-1)2, padding], read-only.

    Joint i's angle code is entry i and its gain row A_i0, A_i1, A_i2 entries k + 3i .. k + 3i + 2;
    R = :func:`record_width` (k) (the paper's k = 3: [theta_0..2, A_00 .. A_22, 4 x padding], R = 16).
    The lookup kernels read one record per query instead of two arrays; the
    dtype is int32 (int64 when a format needs more bits: :func:`record_dtype`), and the array starts
    on a 64-byte boundary, so a record of 16 x int32 is exactly one cache line.
    """
    N, k = int(theta.shape[0]), int(theta.shape[1])
    dt = record_dtype(fmt)
    rec = _aligned_zeros((N, record_width(k)), dt)
    rec[:, 0:k] = theta
    rec[:, k:4 * k] = A.reshape(N, 3 * k)
    _freeze(rec)
    return rec


def fixed_view(fmt: TableFormat, w: np.ndarray, theta: np.ndarray, A: np.ndarray, axes=None,
               records: np.ndarray | None = None, buckets: bool = True) -> FixedView:
    """The :class:`FixedView` of integer entries (w, theta, A) in ``fmt``.

    Every array has one type whatever the widths (the prototype codes int64, the records
    :func:`record_dtype`), so each kernel taking the view compiles once.
    ``axes`` (the per-axis codes of a product lattice, or None) enables the grid
    winner; the bucket tables are built here when every axis allows them (and
    ``buckets``: False leaves the grid winner to the walk).  Any set of neurons
    will do (the measured path builds one of only its visited neurons).
    """
    one = np.zeros(1, dtype=np.int64)
    if axes is None:
        W = (one, one, one)
        tabs = None
    else:
        W = tuple(np.ascontiguousarray(a, dtype=np.int64) for a in axes)
        tabs = [axis_buckets(a, fmt.r_w) for a in W] if buckets else [None]
        if any(t is None for t in tabs):
            tabs = None
    recip = np.array([(len(a) << 32) // ((1 << fmt.r_w) - 1) for a in W], dtype=np.int64)
    if tabs is None:
        bshift = np.zeros(3, dtype=np.int64)
        btabs = (one,) * 6
    else:
        bshift = np.array([t[0] for t in tabs], dtype=np.int64)
        btabs = tuple(np.ascontiguousarray(a, dtype=np.int64) for t in tabs for a in t[1:])
    v = FixedView(
        np.int64(fmt.r_w), np.int64((1 << fmt.r_w) - 1),
        np.array([p.offset for p in fmt.positions], dtype=np.float64), float(fmt.positions[0].scale),
        np.ascontiguousarray(w, dtype=np.int64), table_records(fmt, theta, A) if records is None else
        np.ascontiguousarray(records, dtype=record_dtype(fmt)),
        np.array(fmt.gain_shift, dtype=np.int64), np.array([j.code_max for j in fmt.joints], dtype=np.int64),
        np.array([j.offset for j in fmt.joints], dtype=np.float64),
        np.array([j.scale for j in fmt.joints], dtype=np.float64),
        fmt.r_w > 30, axes is not None, *W, recip, tabs is not None, bshift, *btabs)
    _freeze(*(a for a in v if isinstance(a, np.ndarray)))
    return v


BLOCKED_KEYS = ("bitmap", "neurons", "obstacles", "radii")


def blocked_record(flag, obstacles, radii) -> dict:
    """The ``blocked`` metadata of a table built with obstacles: per neuron (N,) bool ``flag`` (the neuron's cell
    lets a link meet an obstacle under the table's own answers, :func:`fixedpoint_som.redundancy.blocked_neurons`),
    stored as ``bitmap`` -- hex of the bits packed 8 per byte, neuron c in bit c % 8 of byte c // 8 (the C image's
    order), padding bits 0 -- with its count, the obstacles (plain dicts, m) and the link capsules' radii (m)."""
    f = np.asarray(flag, dtype=bool).reshape(-1)
    return {"bitmap": np.packbits(f, bitorder="little").tobytes().hex(), "neurons": int(f.sum()),
            "obstacles": [dict(o) for o in obstacles], "radii": [float(r) for r in np.atleast_1d(radii)]}


def blocked_flags(record, N: int) -> np.ndarray:
    """The per-neuron flag (N,) bool of a ``blocked`` record (:func:`blocked_record`), read-only; ValueError (one
    line) when the bitmap is not N bits of hex with zero padding or its count differs."""
    text = record.get("bitmap") if isinstance(record, dict) else None
    nbytes = (int(N) + 7) // 8
    if not isinstance(text, str) or len(text) != 2 * nbytes:
        raise ValueError(f"blocked.bitmap must be {2 * nbytes} hex digits ({N} neurons, 8 per byte)")
    try:
        raw = np.frombuffer(bytes.fromhex(text), dtype=np.uint8)
    except ValueError:
        raise ValueError("blocked.bitmap is not hexadecimal") from None
    bits = np.unpackbits(raw, bitorder="little").astype(bool)
    if bits[N:].any():
        raise ValueError("blocked.bitmap sets bits beyond the last neuron")
    flag = np.ascontiguousarray(bits[:N])
    if record.get("neurons") != int(flag.sum()):
        raise ValueError(f"blocked.neurons {record.get('neurons')!r} differs from the bitmap's {int(flag.sum())}")
    _freeze(flag)
    return flag


@dataclass(frozen=True, eq=False)
class FixedTable:
    """Integer table: codes of w (N,3), theta (N,k) and A (N,k,3) in ``fmt`` (k joints, ``fmt.k``).

    ``shape`` is the lattice (n1, n2, n3); ``grid`` is True when the
    prototypes form a product lattice (then ``axes`` holds each axis's
    strictly increasing codes and the direct-index winner search applies).
    Immutable: the table owns its arrays and makes them read-only, so the
    derived :attr:`records` and :attr:`kernel_view` are built once and cached.
    """

    workspace: Workspace
    shape: tuple
    fmt: TableFormat
    w: np.ndarray
    theta: np.ndarray
    A: np.ndarray
    meta: dict = field(default_factory=dict)
    kind: ClassVar[str] = "llm"   # the table kind (fixedpoint_som.kinds): the paper's table

    def __post_init__(self):
        k = self.fmt.k
        if self.theta.ndim != 2 or self.theta.shape[1] != k or self.A.shape[1:] != (k, 3):
            raise ValueError(f"a table of {k} joint formats stores theta (N, {k}) and A (N, {k}, 3), got "
                             f"{self.theta.shape} and {self.A.shape}")
        arm = self.workspace.arm
        if arm is not None and arm.k != k:
            raise ValueError(f"a table of {k} joints on arm {arm.name!r}, whose table answers {arm.k}")
        _freeze(self.w, self.theta, self.A)
        object.__setattr__(self, "axes", _product_axes(self.w, self.shape))
        if self.axes is not None:
            _freeze(*self.axes)
        object.__setattr__(self, "accumulator_bits", accumulator_bits(self))

    def __getstate__(self):   # pickles carry the entries, not the derived records and view
        return {k: v for k, v in self.__dict__.items() if k not in ("records", "kernel_view", "blocked")}

    def __setstate__(self, state):
        self.__dict__.update(state)
        _freeze(self.w, self.theta, self.A, *(self.axes or ()))

    @functools.cached_property
    def records(self) -> np.ndarray:
        """(N, R) per-neuron records, read-only: see :func:`table_records`."""
        return table_records(self.fmt, self.theta, self.A)

    @functools.cached_property
    def blocked(self) -> np.ndarray | None:
        """Per neuron (N,) bool: the neuron's cell lets a link meet an obstacle (a table built with obstacles, its
        ``blocked`` metadata, :func:`blocked_record`); the lookup sets STATUS_BLOCKED when the winner is one.  None:
        a table built without obstacles."""
        rec = self.meta.get("blocked")
        return None if rec is None else blocked_flags(rec, self.N)

    @functools.cached_property
    def kernel_view(self) -> FixedView:
        """The :class:`FixedView` the lookup kernels take (built on first use, then the same object)."""
        return fixed_view(self.fmt, self.w, self.theta, self.A, self.axes, self.records)

    @property
    def N(self) -> int:
        return int(self.w.shape[0])

    @property
    def grid(self) -> bool:
        return self.axes is not None

    @property
    def k(self) -> int:
        """The number of joints the table answers."""
        return int(self.theta.shape[1])

    @property
    def storage_bits(self) -> int:
        """Formula (5.1) of this table: :func:`fixedpoint_som.table.storage.storage_bits`."""
        return storage_bits(self.shape, self.fmt.r_w, self.fmt.r_theta, self.fmt.r_A, self.k)

    def dequantised(self) -> FloatTable:
        """The real values the integer table stands for."""
        f = self.fmt
        w = np.stack([f.positions[a].dequantise(self.w[:, a]) for a in range(3)], axis=1)
        th = np.stack([f.joints[i].dequantise(self.theta[:, i]) for i in range(f.k)], axis=1)
        A = np.stack([self.A[:, i, :].astype(np.float64) * f.gain_scale(i) for i in range(f.k)], axis=1)
        return FloatTable(self.workspace, self.shape, w, th, A)


def _aligned_zeros(shape, dtype, align: int = 64) -> np.ndarray:
    """Zeros of ``shape`` whose data start on an ``align``-byte boundary (a cache line)."""
    dt = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dt.itemsize
    buf = np.zeros(nbytes + align, dtype=np.uint8)
    off = (-buf.ctypes.data) % align
    return buf[off:off + nbytes].view(dt).reshape(shape)


def _product_axes(w: np.ndarray, shape):
    """Per-axis codes if ``w`` is the product lattice of strictly increasing axes, else None."""
    n0, n1, n2 = shape
    if w.shape[0] != n0 * n1 * n2:
        return None
    g = w.reshape(n0, n1, n2, 3).astype(np.int64)
    W0, W1, W2 = g[:, 0, 0, 0], g[0, :, 0, 1], g[0, 0, :, 2]
    if not (np.all(g[..., 0] == W0[:, None, None]) and np.all(g[..., 1] == W1[None, :, None])
            and np.all(g[..., 2] == W2[None, None, :])):
        return None
    if not all(np.all(np.diff(W) > 0) for W in (W0, W1, W2)):
        return None
    return (np.ascontiguousarray(W0), np.ascontiguousarray(W1), np.ascontiguousarray(W2))


def max_offset(table: FixedTable) -> int:
    """Bound on |x_q - w_q,c| (position LSBs) for every input and its winner.

    On a product lattice the exact bound from each axis's Voronoi intervals;
    otherwise the whole code range 2**r_w - 1.
    """
    top = (1 << table.fmt.r_w) - 1
    if table.axes is None:
        return top
    worst = 0
    for W in table.axes:
        W = W.astype(np.int64)
        mids_lo = np.concatenate([[0], (W[:-1] + W[1:]) // 2 + 1])
        mids_hi = np.concatenate([(W[:-1] + W[1:]) // 2, [top]])
        worst = max(worst, int(np.max(W - mids_lo)), int(np.max(mids_hi - W)))
    return worst


def accumulator_bits(table: FixedTable) -> int:
    """Bits (incl. sign) needed by the widest intermediate of the lookup, from worst-case bounds.

    |d| <= max_offset; |acc| <= 3 * 2**(r_A-1) * |d|; the rounding adds
    2**(s-1); a negative shift multiplies by 2**-s; the sum adds 2**r_theta.
    Raises ValueError if the bound does not fit int64.
    """
    f = table.fmt
    d = max_offset(table)
    acc = 3 * (1 << (f.r_A - 1)) * d
    worst = acc
    for s in f.gain_shift:
        if s > 0:   # the constant 2^s itself (the rounding half is (2^s) >> 1) is an intermediate too
            worst = max(worst, 1 << s, acc + (1 << (s - 1)), (1 << f.r_theta) + (acc >> s) + 1)
        else:
            worst = max(worst, (acc << -s) + (1 << f.r_theta))
    bits = worst.bit_length() + 1
    if bits > 64:
        raise ValueError(
            f"r_w={f.r_w}, r_theta={f.r_theta}, r_A={f.r_A}: the lookup's intermediate values reach "
            f"2^{bits - 1} and cannot be computed in 64-bit integers without overflow")
    return bits


def quantise_table(ft: FloatTable, r_w: int, r_theta: int, r_A: int, fmt: TableFormat | None = None,
                   meta: dict | None = None) -> FixedTable:
    """Store a float table at (r_w, r_theta, r_A) bits: round to nearest (ties up), saturate.

    Refuses r_w with fewer codes than cells per axis (2**r_w < n): the
    prototypes of neighbouring cells would coincide.  The formats (unless ``fmt``): the workspace's
    for a three-joint table, the entries' own (:func:`entry_ranges`) within the joints' limits for a table of
    k > 3 joints.
    """
    if fmt is None and ft.k == 3:
        fmt = TableFormat.for_workspace(ft.workspace, r_w, r_theta, r_A)
    elif fmt is None:
        fmt = TableFormat.for_workspace(ft.workspace, r_w, r_theta, r_A, entry_ranges(ft),
                                        limits=table_joint_limits(ft.workspace, ft.k))
    if (1 << fmt.r_w) < max(ft.shape):
        raise ValueError(f"r_w={fmt.r_w} gives {1 << fmt.r_w} position codes per axis, fewer than "
                         f"the {max(ft.shape)} cells per axis: prototypes would coincide")
    w, th, A = quantise_entries(fmt, ft.w, ft.theta, ft.A)
    m = {"source": "converged"}
    m.update(meta or {})
    return FixedTable(ft.workspace, tuple(ft.shape), fmt, w, th, A, m)


def quantise_entries(fmt: TableFormat, w, theta, A) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Codes of float entries w (N,3) m, theta (N,k) rad, A (N,k,3) rad/m in ``fmt`` (k = ``fmt.k``).

    Round to nearest (ties up), saturate; C-contiguous arrays of the format's dtypes.
    """
    w = np.stack([quantise(w[:, a], fmt.positions[a]) for a in range(3)], axis=1).astype(fmt.w_dtype)
    th = np.stack([quantise(theta[:, i], fmt.joints[i]) for i in range(fmt.k)], axis=1).astype(fmt.theta_dtype)
    gf = fmt.gain_format
    A = np.stack([quantise(A[:, i, :], gf[i]) for i in range(fmt.k)], axis=1).astype(fmt.A_dtype)
    return np.ascontiguousarray(w), np.ascontiguousarray(th), np.ascontiguousarray(A)


def cell_reach(A, h) -> np.ndarray:
    """(N, k) rad: how far (4.1) moves each joint from Theta_c over the neuron's cell, a box of edges ``h`` (3,) m
    centred on w_c: sum_a |A_ia| h_a / 2, exactly (the answer is linear in x, its extremes at the box's corners)."""
    return np.abs(np.asarray(A, dtype=np.float64)) @ (np.asarray(h, dtype=np.float64) / 2)


def table_joint_limits(ws: Workspace, k: int):
    """(k, 2) rad (m): the limits of the workspace arm's k table joints, or None when the workspace has no arm
    answering k joints."""
    arm = ws.arm
    if arm is None or len(arm.table_joint_models) != k:
        return None
    return np.array([[j.lower, j.upper] for j in arm.table_joint_models], dtype=np.float64)


def entry_ranges(ft: FloatTable) -> tuple[np.ndarray, np.ndarray]:
    """(theta (k, 2) rad, gain (k,) rad/m): per joint the smallest and largest value the float lookup (4.1)
    takes over the cube -- Theta_c + A_c (x - w_c) at the 8 corners of each neuron's cell (linear in x, so
    its extremes over the cell are there) -- and the largest |A_ij|: the ranges of a k-joint table's formats
    (:meth:`TableFormat.for_workspace`, which clips them to the joints' limits)."""
    h = ft.cell
    lo = ft.workspace.origin + np.stack(np.unravel_index(np.arange(ft.N), ft.shape), axis=1) * h
    corners = np.array([[i, j, l] for i in (0, 1) for j in (0, 1) for l in (0, 1)], dtype=np.float64)
    tmin = np.full(ft.k, np.inf)
    tmax = np.full(ft.k, -np.inf)
    for c in corners:
        t = ft.theta + np.einsum("nij,nj->ni", ft.A, lo + c * h - ft.w)
        tmin, tmax = np.minimum(tmin, t.min(axis=0)), np.maximum(tmax, t.max(axis=0))
    return np.stack([tmin, tmax], axis=1), np.abs(ft.A).max(axis=(0, 2))


def build_table(ws: Workspace, n, r_w: int, r_theta: int, r_A: int) -> FixedTable:
    """Converged table of section 4 stored at the given resolutions."""
    return quantise_table(build_converged(ws, n), r_w, r_theta, r_A)
