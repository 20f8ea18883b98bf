"""A grid of configurations (n, r_w, r_theta, r_A) -> one measured row each.

For each n the float table, the protocol's test points with their exact joint
angles, and e^LA are computed once; each resolution triple then costs one
quantisation and one fused lookup + forward-kinematics pass.
"""
from __future__ import annotations

import itertools
import re

from .fixedpoint import check_bits
from .measure import DEFAULT_RANDOM, DEFAULT_SEED, errors_float, errors_fixed, summarise, test_points
from .table import build_converged, parse_shape, quantise_table
from .workspace import Workspace

ROW_FIELDS = ("n", "N", "r_w", "r_theta", "r_A", "bits_per_neuron", "storage_bits", "storage_bytes",
              "e_la_max_mm", "e_max_mm", "e_mean_mm", "e_rms_mm", "e_p99_mm", "joint_err_max_deg")


def parse_range(text, what: str) -> list[int]:
    """Integers from ``start:stop[:step]`` (stop included), ``a,b,c`` or a single integer."""
    s = str(text).strip()
    out: list[int] = []
    for part in s.split(","):
        part = part.strip()
        m = re.fullmatch(r"(-?\d+)(?::(-?\d+)(?::(-?\d+))?)?", part)
        if not m:
            raise ValueError(f"{what}: malformed range {text!r} (use start:stop:step, a,b,c or a number)")
        a = int(m.group(1))
        if m.group(2) is None:
            out.append(a)
            continue
        b = int(m.group(2))
        step = int(m.group(3)) if m.group(3) else 1
        if step <= 0 or b < a:
            raise ValueError(f"{what}: malformed range {text!r} (needs start <= stop and step > 0)")
        out.extend(range(a, b + 1, step))
    if not out:
        raise ValueError(f"{what}: empty range {text!r}")
    return sorted(set(out))


def configurations(ns, rws, rths, ras) -> list[tuple[int, int, int, int]]:
    """Validated configurations in sweep order (n outermost)."""
    for n in ns:
        parse_shape(n)
    for name, vals in (("r_w", rws), ("r_theta", rths), ("r_A", ras)):
        for v in vals:
            check_bits(v, name)
    return list(itertools.product(ns, rws, rths, ras))


def run_sweep(ws: Workspace, configs, n_random: int = DEFAULT_RANDOM, seed: int = DEFAULT_SEED,
              progress=None):
    """Yield one row dict (fields ``ROW_FIELDS``) per configuration, in order."""
    cache_n = None
    for n, rw, rth, ra in configs:
        if n != cache_n:
            ft = build_converged(ws, n)
            ts = test_points(ws, ft.shape, n_random, seed)
            la = summarise(*errors_float(ft, ts), prefix="e_la")
            cache_n = n
        tb = quantise_table(ft, rw, rth, ra)
        st = summarise(*errors_fixed(tb, ts))
        bits = tb.storage_bits
        row = {"n": n, "N": tb.N, "r_w": rw, "r_theta": rth, "r_A": ra,
               "bits_per_neuron": tb.fmt.bits_per_neuron, "storage_bits": bits,
               "storage_bytes": (bits + 7) // 8, "e_la_max_mm": la["e_la_max_mm"],
               "e_max_mm": st["e_max_mm"], "e_mean_mm": st["e_mean_mm"], "e_rms_mm": st["e_rms_mm"],
               "e_p99_mm": st["e_p99_mm"], "joint_err_max_deg": st["e_joint_max_deg"]}
        if progress:
            progress(1)
        yield row
