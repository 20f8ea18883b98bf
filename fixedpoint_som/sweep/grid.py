"""A grid of configurations (n, r_w, r_theta, r_A) -> one measured row each.

For each n the float table, the protocol's test points with their exact joint
angles, and e^LA are computed once; each resolution triple then costs one
quantisation and one fused lookup + forward-kinematics pass.
"""
from __future__ import annotations

import itertools
import re

from fixedpoint_som.formats import check_bits
from fixedpoint_som.measure import DEFAULT_RANDOM, DEFAULT_SEED, errors_float, evaluate, summarise, test_points
from fixedpoint_som.table import build_converged, parse_shape, quantise_table
from fixedpoint_som.robot import Workspace

ROW_FIELDS = ("n", "N", "r_w", "r_theta", "r_A", "bits_per_neuron", "storage_bits", "storage_bytes",
              "e_la_max_mm", "e_max_mm", "e_mean_mm", "e_rms_mm", "e_p99_mm", "e_joint_max_deg")


MAX_RANGE_VALUES = 100_000   # a sweep or a table of more rows is not a range anyone means


def parse_range(text, what: str, check=None, max_values: int = MAX_RANGE_VALUES) -> list[int]:
    """Integers from ``start:stop[:step]`` (stop included), ``a,b,c`` or a single integer.

    Checked from the endpoints before anything is expanded: ``check(value)`` (e.g.
    :func:`range_of_bits` or :func:`range_of_n`; it raises ValueError) on each start
    and stop, and at most ``max_values`` values in all.
    """
    s = str(text).strip()
    parts = []
    count = 0
    for part in s.split(","):
        part = part.strip()
        m = re.fullmatch(r"(-?\d{1,30})(?::(-?\d{1,30})(?::(-?\d{1,30}))?)?", part)
        if not m:
            raise ValueError(f"{what}: malformed range {_short(text)} (use start:stop:step, a,b,c or a number)")
        a = int(m.group(1))
        b = a if m.group(2) is None else int(m.group(2))
        step = int(m.group(3)) if m.group(3) else 1
        if step <= 0 or b < a:
            raise ValueError(f"{what}: malformed range {_short(text)} (needs start <= stop and step > 0)")
        if check is not None:
            for v in (a, b):
                try:
                    check(v)
                except ValueError as exc:
                    raise ValueError(f"{what}: {exc}") from None
        count += (b - a) // step + 1
        if count > max_values:
            raise ValueError(f"{what}: the range {_short(text)} has more than {max_values} values")
        parts.append((a, b, step))
    out = sorted({v for a, b, step in parts for v in range(a, b + 1, step)})
    if not out:
        raise ValueError(f"{what}: empty range {_short(text)}")
    return out


def range_of_bits(v) -> None:
    """A range check for :func:`parse_range`: a bit width 2..32 (:func:`fixedpoint_som.formats.check_bits`)."""
    check_bits(v, "bit width")


def range_of_n(v) -> None:
    """A range check for :func:`parse_range`: neurons per axis, n >= 2 and n^3 <= 2^31 (``parse_shape``)."""
    parse_shape(int(v))


def _short(text) -> str:
    r = repr(str(text))
    return r if len(r) <= 60 else r[:57] + "..."


def configurations(ns, rws, rths, ras) -> list[tuple[int, int, int, int]]:
    """Validated configurations in sweep order (n outermost); refused if they cannot fit.

    The memory of the largest n is checked before anything is built
    (:func:`fixedpoint_som.resources.require_lattice`), and so is the number of rows.
    """
    from fixedpoint_som.resources import BYTES_PER_OUTPUT_ROW, require_lattice, require_memory
    for n in ns:
        parse_shape(n)
    for name, vals in (("r_w", rws), ("r_theta", rths), ("r_A", ras)):
        for v in vals:
            check_bits(v, name)
    total = len(ns) * len(rws) * len(rths) * len(ras)
    if total > MAX_RANGE_VALUES:
        raise ValueError(f"the sweep has {total} configurations, more than {MAX_RANGE_VALUES}")
    require_memory(total * BYTES_PER_OUTPUT_ROW, f"the {total} rows of the sweep")
    n_max = max(ns)
    require_lattice(n_max ** 3, f"the sweep at n={n_max}", points=2 * n_max ** 3)
    return list(itertools.product(ns, rws, rths, ras))


def _row(n, tb, la, st) -> dict:
    bits = tb.storage_bits
    return {"n": n, "N": tb.N, "r_w": tb.fmt.r_w, "r_theta": tb.fmt.r_theta, "r_A": tb.fmt.r_A,
            "bits_per_neuron": tb.fmt.bits_per_neuron, "storage_bits": bits,
            "storage_bytes": (bits + 7) // 8, "e_la_max_mm": la["e_la_max_mm"],
            "e_max_mm": st["e_max_mm"], "e_mean_mm": st["e_mean_mm"], "e_rms_mm": st["e_rms_mm"],
            "e_p99_mm": st["e_p99_mm"], "e_joint_max_deg": st["e_joint_max_deg"]}


def iter_group(ws: Workspace, n: int, triples, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED):
    """Yield the row of each resolution triple (r_w, r_theta, r_A) of one n, in the given order.

    The float table, the test set and e^LA of ``n`` are computed once for the
    whole group (the unit of work a sweep worker receives).  A row depends
    only on (ws, n, r_w, r_theta, r_A, n_random, seed), never on which other
    triples share the group, so any split of a sweep into groups gives the
    same rows.
    """
    triples = list(triples)
    if not triples:
        return
    ft = build_converged(ws, n)
    ts = test_points(ws, ft.shape, n_random, seed)
    la = summarise(*errors_float(ft, ts), prefix="e_la")
    for rw, rth, ra in triples:
        tb = quantise_table(ft, rw, rth, ra)
        yield _row(n, tb, la, evaluate(tb, ts))   # protocol 2: with the ascent from the worst samples


def group_by_n(configs) -> list[tuple[int, list[tuple[int, int, int]]]]:
    """Consecutive configurations with the same n, as (n, [(r_w, r_theta, r_A), ...])."""
    groups: list = []
    for n, rw, rth, ra in configs:
        if not groups or groups[-1][0] != n:
            groups.append((n, []))
        groups[-1][1].append((rw, rth, ra))
    return groups


def run_sweep(ws: Workspace, configs, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED,
              progress=None):
    """Yield one row dict (fields ``ROW_FIELDS``) per configuration, in order."""
    for n, triples in group_by_n(configs):
        for row in iter_group(ws, n, triples, n_random, seed):
            if progress:
                progress(1)
            yield row


def with_bounds(ws: Workspace, rows, kind, progress=None) -> list[dict]:
    """``rows`` of table kind ``kind`` (a :class:`fixedpoint_som.kinds.TableKind`) with the certified
    bound e_bound_mm of each configuration (docs/certify.md), in process.

    Deterministic from the configuration alone (no random points), so it is not stored: a
    row's e_bound_mm is the same whichever store or executor produced the row.
    """
    out = []
    for row in rows:
        tb = kind.build(ws, row["n"], row["r_w"], row["r_theta"], row["r_A"])
        out.append({**row, "e_bound_mm": kind.certify(tb).bound * 1000.0})
        if progress:
            progress(1)
    return out
