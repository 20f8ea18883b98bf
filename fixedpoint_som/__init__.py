"""fixedpoint_som: fixed-point Kohonen-map inverse kinematics tables for the PUMA 560.

Implements R. Brause, "Optimal Information Distribution and Performance in
Neighbourhood-conserving Maps for Robot Control": a 3-D lattice of neurons c
with prototype w_c, joint angles Theta_c and gain matrix A_c answers a query
x by Theta(x) = Theta_c + A_c (x - w_c) (4.1), everything stored as integers
at configurable bit widths, and the positioning error is measured next to
the storage formula (5.1).

Stage packages, in import order
-------------------------------
Each module imports only from its own stage and the stages listed before it, at the top of
a file or inside a function alike (tests/test_architecture.py builds the import graph and
fails on any import against this order); the package itself (``__version__``) is importable
from anywhere.

resources.py  memory estimates checked before allocating (--max-memory)
fileio.py     atomic file writes, the outputs transaction, the points reader
formats/      fixed-point codes: FixedFormat, rounding and overflow, their kernels
robot/        the arm and its workspace: kinematics (FK, IK, Jacobian, limits), the cube
table/        the tables' data: formats, float and fixed-point tables of every kind, (5.1), file I/O
lookup/       answering a query: the winner search (2.1), the linear output (4.1), the vertex kinds' lookup
certify/      the certified maximum error over the cube, the adversarial code search
measure/      the error protocol, the linear path (Fig. 4), the fit (4.3, 4.4)
learning/     lattice, densities, Kohonen (2.2), output learning (2.4, 4.2), map quality
sweep/        the configuration grid, its execution (serial, processes, Dask), results store
optimum/      the error model (5.2) and the optimum (5.3), the choice among table kinds
kinds/        the table kinds' registry: one TableKind per kind composing every stage's part
pose/         pose in, six joints out: wrist centre, joints 1-3 by the table (any kind), integer wrist
redundancy/   arms with k > 3 joints: the k-joint chain, criteria, the self-motion resolution (R.1)

Outside the science package: ``firmware_model`` (memory images, ranges, the emulated
controller, C code generation, toolchain), ``cli`` (the ``fpsom`` command, thin),
``reproduce`` (the figures and prose of ``fpsom reproduce``).  A name starting with
``_`` is imported only inside its own package (tests/test_architecture.py).

Equation -> function
--------------------
The one home of each of the paper's equations, as a path relative to this package
(`lookup.linear_int` is ``fixedpoint_som.lookup.linear_int``); one row per equation,
units of the result; tests/test_architecture.py checks that every path resolves.  Rows
(FK) and (code) are the formulas the paper uses without a number: the arm's forward
kinematics and the rounding of a position to its code.

======== ============================================================ ================ =====================================
eq.      what                                                         result (units)   function
======== ============================================================ ================ =====================================
(2.1)    winner c, grid: per-axis bucket tables of a product lattice  index            `lookup.winner_grid`
(2.1)    winner c, grid, one axis: the walk (int codes or metres)     index            `lookup.nearest_on_axis`
(2.1)    winner c, exact: ring bucket search (int codes or metres)    index            `lookup.winner_exact`
(2.1)    winner c, brute force (int64, exact 128-bit for r_w > 30)    index            `lookup.brute_winner`
(2.2)    Kohonen update w_k += gamma h_ck (x - w_k)                   w codes or m     `learning.kohonen_step`
(2.3)    learning-rate conditions on gamma(t)                         bool             `learning.Schedule.satisfies_2_3`
(2.4)    output update u_k += gamma' h'_ck (u*_c - u_k)               codes or rad     `learning.output_step`
(2.4)'   changed (2.4): Theta*_c += m (m . U_c) / (m . m), J_c m = 0  codes or rad     `learning.null_step`
(2.4)'   forward Jacobian J_c from the exploring fine move            codes or m/rad   `learning.forward_step`
(2.4)'   the criterion's step U_c: Newton along the self-motion       codes or rad     `learning.null_target`
(3.1)    <I_out> = -sum_i P(w_i) ln P(w_i): max at P(w_i) = 1/N       nats             `learning.information_out`
(3.2)    <I_out/inp> = -<sum_i P(w_i/x) ln P(w_i/x)>_x: min (= 0)     nats             `learning.information_out_given_in`
(4.1)    Theta_c + A_c (x - w_c), integer: round half up, saturate    joint codes      `lookup.linear_int`
(4.1)    Theta_c + A_c (x - w_c), float64                             rad              `lookup.linear_float`
(4.2)    estimates Theta*_c, A*_c, rule "paper" (divisor guard)       rad, rad/m       `learning.estimates`
(4.2)    estimate A*_c, rule "two-step" (coarse + fine move)          rad/m            `learning.estimates`
(4.3)    fit lg e = a + b lg n, C = 10^a (4.4)                        a, b, C (e's)    `measure.fit_power_law`
(5.1)    s = N (3 r_w + k r_theta + 3k r_A), k joints (paper: 3)      bits             `table.storage_bits`
(5.1)    per neuron: 3 r_w + k r_theta + 3k r_A (k = 3: 3, 3, 9)      bits             `table.bits_per_neuron`
(5.1)'   vertex kinds: s = (n1+1)(n2+1)(n3+1) x bits per vertex       bits             `table.kinds.vertex_storage_bits`
(5.1)'   per vertex: 3 r_theta; blend 3 r_theta + 9 r_A               bits             `table.kinds.bits_per_vertex`
(5.2)    e^MAX = e^LA + e^RES                                         mm               `optimum.ErrorModel.e_max`
(5.3)    optimum: equal marginal error per stored bit, given s        n, r_* (bits)    `optimum.continuous_optimum`
(FK)     forward kinematics: the table's point of joint values (any   m                `robot.fk_scalar`
(FK)     arm: the PUMA's closed form or a chain), kernel and array    m                `robot.ArmModel.fk`
(FK)     of a table's k joints (a redundant arm's), kernel and array  m                `robot.fk_vec`
(FK)     of a table's k joints, array                                 m                `robot.ArmModel.table_fk`
(code)   position code of x: nearest (ties up, exact), saturated      code             `formats.position_code`
======== ============================================================ ================ =====================================

Pose (docs/pose.md) -> function
-------------------------------
Not the paper's: the flange pose of a six-joint arm with a spherical wrist (the pose stage);
tests/pose/test_pose.py checks that every path resolves and is public.

======== ============================================================ ================ =====================================
eq.      what                                                         result (units)   function
======== ============================================================ ================ =====================================
(P1)     spherical wrist: axes 4-6 meet; R = R03 Rz(a) Ry(b) Rz(c) H  wrist facts      `robot.spherical_wrist`
(P2)     six-joint forward kinematics, the flange pose                4 x 4 (m)        `robot.pose_fk`
(P3)     round(v / 2^s), half up: floor((v + 2^(s-1)) / 2^s)          int              `pose.rshift`
(P4)     cos, sin: a 256-angle table and a Taylor polynomial (3 LSB)  Q30              `pose.sincos`
(P5)     atan2, |(x, y)|: octant fold, one division, table quadratic BAM, int         `pose.atan2m`
(P6)     R of q, wrist centre c = p - R t (integer)                   Q30, codes       `pose.prepare_pose`
(P7)     R03(q1..q3), R03^T R H^T, ZYZ joints 4-6, status             joint codes      `pose.wrist_lookup`
(P8)     the integer pose lookup, raw codes in, six codes out         codes, status    `pose.pose_lookup_codes`
(P9)     tool-point (mm) and orientation (deg) errors over poses      mm, deg          `pose.evaluate_pose`
======== ============================================================ ================ =====================================
"""
__version__ = "0.1.0"
