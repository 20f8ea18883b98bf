"""fixedpoint_som: fixed-point Kohonen-map inverse kinematics tables for the PUMA 560.

Implements R. Brause, "Optimal Information Distribution and Performance in
Neighbourhood-conserving Maps for Robot Control": a 3-D lattice of neurons c
with prototype w_c, joint angles Theta_c and gain matrix A_c answers a query
x by Theta(x) = Theta_c + A_c (x - w_c) (4.1), everything stored as integers
at configurable bit widths, and the positioning error is measured next to
the storage formula (5.1).
"""
__version__ = "0.1.0"
