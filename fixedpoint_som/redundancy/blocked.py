"""Blocked neurons: the neurons whose answers could bring a link within an obstacle, over every target they answer.

A table built or learned with obstacles keeps a per-neuron flag; the lookup refuses every target whose winner is
flagged (``STATUS_BLOCKED``, in Python, numba, the chip model and the C).  The flag is decided over every position
a neuron answers, not at sample points:

* **Where a neuron answers.**  A converged table's grid search answers the points of the neuron's lattice cell; the
  position codes move a cell boundary by at most one position step, so the cell is taken two steps wider on each
  side (and within the cube, two steps wider: beyond it the lookup says OUTSIDE).  A learned table's nearest-
  prototype search answers a point by a neuron c only if no other prototype is nearer; over a box B that is
  possible only when ``min_x |x - w_c| <= min_c' max_x |x - w_c'|`` over B (distances to the box two position
  steps wider): the neuron is a *candidate* of B.
* **What it answers there.**  (4.1): q(x) = Theta_c + A_c (x - w_c), affine in x; over a box of half-edges h about
  x_0, |q_i(x) - q_i(x_0)| <= sum_a |A_ia| h_a + s_i, with s_i the stored table's rounding (the input's position
  code, |A_ia| one position step per axis, and two joint steps for the product's rounding; 0 for a float table).
* **Saturation.**  A stored table's lookup saturates each joint's answer into its format's range (``joint_range``;
  status SATURATED), so the answer is clip(q(x)), not q(x).  Clipping is 1-Lipschitz in each joint, so the bound
  above holds about the clipped centre answer clip(q(x_0)), which the decision uses; where the range of q over the
  box reaches a format's edge the answer is not affine there, and only the Lipschitz bound below (not Taylor's) is
  used.
* **How far a link can move.**  Link s (the capsule about o_s .. o_{s+1}, fixed in body s) moves by at most
  sum_{j <= s} rho_js |dq_j| when the joints change by dq: a point at distance r from a revolute joint's axis moves
  at most r |dq_j|, and r <= rho_js = the sum of the link lengths from joint j to the end of link s
  (:meth:`fixedpoint_som.robot.KChain.link_lengths`; 1 for a prismatic joint).  The distance from a segment to a
  convex obstacle is 1-Lipschitz in the segment's points, so the clearance of link s over the box is at least its
  clearance at q(x_0) minus that sum.  Where it is smaller, Taylor's theorem about q(x_0) bounds the motion instead:
  first order |J_e A_c (x - x_0)| + |J_e| s at the link's two ends e (the segment's points move by at most the larger
  end's motion), plus the remainder R_s (sum_{j <= s} dq_j)^2, R_s = max(1, max_j rho_js) (each second derivative
  of a point of link s is at most 2 R_s); the smaller of the two bounds is used.
* **The decision.**  Each (neuron, box) is *clear* when every link's lower bound is at least ``margin`` (+1e-9 m for
  the distance computation); a box that is not clear is split into 8 (down to ``depth`` halvings of the cell); a
  neuron is **blocked** when its answer at a box centre it wins (the lookup's own winner) brings a link within
  ``margin``, or when a box it may answer is still not clear at the last depth.  So an unblocked neuron answers no
  target of the cube with a link capsule within ``margin`` of an obstacle (the table's own answers, every position),
  and a blocked neuron is one whose answers meet an obstacle somewhere, or could within the last box's size.
"""
from __future__ import annotations

import numpy as np

from .criteria import link_distances

DEPTH = 5
"""How many times :func:`blocked_neurons` halves a cell (a box of 1/32 of the cell's edge at the last depth)."""

DISTANCE_TOL = 1e-9
"""m: added to the margin for the segment-obstacle distance's own error (golden-section search, ≲ 1e-12 m)."""


def link_reach(chain) -> np.ndarray:
    """rho (k, k): rho[j, s] bounds how far a point of link s moves per unit change of joint j (m/rad for a revolute
    joint, 1 for a prismatic one; 0 for j > s, which do not move it): module docstring."""
    L = chain.link_lengths()
    k = chain.k
    rho = np.zeros((k, k))
    for s in range(k):
        for j in range(s + 1):
            rho[j, s] = 1.0 if chain.prismatic[j] else float(L[j:s + 1].sum())
    return rho


def taylor_motion(chain, q0, A, half, slack, dq, rho) -> np.ndarray:
    """(P, k): how far a point of each link can move over the box, by Taylor's theorem about q0 (P, k) with the
    remainder bounded: first order max over the link's two ends e of sum_a |(J_e A)_{:, a}| h_a + sum_j |J_e,j| s_j
    (the answer's change A (x - x_0) over the box's half-edges h and the rounding s), second order
    R_s (sum_{j <= s} dq_j)^2 with R_s = max(1, max_j rho_js) (every second derivative of a point of link s is at
    most 2 R_s in magnitude)."""
    p, o, z, _ = chain.kinematics(q0)
    ends = np.concatenate([o, p[:, None, :]], axis=1)
    out = np.empty(q0.shape)
    for s in range(chain.k):
        first = np.zeros(len(q0))
        for e in (s, s + 1):
            J = chain.point_jacobian(ends[:, e], s, o, z)                                # (P, 3, k)
            box = np.einsum("pa,pa->p", np.linalg.norm(np.einsum("pik,pka->pia", J, A), axis=1), half)
            first = np.maximum(first, box + np.einsum("pk,pk->p", np.linalg.norm(J, axis=1), slack))
        R = max(1.0, float(rho[:s + 1, s].max()))
        out[:, s] = first + R * dq[:, :s + 1].sum(axis=1) ** 2
    return out


def candidate_test(w, step: float):
    """The test ``(nb (P,), lo (P, 3), hi (P, 3)) -> (P,) bool``: may neuron nb[p] be the nearest of the prototypes
    ``w`` (N, 3) m at some point of the box [lo[p], hi[p]] taken ``step`` m wider (module docstring)?"""
    w = np.asarray(w, dtype=np.float64)

    def test(nb, lo, hi):
        out = np.empty(len(nb), bool)
        for s in range(0, len(nb), 2048):            # chunks of (2048, N) distances
            l, h = lo[s:s + 2048] - step, hi[s:s + 2048] + step
            far = np.maximum(np.abs(w[None] - l[:, None]), np.abs(w[None] - h[:, None]))
            wc = w[nb[s:s + 2048]]
            near = np.maximum(0.0, np.maximum(l - wc, wc - h))
            out[s:s + 2048] = (near * near).sum(axis=1) <= (far * far).sum(axis=2).min(axis=1)
        return out
    return test


def box_candidates(w, lo, hi, step: float):
    """(box (P,), neuron (P,)): every pair of a box [lo[b], hi[b]] (B, 3) and a neuron that may be the nearest
    prototype of ``w`` (N, 3) somewhere in it (box ``step`` m wider)."""
    w = np.asarray(w, dtype=np.float64)
    bs, ns = [], []
    for s in range(0, len(lo), 256):
        l, h = lo[s:s + 256] - step, hi[s:s + 256] + step
        far = np.maximum(np.abs(w[None] - l[:, None]), np.abs(w[None] - h[:, None]))
        near = np.maximum(0.0, np.maximum(l[:, None] - w[None], w[None] - h[:, None]))
        b, n = np.nonzero((near * near).sum(axis=2) <= (far * far).sum(axis=2).min(axis=1)[:, None])
        bs.append(b + s)
        ns.append(n)
    return np.concatenate(bs), np.concatenate(ns)


def blocked_neurons(chain, w, theta, A, obstacles, radii, *, origin, edge, shape, grid: bool = True,
                    winner=None, margin: float = 0.0, position_step: float = 0.0, joint_step=None,
                    joint_range=None, depth: int = DEPTH) -> np.ndarray:
    """The blocked neurons (N,) bool of a k-joint table over every position of its cube (module docstring).

    ``w`` (N, 3) m, ``theta`` (N, k) rad, ``A`` (N, k, 3) rad/m: the table's values (a stored table's dequantised);
    the cube ``origin`` (3,) m and ``edge`` m with the lattice ``shape``; ``grid``: the table answers by lattice cell
    (a converged table's grid search), else by the nearest prototype; ``winner(x) -> (M,) int`` the lookup's own
    winners (default: the lattice cell); ``position_step`` m and ``joint_step`` (k,) rad: a stored table's code
    steps (0 for a float table); ``joint_range`` (k, 2) rad: the range a stored table's lookup saturates each joint's
    answer into (None: no saturation); ``obstacles``, ``radii`` (m, one or k) the link capsules'."""
    w = np.asarray(w, dtype=np.float64)
    theta = np.asarray(theta, dtype=np.float64)
    A = np.asarray(A, dtype=np.float64)
    N, k = theta.shape
    shape = tuple(int(v) for v in shape)
    origin = np.asarray(origin, dtype=np.float64) * np.ones(3)
    cell = float(edge) / np.array(shape, dtype=np.float64)
    obstacles = tuple(obstacles)
    rho = link_reach(chain)
    js = np.zeros(k) if joint_step is None else np.asarray(joint_step, dtype=np.float64) * np.ones(k)
    slack = np.abs(A).sum(axis=2) * position_step + 2.0 * js            # (N, k) rad
    jr = None if joint_range is None else np.asarray(joint_range, dtype=np.float64).reshape(k, 2)
    lo_cube, hi_cube = origin - 2 * position_step, origin + float(edge) + 2 * position_step
    if winner is None:
        def winner(x):
            ijk = np.clip(np.floor((x - origin) / cell).astype(np.int64), 0, np.array(shape) - 1)
            return (ijk[:, 0] * shape[1] + ijk[:, 1]) * shape[2] + ijk[:, 2]
    ijk = np.stack(np.unravel_index(np.arange(N), shape), axis=1).astype(np.float64)
    lo = origin + ijk * cell
    hi = lo + cell
    if grid:           # each neuron its own cell, two position steps wider (the codes' boundaries), in the cube
        nb = np.arange(N)
        lo, hi = np.maximum(lo - 2 * position_step, lo_cube), np.minimum(hi + 2 * position_step, hi_cube)
        candidate = None
    else:              # every box of the lattice with each neuron that may be nearest there
        candidate = candidate_test(w, 2 * position_step)
        lo, hi = np.maximum(lo, lo_cube), np.minimum(hi, hi_cube)
        lo[ijk == 0] = np.broadcast_to(lo_cube, lo.shape)[ijk == 0]          # the faces' boxes reach the band
        hi[ijk == np.array(shape) - 1] = np.broadcast_to(hi_cube, hi.shape)[ijk == np.array(shape) - 1]
        bx, nb = box_candidates(w, lo, hi, 2 * position_step)
        lo, hi = lo[bx], hi[bx]
    blocked = np.zeros(N, bool)
    r = np.broadcast_to(np.asarray(radii, dtype=np.float64), (k,))
    need = float(margin) + DISTANCE_TOL
    for level in range(depth + 1):
        live = ~blocked[nb]
        nb, lo, hi = nb[live], lo[live], hi[live]
        if candidate is not None and level:
            keep = candidate(nb, lo, hi)
            nb, lo, hi = nb[keep], lo[keep], hi[keep]
        if not len(nb):
            break
        xc, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        q0 = theta[nb] + np.einsum("pka,pa->pk", A[nb], xc - w[nb])
        dq = np.einsum("pka,pa->pk", np.abs(A[nb]), half) + slack[nb]
        if joint_range is not None:       # the lookup's saturated answer (module docstring, "Saturation")
            affine = ((q0 - dq > jr[:, 0]) & (q0 + dq < jr[:, 1])).all(axis=1)
            q0 = np.clip(q0, jr[:, 0], jr[:, 1])
        d = link_distances(chain, q0, obstacles, r)[0].min(axis=2)      # (P, k) clearance of each link at q0
        motion = np.minimum(dq @ rho, taylor_motion(chain, q0, A[nb], half, slack[nb], dq, rho))
        if joint_range is not None:
            motion = np.where(affine[:, None], motion, dq @ rho)
        low = d - motion
        clear = (low >= need).all(axis=1)
        meets = (d < need).any(axis=1) & (winner(xc) == nb)
        blocked[nb[meets]] = True
        open_ = ~clear & ~meets
        if level == depth:
            blocked[nb[open_]] = True
            break
        nb, lo, hi = nb[open_], lo[open_], hi[open_]
        if not len(nb):
            break
        # the 8 children of each open box
        mid = 0.5 * (lo + hi)
        kids_lo, kids_hi = [], []
        for corner in range(8):
            bits = np.array([(corner >> a) & 1 for a in range(3)], bool)
            kids_lo.append(np.where(bits, mid, lo))
            kids_hi.append(np.where(bits, hi, mid))
        nb = np.tile(nb, 8)
        lo, hi = np.concatenate(kids_lo), np.concatenate(kids_hi)
    return blocked
