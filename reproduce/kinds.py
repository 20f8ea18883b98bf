"""The table kinds on one set of axes: measured e_max against flash bytes (``fpsom reproduce``, ``optimize --plot``)."""
from __future__ import annotations

import io

from fixedpoint_som.fileio import atomic_write

MARKERS = "os^vDP*X"


def _style() -> dict:
    """Colour, marker and legend label of each registered kind, in registration order."""
    from fixedpoint_som.kinds import KINDS
    return {k.name: (f"C{i}", MARKERS[i % len(MARKERS)], k.label) for i, k in enumerate(KINDS.values())}


def pareto_figure(rows, target_mm=None, budget_bytes=None):
    """A matplotlib figure: every measured (bytes, e_max) per kind, its Pareto front as a line."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5.2), layout="constrained")
    style = _style()
    for kind in dict.fromkeys(r["kind"] for r in rows):
        col, mk, label = style.get(kind, ("k", "x", kind))
        mine = sorted((r for r in rows if r["kind"] == kind), key=lambda r: (r["image_bytes"], r["e_max_mm"]))
        ax.scatter([r["image_bytes"] for r in mine], [r["e_max_mm"] for r in mine], s=10, color=col, alpha=0.3,
                   marker=mk)
        front, best = [], float("inf")
        for r in mine:
            if r["e_max_mm"] < best:
                front.append(r)
                best = r["e_max_mm"]
        ax.step([r["image_bytes"] for r in front], [r["e_max_mm"] for r in front], where="post", color=col,
                marker=mk, ms=4, label=label)
    if target_mm:
        ax.axhline(target_mm, color="grey", ls="--", lw=0.8)
    if budget_bytes:
        ax.axvline(budget_bytes, color="grey", ls="--", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("flash image bytes (bitpacked, 32-bit words)")
    ax.set_ylabel("measured e_max (mm)")
    ax.set_title("table kinds: maximum error against flash bytes (Pareto fronts)")
    ax.grid(True, which="both", alpha=0.3)
    ax.scatter([], [], s=10, color="grey", alpha=0.3, label="faded: measured, off the front")
    fig.legend(loc="outside lower center", ncol=3, fontsize=8)   # below the axes: the fronts fill the corners
    return fig


def plot_pareto(rows, path, target_mm=None, budget_bytes=None) -> str:
    """Write :func:`pareto_figure` of ``rows`` to ``path`` (PNG, atomic, no timestamp)."""
    import matplotlib.pyplot as plt
    fig = pareto_figure(rows, target_mm, budget_bytes)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    atomic_write(path, buf.getvalue())
    return path
