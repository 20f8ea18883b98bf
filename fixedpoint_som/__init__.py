"""fixedpoint_som: fixed-point Kohonen-map inverse kinematics tables for the PUMA 560.

Implements R. Brause, "Optimal Information Distribution and Performance in
Neighbourhood-conserving Maps for Robot Control": a 3-D lattice of neurons c
with prototype w_c, joint angles Theta_c and gain matrix A_c answers a query
x by Theta(x) = Theta_c + A_c (x - w_c) (4.1), everything stored as integers
at configurable bit widths, and the positioning error is measured next to
the storage formula (5.1).

Stage packages (the data flow, left to right)
---------------------------------------------
formats/    fixed-point codes: FixedFormat, rounding and overflow, their kernels
robot/      the arm and its workspace: kinematics (FK, IK, Jacobian, limits), the cube
table/      the (w, Theta, A) table: formats, float and fixed-point table, (5.1), file I/O
lookup/     answering a query: the winner search (2.1), the linear output (4.1), drivers
measure/    the error protocol, the linear path (Fig. 4), the fit (4.3, 4.4)
learning/   lattice, densities, Kohonen (2.2), output learning (2.4, 4.2), map quality
sweep/      the configuration grid, its execution (serial, processes, Dask), results store
optimum/    the error model (5.2) and the optimum (5.3)
redundancy/ arms with k > 3 joints: the k-joint chain, criteria, the self-motion resolution (R.1)
fileio.py   atomic file writes, the points reader

Outside the science package: ``firmware_model`` (memory images, ranges, the emulated
controller, C code generation, toolchain), ``cli`` (the ``fpsom`` command, thin),
``reproduce`` (the figures and prose of ``fpsom reproduce``).  A name starting with
``_`` is imported only inside its own package (tests/test_architecture.py).

Equation -> function
--------------------
The one home of each of the paper's equations, as a path relative to this package
(`lookup.linear_int` is ``fixedpoint_som.lookup.linear_int``); one row per equation,
units of the result; tests/test_architecture.py checks that every path resolves.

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
(4.1)    Theta_c + A_c (x - w_c), integer: round half up, saturate    joint codes      `lookup.linear_int`
(4.1)    Theta_c + A_c (x - w_c), float64                             rad              `lookup.linear_float`
(4.2)    estimates Theta*_c, A*_c, rule "paper" (divisor guard)       rad, rad/m       `learning.estimates`
(4.2)    estimate A*_c, rule "two-step" (coarse + fine move)          rad/m            `learning.estimates`
(4.3)    fit lg e = a + b lg n, C = 10^a (4.4)                        a, b, C (e's)    `measure.fit_power_law`
(5.1)    s = N (3 r_w + 3 r_theta + 9 r_A)                            bits             `table.storage_bits`
(5.1)    per neuron: 3 r_w + 3 r_theta + 9 r_A                        bits             `table.bits_per_neuron`
(5.1)'   vertex kinds: s = (n1+1)(n2+1)(n3+1) x bits per vertex       bits             `table.kinds.vertex_storage_bits`
(5.1)'   per vertex: 3 r_theta; blend 3 r_theta + 9 r_A               bits             `table.kinds.bits_per_vertex`
(5.2)    e^MAX = e^LA + e^RES                                         mm               `optimum.ErrorModel.e_max`
(5.3)    optimum: equal marginal error per stored bit, given s        n, r_* (bits)    `optimum.continuous_optimum`
======== ============================================================ ================ =====================================
"""
__version__ = "0.1.0"
