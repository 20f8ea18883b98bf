"""Measurements of an exported table on a target of :mod:`firmware_model.targets` (``target=``, default
``targets.DEFAULT``): sizes and instructions per lookup (qemu, deterministic).

Shared by ``benchmarks/firmware_lookup.py``, ``fpsom chip``, ``fpsom optimize --kinds`` and ``fpsom reproduce``.  qemu runs one
instruction per translation block and logs every block executed; the count between
the entries of two marker functions, less the count of an empty marker pair, is the
cost of one call (argument set-up, call, body, return).  Same ELF, same counts.
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from . import targets
from .codegen import Export
from .vectors import in_range_inputs

LAYOUTS = (("native", 32), ("words", 32), ("bitpacked", 32), ("bitpacked", 8))


def lookup_counts(tb, name: str, directory: str, x_raw, layout: str = "native", word_bits: int = 32,
                  search: str = "auto", index_shift=None, target: str = targets.DEFAULT) -> dict:
    """Export ``tb`` and count the instructions of ``NAME_lookup`` on ``target`` on each of ``x_raw`` (qemu).

    Returns median/mean/min/max instructions, calls, .text and .rodata of NAME.o (without the
    float entry: the integer lookup and conversions), image and index bytes and the search the
    plan chose.
    """
    t = targets.get(target)
    ex = Export(tb, name, layout=layout, word_bits=word_bits, search=search, golden=8, index_shift=index_shift)
    d = os.path.join(directory, name)
    ex.write(d)
    rep = t.object(d, name, (f"-D{name.upper()}_NO_FLOAT",))
    bench = os.path.join(d, f"bench-{t.name}")
    elf = t.bench_lookup_elf(d, name, x_raw, bench)
    c = t.count_instructions(elf, os.path.join(bench, "trace.log"))
    os.unlink(os.path.join(bench, "trace.log"))
    return {"median": int(np.median(c)), "mean": float(c.mean()), "min": int(c.min()), "max": int(c.max()),
            "calls": len(c), "text": rep.text, "rodata": rep.rodata, "image_bytes": ex.image_bytes,
            "index_bytes": ex.index_bytes, "search": ex.plan.search, "target": t.name,
            "mean_candidates": ex.index.mean_candidates if ex.index is not None else None}


def measurements(tb, ws, count: int = 200, exact_count: int = 10, layouts=LAYOUTS,
                 searches=("grid", "exact"), float_points: int = 50,
                 target: str = targets.DEFAULT) -> tuple[list[dict], dict]:
    """Per layout and search: instructions per lookup on ``target`` (median/min/max), .text, .rodata,
    image bytes; and the closed-form IK in double and float (the target's libm) on the same workspace.

    Raises :class:`firmware_model.toolchain.ToolMissing` when the target's toolchain or qemu is absent.
    """
    t = targets.get(target)
    rw, rth, ra = tb.fmt.r_w, tb.fmt.r_theta, tb.fmt.r_A
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        x = in_range_inputs(tb, count, seed=0)
        for layout, W in layouts:
            for search in searches:
                if layout == "words" and max(rw, rth, ra) > W:
                    continue
                if search == "brute" and layout not in ("native", "bitpacked"):
                    continue
                name = f"t_{layout}{W}_{search}"
                xx = x if search == "grid" else x[:exact_count]
                r = lookup_counts(tb, name, tmp, xx, layout, W, search, target=t)
                rows.append({"layout": f"{layout}/{W}" if layout != "native" else "native", **r})
        pts = ws.origin + ws.edge * np.random.default_rng(0).random((min(count, float_points), 3))
        flt = {}
        # the comparison with a closed-form inverse in C exists for the PUMA 560 only (any other arm: none)
        for single in ((False, True) if getattr(ws, "fast", True) else ()):
            real = "float" if single else "double"
            d = os.path.join(tmp, f"ik_{real}")
            elf = t.bench_float_elf(ws.arm, ws.config, pts, d, single)
            c = t.count_instructions(elf, os.path.join(d, "trace.log"))
            out = np.array(t.run(elf).split(), dtype=np.int64).reshape(-1, 3) * 1e-6
            err = float(np.abs(out - ws.ik(pts)).max())
            flt[real] = {"median": int(np.median(c)), "min": int(c.min()), "max": int(c.max()),
                         "calls": len(c), "max_err_rad": err}
    for r in rows:
        r["fewer_than_double_ik"] = flt["double"]["median"] / r["median"] if flt else None
    return rows, flt
