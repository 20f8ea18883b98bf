"""Tables shared by the firmware tests (small, deterministic)."""
import functools

import numpy as np

from fixedpoint_som.lookup import lookup_codes
from fixedpoint_som.table import FixedTable, TableFormat, build_table
from fixedpoint_som.robot import Workspace

SHAPE = (5, 6, 7)


@functools.lru_cache(maxsize=None)
def converged(r_w=13, r_theta=11, r_A=17, shape=SHAPE):
    """The converged table of section 4 (a product lattice)."""
    return build_table(Workspace(), shape, r_w, r_theta, r_A)


@functools.lru_cache(maxsize=None)
def wild(r_w=13, r_theta=11, r_A=17, shape=SHAPE, seed=1):
    """The converged lattice with random full-range Theta and A: saturation and extreme accumulators."""
    base = converged(r_w, r_theta, r_A, shape)
    fmt = base.fmt
    rng = np.random.default_rng(seed)
    N = base.N
    th = rng.integers(0, 1 << r_theta, size=(N, 3)).astype(fmt.theta_dtype)
    A = rng.integers(-(1 << (r_A - 1)), 1 << (r_A - 1), size=(N, 3, 3))
    A[::7] = -(1 << (r_A - 1))
    A[3::7] = (1 << (r_A - 1)) - 1
    return FixedTable(base.workspace, shape, fmt, base.w.copy(), th, A.astype(fmt.A_dtype))


@functools.lru_cache(maxsize=None)
def scattered(r_w=12, r_theta=12, r_A=12, n=60, seed=2):
    """Prototypes not on a lattice (as a learned map might leave them): exact search only."""
    fmt = TableFormat.for_workspace(Workspace(), r_w, r_theta, r_A)
    rng = np.random.default_rng(seed)
    w = rng.integers(0, 1 << r_w, size=(n, 3)).astype(fmt.w_dtype)
    w[1] = w[0]                                   # a duplicate prototype: ties to the lower index
    th = rng.integers(0, 1 << r_theta, size=(n, 3)).astype(fmt.theta_dtype)
    A = rng.integers(-(1 << (r_A - 1)), 1 << (r_A - 1), size=(n, 3, 3)).astype(fmt.A_dtype)
    return FixedTable(Workspace(), (3, 4, 5), fmt, w, th, A)


def assert_reference_fast_core_agree(ctl, x):
    """Reference (Python ints, checked), fast path (numba) and the core lookup: bit for bit."""
    ref, rst = ctl.lookup_reference(x)
    fast, fst = ctl.lookup(x)
    want, wst = lookup_codes(ctl.table, x, "grid" if ctl.search == "grid" else "brute")
    np.testing.assert_array_equal(ref, want)
    np.testing.assert_array_equal(rst, wst)
    np.testing.assert_array_equal(fast, want)
    np.testing.assert_array_equal(fst, wst)


@functools.lru_cache(maxsize=None)
def learned_like(r_w=16, r_theta=16, r_A=16, shape=(6, 6, 6), seed=4):
    """A converged table whose prototypes are jittered off the lattice by up to 1/4 cell, as a learned
    map leaves them (exact search; Theta and A kept: a realistic, non-lattice table)."""
    base = converged(r_w, r_theta, r_A, shape)
    X = (1 << r_w) - 1
    rng = np.random.default_rng(seed)
    cell = (X + 1) // max(shape)
    w = base.w.astype(np.int64) + rng.integers(-cell // 4, cell // 4 + 1, size=base.w.shape)
    w = np.clip(w, 0, X).astype(base.fmt.w_dtype)
    return FixedTable(base.workspace, shape, base.fmt, w, base.theta.copy(), base.A.copy())


def k_float_table(arm, n=(4, 5, 3), seed=0):
    """A float table of the arm's k joints on its held arm's cube: the held postures with each extra joint moved
    by a smooth function of the point, and a gain whose extra rows are that function's gradient plus noise."""
    from fixedpoint_som.table import FloatTable, lattice_centres
    ws = Workspace(centre=(0.25, 0.0, 0.15), edge=0.05, arm=arm, posture=(0.0, 0.0, 0.0))
    w = lattice_centres(ws, n)
    q3 = ws.ik(w)
    th = arm.table_posture(q3)
    rng = np.random.default_rng(seed)
    k = arm.k
    A = np.zeros((len(w), k, 3))
    A[:, :3] = ws.inverse_jacobian(q3)
    u = (w - ws.centre) / ws.edge
    for i in range(3, k):
        th[:, i] += 0.4 * np.sin(3 * u[:, 0] + i) * u[:, 1]
        A[:, i] = rng.normal(0, 3.0, (len(w), 3))
    return ws, FloatTable(ws, n, w, th, A)


def px150_arm(k=4):
    """The PincherX 150 file's arm answering k = 4 joints (waist, shoulder, elbow, wrist pitch), or k = 5 with a
    wrist roll added after the wrist pitch (held at 0.3 rad by the held arm)."""
    import dataclasses
    import os
    from fixedpoint_som.robot import Joint, load_arm
    arm = load_arm(os.path.join(os.path.dirname(__file__), "..", "redundancy", "px150.dh"))
    if k == 5:
        js = list(arm.joints)
        js[3] = dataclasses.replace(js[3], a=0.0, alpha=np.pi / 2)
        roll = Joint("roll", a=0.0, alpha=0.0, d=0.158575, theta=0.0, lower=-np.pi, upper=np.pi, hold=0.3)
        arm = dataclasses.replace(arm, name="px150 roll", joints=(*js, roll), tip_frame=5, posture=None, cube=None)
    return arm


@functools.lru_cache(maxsize=None)
def k_joints(k=4, r_w=12, r_theta=12, r_A=12, shape=(4, 5, 3), seed=0):
    """A table of the PincherX 150 answering k = 4 joints (its waist, shoulder, elbow and wrist pitch), or k = 5
    with a wrist roll added: the held postures with the extra joints moved by a smooth function of the point and
    full-range random codes on every seventh neuron (saturation, extreme accumulators)."""
    from fixedpoint_som.table import quantise_table
    arm = px150_arm(k).with_table_joints(tuple(range(k)))
    _, ft = k_float_table(arm, shape, seed)
    rng = np.random.default_rng(seed)
    rng.normal(0, 3.0, (ft.N * (k - 3), 3))   # k_float_table's draws of this seed: the random codes below as recorded
    tb = quantise_table(ft, r_w, r_theta, r_A)
    th_c, A_c = tb.theta.copy(), tb.A.copy()
    th_c[::7] = rng.integers(0, 1 << r_theta, size=th_c[::7].shape)
    A_c[::7] = rng.integers(-(1 << (r_A - 1)), 1 << (r_A - 1), size=A_c[::7].shape)
    return FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w.copy(), th_c.astype(tb.theta.dtype),
                      A_c.astype(tb.A.dtype))


@functools.lru_cache(maxsize=None)
def k_joints_blocked(k=4, r_w=12, r_theta=12, r_A=12, shape=(4, 5, 3), seed=0):
    """:func:`k_joints` built with an obstacle: a box at the cube's centre that the links of some neurons' cells
    may meet under the table's own (decoded) answers (fixedpoint_som.redundancy.blocked_neurons), in the table's
    ``blocked`` metadata -- some neurons blocked, most not."""
    from fixedpoint_som.redundancy import Box, blocked_neurons, obstacle_dict
    from fixedpoint_som.table import blocked_record
    tb = k_joints(k, r_w, r_theta, r_A, shape, seed)
    f = tb.fmt
    w = np.stack([f.positions[a].dequantise(tb.w[:, a]) for a in range(3)], axis=1)
    th = np.stack([f.joints[i].dequantise(tb.theta[:, i]) for i in range(k)], axis=1)
    A = np.stack([f.gain_format[i].dequantise(tb.A[:, i, :]) for i in range(k)], axis=1)
    box, radii = Box(tuple(tb.workspace.centre), (0.004, 0.004, 0.004)), (0.003,) * k
    flag = blocked_neurons(tb.workspace.arm.table_chain, w, th, A, (box,), radii, origin=tb.workspace.origin,
                           edge=tb.workspace.edge, shape=tb.shape, position_step=f.positions[0].scale,
                           joint_step=[j.scale for j in f.joints])
    rec = {"criterion": "clearance", "gain": "pinv", "joints": list(range(k)), "seed": [0.0] * k, "unconverged": 0,
           "neighbour_step_rad": 0.0}
    return FixedTable(tb.workspace, tb.shape, tb.fmt, tb.w, tb.theta, tb.A,
                      {"redundancy": rec, "blocked": blocked_record(flag, [obstacle_dict(box)], radii)})
