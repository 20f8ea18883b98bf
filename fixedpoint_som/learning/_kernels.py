"""Numba kernels of the motor-map learner (private; see :mod:`fixedpoint_som.learning`).

A table answers k joints (the paper's 3, or a redundant arm's k > 3): Theta_c has k entries and A_c is
k x 3; every step below loops over the k joints (the k = 3 text does the same operations in the same
order as before, so three-joint tables keep their bytes).

One step t of the robot-in-the-loop learner (both arithmetic modes)
--------------------------------------------------------------------
 1. x is drawn (metres, by the caller); integer mode reads it through the
    r_w-bit position sensor: xq = nearest code, clamped to [0, 2^r_w - 1].
 2. winner c of (2.1): exact bucket search (``fixedpoint_som.lookup.winner_exact``).
 3. (2.2) for every k of the input window: w_k += gamma h_ck (x - w_k)
    (:func:`kohonen_step`).
 4. command Theta0 = Theta_c + A_c (x - w_c) (4.1) (:func:`command`, i.e.
    ``lookup.linear_int`` with the core lookup arithmetic (round half up,
    saturate) or ``lookup.linear_float``) -- and the robot moves:
    x_F = FK(Theta0).  Integer mode reads x_F through the sensor extended to
    [-2^r_w, 2^(r_w+1) - 1] (it sees one cube beyond each face).
 5. estimates (:func:`estimates`), dx = x - x_F:
    Theta*_c = Theta_c + A_c dx                                          (4.2)
       (integer: ``linear_int`` of the row, the command's arithmetic)
    rule 0 ("paper", (4.2) as written):
       (A*_c)_ij = [A_c dx]_i / dx_j  for the columns j with
       |dx_j| >= max(guard_abs, guard_rel * max_l |dx_l|); other columns keep
       A*_ij = (A_c)_ij (the guard against a tiny divisor).
    rule 1 ("two-step", Ritter, Martinetz and Schulten): a fine move
       Theta1 = Theta0 + A_c dx lands at x_1 = FK(Theta1); with
       dv = x_1 - x_F and dTheta = Theta1 - Theta0 the Widrow-Hoff estimate
       A*_c = A_c + (dTheta - A_c dv) dv^T / |dv|^2       if guard_abs <= max|dv_j| <= guard_max,
       A*_c = A_c otherwise (guard_max, default infinite: no secant over a long chord, relearning).
       With ``explore`` != 0 (a table of k > 3 joints) the fine move adds uniform noise of that amplitude
       to every joint (:func:`noise`), so dTheta spans all k joint directions.
 5b. the changed (2.4), with a criterion (``crit``, k = 4; :func:`forward_step`, :func:`null_step`):
    the winner's forward Jacobian J_c (3 x k, learner state) learns from the same fine move,
    J_c += gamma_J (dv - J_c dTheta) dTheta^T / |dTheta|^2; its null vector m (J_c m = 0: the 3 x 3
    minors) is the self-motion's direction, and Theta*_c += m (m . U_c) / (m . m), U_c the criterion's
    step given by the caller (``motor.null_target``: a Newton step along the self-motion), unless a
    joint would go further beyond its limit; with ``null_gain`` rows also each column of A*_c.
 6. (2.4) for every k of the output window (:func:`output_step`):
    Theta_k += gamma' h'_ck (Theta*_c - Theta_k),  A_k += gamma' h'_ck (A*_c - A_k).

One text, two arithmetics
-------------------------
The drivers (:func:`motor_steps`, :func:`kohonen_steps`, :func:`log_steps`) take
one kernel view (:class:`MotorView` / :class:`KohonenView`, NamedTuples built
once by the learner), bind its arrays once per chunk and pass them to the
steps.  The few operations whose arithmetic differs -- the rate and the move
u += rate (target - u), the sensor, the command, the robot's reading, the
divisions and saturations of the estimates -- are named stubs declared with
:func:`arithmetic`, each with an integer and a float body.  The steps and the
drivers are written once, as Python text calling the stubs' names;
:func:`compile_kernels` compiles that one text twice (the factory the umap
epochs use): each copy of a function gets a globals table in which the stubs'
names are the integer (or the float) bodies, jitted with ``inline="always"``,
so numba inlines every body into the steps and the steps into the drivers with
no call and no branch on the arithmetic at run time.  :data:`INT` and
:data:`FLOAT` are the two compiled sets; :func:`kernels` picks one by the
type of a view's ``w`` (int64 codes or float64 metres).  (Both copies keep the
text's file and names, so numba's on-disk cache holds them side by side,
keyed by their signatures -- integer and float views never share one.)

Integer mode arithmetic
-----------------------
w, Theta, A are int64 codes of the table's formats throughout.  The factor
gamma h (float64 from the schedule) becomes the integer G = floor(gamma h 2^24
+ 1/2); every update is u += R(G (target - u) / 2^24) with R the chosen
rounding of ``formats.shift_round_code`` (so an update whose exact value
is below half an LSB is zero under NEAREST: the stall).  A_c dx is the lookup's
acc_i = sum_j A_ij dx_j shifted by s_i with round-half-up (``linear_int``: the
same value as shift_round_code(acc_i, s_i, NEAREST) for the s_i >= 0 that integer
learning requires, then saturated to [0, tmax_i]).  The divisions of
rule 0 and rule 1 are :func:`div_round` (floor quotient by sign-explicit
integer ops, then the chosen rounding of the remainder).  Stochastic rounding
draws its bits from ``splitmix64``: event e of step t under seed s uses
splitmix64(splitmix64(splitmix64(s) + t) + e) with e = 32 q + slot for
neuron q (slots 0-2 w, 3 .. 2 + k Theta, 3 + k .. 2 + 4k A: 3-5 and 6-14 for k = 3; k <= 7) and
e = 32 N + ... for the winner's estimates: 3 a + b the A* divisions, 3 k + a the log rule's Theta*,
4 k + a the exploration, 5 k + a the null step, 6 k + 3 a + b and 9 k + 3 a + b the forward
Jacobian, 12 k + 3 a + j the gain's null step (a self-motion's further directions i = 1 .. k - 4:
20 k + 4 k (i - 1) + a the null step, + k + 3 a + j the gain's).  The same seed gives the same table whatever the thread
count (the learner itself is sequential).  The criterion's data U, UA are integers (joint codes;
codes per position LSB times 2^min s) computed by the caller from the decoded table; every operation on
them in the step is integer, rounded by the run's rule (the null vector's normalisation to nearest).
"""
from __future__ import annotations

import math
import types as pytypes
from typing import NamedTuple

import numpy as np
from numba import njit

from fixedpoint_som.formats import FLOOR, NEAREST, STOCHASTIC, position_code, round_code, shift_round_code, splitmix64
from fixedpoint_som.formats import saturate as sat
from fixedpoint_som.robot import fk_scalar, fk_vec
from fixedpoint_som.lookup import bucket_move, linear_int, prefetch_rows, winner_exact

RATE_BITS = 24
RATE_ONE = 1 << RATE_BITS
RULE_PAPER = 0
RULE_TWOSTEP = 1


@njit(cache=True)
def sched_value(p, t):
    """Schedule value at step t; p = [kind, start, end, tau, steps] (see :mod:`..lattice`)."""
    kind = int(p[0])
    if kind == 0:
        return p[1] / (1.0 + t / p[3])
    if kind == 1:
        if t >= p[4]:
            return p[2]
        return p[1] * (p[2] / p[1]) ** (t / p[4])
    return p[1]


@njit(cache=True)
def gauss_table(sigma, K, e):
    """e[d] = exp(-d^2 / (2 sigma^2)) for d = 0..K (h = e[|di|] e[|dj|] e[|dk|])."""
    for d in range(K + 1):
        e[d] = math.exp(-(d * d) / (2.0 * sigma * sigma))


@njit(cache=True)
def half_width(nbkind, cutoff, sigma, cap):
    """Window half-width: floor(R) for the step neighbourhood, floor(cutoff sigma) for the Gaussian."""
    v = sigma if nbkind == 1 else cutoff * sigma
    if v >= cap:
        return cap
    return int(math.floor(v))


@njit(cache=True, inline="always")
def h_value(nbkind, lim2, e, di, dj, dk):
    """h of lattice offset (di, dj, dk) inside the window (0 beyond the Gaussian's cut-off lim2)."""
    if nbkind == 1:
        return 1.0
    if di * di + dj * dj + dk * dk > lim2:
        return 0.0
    return e[abs(di)] * e[abs(dj)] * e[abs(dk)]


@njit(cache=True, inline="always")
def rate_code(gamma, h):
    """G = gamma h 2^RATE_BITS rounded to the nearest integer, ties up (the formats' NEAREST rule)."""
    return np.int64(round_code(gamma * h * RATE_ONE, NEAREST, 0.0))


@njit(cache=True, inline="always")
def event_bits(key, e):
    return splitmix64(key + np.uint64(e))


@njit(cache=True, inline="always")
def rbits(mode, key, e, mask):
    """The random word of event e for STOCHASTIC (masked to the rate's 24 bits); 0 otherwise."""
    if mode != STOCHASTIC:
        return np.int64(0)
    return np.int64(splitmix64(key + np.uint64(e)) & mask)


@njit(cache=True, inline="always")
def div_round(num, den, mode, rbits):
    """round(num / den) for den > 0 by ``mode`` (FLOOR, NEAREST ties up, STOCHASTIC; others: NEAREST)."""
    if num >= 0:
        q = num // den
    else:
        q = -((-num + den - 1) // den)
    r = num - q * den            # 0 <= r < den
    if mode == FLOOR:
        return q
    if mode == STOCHASTIC:
        return q + 1 if np.int64(rbits >> np.uint64(1)) % den < r else q
    return q + 1 if 2 * r >= den else q


# -- kernel views -------------------------------------------------------------------------------

class KohonenView(NamedTuple):
    """Kernel view of a plain Kohonen map (2.1, 2.2): the state and the parameters of its steps."""

    w: np.ndarray            # (N, 3) prototypes, the array ``ix.coords`` (modified in place)
    ix: object               # fixedpoint_som.lookup.BucketIndex over w (learning layout)
    shape: np.ndarray        # (3,) int64 lattice n0, n1, n2
    sched: np.ndarray        # (2 or 4, 5) schedules: gamma, sigma of (2.2) [, gamma', sigma' of (2.4)]
    nb_in: np.ndarray        # neighbourhood of (2.2): [kind, cutoff]
    etab: np.ndarray         # scratch: Gaussian factors
    qbuf: np.ndarray         # (N,) int64 scratch: the window's neurons
    gbuf: np.ndarray         # (N,) scratch: their rates (int64 G codes or float64 gamma h)
    mode: np.int64           # rounding code (integer mode; float: unused)
    seedkey: np.uint64       # splitmix64(seed) (integer mode; float: unused)


class MotorView(NamedTuple):
    """Kernel view of the motor-map learner: :class:`KohonenView`'s fields, then Theta, A and the robot."""

    w: np.ndarray            # (N, 3) int64 codes or float64 m (= ix.coords)
    ix: object
    shape: np.ndarray
    sched: np.ndarray        # (4, 5)
    nb_in: np.ndarray
    etab: np.ndarray
    qbuf: np.ndarray
    gbuf: np.ndarray
    mode: np.int64
    seedkey: np.uint64
    th: np.ndarray           # (N, k) int64 codes or float64 rad
    A: np.ndarray            # (N, k, 3) int64 codes or float64 rad/m
    nb_out: np.ndarray       # neighbourhood of (2.4)
    geom: object             # the arm, robot.ArmView (fk_scalar)
    rule: np.int64           # RULE_PAPER or RULE_TWOSTEP
    guard_abs: object        # int64 position LSBs or float64 m
    guard_rel: float
    # integer mode only (float mode: placeholders)
    offs: np.ndarray         # (3,) position offsets (m)
    scale: float             # position LSB (m)
    rw: np.int64
    shifts: np.ndarray       # (k,) int64 gain shifts s_i
    tmax: np.ndarray         # (k,) int64 joint code maxima
    amin: np.int64           # gain code range
    amax: np.int64
    th_off: np.ndarray       # (k,) joint offsets (rad)
    th_scale: np.ndarray     # (k,) joint LSBs (rad)
    lscale2: object = 0.0    # log learning: L^2 of the NLMS regressor (int64 position LSB^2 or float64 m^2)
    corr: np.int64 = np.int64(0)   # (2.4) towards the winner's correction (relearning), see output_step
    guard_max: object = np.inf     # two-step: no A estimate from a fine move with max|dv_j| beyond this (LSBs or m)
    # k joints and the changed (2.4) (see the module docstring)
    kgeom: object = None           # the arm's table_kernel_view (robot.fk_vec; k = 3: unused, geom moves)
    qf: np.ndarray = None          # (k,) float64 scratch of the robot's joint values
    null_target: np.ndarray = None  # (N, k) the criterion's step U_k = -eta grad c(Theta_k) (joint codes or rad)
    crit: np.int64 = np.int64(0)   # 1: add the projected step P_c U_c to Theta*_c (null_step)
    explore: object = 0            # the fine move's exploration amplitude (joint codes or rad; 0: none)
    null_bits: np.int64 = np.int64(20)  # integer: bits of the scaled null vector (null_scale)
    limits: np.ndarray = None      # (k, 2) the arm's joint limits (codes: nearest, clamped; or rad) (null_step)
    Jf: np.ndarray = None          # (N, 3, k) the forward Jacobian dx/dTheta per neuron (codes: position LSB
                                   # per joint LSB times 2^jshift_a; or m/rad), whose null vector null_step follows
    jshift: np.ndarray = None      # (k,) int64 fraction bits of Jf's columns (integer; float: zeros)
    null_gain: np.ndarray = None   # (N, k, 3) or (0, k, 3): the criterion's correction data of A (null_step)
    ashift: np.ndarray = None      # (k,) int64 s_a - min s (integer; float: zeros)
    jfmax: np.int64 = np.int64(0)  # max_a jshift_a
    jmax: object = 0               # |Jf| bound (integer codes; float: unused)
    jrate: object = 0.0            # the forward Jacobian's rate (integer: its rate_code G; float: the rate)
    tmin: np.ndarray = None        # (k,) the joints' lower bounds (integer: zeros, unused; float: the format's
                                   # values for k > 3, -inf for three joints; tmax then the upper ones)
    gain_rule: np.int64 = np.int64(0)  # GAIN_ADD: A*_c += P_c UA_c (null_gain); GAIN_PROJECT: A*_c's null part removed
    gain_weights: np.ndarray = None  # (2, k) the joint metric of GAIN_PROJECT (integer: codes, gain_project; float: ones)
    gain_bits: np.int64 = np.int64(12)  # integer: bits of the null vector in gain_project


# -- one name, two arithmetics --------------------------------------------------------------------

_INT_BODIES: dict = {}
_FLOAT_BODIES: dict = {}


def arithmetic(int_impl, float_impl):
    """Declare the decorated stub f(...) an operation of two arithmetics: ``int_impl`` for integer codes, ``float_impl`` for float.

    Both bodies have the stub's signature.  The stub itself is never compiled: the steps call
    its name, and :func:`compile_kernels` binds that name to one of the bodies in each compiled copy.
    """
    def deco(stub):
        _INT_BODIES[stub.__name__] = njit(cache=True, inline="always")(int_impl)
        _FLOAT_BODIES[stub.__name__] = njit(cache=True, inline="always")(float_impl)
        return stub
    return deco


def _rate_int(rates, gam, h):
    G = rate_code(gam, h)
    return G, G == 0


def _rate_float(rates, gam, h):
    return gam * h, False


@arithmetic(_rate_int, _rate_float)
def rate(rates, gam, h):
    """The factor gamma h of a window neuron and whether it is a no-op: (G = rate_code, G == 0) or (gamma h, False)."""


def _toward_int(u, target, G, mode, key, e):
    return u + shift_round_code(G * (target - u), RATE_BITS, mode, rbits(mode, key, e, np.uint64(RATE_ONE - 1)))


def _toward_float(u, target, G, mode, key, e):
    return u + G * (target - u)


@arithmetic(_toward_int, _toward_float)
def toward(u, target, G, mode, key, e):
    """u + gamma h (target - u): integer u + R(G (target - u) / 2^24) with rounding ``mode`` (event e), or float."""


def _sense_int(w, x0, x1, x2, rob):
    offs, scale = rob[3], rob[4]
    hi = float((np.int64(1) << rob[5]) - 1)
    c0, _ = position_code(x0, offs[0], scale, hi)
    c1, _ = position_code(x1, offs[1], scale, hi)
    c2, _ = position_code(x2, offs[2], scale, hi)
    return c0, c1, c2


def _sense_float(w, x0, x1, x2, rob):
    return x0, x1, x2


@arithmetic(_sense_int, _sense_float)
def sense(w, x0, x1, x2, rob):
    """Step 1: the query x (m) as the learner sees it (integer: the r_w-bit sensor's codes; float: metres)."""


def _command_int(w, th, A, shifts, tmin, tmax, c, x0, x1, x2, p):
    d0 = x0 - w[c, 0]
    d1 = x1 - w[c, 1]
    d2 = x2 - w[c, 2]
    for a in range(p.shape[0]):
        t, _ = linear_int(th[c, a], A[c, a, 0], A[c, a, 1], A[c, a, 2], d0, d1, d2, shifts[a], tmax[a])
        p[a] = t


def _command_float(w, th, A, shifts, tmin, tmax, c, x0, x1, x2, p):
    d0 = x0 - w[c, 0]
    d1 = x1 - w[c, 1]
    d2 = x2 - w[c, 2]
    for a in range(p.shape[0]):           # ``lookup.linear_float``'s order of operations, joint by joint
        p[a] = min(max(th[c, a] + A[c, a, 0] * d0 + A[c, a, 1] * d1 + A[c, a, 2] * d2, tmin[a]), tmax[a])


@arithmetic(_command_int, _command_float)
def command(w, th, A, shifts, tmin, tmax, c, x0, x1, x2, p):
    """Step 4: p = Theta_c + A_c (x - w_c) (4.1), the k joints -- ``lookup.linear_int`` (the core lookup) per joint, or
    float64 in ``lookup.linear_float``'s order, within [tmin, tmax] (float; +-inf for a three-joint table)."""


def _robot_int(p, rob):
    geom, th_off, th_scale, offs, scale, rw, kgeom, qf = rob
    if p.shape[0] == 3:
        fx, fy, fz = fk_scalar(geom, th_off[0] + th_scale[0] * p[0], th_off[1] + th_scale[1] * p[1],
                               th_off[2] + th_scale[2] * p[2])
    else:
        for a in range(p.shape[0]):
            qf[a] = th_off[a] + th_scale[a] * p[a]
        fx, fy, fz = fk_vec(kgeom, qf)
    slo = -(np.int64(1) << rw)
    shi = (np.int64(2) << rw) - 1
    # the extended sensor: the position code (one text with the lookup's), saturated to [slo, shi]
    c0, _ = position_code(fx, offs[0], scale, shi, slo)
    c1, _ = position_code(fy, offs[1], scale, shi, slo)
    c2, _ = position_code(fz, offs[2], scale, shi, slo)
    return c0, c1, c2


def _robot_float(p, rob):
    if p.shape[0] == 3:
        return fk_scalar(rob[0], p[0], p[1], p[2])
    return fk_vec(rob[6], p)


@arithmetic(_robot_int, _robot_float)
def robot(p, rob):
    """The robot moves to the joint command p (k codes or rad): x_F = FK(p), read by the extended sensor (integer) or exact (float).

    rob = (geom, th_off, th_scale, offs, scale, rw, kgeom, qf): the arm's three-joint view (``fk_scalar``, k = 3),
    the joint and position formats (float: placeholders), the table's k-joint view (``fk_vec``, k > 3) and a
    float scratch (k,) of joint values.
    """


def _joint_step_int(A, base, c, a, dx, acc, shifts, tmin, tmax):
    t, _ = linear_int(base, A[c, a, 0], A[c, a, 1], A[c, a, 2], dx[0], dx[1], dx[2], shifts[a], tmax[a])
    return t


def _joint_step_float(A, base, c, a, dx, acc, shifts, tmin, tmax):
    return min(max(base + acc[a], tmin[a]), tmax[a])


@arithmetic(_joint_step_int, _joint_step_float)
def joint_step(A, base, c, a, dx, acc, shifts, tmin, tmax):
    """Joint a of base + A_c dx: ``linear_int`` of the row (round half up by s_a, saturate) or base + acc_a (within
    [tmin_a, tmax_a])."""


def _realised_int(s, p, a, acc, shifts, explore):
    return (s - p) << shifts[a]


def _realised_float(s, p, a, acc, shifts, explore):
    if explore != 0:
        return s - p
    return acc[a]


@arithmetic(_realised_int, _realised_float)
def realised(s, p, a, acc, shifts, explore):
    """The fine move's joint step in acc units: (s_a - p_a) 2^s_a (after saturation) or, float, acc_a (s_a - p_a
    when the fine move explores)."""


def _noise_int(amp, key, e):
    return np.int64(splitmix64(key + np.uint64(e)) % np.uint64(2 * amp + 1)) - amp


def _noise_float(amp, key, e):
    return amp * (2.0 * (float(splitmix64(key + np.uint64(e)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)) - 1.0)


@arithmetic(_noise_int, _noise_float)
def noise(amp, key, e):
    """The fine move's exploration of one joint, uniform in [-amp, amp]: integer codes (splitmix64 word mod 2 amp + 1,
    minus amp) or float rad (the word's top 53 bits as a fraction)."""


def _threshold_int(guard_abs, guard_rel, dmax):
    return max(guard_abs, np.int64(math.ceil(guard_rel * dmax)))


def _threshold_float(guard_abs, guard_rel, dmax):
    return max(guard_abs, guard_rel * dmax)


@arithmetic(_threshold_int, _threshold_float)
def threshold(guard_abs, guard_rel, dmax):
    """The paper rule's divisor guard max(guard_abs, guard_rel max_l |dx_l|) (integer: ceil to an LSB)."""


def _quotient_int(num, den, mode, key, e):
    return div_round(num, den, mode, event_bits(key, e))


def _quotient_float(num, den, mode, key, e):
    return num / den


@arithmetic(_quotient_int, _quotient_float)
def quotient(num, den, mode, key, e):
    """num / den for den > 0: :func:`div_round` with the chosen rounding (event e) or float division."""


def _gain_int(a, amin, amax):
    return sat(a, amin, amax)


def _gain_float(a, amin, amax):
    return a


@arithmetic(_gain_int, _gain_float)
def gain(a, amin, amax):
    """An estimated gain entry brought into the gain format (integer: saturated to [amin, amax])."""


def _encode_int(row, first, th_off, th_scale, tmax, qc):
    for a in range(qc.shape[0]):
        t, _ = position_code(row[first + a], th_off[a], th_scale[a], tmax[a])
        qc[a] = t


def _encode_float(row, first, th_off, th_scale, tmax, qc):
    for a in range(qc.shape[0]):
        qc[a] = row[first + a]


@arithmetic(_encode_int, _encode_float)
def encode(row, first, th_off, th_scale, tmax, qc):
    """The logged joint values row[first:first + k] (rad or m) as the learner sees them, into qc: integer: the joint
    encoder's nearest codes, clamped to the formats; float: as they are."""


def _shift_up_int(v, a, shifts):
    return v << shifts[a]


def _shift_up_float(v, a, shifts):
    return v


@arithmetic(_shift_up_int, _shift_up_float)
def shift_up(v, a, shifts):
    """v in row a's finer units: integer v 2^shifts[a], float v -- a joint error in the units of acc = A dx
    (shifts s_a: joint codes -> acc codes), a gain correction from the coarsest row's units to row a's."""


def _joint_sat_int(v, lo, hi):
    return sat(v, np.int64(0), hi)


def _joint_sat_float(v, lo, hi):
    return min(max(v, lo), hi)


@arithmetic(_joint_sat_int, _joint_sat_float)
def joint_sat(v, lo, hi):
    """A joint estimate brought into its format: integer: saturated to [0, tmax]; float: to [tmin, tmax] (the format's
    values for a k-joint table, +-inf for three joints: as is)."""


def _null_scale_int(m, shifts, bits):
    k = m.shape[0]
    smin = shifts[0]
    for a in range(1, k):
        smin = min(smin, shifts[a])
    top = np.int64(0)                       # bit length of max_a |m_a| 2^(s_a - smin)
    for a in range(k):
        v = abs(m[a])
        b = np.int64(0)
        while v > 0:
            v >>= 1
            b += 1
        if b > 0:
            top = max(top, b + shifts[a] - smin)
    T = max(top - bits, np.int64(0))
    for a in range(k):
        sh = T - (shifts[a] - smin)
        if sh > 0:
            m[a] = shift_round_code(m[a], sh, NEAREST, np.int64(0))
        elif sh < 0:
            m[a] = m[a] << (-sh)


def _null_scale_float(m, shifts, bits):
    return


@arithmetic(_null_scale_int, _null_scale_float)
def null_scale(m, shifts, bits):
    """The null vector m of A_c's code matrix brought to the joint codes' coordinates and to at most ``bits`` bits
    (integer: m_a 2^(s_a - min s) / 2^T, rounded to nearest, T the least shift that fits); float: as it is."""


def _gain_scale_int(m, bits):
    top = np.int64(0)
    for a in range(m.shape[0]):
        v = abs(m[a])
        b = np.int64(0)
        while v > 0:
            v >>= 1
            b += 1
        top = max(top, b)
    T = top - bits
    if T > 0:
        for a in range(m.shape[0]):
            m[a] = shift_round_code(m[a], T, NEAREST, np.int64(0))


def _gain_scale_float(m, bits):
    return


@arithmetic(_gain_scale_int, _gain_scale_float)
def gain_scale(m, bits):
    """The null vector m (joint codes, from :func:`null_scale`) brought to at most ``bits`` bits for
    :func:`gain_project` (integer: m / 2^T rounded to nearest, T the least shift that fits); float: as it is."""


# -- the one text of the steps and drivers, and the factory compiling it twice ------------------

_TEXTS: list = []


def text(**options):
    """Mark a step or driver as part of the one text :func:`compile_kernels` compiles per arithmetic (with these njit options)."""
    def deco(f):
        _TEXTS.append((f, options))
        return f
    return deco


# -- the steps ------------------------------------------------------------------------------------
# The steps take arrays and scalars (and the small tuple rob), bound once per chunk by the drivers,
# and are inlined into the drivers' loops, which are compiled without numba's reference counting
# (``_nrt=False``; they allocate nothing): with it, numba counts a reference for every array at
# every inline site (an atomic increment and decrement each, ~60 a step), which costs more than a
# late-phase step itself.

@njit(cache=True, inline="always")
def lattice_cell(c, shape):
    """Lattice coordinates (i, j, k) of neuron c = (i n1 + j) n2 + k (computed once per step: three divisions)."""
    n1, n2 = shape[1], shape[2]
    return c // (n1 * n2), (c // n2) % n1, c % n2


@text(inline="always")
def window(shape, etab, qbuf, gbuf, cl, gam, sig, nbkind, cutoff):
    """The neurons k of c's window (cl = lattice_cell(c)) with h_ck > 0 and a non-zero rate into qbuf, their rates
    into gbuf; their count."""
    n0, n1, n2 = shape[0], shape[1], shape[2]
    ci, cj, ck = cl
    K = half_width(nbkind, cutoff, sig, max(n0, max(n1, n2)))
    if nbkind == 0:
        gauss_table(sig, K, etab)
    lim2 = (cutoff * sig) ** 2
    n = 0
    for i in range(max(ci - K, 0), min(ci + K, n0 - 1) + 1):
        for j in range(max(cj - K, 0), min(cj + K, n1 - 1) + 1):
            for k in range(max(ck - K, 0), min(ck + K, n2 - 1) + 1):
                h = h_value(nbkind, lim2, etab, i - ci, j - cj, k - ck)
                if h <= 0.0:
                    continue
                G, zero = rate(gbuf, gam, h)
                if zero:
                    continue
                qbuf[n] = (i * n1 + j) * n2 + k
                gbuf[n] = G
                n += 1
    return n


@text(inline="always")
def kohonen_step(w, ix, shape, sched, nb, etab, qbuf, gbuf, mode, x0, x1, x2, cl, t, key):
    """(2.2) w_k += gamma(t) h_ck(t) (x - w_k) over c's input window, moving each k in its bucket.

    Integer: w_k += R(G (x - w_k) / 2^24), events 32 k + 0..2 (module docstring); float: exact float64.
    """
    n = window(shape, etab, qbuf, gbuf, cl, sched_value(sched[0], float(t)), sched_value(sched[1], float(t)),
               int(nb[0]), nb[1])
    for m in range(n):
        q = qbuf[m]
        G = gbuf[m]
        e = np.uint64(32 * q)
        w[q, 0] = toward(w[q, 0], x0, G, mode, key, e)
        w[q, 1] = toward(w[q, 1], x1, G, mode, key, e + np.uint64(1))
        w[q, 2] = toward(w[q, 2], x2, G, mode, key, e + np.uint64(2))
    bucket_move(ix, qbuf, n)


@text(inline="always")
def output_step(th, A, shape, sched, nb, etab, qbuf, gbuf, mode, c, cl, t, key, tst, ast, corr, tmin, tmax, amin,
                amax):
    """(2.4) Theta_k += gamma' h'_ck (Theta*_c - Theta_k), A_k += gamma' h'_ck (A*_c - A_k) over c's output window.

    ``corr`` != 0 (relearning): every k moves towards its own value plus the winner's correction,
    Theta_k + (Theta*_c - Theta_c) and A_k + (A*_c - A_c) (integer: saturated into the formats), so
    a smooth change of the arm spreads over the window without pulling neighbours onto the winner.
    tst, ast are overwritten by the corrections then.  Integer, K joints: events 32 k + 3 + a (Theta_a) and
    32 k + 3 + K + 3 a + b (A, row-major).
    """
    K = th.shape[1]
    if corr != 0:
        for a in range(K):
            tst[a] = tst[a] - th[c, a]
            for b in range(3):
                ast[a, b] = ast[a, b] - A[c, a, b]
    n = window(shape, etab, qbuf, gbuf, cl, sched_value(sched[2], float(t)), sched_value(sched[3], float(t)),
               int(nb[0]), nb[1])
    ea = np.uint64(3 + K)
    for m in range(n):
        q = qbuf[m]
        G = gbuf[m]
        e = np.uint64(32 * q)
        if corr != 0:
            for a in range(K):
                th[q, a] = toward(th[q, a], joint_sat(th[q, a] + tst[a], tmin[a], tmax[a]), G, mode, key, e + np.uint64(3 + a))
            for a in range(K):
                for b in range(3):
                    A[q, a, b] = toward(A[q, a, b], gain(A[q, a, b] + ast[a, b], amin, amax), G, mode, key,
                                        e + ea + np.uint64(3 * a + b))
            continue
        for a in range(K):
            th[q, a] = toward(th[q, a], tst[a], G, mode, key, e + np.uint64(3 + a))
        for a in range(K):
            for b in range(3):
                A[q, a, b] = toward(A[q, a, b], ast[a, b], G, mode, key, e + ea + np.uint64(3 * a + b))


@text(inline="always")
def estimates(th, A, shifts, tmin, tmax, rob, rule, guards, mode, amin, amax, ev, c, key,
              x0, x1, x2, p, f0, f1, f2, dx, acc, tst, ast, s, explore, fwd, dth):
    """Step 5: Theta*_c (4.2) into tst and A*_c (rule 0: (4.2) with its guard; rule 1: two-step) into ast.

    p: the command (k joints), s: scratch for the fine move; ``explore`` != 0: the fine move adds
    :func:`noise` of amplitude ``explore`` to each joint (events ev + 4 k + a), so that dTheta spans every
    joint direction (docs/learning.md); ``fwd`` = (on, J, column shifts, max shift, bound, rate) of
    :func:`forward_step`.  ev = 32 N, the first event number of the divisions (integer STOCHASTIC);
    guards = (guard_abs, guard_max, guard_rel).
    """
    guard_abs, guard_max, guard_rel = guards
    K = th.shape[1]
    dx[0] = x0 - f0
    dx[1] = x1 - f1
    dx[2] = x2 - f2
    for a in range(K):
        acc[a] = A[c, a, 0] * dx[0] + A[c, a, 1] * dx[1] + A[c, a, 2] * dx[2]
        tst[a] = joint_step(A, th[c, a], c, a, dx, acc, shifts, tmin, tmax)
    if rule == RULE_PAPER:
        thr = threshold(guard_abs, guard_rel, max(abs(dx[0]), max(abs(dx[1]), abs(dx[2]))))
        for a in range(K):
            for b in range(3):
                d = dx[b]
                if d != 0 and abs(d) >= thr:
                    num = acc[a] if d > 0 else -acc[a]
                    ast[a, b] = gain(quotient(num, abs(d), mode, key, ev + np.uint64(3 * a + b)), amin, amax)
                else:
                    ast[a, b] = A[c, a, b]
        return
    for a in range(K):
        s[a] = joint_step(A, p[a], c, a, dx, acc, shifts, tmin, tmax)
    if explore != 0:
        for a in range(K):
            s[a] = joint_sat(s[a] + noise(explore, key, ev + np.uint64(4 * K + a)), tmin[a], tmax[a])
    g0, g1, g2 = robot(s, rob)
    v0 = g0 - f0
    v1 = g1 - f1
    v2 = g2 - f2
    nv = v0 * v0 + v1 * v1 + v2 * v2
    vmax = max(abs(v0), max(abs(v1), abs(v2)))
    if fwd[0] != 0 and nv > 0 and vmax >= guard_abs and vmax <= guard_max:
        forward_step(fwd[1], c, s, p, v0, v1, v2, fwd[2], fwd[3], fwd[4], fwd[5], mode, key, ev, dth)
    for a in range(K):
        if nv > 0 and vmax >= guard_abs and vmax <= guard_max:
            err = realised(s[a], p[a], a, acc, shifts, explore) - (A[c, a, 0] * v0 + A[c, a, 1] * v1 + A[c, a, 2] * v2)
            ast[a, 0] = gain(A[c, a, 0] + quotient(err * v0, nv, mode, key, ev + np.uint64(3 * a)), amin, amax)
            ast[a, 1] = gain(A[c, a, 1] + quotient(err * v1, nv, mode, key, ev + np.uint64(3 * a + 1)), amin, amax)
            ast[a, 2] = gain(A[c, a, 2] + quotient(err * v2, nv, mode, key, ev + np.uint64(3 * a + 2)), amin, amax)
        else:
            ast[a, 0] = A[c, a, 0]
            ast[a, 1] = A[c, a, 1]
            ast[a, 2] = A[c, a, 2]


def _forward_units_int(Jf, c, b, a, err, dth, d2, jshift, fmax, mode, key, e):
    return div_round(err * dth, d2 << (fmax - jshift[a]), mode, event_bits(key, e))


def _forward_units_float(Jf, c, b, a, err, dth, d2, jshift, fmax, mode, key, e):
    return err * dth / d2


@arithmetic(_forward_units_int, _forward_units_float)
def forward_units(Jf, c, b, a, err, dth, d2, jshift, fmax, mode, key, e):
    """The Widrow-Hoff correction err_b dTheta_a / |dTheta|^2 of the forward Jacobian's entry (b, a), in Jf's units
    (integer: err in position LSB 2^-F_max, :func:`quotient` by |dTheta|^2 2^(F_max - F_a), event e)."""


def _fwd_pred_int(J, c, b, dth, jshift, fmax):
    acc = np.int64(0)
    for a in range(dth.shape[0]):
        acc += J[c, b, a] * dth[a] << (fmax - jshift[a])
    return acc


def _fwd_pred_float(J, c, b, dth, jshift, fmax):
    acc = 0.0
    for a in range(dth.shape[0]):
        acc += J[c, b, a] * dth[a]
    return acc


@arithmetic(_fwd_pred_int, _fwd_pred_float)
def fwd_pred(J, c, b, dth, jshift, fmax):
    """Row b of J_c dTheta (integer: in position LSB 2^-F_max, each column brought up from its F_a)."""


def _fwd_err_int(v, fmax):
    return v << fmax


def _fwd_err_float(v, fmax):
    return v


@arithmetic(_fwd_err_int, _fwd_err_float)
def fwd_err(v, fmax):
    """A measured displacement in the units of :func:`fwd_pred` (integer: position LSB 2^-F_max; float: m)."""


def _fwd_sat_int(v, hi):
    return sat(v, -hi, hi)


def _fwd_sat_float(v, hi):
    return v


@arithmetic(_fwd_sat_int, _fwd_sat_float)
def fwd_sat(v, hi):
    """A forward Jacobian entry kept within +-hi (integer; float: as is)."""


@text(inline="always")
def forward_step(Jf, c, s, p, v0, v1, v2, jshift, fmax, jmax, G, mode, key, ev, dth):
    """The forward Jacobian J_c (3 x k) of the winner learned from the fine move: dTheta = s - p (joint units, after
    saturation), dv = v (its measured displacement); J_c += gamma_J (dv - J_c dTheta) dTheta^T / |dTheta|^2
    (Widrow-Hoff, the target saturated to +-jmax: integer: events ev + 6 k + 3 a + b for the quotients,
    ev + 9 k + 3 a + b for the rate's rounding; the correction itself is saturated to +-2 jmax first).
    With the fine move's exploration dTheta spans every joint direction, so J_c's null vector is the self-motion's."""
    K = s.shape[0]
    d2 = (s[0] - p[0]) * (s[0] - p[0])
    dth[0] = s[0] - p[0]
    for a in range(1, K):
        dth[a] = s[a] - p[a]
        d2 += dth[a] * dth[a]
    if d2 <= 0:
        return
    for b in range(3):
        vb = v0 if b == 0 else (v1 if b == 1 else v2)
        err = fwd_err(vb, fmax) - fwd_pred(Jf, c, b, dth, jshift, fmax)
        for a in range(K):
            q = forward_units(Jf, c, b, a, err, dth[a], d2, jshift, fmax, mode, key, ev + np.uint64(6 * K + 3 * a + b))
            tgt = fwd_sat(Jf[c, b, a] + fwd_sat(q, 2 * jmax), jmax)
            Jf[c, b, a] = toward(Jf[c, b, a], tgt, G, mode, key, ev + np.uint64(9 * K + 3 * a + b))


@njit(cache=True, inline="always")
def minor3(J, c, i0, i1, i2):
    """det of columns i0, i1, i2 of J_c (3 x k) (exact in int64 for entries below 2^19)."""
    return (J[c, 0, i0] * (J[c, 1, i1] * J[c, 2, i2] - J[c, 2, i1] * J[c, 1, i2])
            - J[c, 0, i1] * (J[c, 1, i0] * J[c, 2, i2] - J[c, 2, i0] * J[c, 1, i2])
            + J[c, 0, i2] * (J[c, 1, i0] * J[c, 2, i1] - J[c, 2, i0] * J[c, 1, i1]))


GAIN_ADD = 0
GAIN_PROJECT = 1
ORTHO_BITS = 19
"""Integer directions of a self-motion of more than one dimension (k > 4) are orthogonalised at most this many
bits wide: a fraction-free Gram-Schmidt step (e . e) m - (e . m) e stays within 2 k 2^(3 B) < 2^62 for k <= 7."""


def _basis_scale_float(v, bits):
    top = 0.0
    for a in range(v.shape[0]):
        top = max(top, abs(v[a]))
    if top > 0:
        for a in range(v.shape[0]):
            v[a] = v[a] / top


@arithmetic(_gain_scale_int, _basis_scale_float)
def basis_scale(v, bits):
    """A direction of a self-motion of more than one dimension brought to at most ``bits`` bits before and between
    the orthogonalisation's steps (integer: :func:`gain_scale`, nearest; float: divided by its largest |entry|, so
    that the fraction-free steps neither overflow nor underflow)."""


@njit(cache=True, inline="always")
def subset_null(J, c, i0, i1, i2, i3, v):
    """v = the null vector of the columns i0 < i1 < i2 < i3 of J_c (3 x k), zero elsewhere: entry i_p is (-1)^p
    times the 3 x 3 minor of the other three (k = 4, columns 0-3: the null vector of J_c)."""
    for a in range(v.shape[0]):
        v[a] = 0
    v[i0] = minor3(J, c, i1, i2, i3)
    v[i1] = -minor3(J, c, i0, i2, i3)
    v[i2] = minor3(J, c, i0, i1, i3)
    v[i3] = -minor3(J, c, i0, i1, i2)


@text(inline="always")
def orthogonalise(E, d, wts, bits):
    """E[0:d] made mutually orthogonal in the metric diag(``wts``) by fraction-free Gram-Schmidt:
    e_i = (e_l . e_l) e_i - (e_l . e_i) e_l for l < i (weighted dots), each result brought to at most ``bits``
    bits (:func:`basis_scale`): orthogonal to within that rounding (integer: 2^-bits of its size).
    Overflow (integer): |e| < 2^bits, wts <= 2^16, k <= 7: each term <= k 2^(3 bits + 16)."""
    K = E.shape[1]
    for i in range(1, d):
        for l in range(i):
            ll = wts[0] * E[l, 0] * E[l, 0]
            li = wts[0] * E[l, 0] * E[i, 0]
            for a in range(1, K):
                ll += wts[a] * E[l, a] * E[l, a]
                li += wts[a] * E[l, a] * E[i, a]
            if ll <= 0:
                continue
            for a in range(K):
                E[i, a] = ll * E[i, a] - li * E[l, a]
            basis_scale(E[i], bits)


@text(inline="always")
def null_basis(J, c, shifts, bits, E, ones):
    """The self-motion's directions at the winner: d = k - 3 vectors E[0:d] (joint codes; float: rad) spanning the
    null space of the learned forward Jacobian J_c (3 x k, :func:`forward_step`), mutually orthogonal in the
    codes' metric; returns d, or 0 while J_c has rank < 3 (before it is learned: J_c = 0).

    k = 4: the one null vector m_i = (-1)^i times the 3 x 3 minor of J_c without column i (integer: exact), then
    :func:`null_scale` (the joint codes' coordinates, at most ``bits`` bits).  k > 4: the pivots are the three
    columns of the largest |minor| (the first in lexicographic order); for each other column j the null vector
    of the four columns pivots + {j} (:func:`subset_null`; nonzero at j, so the k - 3 are independent), each by
    :func:`null_scale` and brought to at most :data:`ORTHO_BITS` bits, then :func:`orthogonalise` (``ones``: k
    unit weights).  The entries of J_c below 2^JF_BITS keep every minor exact in int64."""
    K = E.shape[1]
    if K == 4:
        subset_null(J, c, 0, 1, 2, 3, E[0])
        null_scale(E[0], shifts, bits)
        return 1
    best = abs(minor3(J, c, 0, 1, 2))
    p0, p1, p2 = 0, 1, 2
    for i0 in range(K):
        for i1 in range(i0 + 1, K):
            for i2 in range(i1 + 1, K):
                v = abs(minor3(J, c, i0, i1, i2))
                if v > best:
                    best, p0, p1, p2 = v, i0, i1, i2
    if best <= 0:
        return 0
    ob = min(bits, ORTHO_BITS)
    d = 0
    for j in range(K):
        if j == p0 or j == p1 or j == p2:
            continue
        if j < p0:
            subset_null(J, c, j, p0, p1, p2, E[d])
        elif j < p1:
            subset_null(J, c, p0, j, p1, p2, E[d])
        elif j < p2:
            subset_null(J, c, p0, p1, j, p2, E[d])
        else:
            subset_null(J, c, p0, p1, p2, j, E[d])
        null_scale(E[d], shifts, bits)
        basis_scale(E[d], ob)
        d += 1
    orthogonalise(E, d, ones, ob)
    return d


@njit(cache=True, inline="always")
def null_event(i, K, a, first):
    """The rounding event of joint a's quotient along self-motion direction i: ``first`` + a for the first
    direction (k = 4: the events as they were), 20 k + 4 k (i - 1) + a for the further ones (k <= 7)."""
    if i == 0:
        return first + a
    return 20 * K + 4 * K * (i - 1) + a


@text(inline="always")
def gain_project(E, d, ast, wts, gbits, ashift, mode, key, ev, amin, amax):
    """A*_c's null part removed (``null_gain`` ``pinv``): each column A*_c[:, j] minus its component in the
    self-motion E[0:d] (:func:`null_basis`; joint codes or rad) in the joints' own metric (rad), so that A_c,
    which (2.4) moves towards A*_c, tends to the minimum-norm inverse J^+ however the fine move's exploration
    falls along the self-motion.

    In joint codes (integer) the metric is diag(D_a^2), D_a the joint LSBs (rad), and a gain code of row a is
    D_a / (P 2^s_a) rad/m (P the position LSB, s_a the gain shift).  Each direction m = E[i] is brought to at most
    ``gbits`` bits (:func:`gain_scale`) and, for d > 1, the d are orthogonalised again in the weights W1
    (:func:`orthogonalise`); then for each m in turn den = sum_a W1_a m_a^2, num_j = sum_b W0_b m_b A*_bj and
    A*_aj -= (m_a num_j / den) 2^(s_a - min s), the quotient by :func:`quotient` (events ev + 12 k + 3 a + j for
    the first direction, ev + 20 k + 4 k (i - 1) + 3 a + j + k for the further ones), saturated; ``wts`` = (W0, W1):
    W1_a = round(2^16 D_a^2 / max D^2), W0_a = round(2^16 D_a^2 2^-(s_a - min s) / max D^2) (``motor.gain_weights``).
    Float: rad, the weights ones, no shifts.  Overflow: |m_a| <= 2^gbits, |A*| <= 2^(r_A - 1), W <= 2^16, so
    |m_a num_j| <= k 2^(2 gbits + r_A + 15) < 2^63 (``motor.gain_bits``); the orthogonalisation's terms
    k 2^(3 gbits + 16) with gbits <= 12.
    """
    K = E.shape[1]
    for i in range(d):
        gain_scale(E[i], gbits)
    if d > 1:
        orthogonalise(E, d, wts[1], gbits)
    for i in range(d):
        den = wts[1, 0] * E[i, 0] * E[i, 0]
        for a in range(1, K):
            den += wts[1, a] * E[i, a] * E[i, a]
        if den <= 0:
            continue
        for j in range(3):
            num = wts[0, 0] * E[i, 0] * ast[0, j]
            for b in range(1, K):
                num += wts[0, b] * E[i, b] * ast[b, j]
            for a in range(K):
                e = null_event(i, K, 3 * a + j + (0 if i == 0 else K), 12 * K)
                d_ = quotient(E[i, a] * num, den, mode, key, ev + np.uint64(e))
                ast[a, j] = gain(ast[a, j] - shift_up(d_, a, ashift), amin, amax)


@text(inline="always")
def null_step(J, U, shifts, tmin, tmax, bits, mode, ev, c, key, tst, m, lim, UA, ashift, ast, amin, amax,
              grule, wts, gbits, E, ones):
    """The changed (2.4): Theta*_c += P_c U_c, the criterion's step U_c (k joints, given: ``U``, from
    ``motor.null_target``) projected onto the winner's self-motion.

    The self-motion's directions E[0:d] (d = k - 3, :func:`null_basis`: the learned forward Jacobian's null space,
    mutually orthogonal) give P_c U = sum_i e_i (e_i . U) / (e_i . e_i), each joint's term by :func:`quotient`
    (events ev + 5 k + a for the first direction, ev + 20 k + 4 k (i - 1) + a for the further ones), saturated.
    Before J_c is learned (rank < 3): no step.  ``UA`` (N, k, 3), when it has rows: the same for each column of
    A*_c (the criterion's Newton correction of the gain, so that the posture (4.1) answers inside the cell
    follows the criterion too): A*_c[:, j] += (P_c UA_c[:, j]) shifted up by s_a - min s (integer: rows of
    ``ashift``), events ev + 12 k + 3 a + j (first direction; further: ev + 20 k + 4 k (i - 1) + 3 a + j + k),
    saturated; not made when the Theta step is not.  The arm's joint limits ``lim`` (k, 2) (codes or rad) bound
    it as an active set: a step that would take any joint further beyond its limit is not made.  ``grule``
    :data:`GAIN_PROJECT` (``null_gain`` ``pinv``): in place of UA, A*_c's null part is removed
    (:func:`gain_project`, ``wts``, ``gbits``), whether or not the Theta step is made.  ``m`` (k) and ``E``
    (max(k - 3, 1), k) are scratch; ``ones`` k unit weights.
    """
    K = tst.shape[0]
    d = null_basis(J, c, shifts, bits, E, ones)
    moved = False
    for a in range(K):
        m[a] = 0
    for i in range(d):
        dot = E[i, 0] * U[c, 0]
        nn = E[i, 0] * E[i, 0]
        for a in range(1, K):
            dot += E[i, a] * U[c, a]
            nn += E[i, a] * E[i, a]
        if nn > 0:
            moved = True
            for a in range(K):
                m[a] += quotient(E[i, a] * dot, nn, mode, key, ev + np.uint64(null_event(i, K, a, 5 * K)))
    if not moved:
        return
    made = True
    for a in range(K):
        new = tst[a] + m[a]
        if (m[a] > 0 and new > lim[a, 1]) or (m[a] < 0 and new < lim[a, 0]):
            made = False
    if made:
        for a in range(K):
            tst[a] = joint_sat(tst[a] + m[a], tmin[a], tmax[a])
    if UA.shape[0] == 0:
        return
    if grule == GAIN_PROJECT:
        gain_project(E, d, ast, wts, gbits, ashift, mode, key, ev, amin, amax)
        return
    if not made:
        return
    for i in range(d):
        nn = E[i, 0] * E[i, 0]
        for a in range(1, K):
            nn += E[i, a] * E[i, a]
        if nn <= 0:
            continue
        for j in range(3):
            dot = E[i, 0] * UA[c, 0, j]
            for a in range(1, K):
                dot += E[i, a] * UA[c, a, j]
            for a in range(K):
                e = null_event(i, K, 3 * a + j + (0 if i == 0 else K), 12 * K)
                d_ = quotient(E[i, a] * dot, nn, mode, key, ev + np.uint64(e))
                ast[a, j] = gain(ast[a, j] + shift_up(d_, a, ashift), amin, amax)


@text(inline="always")
def log_estimates(w, th, A, shifts, tmin, tmax, lscale2, mode, amin, amax, ev, c, key, x0, x1, x2, qc,
                  dx, acc, tst, ast):
    """Step 5 of log learning: Theta*_c, A*_c from one logged pair (q, x) (normalised LMS, module docstring).

    dv = x - w_c, e = q - (Theta_c + A_c dv) (4.1), rho = L^2 + |dv|^2:
    Theta*_c = Theta_c + e L^2 / rho,  A*_c = A_c + e dv^T / rho.  Events ev + 3 a + b (A), ev + 3 k + a (Theta).
    """
    K = th.shape[1]
    dx[0] = x0 - w[c, 0]
    dx[1] = x1 - w[c, 1]
    dx[2] = x2 - w[c, 2]
    rho = lscale2 + dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]
    for a in range(K):
        acc[a] = A[c, a, 0] * dx[0] + A[c, a, 1] * dx[1] + A[c, a, 2] * dx[2]
        e = qc[a] - joint_step(A, th[c, a], c, a, dx, acc, shifts, tmin, tmax)
        tst[a] = joint_sat(th[c, a] + quotient(e * lscale2, rho, mode, key, ev + np.uint64(3 * K + a)), tmin[a],
                           tmax[a])
        err = shift_up(e, a, shifts)
        for b in range(3):
            ast[a, b] = gain(A[c, a, b] + quotient(err * dx[b], rho, mode, key, ev + np.uint64(3 * a + b)),
                             amin, amax)


# -- drivers (sequential: one step depends on the previous one) -----------------------------------

@text()
def motor_steps(samples, t0, v):
    """Motor-map learning over the samples (M, 3) m as steps t0 .. t0 + M - 1 (module docstring), either arithmetic."""
    K = v.th.shape[1]
    _motor_loop(samples, t0, v, np.empty(K, v.th.dtype), np.empty((K, 3), v.A.dtype), np.empty(3, v.w.dtype),
                np.empty(K, v.A.dtype), np.empty(K, v.th.dtype), np.empty(K, v.th.dtype), np.empty(K, v.A.dtype),
                np.empty(K, v.th.dtype), np.empty((max(K - 3, 1), K), v.A.dtype), np.ones(K, v.A.dtype))


@text(_nrt=False)
def _motor_loop(samples, t0, v, tst, ast, dx, acc, p, s, m, dth, E, ones):
    """:func:`motor_steps` with its scratch arrays (tst, ast: Theta*_c, A*_c; dx, acc: x - x_F, A_c dx; p, s: the
    command and the fine move; m: the null step; E: the self-motion's directions; ones: k unit weights)."""
    w, th, A, ix, shape, sched = v.w, v.th, v.A, v.ix, v.shape, v.sched
    nb_in, nb_out, etab, qbuf, gbuf, mode, seedkey = v.nb_in, v.nb_out, v.etab, v.qbuf, v.gbuf, v.mode, v.seedkey
    shifts, tmin, tmax, amin, amax, rule = v.shifts, v.tmin, v.tmax, v.amin, v.amax, v.rule
    guard_abs, guard_rel, corr = v.guard_abs, v.guard_rel, v.corr
    U, crit, explore, bits = v.null_target, v.crit, v.explore, v.null_bits
    rob = (v.geom, v.th_off, v.th_scale, v.offs, v.scale, v.rw, v.kgeom, v.qf)
    fwd = (crit, v.Jf, v.jshift, v.jfmax, v.jmax, v.jrate)
    ev = np.uint64(32 * w.shape[0])
    for i in range(samples.shape[0]):
        t = t0 + i
        key = splitmix64(seedkey + np.uint64(t))
        x0, x1, x2 = sense(w, samples[i, 0], samples[i, 1], samples[i, 2], rob)
        c = winner_exact(x0, x1, x2, ix)
        prefetch_rows(th, c)              # the winner's Theta_c, A_c: needed after (2.2), fetched during it
        prefetch_rows(A, c)
        cl = lattice_cell(c, shape)
        kohonen_step(w, ix, shape, sched, nb_in, etab, qbuf, gbuf, mode, x0, x1, x2, cl, t, key)
        command(w, th, A, shifts, tmin, tmax, c, x0, x1, x2, p)
        f0, f1, f2 = robot(p, rob)
        estimates(th, A, shifts, tmin, tmax, rob, rule, (guard_abs, v.guard_max, guard_rel), mode, amin, amax, ev, c, key,
                  x0, x1, x2, p, f0, f1, f2, dx, acc, tst, ast, s, explore, fwd, dth)
        if crit != 0:
            null_step(v.Jf, U, v.jshift, tmin, tmax, bits, mode, ev, c, key, tst, m, v.limits, v.null_gain, v.ashift, ast,
                      amin, amax, v.gain_rule, v.gain_weights, v.gain_bits, E, ones)
        output_step(th, A, shape, sched, nb_out, etab, qbuf, gbuf, mode, c, cl, t, key, tst, ast, corr, tmin, tmax, amin,
                    amax)


@text(_nrt=False)
def kohonen_steps(samples, t0, v):
    """Plain Kohonen learning (2.1), (2.2) of v.w over the samples (M, 3) as steps t0 .. (unused input axes are 0)."""
    w, ix, shape, sched, nb_in, etab, qbuf, gbuf = v.w, v.ix, v.shape, v.sched, v.nb_in, v.etab, v.qbuf, v.gbuf
    mode, seedkey = v.mode, v.seedkey
    for m in range(samples.shape[0]):
        t = t0 + m
        x0, x1, x2 = samples[m, 0], samples[m, 1], samples[m, 2]
        c = winner_exact(x0, x1, x2, ix)
        kohonen_step(w, ix, shape, sched, nb_in, etab, qbuf, gbuf, mode, x0, x1, x2, lattice_cell(c, shape), t,
                     splitmix64(seedkey + np.uint64(t)))


@text()
def log_steps(rows, t0, v):
    """Learning from a robot's log: rows (M, 3 + k) = x, y, z (m), q_1 .. q_k (rad or m) as steps t0 .. t0 + M - 1.

    Each step: sensor (1), winner (2.1), (2.2), then :func:`log_estimates` in place of the
    robot's move, [the criterion's :func:`null_step`,] then (2.4) -- either arithmetic.
    """
    K = v.th.shape[1]
    _log_loop(rows, t0, v, np.empty(K, v.th.dtype), np.empty((K, 3), v.A.dtype), np.empty(3, v.w.dtype),
              np.empty(K, v.A.dtype), np.empty(K, v.th.dtype), np.empty(K, v.A.dtype),
              np.empty((max(K - 3, 1), K), v.A.dtype), np.ones(K, v.A.dtype))


@text(_nrt=False)
def _log_loop(rows, t0, v, tst, ast, dx, acc, qc, m, E, ones):
    w, th, A, ix, shape, sched = v.w, v.th, v.A, v.ix, v.shape, v.sched
    nb_in, nb_out, etab, qbuf, gbuf, mode, seedkey = v.nb_in, v.nb_out, v.etab, v.qbuf, v.gbuf, v.mode, v.seedkey
    shifts, tmin, tmax, amin, amax, lscale2, corr = v.shifts, v.tmin, v.tmax, v.amin, v.amax, v.lscale2, v.corr
    U, crit, bits = v.null_target, v.crit, v.null_bits
    rob = (v.geom, v.th_off, v.th_scale, v.offs, v.scale, v.rw, v.kgeom, v.qf)
    ev = np.uint64(32 * w.shape[0])
    for i in range(rows.shape[0]):
        t = t0 + i
        key = splitmix64(seedkey + np.uint64(t))
        x0, x1, x2 = sense(w, rows[i, 0], rows[i, 1], rows[i, 2], rob)
        encode(rows[i], 3, v.th_off, v.th_scale, tmax, qc)
        c = winner_exact(x0, x1, x2, ix)
        prefetch_rows(th, c)              # the winner's Theta_c, A_c: needed after (2.2), fetched during it
        prefetch_rows(A, c)
        cl = lattice_cell(c, shape)
        kohonen_step(w, ix, shape, sched, nb_in, etab, qbuf, gbuf, mode, x0, x1, x2, cl, t, key)
        log_estimates(w, th, A, shifts, tmin, tmax, lscale2, mode, amin, amax, ev, c, key, x0, x1, x2, qc,
                      dx, acc, tst, ast)
        if crit != 0:
            null_step(v.Jf, U, v.jshift, tmin, tmax, bits, mode, ev, c, key, tst, m, v.limits, v.null_gain, v.ashift, ast,
                      amin, amax, v.gain_rule, v.gain_weights, v.gain_bits, E, ones)
        output_step(th, A, shape, sched, nb_out, etab, qbuf, gbuf, mode, c, cl, t, key, tst, ast, corr, tmin, tmax, amin,
                    amax)


# -- the two compiled sets ------------------------------------------------------------------------

class Kernels(NamedTuple):
    """One arithmetic's compiled drivers (numba dispatchers)."""

    motor_steps: object
    kohonen_steps: object
    log_steps: object


def compile_kernels(bodies: dict) -> Kernels:
    """Compile the one text of the steps and drivers with the stubs' names bound to ``bodies`` (name -> jitted body).

    Every marked function is copied with the same code and a fresh globals table (this
    module's, the bodies, and the other copies), then jitted with its marked options.
    """
    ns = dict(globals())
    ns.update(bodies)
    for f, options in _TEXTS:
        copy = pytypes.FunctionType(f.__code__, ns, f.__name__, f.__defaults__, f.__closure__)
        copy.__doc__ = f.__doc__
        ns[f.__name__] = njit(cache=True, **options)(copy)
    return Kernels(*(ns[name] for name in Kernels._fields))


INT = compile_kernels(_INT_BODIES)
FLOAT = compile_kernels(_FLOAT_BODIES)


def kernels(v) -> Kernels:
    """The compiled set for the view ``v``: :data:`INT` when ``v.w`` holds integer codes, else :data:`FLOAT`."""
    return INT if np.issubdtype(v.w.dtype, np.integer) else FLOAT
