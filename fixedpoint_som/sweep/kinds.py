"""Sweep rows of the vertex table kinds (``fpsom sweep --kind``): the same fields as the llm rows.

Per n the unquantised kind (its e^LA counterpart) and the protocol's test set are computed once;
each resolution triple is one quantisation and one fused lookup + FK pass, the protocol's e_max
(samples and the worst codes' ascent, :func:`fixedpoint_som.measure.evaluate_vertex`).  The
rows carry a ``kind`` field; ``N`` counts vertices and ``bits_per_neuron`` is bits per vertex.

They are committed to the same results store as the llm rows (:mod:`fixedpoint_som.sweep.store`),
one row per finished configuration, under a context of their own: the llm context plus
``kind`` (and the kind rows' field list), so rows of different kinds never mix and an
interrupted vertex sweep resumes where it stopped.  They are computed in this process (a
vertex-kind sweep is small: no executor).
"""
from __future__ import annotations

from fixedpoint_som.measure import summarise, test_points

from .grid import ROW_FIELDS, group_by_n
from .store import sweep_context

KIND_ROW_FIELDS = ("kind",) + ROW_FIELDS


def kind_rows(ws, kind, configs, n_random: int, seed: int, progress=None):
    """Yield one row per configuration (n, r_w, r_theta, r_A) of table kind ``kind`` (a
    :class:`fixedpoint_som.kinds.TableKind`), in order (grouped by n): its float table and test set
    once per n, then per resolution triple one quantisation and the kind's protocol."""
    for n, triples in group_by_n(configs):
        vf = kind.build_float(ws, n)
        ts = test_points(ws, vf.shape, n_random, seed)
        la = summarise(*kind.errors(vf, ts.points, ts.theta), prefix="e_la")
        for rw, rth, ra in triples:
            tb = kind.quantise(vf, rw, rth, ra)
            st = kind.evaluate(tb, ts)
            bits = tb.storage_bits
            if progress:
                progress(1)
            yield {"kind": kind.name, "n": n, "N": tb.N, "r_w": rw, "r_theta": rth, "r_A": ra,
                   "bits_per_neuron": tb.fmt.bits_per_neuron, "storage_bits": bits, "storage_bytes": (bits + 7) // 8,
                   "e_la_max_mm": la["e_la_max_mm"], "e_max_mm": st["e_max_mm"], "e_mean_mm": st["e_mean_mm"],
                   "e_rms_mm": st["e_rms_mm"], "e_p99_mm": st["e_p99_mm"],
                   "e_joint_max_deg": st["e_joint_max_deg"]}


def kind_context(ws, kind, n_random: int, seed: int) -> dict:
    """The store context of ``kind``'s rows: the llm sweep's context plus the kind's name and its row fields."""
    return {**sweep_context(ws, n_random, seed), "kind": kind.name, **kind.store_context(),
            "row_fields": list(KIND_ROW_FIELDS)}


def kind_into_store(store, ws, kind, configs, n_random: int, seed: int, progress=None) -> dict:
    """Compute every configuration of ``kind`` not yet in ``store`` and commit each row as it is finished.

    Returns {"ctx_key", "total", "skipped", "computed"} as :func:`fixedpoint_som.sweep.run_into_store`.
    """
    configs = [tuple(int(v) for v in c) for c in configs]
    key = store.register(kind_context(ws, kind, n_random, seed))
    done = store.finished(key)
    pending = [c for c in configs if c not in done]
    info = {"ctx_key": key, "total": len(configs), "skipped": len(configs) - len(pending), "computed": 0}
    if progress and info["skipped"]:
        progress(info["skipped"])
    for row in kind_rows(ws, kind, pending, n_random, seed):
        store.put(key, row)
        info["computed"] += 1
        if progress:
            progress(1)
    return info
