"""The error protocol of a vertex table (trilinear, blend, curvature): the llm protocol's points and statistics."""
from __future__ import annotations

import math

from fixedpoint_som.lookup import vertex_errors
from fixedpoint_som.table.kinds import VertexFloat

from .protocol import ASCENT_CELLS, ASCENT_STARTS, ASCENT_STEPS, DEFAULT_RANDOM, DEFAULT_SEED, summarise, test_points


def evaluate_vertex(table, ts=None, n_random: int | None = None, seed: int | None = None,
                    bound: bool = False) -> dict:
    """Error statistics of a vertex table under the protocol of :mod:`fixedpoint_som.measure` (same points).

    The test set of a grid of n cells is the llm protocol's for lattice n: its corners are the vertices.
    As for an llm table (protocol version 2), an integer table's e_max also takes the exact code
    errors of the worst samples' codes, their cells' corner codes and a local ascent from them
    (:func:`fixedpoint_som.certify.vertex_worst_case`).  ``bound``: also the certified bounds
    e_bound_mm and e_joint_bound_deg (:func:`fixedpoint_som.certify.certify_vertex`, docs/certify.md section 9).
    """
    ts = ts or test_points(table.workspace, table.shape, DEFAULT_RANDOM if n_random is None else n_random,
                           DEFAULT_SEED if seed is None else seed)
    cart, joint = vertex_errors(table, ts.points, ts.theta)
    unquantised = isinstance(table, VertexFloat)
    st = summarise(cart, joint, prefix="e_la" if unquantised else "e")
    if not unquantised:
        from fixedpoint_som.certify import certify_vertex, vertex_worst_case
        worst = vertex_worst_case(table, ts.points, cart, ASCENT_STARTS, ASCENT_STEPS, ASCENT_CELLS)
        st["e_max_mm"] = max(st["e_max_mm"], worst * 1000.0)
        if bound:
            cert = certify_vertex(table)
            st["e_bound_mm"] = cert.bound * 1000.0
            st["e_joint_bound_deg"] = math.degrees(cert.joint_bound)
    return st
