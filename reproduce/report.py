"""``fpsom reproduce``: regenerate the paper's tables and figures beside the paper's numbers.

Each section is a function ``section_*(ctx) -> str`` that writes its PNG/CSV files into
``ctx.out`` and returns its part of REPORT.md; every number stands next to the paper's
value or "not in the paper".  ``quick`` shrinks the measurement sets (documented in the
report's header): 2 min 32 s against 12 min 22 s for the full run on a shared 2-core host at
load 12-13, with the numba kernels compiled (README, "Quick start").  Every figure is checked when it is saved (:func:`figure_problems`):
no text outside the canvas, no legend covering plotted data.

The paper's definitions, as this report applies them
----------------------------------------------------
* Fig. 4b: "the maximal positioning error ... for each neuron y_c in the linear path" --
  the maximum over the neuron's whole cell (``path_errors(over="cell")``).
* Fig. 5b: the optimal parameters for the maximal *joint* error (a joint-space error
  model, fitted here like the Cartesian one); Fig. 5c: the Cartesian error "for the
  point P in the linear path" (a model fitted on P's cell), against "optimized n, but an
  optimal equal resolution".
* Section 5's comparison: the equal-resolution table "for the same number of neurons"
  (both of the paper's 1.9 MB configurations hold 39.6^3 neurons); re-optimising n for
  the equal-resolution table is shown as an extra, labelled as ours.
"""
from __future__ import annotations

import io
import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from types import SimpleNamespace

import numpy as np

from fixedpoint_som.fileio import atomic_write

NOT_IN_PAPER = "not in the paper"
PATH_P = 0.5
"""Where the point P lies on the linear path (fraction from its start; the paper marks P in a figure only)."""


@dataclass
class Context:
    out: str
    ws: object
    quick: bool
    seed: int = 0
    files: list = field(default_factory=list)
    data: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)
    progress: object = None

    @property
    def n_random(self) -> int:
        return 5_000 if self.quick else 100_000

    def save_png(self, fig, name: str) -> str:
        """Write the figure at :data:`DPI`; what :func:`figure_problems` finds goes into the report's header."""
        self.problems += [f"{name}: {p}" for p in figure_problems(fig)]
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
        atomic_write(os.path.join(self.out, name), buf.getvalue())
        self.files.append(name)
        import matplotlib.pyplot as plt
        plt.close(fig)
        return name

    def save_text(self, name: str, text: str) -> str:
        atomic_write(os.path.join(self.out, name), text)
        self.files.append(name)
        return name

    def tick(self):
        if self.progress:
            self.progress(1)


DPI = 110


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def figure(plt, *args, **kw):
    """``plt.subplots`` with constrained layout (labels kept inside the canvas)."""
    return plt.subplots(*args, layout="constrained", **kw)


def figure_problems(fig) -> list[str]:
    """What a reader would see wrong in ``fig``: text outside the canvas, a legend over data, no title.

    Checks every visible text artist's extent against the canvas, and for each 2-D axes
    with a legend, that no plotted point (lines, markers) lies under the legend box.
    """
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    out = []
    def off_canvas(bb):
        return bb is not None and (bb.x0 < -1 or bb.y0 < -1 or bb.x1 > W + 1 or bb.y1 > H + 1)
    for ax in fig.axes:
        if off_canvas(ax.get_tightbbox(r)):
            out.append(f"the labels of the axes {ax.get_title() or ax.get_ylabel()!r} reach outside the canvas")
    for t in list(fig.texts) + list(fig.legends) + ([fig._suptitle] if fig._suptitle else []):
        if t.get_visible() and off_canvas(t.get_window_extent(r)):
            out.append(f"{type(t).__name__} {getattr(t, 'get_text', lambda: '')()!r} outside the canvas")
    for leg in fig.legends:
        lb = leg.get_window_extent(r)
        for ax in fig.axes:
            if lb.overlaps(ax.get_tightbbox(r)):
                out.append(f"a figure legend overlaps the axes {ax.get_title()!r}")
    has_title = bool(fig._suptitle and fig._suptitle.get_text()) or any(
        ax.get_title() for ax in fig.axes)
    if not has_title:
        out.append("no title")
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None or ax.name == "3d":
            continue
        lb = leg.get_window_extent(r)
        for line in ax.get_lines():
            xy = line.get_xydata()
            if len(xy) == 0:
                continue
            d = ax.transData.transform(np.asarray(xy, float))
            inside = (d[:, 0] > lb.x0) & (d[:, 0] < lb.x1) & (d[:, 1] > lb.y0) & (d[:, 1] < lb.y1)
            if inside.any():
                out.append(f"the legend covers data of {line.get_label()!r}")
        for coll in ax.collections:
            off = coll.get_offsets()
            if len(off) == 0:
                continue
            d = ax.transData.transform(np.asarray(off, float))
            inside = (d[:, 0] > lb.x0) & (d[:, 0] < lb.x1) & (d[:, 1] > lb.y0) & (d[:, 1] < lb.y1)
            if inside.any():
                out.append(f"the legend covers markers of {coll.get_label()!r}")
    return out


def outside_legend(ax, **kw):
    """A legend below the axes (never over the data)."""
    kw.setdefault("fontsize", 8)
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=kw.pop("ncol", 2), frameon=False, **kw)


def md_table(rows: list[dict], cols=None) -> str:
    cols = cols or list(rows[0].keys())

    def cell(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(cell(r.get(c, "")) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def path_point_p(ws) -> np.ndarray:
    """The point P of Fig. 5c: fraction :data:`PATH_P` along the default linear path (m)."""
    from fixedpoint_som.measure import default_path
    p0, p1 = default_path(ws)
    return p0 + PATH_P * (p1 - p0)


def cell_grid(ws, n: int, p, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The cell of the n^3 lattice holding point ``p``: its centre and a samples^3 grid, corners included."""
    h = ws.edge / n
    idx = np.clip(np.floor((np.asarray(p) - ws.origin) / h).astype(int), 0, n - 1)
    c = ws.origin + (idx + 0.5) * h
    u = np.linspace(-0.5, 0.5, samples)
    g = np.stack(np.meshgrid(u, u, u, indexing="ij"), -1).reshape(-1, 3)
    return c, c + g * h


def cell_la_error(ws, n: int, p, samples: int = 9) -> float:
    """e^LA of the converged neuron whose cell holds ``p``: max over its cell, mm."""
    from fixedpoint_som.table import converged_entries
    c, pts = cell_grid(ws, n, p, samples)
    th, A = converged_entries(ws, c[None, :])
    est = th[0] + (pts - c) @ A[0].T
    return float(np.linalg.norm(ws.arm.fk(est) - pts, axis=1).max() * 1000.0)


def joint_resolution_error(ft, r_w: int, r_theta: int, r_A: int, points) -> float:
    """e^RES in joint space: max_i |Theta_fixed,i(x) - Theta_float,c,i(x)| over ``points``, degrees.

    As :func:`fixedpoint_som.optimum.resolution_error`, with the same winner for both.
    """
    from fixedpoint_som.lookup import linear_float_batch, lookup, winners
    from fixedpoint_som.table import quantise_table
    tb = quantise_table(ft, r_w, r_theta, r_A)
    th_q, _ = lookup(tb, points)
    th_f = linear_float_batch(ft, winners(tb, points), points)
    return float(np.degrees(np.abs(th_q - th_f).max()))


def fit_resolution_terms(measure, ns, bits) -> tuple[dict, dict, list]:
    """k_w, k_theta, k_A of e^RES = k_w 2^-r_w + k_theta 2^-r_theta + k_A 2^-r_A / n.

    ``measure(n, r_w, r_theta, r_A)`` gives the measured e^RES; each source is varied with
    the other two at 30 bits; the constant is the geometric mean of e 2^r (times n for A),
    as :func:`fixedpoint_som.optimum.fit_error_model` does for the Cartesian cube maximum.
    """
    from fixedpoint_som.optimum import EXACT_BITS
    logs = {"w": [], "theta": [], "A": []}
    rows = []
    for n in ns:
        for src in logs:
            for r in bits:
                res = {"w": EXACT_BITS, "theta": EXACT_BITS, "A": EXACT_BITS}
                res[src] = r
                e = measure(n, res["w"], res["theta"], res["A"])
                rows.append({"source": src, "n": n, "r": r, "e_res": e})
                logs[src].append(math.log(e) + r * math.log(2) + (math.log(n) if src == "A" else 0.0))
    k = {s: math.exp(float(np.mean(v))) for s, v in logs.items()}
    spread = {s: math.exp(float(np.max(v) - np.min(v))) for s, v in logs.items()}
    return k, spread, rows


# -- sections ------------------------------------------------------------------------------

def arm_points(robot, theta) -> np.ndarray:
    """Base, shoulder, elbow, forearm offset and wrist centre of the arm at ``theta`` (standard DH), m."""
    def dh(t, d, a, al):
        ct, st, ca, sa = math.cos(t), math.sin(t), math.cos(al), math.sin(al)
        return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                         [0, sa, ca, d], [0, 0, 0, 1.0]])
    T1 = dh(theta[0], robot.d1, 0.0, math.pi / 2)
    T2 = T1 @ dh(theta[1], 0.0, robot.a2, 0.0)
    T2d = T2 @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, robot.d3], [0, 0, 0, 1.0]])
    T3 = T2 @ dh(theta[2], robot.d3, robot.a3, -math.pi / 2)
    wrist = T3[:3, 3] + robot.d4 * T3[:3, 2]
    return np.array([[0, 0, 0], T1[:3, 3], T2[:3, 3], T2d[:3, 3], T3[:3, 3], wrist])


def _sparse_ticks(ax):
    """At most four ticks per axis of a 3-D plot (their labels do not collide at the corners)."""
    from matplotlib.ticker import MaxNLocator
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))


def _cube_edges(ax, origin, edge, **kw):
    o = np.asarray(origin, float)
    for a in range(3):
        for u in (0, 1):
            for v in (0, 1):
                p = o.copy()
                b, c = [k for k in range(3) if k != a]
                p[b] += u * edge
                p[c] += v * edge
                q = p.copy()
                q[a] += edge
                ax.plot(*zip(p, q), **kw)
                kw.pop("label", None)


def section_arithmetic(ctx: Context) -> str:
    """The paper's small arithmetic claims, recomputed; and Fig. 1 (the robot and its cubic workspace)."""
    from fixedpoint_som.table import storage_bits
    E = 0.717
    rows = []

    def claim(what, paper, ours, holds):
        rows.append({"claim (section)": what, "paper": paper, "recomputed": ours, "holds": holds})
    q12, q10 = E / 2 ** 12 * 1000, E / 2 ** 10 * 1000
    claim("12-bit increment over 71.7 cm (5)", "0.175 mm", f"{q12:.4f} mm (E/2^12; our format E/(2^12−1): "
          f"{E / 4095 * 1000:.4f} mm; worst rounding half of it)", "yes" if abs(q12 - 0.175) < 5e-4 else "no")
    claim("10-bit increment over 71.7 cm (5)", "0.7 mm", f"{q10:.4f} mm", "yes" if abs(q10 - 0.7) < 5e-3 else "no")
    diag = 0.70 / 10 * math.sqrt(3) * 100
    claim("cell diagonal, 70 cm cube, N = 1000 (4)", "7·3^½ = 12.12 cm",
          f"{diag:.2f} cm (the largest distance to the nearest prototype is half of it, {diag / 2:.2f} cm)",
          "yes" if abs(diag - 12.12) < 0.01 else "no")
    s_eq = 39.6 ** 3 * 15 * 16.4 / 8
    claim("1.9 MB = 39.6³ neurons × 15 values × 16.4 bits (5)", "1.9 MB", f"{s_eq / 1e6:.3f} MB",
          "yes" if abs(s_eq / 1e6 - 1.9) < 0.05 else "no")
    s_opt = storage_bits(39.6, 17, 20.1, 15) / 8
    claim("the optimal 17 / 20.1 / 15 bits in the same 1.9 MB at the same n (5)", "1.9 MB",
          f"{s_opt / 1e6:.3f} MB at n = 39.6 ({3 * 17 + 3 * 20.1 + 9 * 15:.1f} bits per neuron against "
          f"15 × 16.4 = {15 * 16.4:.1f}): the paper compares the two at the same number of neurons",
          "yes" if abs(s_opt / 1e6 - 1.9) < 0.05 else "no")
    claim("0.201 → 0.164 mm is 18 % less (5)", "18 %", f"{100 * (1 - 0.164 / 0.201):.1f} %", "yes")
    claim("40³ neurons (6)", "64000", f"{40 ** 3}", "yes")
    ctx.data["arithmetic"] = rows
    # Fig. 1: the robot reaching the cube's centre, the cube, and the paper's 71.7 cm cube for scale
    ws = ctx.ws
    plt = pyplot()
    fig = plt.figure(figsize=(7.5, 6.2), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    th = ws.ik(ws.centre)
    pts = arm_points(ws.arm, th)
    assert np.allclose(pts[-1], ws.arm.fk(th), atol=1e-9), "Fig. 1 arm drawing disagrees with fk"
    ax.plot(*pts.T, "-o", color="tab:blue", lw=4, ms=5, label="PUMA 560 (joints 1–3, wrist centre at the cube centre)")
    n = 4
    grid = [ws.origin[a] + np.arange(n + 1) * ws.edge / n for a in range(3)]
    for a in range(3):
        b, c = [k for k in range(3) if k != a]
        for u in grid[b]:
            for v in grid[c]:
                p, q = np.zeros(3), np.zeros(3)
                p[b] = q[b] = u
                p[c] = q[c] = v
                p[a], q[a] = ws.origin[a], ws.origin[a] + ws.edge
                ax.plot(*zip(p, q), color="0.75", lw=0.5)
    _cube_edges(ax, ws.origin, ws.edge, color="k", lw=1.5, label=f"workspace cube, edge {ws.edge:g} m (cells: n = {n})")
    big_origin = np.asarray(ws.centre, float) - E / 2
    _cube_edges(ax, big_origin, E, color="tab:red", lw=1, ls="--", label="the paper's 71.7 cm cube, same centre (out of reach)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_box_aspect((1, 1, 1))
    lo = np.minimum(big_origin, pts.min(0)) - 0.05
    hi = np.maximum(big_origin + E, pts.max(0)) + 0.05
    span = (hi - lo).max()
    mid = (hi + lo) / 2
    ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    ax.set_zlim(max(0, mid[2] - span / 2), max(0, mid[2] - span / 2) + span)
    ax.view_init(elev=20, azim=-35)
    _sparse_ticks(ax)
    fig.legend(loc="outside lower center", fontsize=8, ncol=1, frameon=False)
    ax.set_title("Fig. 1: the PUMA 560 and a cubic workspace of its wrist centre")
    f1 = ctx.save_png(fig, "fig1_robot_workspace.png")
    ctx.tick()
    return ("## The paper's arithmetic\n\n" + md_table(rows) +
            "\n## Fig. 1 — the robot and a cubic workspace\n\n"
            f"![]({f1})\n\nThe arm drawn with the toolbox's standard DH chain at the inverse kinematics of the cube's "
            f"centre (its wrist centre checked against `fk`). The paper's 71.7 cm cube, drawn at the same centre, "
            f"is not reachable by the wrist centre (`fpsom workspace --edge 0.717` refuses it); the cube used "
            f"throughout is the one of the header.\n")


def section_storage(ctx: Context) -> str:
    from fixedpoint_som.table import table_5a
    rows = table_5a()
    ctx.save_text("table_5a.json", json.dumps(rows, indent=1))
    ctx.tick()
    t = md_table([{"n": r["n"], "N": r["N"], "SE (ours)": r["SE"], "SE (paper)": r["paper_SE"],
                   "10-bit 3SE=4B (ours)": r["ours_10bit"], "(paper)": r["paper_10bit"],
                   "12-bit 2SE=4B (ours)": r["ours_12bit"], "(paper) ": r["paper_12bit"],
                   "differences": r["disagreement"]} for r in rows])
    return ("## Table 5a — storage requirements (5.1)\n\n" + t +
            "\nFormula (5.1), s = n³(3r_w + 3r_θ + 9r_A) bits, 15 n³ storage elements. The two "
            "differences at n = 50 are printing truncations (1.875·10⁶ → 1.87·10⁶, 3.75 MB → 3.74 MB).\n")


def section_path(ctx: Context) -> str:
    """Fig. 4a (the path in the lattice) and Fig. 4b (each visited neuron's maximum over its cell)."""
    from fixedpoint_som.measure import default_path, path_errors
    plt = pyplot()
    ws = ctx.ws
    p0, p1 = default_path(ws)
    P = path_point_p(ws)
    # Fig. 4a
    n = 10
    rows10 = path_errors(ws, n, samples_per_cell=3, over="piece")
    fig = plt.figure(figsize=(6.5, 6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    _cube_edges(ax, ws.origin, ws.edge, color="k", lw=1)
    h = ws.edge / n
    cen = np.array([ws.origin + (np.array([r["i"], r["j"], r["k"]]) + 0.5) * h for r in rows10])
    ax.plot(*zip(p0, p1), color="tab:red", lw=2, label="the linear path")
    ax.scatter(*cen.T, s=14, color="tab:blue", depthshade=False,
               label=f"prototypes w_c of the {len(cen)} neurons it visits (n = {n})")
    ax.plot(cen[:, 0], cen[:, 1], cen[:, 2], color="tab:blue", lw=0.6)
    ax.scatter(*P, s=60, marker="*", color="k", depthshade=False, label="point P (Fig. 5c)")
    for a, name in enumerate("xyz"):
        getattr(ax, f"set_{name}label")(f"{name} (m)")
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-50)
    _sparse_ticks(ax)
    fig.legend(loc="outside lower center", fontsize=8, frameon=False)
    ax.set_title(f"Fig. 4a: a linear path through the {n}³ lattice")
    f4a = ctx.save_png(fig, "fig4a_path.png")
    # Fig. 4b
    fig, ax = figure(plt, figsize=(7.5, 5))
    rows_md = []
    samples = 5 if ctx.quick else 9
    for n in (10, 100, 1000):
        rows = path_errors(ws, n, samples_per_cell=samples, over="cell")
        piece = path_errors(ws, n, samples_per_cell=9, over="piece")
        e = np.array([r["e_max_mm"] for r in rows])
        x = np.linspace(0, 1, len(e))
        line, = ax.semilogy(x, e, label=f"n = {n} ({len(e)} neurons on the path)")
        kp = next(i for i, r in enumerate(rows) if r["t_from"] <= PATH_P <= r["t_to"])
        ax.semilogy([x[kp]], [e[kp]], "*", color=line.get_color(), ms=9)
        rows_md.append({"n": n, "neurons visited": len(e), "max (mm)": float(e.max()),
                        "median (mm)": float(np.median(e)), "at P (mm)": float(e[kp]),
                        "median over the path's piece only (mm)": float(np.median([r["e_max_mm"] for r in piece])),
                        "paper": NOT_IN_PAPER + " (figure only)"})
        ctx.data[f"path_{n}"] = e.tolist()
        ctx.tick()
    ax.plot([], [], "k*", ms=9, label="the neuron holding point P")
    ax.set_xlabel("neuron along the path (normalised index)")
    ax.set_ylabel("max Cartesian error over the neuron's cell (mm)")
    ax.set_title("Fig. 4b: linear-approximation error per neuron along the path")
    outside_legend(ax, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    f = ctx.save_png(fig, "fig4b_path_error.png")
    med = [r["median (mm)"] for r in rows_md]
    ratio = med[0] / med[1], med[1] / med[2]
    ctx.data["path_ratio"] = ratio
    return ("## Fig. 4a — a linear path in the workspace\n\n"
            f"![]({f4a})\n\nThe path runs from ({', '.join(f'{v:.3f}' for v in p0)}) to "
            f"({', '.join(f'{v:.3f}' for v in p1)}) m; P is its midpoint, ({', '.join(f'{v:.3f}' for v in P)}) m "
            f"(the paper shows P in a figure only).\n\n"
            "## Fig. 4b — error per neuron along a linear path\n\n"
            "Each visited neuron's maximum Cartesian error over its whole cell (a "
            f"{samples}³ grid, corners included; `fpsom path --over cell`), as the paper defines it (\"the maximal "
            "positioning error … for each neuron y_c in the linear path\"). The last column is the maximum over "
            "only the piece of the path inside the cell (`--over piece`), lower and jagged.\n\n"
            + md_table(rows_md) +
            f"\n![]({f})\n\nThe curves have the same shape, shifted by a factor {ratio[0]:.0f} and "
            f"{ratio[1]:.0f} per decade of n (the paper: \"the same … only shifted for a certain, "
            f"constant amount\"; b ≈ −2 predicts 100).\n")


def section_fit_la(ctx: Context) -> str:
    from matplotlib.ticker import NullFormatter, ScalarFormatter
    from fixedpoint_som.measure import fit_power_law, measure_la
    ns = (4, 6, 8, 11, 16, 23, 32) if ctx.quick else (4, 6, 8, 11, 16, 23, 32, 45, 64)
    rows = measure_la(ctx.ws, ns, ctx.n_random, ctx.seed)
    ctx.data["la_rows"] = rows
    ctx.tick()
    fit = fit_power_law([r["n"] for r in rows], [r["e_la_max_mm"] for r in rows])
    ctx.data["fit_la"] = fit
    plt = pyplot()
    fig, ax = figure(plt, figsize=(6.5, 4.5))
    n = np.array([r["n"] for r in rows])
    e = np.array([r["e_la_max_mm"] for r in rows])
    ax.loglog(n, e, "o", label="measured e^LA (max over the test points)")
    ax.loglog(n, fit["C"] * n ** fit["b"], "-", label=f"fit C n^b: b = {fit['b']:.3f} ± {fit['b_se']:.3f}, "
              f"C = {fit['C']:.1f} mm")
    ax.set_xticks(n)
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("n (neurons per axis)")
    ax.set_ylabel("e^LA max (mm)")
    ax.set_title("e^LA = C n^b (4.3, 4.4): converged table, no quantisation")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    f = ctx.save_png(fig, "fit_la.png")
    t = md_table([{"quantity": "b", "measured": f"{fit['b']:.3f} ± {fit['b_se']:.3f}",
                   "paper": "b < 0 (value not given)", "first-order Taylor": "−2"},
                  {"quantity": "C (mm)", "measured": f"{fit['C']:.4g} ± {fit['C_se']:.2g}", "paper": NOT_IN_PAPER,
                   "first-order Taylor": ""},
                  {"quantity": "R²", "measured": f"{fit['r2']:.5f}", "paper": "\"fits the data very well\"",
                   "first-order Taylor": ""}])
    return ("## e^LA = C n^b (4.3, 4.4)\n\n" + md_table(rows, ["n", "N", "e_la_max_mm", "e_la_mean_mm"]) + "\n" + t +
            f"\n![]({f})\n")


def section_model(ctx: Context) -> str:
    """The error models: Cartesian over the cube (the optimiser's), joint over the cube (Fig. 5b), Cartesian at P (Fig. 5c)."""
    from fixedpoint_som.measure import fit_power_law, test_points
    from fixedpoint_som.optimum import ErrorModel, fit_error_model, resolution_error, validate_model
    from fixedpoint_som.sweep import configurations, run_sweep
    from fixedpoint_som.table import build_converged
    ws = ctx.ws
    kw = dict(ns=(8, 16), bits=(8, 12, 16), la_ns=(6, 8, 11, 16, 23)) if ctx.quick else {}
    model, rows = fit_error_model(ws, n_random=min(ctx.n_random, 20_000), seed=ctx.seed, **kw)
    ctx.data["model"] = model
    ctx.tick()
    grid = configurations([10, 20] if ctx.quick else [10, 20, 30, 40], [10, 14, 18], [10, 14, 18], [10, 14, 18])
    sweep = list(run_sweep(ws, grid, n_random=min(ctx.n_random, 20_000), seed=ctx.seed))
    v = validate_model(model, sweep)
    ctx.data["validation"] = v
    ctx.save_text("model_fit_measurements.json", json.dumps(rows, indent=1))
    ctx.save_text("model_validation_sweep.json", json.dumps(sweep, indent=1))
    ctx.tick()
    res_ns, res_bits = ((8, 16), (8, 12, 16)) if ctx.quick else ((8, 16, 32), (8, 11, 14, 17))
    tables = {n: build_converged(ws, n) for n in res_ns}
    # joint space, whole cube (Fig. 5b)
    la = ctx.data.get("la_rows")
    jfit = fit_power_law([r["n"] for r in la], [r["e_la_joint_max_deg"] for r in la])
    tsets = {n: test_points(ws, tables[n].shape, min(ctx.n_random, 20_000), ctx.seed).points for n in res_ns}
    kj, sj, _ = fit_resolution_terms(lambda n, a, b, c: joint_resolution_error(tables[n], a, b, c, tsets[n]),
                                     res_ns, res_bits)
    jmodel = ErrorModel(C=jfit["C"], b=jfit["b"], k_w=kj["w"], k_theta=kj["theta"], k_A=kj["A"],
                        b_se=jfit["b_se"], spread=sj)
    ctx.data["joint_model"] = jmodel
    jv = np.array([jmodel.e_max(r["n"], r["r_w"], r["r_theta"], r["r_A"]) / r["e_joint_max_deg"] for r in sweep])
    ctx.tick()
    # Cartesian, the cell holding P (Fig. 5c)
    P = path_point_p(ws)
    pns = [4, 6, 8, 11, 16, 23, 32, 45, 64, 100, 180, 320, 560, 1000]
    pe = [cell_la_error(ws, n, P, 5 if ctx.quick else 9) for n in pns]
    pfit = fit_power_law(pns, pe)
    cells = {n: cell_grid(ws, n, P, 5 if ctx.quick else 9)[1] for n in res_ns}
    kp, sp, _ = fit_resolution_terms(
        lambda n, a, b, c: resolution_error(tables[n], a, b, c, SimpleNamespace(points=cells[n])), res_ns, res_bits)
    pmodel = ErrorModel(C=pfit["C"], b=pfit["b"], k_w=kp["w"], k_theta=kp["theta"], k_A=kp["A"],
                        b_se=pfit["b_se"], spread=sp)
    ctx.data["p_model"] = pmodel
    ctx.tick()

    def mrow(name, m, unit):
        return {"model": name, "C": m.C, "b": f"{m.b:.3f} ± {m.b_se:.3f}", "k_w": m.k_w, "k_θ": m.k_theta,
                "k_A": m.k_A, "unit": unit,
                "spread of the isolating measurements (w / θ / A)": " / ".join(f"{m.spread[k]:.2f}×" for k in ("w", "theta", "A"))}
    return ("## Error models e^MAX = e^LA + e^RES (5.2)\n\n"
            "Derived from the lookup's arithmetic (see `fixedpoint_som/optimum/model.py`): "
            "e = C n^b + k_w 2^-r_w + k_θ 2^-r_θ + k_A 2^-r_A / n. Constants fitted from measurements "
            "that isolate each source (the other resolutions at 30 bits, the same winner as the integer lookup), "
            "for three maxima: the Cartesian error over the cube (what `fpsom optimize` uses), the joint error "
            "over the cube (Fig. 5b: \"the maximal joint positioning error\"), and the Cartesian error over the "
            f"cell holding P (Fig. 5c; e^LA fitted over n = {pns[0]}…{pns[-1]}):\n\n"
            + md_table([mrow("Cartesian, cube", model, "mm"), mrow("joint, cube", jmodel, "deg"),
                        mrow("Cartesian, cell of P", pmodel, "mm")]) +
            f"\nThe paper gives none of these constants ({NOT_IN_PAPER}).\n\n"
            f"Checked against a {v['rows']}-configuration sweep: Cartesian model / measured e_max median "
            f"{v['median_ratio']:.3f}, range {v['min_ratio']:.3f} … {v['max_ratio']:.3f}; joint model / measured "
            f"e_joint_max_deg median {np.median(jv):.3f}, range {jv.min():.3f} … {jv.max():.3f}. The models add "
            f"the maxima of the sources, which occur at different points, so they overestimate — the safe side "
            f"for a tolerance.\n")


def _gain_same_n(model, bits):
    """(optimum, equal resolution at the optimum's n, equal resolution with its own best n)."""
    from fixedpoint_som.optimum import continuous_optimum, equal_resolution_optimum
    from fixedpoint_som.table import storage_bits
    o = continuous_optimum(model, bits)
    r = bits / storage_bits(o["n"], 1, 1, 1)
    same = {"n": o["n"], "r_w": r, "r_theta": r, "r_A": r, "e_max_mm": float(model.e_max(o["n"], r, r, r))}
    return o, same, equal_resolution_optimum(model, bits)


def section_optimum(ctx: Context) -> str:
    from fixedpoint_som.measure import path_errors
    from fixedpoint_som.optimum import continuous_optimum, integer_candidates, measure_configs
    from fixedpoint_som.table import storage_bits
    model, jmodel, pmodel = ctx.data["model"], ctx.data["joint_model"], ctx.data["p_model"]
    ws = ctx.ws
    plt = pyplot()
    S = np.logspace(2, 14, 61)                    # bytes
    jopt = [_gain_same_n(jmodel, s * 8) for s in S]
    budgets = [2e4, 1.9e6] if ctx.quick else [5e3, 2e4, 1e5, 5e5, 1.9e6]
    nr = min(ctx.n_random, 20_000)
    jmeas = []
    for b in budgets:
        cands = integer_candidates(jmodel, b * 8, keep=4 if ctx.quick else 8)
        m = measure_configs(ws, cands, nr, ctx.seed)
        best = min(cands, key=lambda c: m[c]["e_joint_max_deg"])
        jmeas.append((b, best, m[best]["e_joint_max_deg"]))
        ctx.tick()
    # Fig. 5b: the optimum of the joint error model
    fig, ax = figure(plt, 1, 3, figsize=(13, 4.6))
    ax[0].loglog(S, [o["n"] for o, s, e in jopt], label="n, optimal distribution")
    ax[0].loglog(S, [e["n"] for o, s, e in jopt], "--", label="n, best equal resolution (ours)")
    ax[0].scatter([b for b, c, e in jmeas], [c[0] for b, c, e in jmeas], color="k", zorder=5,
                  label="measured integer optimum")
    ax[0].set_ylabel("n (neurons per axis)")
    cols = {"r_w": "tab:blue", "r_theta": "tab:orange", "r_A": "tab:green"}
    marks = {"r_w": "o", "r_theta": "s", "r_A": "^"}
    for i, (key, lab) in enumerate((("r_w", "r_w"), ("r_theta", "r_θ"), ("r_A", "r_A"))):
        ax[1].semilogx(S, [o[key] for o, s, e in jopt], color=cols[key], label=lab + " optimal")
        ax[1].scatter([b * (0.7, 1.0, 1.4)[i] for b, c, e in jmeas], [c[1 + i] for b, c, e in jmeas], color=cols[key],
                      marker=marks[key], edgecolor="k", zorder=5,
                      label=lab + " measured integer optimum" + (" (drawn ÷1.4 / ×1.4 sideways)" if i != 1 else ""))
    ax[1].semilogx(S, [s["r_w"] for o, s, e in jopt], "k--", label="r, equal resolution, same n")
    ax[1].set_ylabel("bits")
    ax[2].loglog(S, [o["e_max_mm"] for o, s, e in jopt], label="optimal distribution")
    ax[2].loglog(S, [s["e_max_mm"] for o, s, e in jopt], "--", label="equal resolution, same n")
    ax[2].scatter([b for b, c, e in jmeas], [e for b, c, e in jmeas], color="k", zorder=5,
                  label="measured integer optimum")
    ax[2].set_ylabel("e^MAX, joint (deg)")
    for a in ax:
        a.set_xlabel("storage (bytes)")
        a.grid(True, which="both", alpha=0.3)
        outside_legend(a, ncol=1)
    ax[0].set_title("neurons")
    ax[1].set_title("resolutions")
    ax[2].set_title("maximal joint error")
    fig.suptitle("Fig. 5b: optimal information distribution for the maximal joint error (model; dots measured)")
    f5b = ctx.save_png(fig, "fig5b_optimal_parameters.png")
    ctx.tick()
    # Fig. 5c: Cartesian error at P
    popt = [_gain_same_n(pmodel, s * 8) for s in S]
    pmeas = []
    for b in budgets:
        o = continuous_optimum(pmodel, b * 8)
        best = integer_candidates(pmodel, b * 8, keep=1)[0]
        n_same = best[0]
        r = int(b * 8 // storage_bits(n_same, 1, 1, 1))
        e = {}
        for cfg in (best, (n_same, r, r, r)):
            rows = path_errors(ws, cfg[0], samples_per_cell=5 if ctx.quick else 9, quantise=cfg[1:], over="cell")
            k = next(i for i, row in enumerate(rows) if row["t_from"] <= PATH_P <= row["t_to"])
            e[cfg] = rows[k]["e_max_mm"]
        pmeas.append((b, best, (n_same, r, r, r), e[best], e[(n_same, r, r, r)], o))
    fig, ax = figure(plt, 2, 1, figsize=(7.5, 7.5), sharex=True, height_ratios=(2, 1))
    ax[0].loglog(S, [o["e_max_mm"] for o, s, e in popt], color="tab:blue", lw=2, label="optimal distribution")
    ax[0].loglog(S, [s["e_max_mm"] for o, s, e in popt], "--", color="tab:red", label="equal resolution, the optimum's n")
    ax[0].loglog(S, [e["e_max_mm"] for o, s, e in popt], ":", color="0.4", label="equal resolution, its own best n (ours)")
    ax[0].scatter([m[0] / 1.6 for m in pmeas], [m[3] for m in pmeas], color="tab:blue", edgecolor="k", zorder=5,
                  label="measured integer table, optimal")
    ax[0].scatter([m[0] * 1.6 for m in pmeas], [m[4] for m in pmeas], marker="s", color="tab:red", edgecolor="k", zorder=5,
                  label="measured integer table, equal r, same n")
    ax[0].set_ylabel("e^MAX over P's cell (mm); markers at budget ÷/× 1.6")
    ax[0].grid(True, which="both", alpha=0.3)
    ax[0].legend(loc="lower left", fontsize=8)
    ax[0].set_title("Fig. 5c: maximal Cartesian error at point P (lines: model)")
    ax[1].semilogx(S, [s["e_max_mm"] / o["e_max_mm"] for o, s, e in popt], "--", color="tab:red",
                   label="equal resolution, the optimum's n")
    ax[1].semilogx(S, [e["e_max_mm"] / o["e_max_mm"] for o, s, e in popt], ":", color="0.4",
                   label="equal resolution, its own best n (ours)")
    ax[1].scatter([1.9e6, 1.13e14], [0.201 / 0.164, 5.6], marker="x", color="k", s=50, zorder=5,
                  label="the paper (1.9 MB: 0.201/0.164; 1.13·10¹⁴ B: 5.6×)")
    ax[1].set_ylabel("error / optimal error")
    ax[1].set_xlabel("storage (bytes)")
    ax[1].grid(True, which="both", alpha=0.3)
    ax[1].legend(loc="upper left", fontsize=8)
    f5c = ctx.save_png(fig, "fig5c_error_vs_storage.png")
    ctx.tick()
    # the paper's comparisons, as the paper defines them (the same n), and ours
    comp = []
    for name, m in (("Cartesian, cube", model), ("Cartesian, cell of P (Fig. 5c)", pmodel)):
        o, s, e = _gain_same_n(m, 1.9e6 * 8)
        oB, sB, eB = _gain_same_n(m, 1.13e14 * 8)
        comp += [
            {"model": name, "comparison": "1.9 MB: optimal n; r_w, r_θ, r_A",
             "ours": f"n = {o['n']:.1f}; {o['r_w']:.1f}, {o['r_theta']:.1f}, {o['r_A']:.1f}",
             "paper": "n = 39.6; 17, 20.1, 15"},
            {"model": name, "comparison": "1.9 MB: equal resolution at the same n",
             "ours": f"r = {s['r_w']:.1f}", "paper": "r = 16.4"},
            {"model": name, "comparison": "1.9 MB: e_max equal → optimal, same n",
             "ours": f"{s['e_max_mm']:.3f} → {o['e_max_mm']:.3f} mm ({100 * (1 - o['e_max_mm'] / s['e_max_mm']):.1f} % less)",
             "paper": "0.201 → 0.164 mm (18 % less)"},
            {"model": name, "comparison": "1.13·10¹⁴ B: equal / optimal, same n",
             "ours": f"{sB['e_max_mm'] / oB['e_max_mm']:.2f}×", "paper": "5.6×"},
            {"model": name + " — ours", "comparison": "extra (ours): equal resolution with its own best n",
             "ours": f"1.9 MB: n = {e['n']:.1f}, r = {e['r_w']:.1f}, {100 * (1 - o['e_max_mm'] / e['e_max_mm']):.1f} % "
                     f"above the optimum; 1.13·10¹⁴ B: {eB['e_max_mm'] / oB['e_max_mm']:.2f}×",
             "paper": "not the paper's comparison"},
        ]
    ctx.data["comparisons"] = comp
    # the remaining difference at 1.9 MB: how much the fitted constants' spread moves the same-n gain
    gains = []
    for fw in (model.spread["w"] ** -0.5, model.spread["w"] ** 0.5):
        for ft in (model.spread["theta"] ** -0.5, model.spread["theta"] ** 0.5):
            for fa in (model.spread["A"] ** -0.5, model.spread["A"] ** 0.5):
                mm = replace(model, k_w=model.k_w * fw, k_theta=model.k_theta * ft, k_A=model.k_A * fa)
                o, s, _ = _gain_same_n(mm, 1.9e6 * 8)
                gains.append(100 * (1 - o["e_max_mm"] / s["e_max_mm"]))
    # measured integer tables at 1.9 MB: the chosen one against equal resolution at the same n
    cands = integer_candidates(model, 1.9e6 * 8, keep=4 if ctx.quick else 8)
    mc = measure_configs(ws, cands, nr, ctx.seed)
    best = min(cands, key=lambda c: mc[c]["e_max_mm"])
    r_eq = int(1.9e6 * 8 // storage_bits(best[0], 1, 1, 1))
    eqc = (best[0], r_eq, r_eq, r_eq)
    me = mc.get(eqc) or measure_configs(ws, [eqc], nr, ctx.seed)[eqc]
    mgain = 100 * (1 - mc[best]["e_max_mm"] / me["e_max_mm"])
    ctx.data["measured_1p9"] = {"best": best, "equal": eqc, "e_best": mc[best]["e_max_mm"], "e_equal": me["e_max_mm"]}
    mrows = [{"budget (bytes)": b, "n": c[0], "r_w": c[1], "r_θ": c[2], "r_A": c[3],
              "measured joint max (deg)": e, "predicted (deg)": float(jmodel.e_max(*c))} for b, c, e in jmeas]
    prow = [{"budget (bytes)": m[0], "optimal (n, r_w, r_θ, r_A)": str(m[1]), "e at P (mm)": m[3],
             "equal r, same n": str(m[2]), "e at P (mm) ": m[4],
             "equal / optimal": m[4] / m[3]} for m in pmeas]
    return ("## Figs. 5b and 5c — optimal information distribution\n\n"
            f"![]({f5b})\n\nMeasured integer optima of the joint model (best measured joint error among the "
            "model's integer candidates):\n\n" + md_table(mrows) +
            f"\n![]({f5c})\n\nMeasured at P (the integer lookup over P's cell, `path_errors(quantise=…, over='cell')`):\n\n"
            + md_table(prow) +
            "\n### Section 5's comparisons, at the same number of neurons as the paper makes them\n\n" + md_table(comp) +
            f"\nMeasured integer tables in 1.9 MB (`fpsom optimize --budget 1.9MB` chooses the same way): the best "
            f"measured candidate n = {best[0]}, r_w = {best[1]}, r_θ = {best[2]}, r_A = {best[3]} gives "
            f"{mc[best]['e_max_mm']:.4f} mm, the equal-resolution table with the same n (r = {r_eq}, the most that "
            f"fits) {me['e_max_mm']:.4f} mm: {mgain:.1f} % less (the paper: 18 %).\n\n"
            f"What remains different: at the same n the cube model gives "
            f"{100 * (1 - _gain_same_n(model, 1.9e6 * 8)[0]['e_max_mm'] / _gain_same_n(model, 1.9e6 * 8)[1]['e_max_mm']):.1f} % "
            f"against the paper's 18 %; moving each fitted constant k_w, k_θ, k_A across the spread of its own "
            f"isolating measurements (±½ of the max/min ratio, on a log scale) moves this gain over "
            f"{min(gains):.1f} … {max(gains):.1f} %, so the difference is within the precision of the constants. The "
            f"absolute errors differ because the workspaces differ: ours is the {ws.edge:g} m cube a PUMA 560 wrist "
            "centre can reach, the paper's 71.7 cm cube cannot be reached. Re-optimising n for the equal-resolution "
            "table (our extra rows) is a different question, not the paper's: it recovers most of the loss. "
            "Beyond about 10⁸ bytes the curves are model "
            "extrapolation (the markers are measured).\n")


def section_unfolding(ctx: Context) -> str:
    """Fig. 2a: a 2-D Kohonen map unfolding on uniform 2-D inputs, snapshots 0 ... 100 000."""
    from fixedpoint_som.learning import Lattice, Neighbourhood, Schedule
    from fixedpoint_som.learning import kohonen
    plt = pyplot()
    side = 10
    lat = Lattice((side, side, 1))
    T = 100_000
    marks = [0, 100, 1_000, 10_000, T]
    gamma = Schedule("harmonic", 0.5, tau=T / 100)
    nb = Neighbourhood("gaussian", Schedule("exponential", side / 2, 0.5, steps=T), 3.0)
    w0 = np.random.default_rng([ctx.seed, 2]).random((lat.N, 2))
    fig, axes = figure(plt, 1, len(marks), figsize=(3 * len(marks), 3.6))
    for ax, t in zip(axes, marks):
        rng = np.random.default_rng([ctx.seed, 1])      # the same input stream for every snapshot
        w = w0.copy() if t == 0 else kohonen(lambda m: rng.random((m, 2)), lat, t, gamma, nb, w0,
                                              [0.0, 0.0], [1.0, 1.0])
        g = w.reshape(side, side, 2)
        for i in range(side):
            ax.plot(g[i, :, 0], g[i, :, 1], "k-", lw=0.7)
            ax.plot(g[:, i, 0], g[:, i, 1], "k-", lw=0.7)
        ax.set_xlim(-0.02, 1.02)
        ax.set_ylim(-0.02, 1.02)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"t = {t}")
    fig.suptitle("Fig. 2a: a 10 × 10 map learning uniform 2-D inputs (prototypes joined to lattice neighbours)")
    f = ctx.save_png(fig, "fig2a_unfolding.png")
    ctx.tick()
    return ("## Fig. 2a — learning a 2-D topographic map\n\n"
            f"![]({f})\n\n10 × 10 lattice, random initial prototypes, (2.1)/(2.2) with γ(t) = 0.5/(1 + t/1000) "
            "(satisfies 2.3) and a Gaussian neighbourhood σ: 5 → 0.5 over 100 000 steps (Ritter–Schulten), "
            "seeded. As in the paper, the random start unfolds into an ordered grid.\n")


def magnification_2d(side: int, steps: int, seeds, slope: float = 3.0, trim: float = 0.15) -> dict:
    """Exponent alpha of M ~ p^alpha for a side x side map on p(x, y) ~ 1 + slope x over [0, 1]^2.

    Step neighbourhood shrinking from side/4 to radius 1 over the first third of the run,
    learning rate 0.5 / (1 + t / (steps/50)); M_i = 1 / (area of the quadrilateral spanned by
    unit i's four lattice neighbours / 4) for interior units (dropping ``trim`` of each edge);
    alpha = OLS slope of ln M_i on ln p(w_i), mean +- standard error over ``seeds``.  Also the
    winner entropy H of the map on fresh inputs against ln N (section 3's P(w_i) = 1/N).
    """
    from fixedpoint_som.learning import Lattice, Neighbourhood, Schedule, kohonen, map_quality
    lat = Lattice((side, side, 1))
    alphas, ent = [], []
    for s in seeds:
        rng = np.random.default_rng([int(s), 11])

        def draw(m):
            u = rng.random(m)
            x = (-1 + np.sqrt(1 + slope * (2 + slope) * u)) / slope
            return np.stack([x, rng.random(m)], 1)
        g = (np.arange(side) + 0.5) / side
        w0 = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
        nb = Neighbourhood("step", Schedule("exponential", side / 4, 1.0, steps=max(1, steps // 3)))
        w = kohonen(draw, lat, steps, Schedule("harmonic", 0.5, tau=steps / 50), nb, w0, [0.0, 0.0], [1.0, 1.0])
        gw = w.reshape(side, side, 2)
        k = max(1, int(round(trim * side)))
        i = np.arange(k, side - k)
        I, J = np.meshgrid(i, i, indexing="ij")
        dx = gw[I + 1, J] - gw[I - 1, J]
        dy = gw[I, J + 1] - gw[I, J - 1]
        area = np.abs(dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0]) / 4.0
        M = 1.0 / area
        p = (1 + slope * gw[I, J, 0]) / (1 + slope / 2)
        alphas.append(float(np.polyfit(np.log(p).ravel(), np.log(M).ravel(), 1)[0]))
        ent.append(map_quality(w, lat, draw(50_000))["entropy_ratio"])
    a = np.array(alphas)
    return {"alpha": float(a.mean()), "alpha_se": float(a.std(ddof=1) / math.sqrt(len(a))), "per_seed": alphas,
            "side": side, "steps": steps, "seeds": list(seeds), "entropy_ratio": float(np.mean(ent))}


def section_information(ctx: Context) -> str:
    """Section 3: the winner entropy (P(w_i) = 1/N maximises it) and the magnification exponents, 1-D and 2-D."""
    from fixedpoint_som.learning import Lattice, magnification_1d, map_quality
    from fixedpoint_som.table import lattice_centres
    ws = ctx.ws
    n = 10
    rng = np.random.default_rng([ctx.seed, 12])
    x = ws.origin + ws.edge * rng.random((200_000, 3))
    conv = map_quality(lattice_centres(ws, (n, n, n)), Lattice((n, n, n)), x)
    mag1 = magnification_1d(n=50 if ctx.quick else 100, steps=100_000 if ctx.quick else 500_000,
                            seeds=(0, 1, 2) if ctx.quick else (0, 1, 2, 3, 4))
    ctx.data["magnification"] = mag1
    ctx.tick()
    mag2 = magnification_2d(side=16 if ctx.quick else 24, steps=150_000 if ctx.quick else 1_000_000,
                            seeds=(0, 1, 2) if ctx.quick else (0, 1, 2, 3, 4))
    ctx.data["magnification_2d"] = mag2
    ctx.tick()
    # the entropy a map with exponent alpha would have on the ramp: P_i ~ p^(1 - alpha) per unit
    xs = np.linspace(0, 1, 20001)
    p = (1 + 3 * xs) / 2.5

    def h_ratio(alpha, N):
        m = p ** alpha
        cdf = np.cumsum(m) / m.sum()
        k = np.minimum((cdf * N).astype(int), N - 1)
        P = np.bincount(k, weights=p, minlength=N)
        P = P / P.sum()
        P = P[P > 0]
        return float(-(P * np.log(P)).sum() / math.log(N))
    ctx.data["entropy"] = {"converged": conv["entropy_ratio"], "2d": mag2["entropy_ratio"]}
    rows = [{"map": f"converged 3-D table, n = {n}, uniform inputs", "H / ln N": conv["entropy_ratio"],
             "M ∝ p would give": 1.0, "paper": "P(w_i) = 1/N maximises ⟨I_out⟩ (3.1)"},
            {"map": f"2-D map {mag2['side']}×{mag2['side']} on p ∝ 1 + 3x", "H / ln N": mag2["entropy_ratio"],
             "M ∝ p would give": 1.0, "paper": "(3.1)"},
            {"map": f"1-D chain of {mag1['n']} on p ∝ 1 + 3x, α = 2/3 (model)", "H / ln N": h_ratio(2 / 3, mag1["n"]),
             "M ∝ p would give": h_ratio(1.0, mag1["n"]), "paper": "(3.1)"}]
    return ("## Section 3 — maximal information: winner entropy and magnification\n\n"
            "Winner entropy H = −Σ P(w_i) ln P(w_i) of the winner frequencies on 2·10⁵ inputs (50 000 for the "
            "2-D maps), against its maximum ln N, reached when P(w_i) = 1/N (the paper's condition for (3.1)):\n\n"
            + md_table(rows) +
            "\nThe converged table's cells have equal volume, so on uniform inputs its winners are equally "
            "likely and H is at its maximum up to sampling noise.\n\n"
            + md_table([{"claim": "1-D chain: M ∝ p^{2/3} (Ritter and Schulten, cited in §3)",
                         "measured α": f"{mag1['alpha']:.3f} ± {mag1['alpha_se']:.3f}",
                         "how": f"{mag1['n']} units, {len(mag1['seeds'])} seeds × {mag1['steps']} steps, "
                                f"density 1 + 3x, step neighbourhood radius 1, interior units",
                         "paper": "2/3"},
                        {"claim": "2-D map: M ∝ p (the paper, citing Ritter and Schulten)",
                         "measured α": f"{mag2['alpha']:.3f} ± {mag2['alpha_se']:.3f}",
                         "how": f"{mag2['side']}×{mag2['side']} units, {len(mag2['seeds'])} seeds × {mag2['steps']} "
                                f"steps, density 1 + 3x (uniform in y), step neighbourhood radius 1, interior units",
                         "paper": "1"}]) +
            f"\nThe 2-D exponent {mag2['alpha']:.2f} ± {mag2['alpha_se']:.2f} is "
            f"{abs(mag2['alpha'] - 1) / mag2['alpha_se']:.1f} standard errors from the paper's 1 and "
            f"{abs(mag2['alpha'] - 2 / 3) / mag2['alpha_se']:.1f} from 2/3: for a density that varies along one axis "
            f"this learning rule does not give M ∝ p (`fpsom magnification --dim 1` for the 1-D figure).\n")


def section_learning(ctx: Context) -> str:
    """The learned table against the converged one, float and integer; Fig. 2b (the learned map in both spaces)."""
    from fixedpoint_som.learning import LearnConfig, train
    from fixedpoint_som.measure import evaluate, test_points
    from fixedpoint_som.table import build_converged
    n = 6 if ctx.quick else 10
    spn = 150 if ctx.quick else 500                     # steps per neuron
    ts = test_points(ctx.ws, n, ctx.n_random, ctx.seed)
    conv = evaluate(build_converged(ctx.ws, n), ts)["e_la_mean_mm"]
    rows = []
    first = None
    for mode, rounding in (("float", "stochastic"), ("int", "stochastic"), ("int", "nearest")):
        cfg = LearnConfig(shape=(n, n, n), steps=spn * n ** 3, mode=mode, rounding=rounding, seed=ctx.seed)
        res = train(ctx.ws, cfg)
        first = first or res
        st = evaluate(res.table, ts)
        rows.append({"mode": mode + (f" 16-bit {rounding}" if mode == "int" else ""),
                     "steps per neuron": spn, "mean error (mm)": st["e_mean_mm"], "max error (mm)": st["e_max_mm"],
                     "vs converged mean": st["e_mean_mm"] / conv, "paper": NOT_IN_PAPER})
        ctx.tick()
    # Fig. 2b: the learned lattice in the workspace and in joint space
    plt = pyplot()
    fig = plt.figure(figsize=(11, 5.4), layout="constrained")
    w = first.w.reshape(n, n, n, 3)
    th = np.degrees(first.theta).reshape(n, n, n, 3)
    for pos, (data, unit, names, title) in enumerate(
            ((w, "m", ("x", "y", "z"), "prototypes w_c in the workspace"),
             (th, "deg", ("θ1", "θ2", "θ3"), "joint angles Θ_c of the same neurons"))):
        ax = fig.add_subplot(1, 2, pos + 1, projection="3d")
        for a in range(3):
            for i in range(n):
                for j in range(n):
                    idx = [i, j]
                    idx.insert(a, slice(None))
                    seg = data[tuple(idx)]
                    ax.plot(*seg.T, color="tab:blue" if pos == 0 else "tab:green", lw=0.5)
        for a, nm in enumerate(names):
            getattr(ax, f"set_{'xyz'[a]}label")(f"{nm} ({unit})")
        ax.set_title(title, fontsize=10)
        ax.set_box_aspect(None, zoom=0.85)
        ax.view_init(elev=20, azim=-50)
        _sparse_ticks(ax)
    fig.suptitle(f"Fig. 2b: the learned {n}³ map (float, robot in the loop), lattice neighbours joined")
    f2b = ctx.save_png(fig, "fig2b_learned_map.png")
    ctx.tick()
    return ("## Learning the map with the robot in the loop (2.2, 2.4)\n\n"
            f"n = {n} ({n ** 3} neurons), uniform density, two-step rule (the default; the paper's (4.2) as "
            f"written does not learn A from a non-analytic start — docs/learning.md), the table stored at "
            f"16/16/16 bits; the converged table's mean error on the same points is {conv:.4f} mm.\n\n"
            + md_table(rows) +
            f"\n## Fig. 2b — the map from the workspace to the joint space\n\n![]({f2b})\n\nThe float-learned map "
            "of the first row: the same lattice drawn through its prototypes w_c (left) and through its joint "
            "angles Θ_c (right). Both stay ordered lattices — the neighbourhood-conserving mapping the robot "
            "control (2.1, 4.1) relies on. (The text of the paper we have names Fig. 2a only; this figure "
            "shows what its \"Robotics\" paragraph describes.)\n")


def section_firmware(ctx: Context) -> str:
    """Flash image sizes next to (5.1), and instructions per lookup on a Cortex-M3 (qemu)."""
    from firmware_model.memory import layout_bytes
    from fixedpoint_som.table import build_table
    n = 10
    tb = build_table(ctx.ws, n, 12, 12, 12)
    sizes = []
    for r in (10, 12, 16):
        s51 = n ** 3 * 15 * r / 8
        sizes.append({"r (all)": r, "(5.1) bytes": s51,
                      "bitpacked/32": layout_bytes(n ** 3, r, r, r, "bitpacked", 32),
                      "words/32": layout_bytes(n ** 3, r, r, r, "words", 32),
                      "native": layout_bytes(n ** 3, r, r, r, "native", 32),
                      "Table 5a (paper)": {10: "20kB (3SE = 4 byte)", 12: "30kB (2SE = 4 byte)"}.get(r, NOT_IN_PAPER)})
    ctx.tick()
    text = ("## Firmware: flash image and speed on a Cortex-M3\n\n"
            f"Image bytes of an n = {n} table in each layout (`firmware_model/memory.py`) next to (5.1):\n\n"
            + md_table(sizes))
    try:
        from firmware_model.counts import LAYOUTS, measurements
        from firmware_model.toolchain import ToolMissing
    except ImportError as exc:  # pragma: no cover
        return text + f"\nInstruction counts skipped: {exc}\n"
    try:
        rows, flt = measurements(tb, ctx.ws, count=20 if ctx.quick else 200,
                                 exact_count=2 if ctx.quick else 10,
                                 layouts=(("native", 32), ("bitpacked", 32)) if ctx.quick else LAYOUTS)
    except ToolMissing as exc:
        return text + f"\nInstruction counts skipped: {exc}.\n"
    ctx.tick()
    t = md_table([{"layout": r["layout"], "search": r["search"], "instructions/lookup (median)": r["median"],
                   "min…max": f"{r['min']}…{r['max']}", ".text": r["text"], ".rodata": r["rodata"],
                   "against the double-precision IK": versus_ik(r["fewer_than_double_ik"])} for r in rows])
    return (text + f"\nInstructions per lookup of the generated C (`fpsom export-c`, n = {n}, 12/12/12 bits, "
            "arm-none-eabi-gcc -mcpu=cortex-m3 -mthumb -Os, qemu mps2-an385, counted from the execution "
            "trace — deterministic):\n\n" + t +
            f"\nThe closed-form inverse kinematics in C, soft-float: double {flt['double']['median']}, "
            f"float {flt['float']['median']} instructions per call (median). The paper: \"the inverse control "
            f"is very fast because it is based on a memory mapping\" — {NOT_IN_PAPER} as a number.\n")


def section_kinds(ctx: Context) -> str:
    """Beyond the paper: every table kind's measured e_max against flash bytes on one set of axes."""
    from fixedpoint_som.kinds import DEFAULT_KIND, KINDS
    from fixedpoint_som.optimum.kinds import cheapest_meeting, kinds_pareto
    from reproduce.kinds import pareto_figure
    rows = kinds_pareto(ctx.ws, list(KINDS.values()), n_random=min(ctx.n_random, 20_000), seed=ctx.seed,
                        quick=ctx.quick)
    ctx.tick()
    f = ctx.save_png(pareto_figure(rows), "kinds_pareto.png")
    ctx.save_text("kinds_pareto.json", json.dumps(rows, indent=1) + "\n")
    table = []
    for tol in (1.0, 0.2):
        llm = cheapest_meeting(rows, DEFAULT_KIND, tol)
        for kind in KINDS:
            r = cheapest_meeting(rows, kind, tol)
            if r is None:
                table.append({"e_max ≤ (mm)": tol, "kind": kind, "config": "none of the grid meets it"})
                continue
            table.append({"e_max ≤ (mm)": tol, "kind": kind,
                          "config": f"n={r['n']}, r_w={r['r_w']}, r_θ={r['r_theta']}"
                                    + (f", r_A={r['r_A']}" if r["r_A"] else ""),
                          "image bytes": r["image_bytes"], "measured e_max (mm)": r["e_max_mm"],
                          "llm bytes / this": f"{llm['image_bytes'] / r['image_bytes']:.1f}" if llm else "—"})
    return ("## Beyond the paper: table kinds on one Pareto plot\n\n"
            f"![kinds]({f})\n\nMeasured on a grid of configurations per kind (each kind's "
            f"`pareto_grid`, `fixedpoint_som.kinds`{', every other n' if ctx.quick else ''}; {min(ctx.n_random, 20_000)} random points): the "
            "paper's table (`llm`) against Θ at the cell corners (`trilinear`) and Θ plus gradients there "
            "(`blend`) or their differences along the cell edges (`curvature`, docs/kinds.md); bytes are the bitpacked flash image. Cheapest measured configuration per "
            f"kind meeting each error — {NOT_IN_PAPER}:\n\n" + md_table(table))


def versus_ik(ratio: float) -> str:
    """'145× fewer instructions' or '1.4× more (slower)': instructions of the IK / of the lookup."""
    if ratio >= 1:
        return f"{ratio:.1f}× fewer instructions"
    return f"{1 / ratio:.1f}× more instructions (slower than the IK)"


def section_chip(ctx: Context) -> str:
    """Neural chip versus microcontroller (section 6): lookup time against N, and what L1/L-sup at 8 bits cost."""
    from firmware_model.chip import error_cost, lookup_time_vs_n
    from fixedpoint_som.learning import LearnConfig, train
    from fixedpoint_som.measure import test_points
    from fixedpoint_som.table import build_table
    head = "## Neural chip versus microcontroller (§6)\n\n"
    n_conv, n_learn = (20, 6) if ctx.quick else (40, 10)
    cost = []
    for label, tb in (("converged", build_table(ctx.ws, n_conv, 16, 16, 16)),
                      ("learned", train(ctx.ws, LearnConfig(shape=(n_learn,) * 3, steps=(150 if ctx.quick else 500)
                                                            * n_learn ** 3, seed=ctx.seed)).table)):
        ts = test_points(ctx.ws, tb.shape, ctx.n_random, ctx.seed)
        cost += [{"table": f"{label} n = {tb.shape[0]}, 16/16/16", **r} for r in error_cost(tb, ts)]
    text = (head + "The error cost of the chips' distances: every lookup of the table through the chip model "
            "(`firmware_model/chip.py`, `fpsom chip`), the protocol's points. `ideal`/`l2` is the integer lookup "
            "itself (bit for bit); `ideal` with L1/L-sup isolates the distance, `nm500` adds 8-bit components "
            "(r_w capped to its top 8 bits for the winner search; (4.1) still uses the full 16-bit w and x):\n\n"
            + md_table(cost, ["table", "chip", "distance", "component_bits", "e_max_mm", "e_mean_mm", "e_p99_mm",
                              "e_mean_vs_l2", "e_max_vs_l2"]))
    try:
        from firmware_model.toolchain import ToolMissing
        res = lookup_time_vs_n(ctx.ws, ns=(10, 20, 30, 40), grid_measured=(10,) if ctx.quick else (10, 20),
                               exact_measured=(5, 8) if ctx.quick else (5, 8, 10), seed=ctx.seed)
    except ToolMissing as exc:
        return text + f"\nLookup time against N skipped (the microcontroller side needs qemu): {exc}.\n"
    rows = res["rows"]
    plt = pyplot()
    fig, ax = figure(plt, figsize=(6.4, 4.2))
    Ns = [r["N"] for r in rows]
    for key, label in (("nm500_us", "NM500 chain (model)"), ("cm1k_us", "CM1K chain (model)"),
                       ("ideal_us", "ideal chip (model)"), ("mcu_grid_us", "Cortex-M3 grid lookup"),
                       ("mcu_exact_us", "Cortex-M3 brute-force search, learned table")):
        ax.loglog(Ns, [r[key] for r in rows], "o-", label=label)
    ax.set_xlabel("neurons N")
    ax.set_ylabel("µs per lookup")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Lookup time against N: neural chips and a Cortex-M3")
    f = ctx.save_png(fig, "chip_vs_mcu.png")
    t = md_table([{"N": r["N"], "NM500 chips": r["nm500_chips"], "NM500 cycles": r["nm500_cycles"],
                   "NM500 µs": r["nm500_us"], "CM1K µs": r["cm1k_us"], "ideal µs": r["ideal_us"],
                   "M3 grid instr.": r["mcu_grid_instructions"], "(grid)": r["mcu_grid_source"],
                   "M3 exact instr.": r["mcu_exact_instructions"], "(exact)": r["mcu_exact_source"],
                   "M3 grid µs": r["mcu_grid_us"], "M3 exact µs": r["mcu_exact_us"]} for r in rows])
    fit = res["exact_fit"]
    meas = ", ".join(f"N = {k}: {v}" for k, v in sorted(res["exact_measured"].items()))
    big = rows[-1]
    tail = (f"\nMeasured sequential-search counts (learned tables): {meas}. At N = {big['N']} the NM500 chain "
             f"({big['nm500_chips']} chips) answers in {big['nm500_us']:.2f} µs, "
             f"{big['mcu_exact_us'] / big['nm500_us']:.0f}× faster than the M3's sequential search "
             f"({big['mcu_exact_us']:.0f} µs), but {big['nm500_us'] / big['mcu_grid_us']:.1f}× slower than the M3's "
             f"direct-index grid lookup ({big['mcu_grid_us']:.2f} µs), which needs prototypes on a regular lattice "
             "(the paper: the direct transformation \"can not use the problem-specific resolution\").\n")
    return (text + f"\nLookup time against N (n = 10 … 40, 16/16/16 bits). Chips: the cycle model of each phase "
            "(docs/chip.md; NM500 and CM1K from their manuals, `ideal` assumed). Cortex-M3: instructions per lookup "
            "of the generated C in qemu (native layout, -Os), measured where marked, else modelled; the sequential (brute-force) search "
            f"of a learned table fitted as {fit['a']:.0f} + {fit['b_per_neuron']:.2f} N instructions through the "
            f"measured points; µs at an assumed {res['mcu_hz'] / 1e6:.0f} MHz and one instruction per cycle:\n\n"
            f"![]({f})\n\n" + t + tail +
            "\nThe paper: the sequential search (2.1) \"takes a long time\" and \"can be parallelized … by neural "
            "chips which model each neuron by a separate hardware unit\" — the chips' time does not grow with N "
            f"(the NM500 chain drops from 35 to 18 MHz once it spans two chips), the sequential search (2.1) grows as N (the indexed exact search of `export-c --search exact`, docs/firmware.md, does not); "
            f"{NOT_IN_PAPER} as numbers.\n")


SECTIONS = [("arithmetic, Fig. 1", section_arithmetic), ("Table 5a", section_storage), ("Figs. 4a/4b", section_path),
            ("e^LA fit", section_fit_la), ("error models", section_model), ("Figs. 5b/5c", section_optimum),
            ("Fig. 2a", section_unfolding), ("section 3", section_information), ("learning, Fig. 2b", section_learning),
            ("firmware", section_firmware), ("neural chip", section_chip), ("kinds", section_kinds)]
# the sections that need the PUMA 560's closed form (Fig. 1 draws the PUMA's links; the firmware section
# times its C inverse kinematics)
PUMA_ONLY = ("arithmetic, Fig. 1", "firmware")


def sections_for(ws) -> list:
    """The sections for the workspace's arm: all of them for the PUMA's closed form, else the generic ones."""
    return [s for s in SECTIONS if ws.fast or s[0] not in PUMA_ONLY]


def section_certify(ctx: Context) -> str:
    """The sampled e_max beside the certified bound e_bound, and the tolerance result by the bound."""
    from fixedpoint_som.certify import certify
    from fixedpoint_som.measure import evaluate
    from fixedpoint_som.optimum import optimise_tolerance
    from fixedpoint_som.table import build_table, si_bytes, storage_bits
    cfgs = ([(10, 12, 12, 12)] if ctx.quick else
            [(10, 12, 12, 12), (20, 12, 12, 12), (40, 12, 12, 12), (40, 16, 16, 12), (40, 18, 19, 14)])
    rows = []
    for c in cfgs:
        tb = build_table(ctx.ws, *c)
        st = evaluate(tb, n_random=ctx.n_random, seed=ctx.seed)
        cert = certify(tb)
        rows.append({"n": c[0], "r_w": c[1], "r_θ": c[2], "r_A": c[3], "e_max (mm)": st["e_max_mm"],
                     "e_bound (mm)": cert.bound * 1e3, "largest found (mm)": cert.found * 1e3,
                     "e_bound / found": cert.bound / cert.found})
    if ctx.quick:   # the tolerance search certifies several n ~ 30 tables: only in the full run
        line = "The tolerance result by the certified bound: in the full run (without --quick)."
    else:
        res = optimise_tolerance(ctx.ws, ctx.data["model"], 0.2, min(ctx.n_random, 20_000), ctx.seed)
        b = res["best"]
        m = res["measured"][b]
        line = (f"The smallest table whose **certified** bound meets 0.2 mm: n = {b[0]}, r_w = {b[1]}, "
                f"r_θ = {b[2]}, r_A = {b[3]} — {si_bytes((storage_bits(*b) + 7) // 8)} by (5.1); e_max "
                f"{m['e_max_mm']:.3f} mm, e_bound {m['e_bound_mm']:.3f} mm (`fpsom optimize --tolerance 0.2mm`).")
    return ("## The certified maximum error (docs/certify.md)\n\n"
            "e_max is the protocol's sampled maximum (with the worst cells' extreme codes, the codes of "
            "aligned rounding residuals at their worst corners, and a pattern search on learned tables); e_bound bounds the error over every position of the cube (`fpsom certify`); the largest "
            f"found is a real code's error ({NOT_IN_PAPER}).\n\n" + md_table(rows) + "\n" + line + "\n")


SECTIONS.append(("certified bound", section_certify))


def section_pose(ctx: Context) -> str:
    """Beyond the paper: the tool's pose (position and orientation) to all six joints, sampled and certified."""
    from fixedpoint_som.kinds import build_kind_table, kind_of
    from fixedpoint_som.pose import PoseError, evaluate_pose, pose_bound, pose_table
    from fixedpoint_som.robot import ArmError
    from fixedpoint_som.table import build_table
    head = "## Beyond the paper: the tool's pose, six joints (docs/pose.md)\n\n"
    if ctx.quick:
        kind, cfg, r_R, wb = "llm", (4, 12, 12, 10), 16, 12
        tb = build_table(ctx.ws, *cfg)
    else:
        kind, cfg, r_R, wb = "trilinear", (16, 16, 16, 8), 16, 16
        tb = build_kind_table(ctx.ws, kind, *cfg)
    try:
        pt = pose_table(tb, r_R=r_R, wrist_bits=wb, branch="-")
    except (PoseError, ArmError) as exc:
        ctx.tick()
        return head + f"Not for this arm: {exc}.\n"
    cert = kind_of(tb).certify(tb, gap=0.03)
    b = pose_bound(pt, cert.bound)
    n = 5_000 if ctx.quick else ctx.n_random
    r = evaluate_pose(pt, n, seed=ctx.seed)
    ctx.tick()
    rows = [{"": "tool point (mm)", "sampled max": r["e_tool_max_mm"], "with worst-case candidates": r["e_tool_worst_mm"],
             "certified (every unflagged pose)": b["tool_mm"]},
            {"": "orientation (deg)", "sampled max": r["e_orient_max_deg"],
             "with worst-case candidates": r["e_orient_worst_deg"], "certified (every unflagged pose)": b["orient_deg"]}]
    return (head + f"A flange pose (tool point, unit quaternion at r_R = {r_R} bits) to joints 1–3 by the position "
            f"table of the wrist centre ({kind}, n = {cfg[0]}, "
            + (f"r_w/r_θ/r_A = {cfg[1]}/{cfg[2]}/{cfg[3]}" if kind_of(tb).uses_r_A else f"r_w/r_θ = {cfg[1]}/{cfg[2]}")
            + ") and joints "
            f"4–6 by the integer wrist ({wb}-bit codes, branch −, 1° singular band); {n} poses of the cube × a "
            f"30° cone about the natural approach {tuple(round(v, 3) for v in r['approach'])} (seed {ctx.seed}), "
            f"{r['ok']} answered, {n - r['ok']} flagged (singular {r['singular']}, limit {r['limit']}); "
            f"`fpsom evaluate --pose`, `fpsom certify --pose`, `python benchmarks/pose_goals.py` "
            f"({NOT_IN_PAPER}):\n\n" + md_table(rows) + "\n")


SECTIONS.append(("pose", section_pose))


def ticks(quick: bool) -> int:
    """Progress steps of a run (for the progress bar)."""
    return 1 + 1 + 3 + 1 + 4 + (2 if quick else 5) + 2 + 1 + 2 + 4 + 2 + 1 + 1 + 1


# what a section reads of another's ``ctx.data``: such sections run in one process, in this order
NEEDS = {"error models": ("e^LA fit",), "Figs. 5b/5c": ("error models",), "certified bound": ("error models",)}


def section_groups(names) -> list[list[int]]:
    """The sections (indices into ``names``) that share data (:data:`NEEDS`), each group in report order;
    the groups ordered largest first (they start first on the workers), then by their first section."""
    group = list(range(len(names)))

    def root(i):
        while group[i] != i:
            i = group[i]
        return i
    where = {n: i for i, n in enumerate(names)}
    for i, n in enumerate(names):
        for dep in NEEDS.get(n, ()):
            if dep in where:
                group[root(i)] = root(where[dep])
    out: dict = {}
    for i in range(len(names)):
        out.setdefault(root(i), []).append(i)
    return sorted(out.values(), key=lambda g: (-len(g), g[0]))


def reproduce(out: str, ws, quick: bool = False, seed: int = 0, progress=None, sections=None,
              workers: int = 1) -> list[str]:
    """Run every section, write REPORT.md and the figures into ``out``; return the file names.

    ``workers`` > 1: the groups of :func:`section_groups` run on that many spawned processes (each
    with cores // workers numba threads), whose results are put together in report order: the same
    files, bytes for bytes, as one process (every section takes its seed, none reads another's state
    but through :data:`NEEDS`).  The sections must then be module-level functions (picklable).

    All or nothing: the sections write into a hidden sibling directory (``.NAME.partial-*`` beside
    ``out``), and only when every section has finished are the files renamed into ``out``.  A run that
    fails removes that directory; one that is killed leaves only it, never a partial ``out``."""
    import shutil
    import tempfile
    target = os.path.abspath(out)
    parent, name = os.path.split(target)
    os.makedirs(parent, exist_ok=True)
    if os.path.exists(target) and not os.path.isdir(target):
        raise NotADirectoryError(f"{out} exists and is not a directory")
    work = tempfile.mkdtemp(prefix=f".{name}.partial-", dir=parent)
    try:
        files = _run_sections(work, ws, quick, seed, progress, sections, workers)
        os.makedirs(target, exist_ok=True)
        for f in files:
            os.replace(os.path.join(work, f), os.path.join(target, f))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return files


def _run_group(out: str, ws, quick: bool, seed: int, named, progress=None):
    """Run the sections ``named`` [(name, fn)] in order on one Context: (parts, files and problems per section)."""
    ctx = Context(out=out, ws=ws, quick=quick, seed=seed, progress=progress or _WORKER["progress"])
    parts, files, problems = [], [], []
    for _, fn in named:
        f0, p0 = len(ctx.files), len(ctx.problems)
        parts.append(fn(ctx))
        files.append(ctx.files[f0:])
        problems.append(ctx.problems[p0:])
    return parts, files, problems


_WORKER: dict = {"progress": None}


def _worker_init(parent_pid: int, queue, threads: int) -> None:
    """A reproduce worker: dies with its parent, reports progress ticks on ``queue``, ``threads`` numba threads."""
    from fixedpoint_som.sweep.execute import watch_parent
    watch_parent(parent_pid)
    _WORKER["progress"] = queue.put
    import numba
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))


def _run_parallel(out: str, ws, quick: bool, seed: int, progress, sections, workers: int):
    """:func:`_run_group` of each section group on ``workers`` spawned processes: (parts, files, problems) in
    report order."""
    import multiprocessing as mp
    import queue as queues
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    groups = section_groups([name for name, _ in sections])
    workers = max(1, min(int(workers), len(groups)))
    threads = max(1, (os.cpu_count() or 1) // workers)
    ctx = mp.get_context("spawn")
    ticks = ctx.Queue()
    parts, files, problems = [None] * len(sections), [None] * len(sections), [None] * len(sections)

    def drain():
        while True:
            try:
                k = ticks.get_nowait()
            except queues.Empty:
                return
            if progress:
                progress(k)
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                             initargs=(os.getpid(), ticks, threads)) as pool:
        futs = {pool.submit(_run_group, out, ws, quick, seed, [sections[i] for i in g]): g for g in groups}
        pending = set(futs)
        try:
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                drain()
                for f in done:
                    p, fl, pr = f.result()
                    for i, a, b_, c in zip(futs[f], p, fl, pr):
                        parts[i], files[i], problems[i] = a, b_, c
        except BaseException:
            for f in pending:
                f.cancel()
            raise
    time.sleep(0.05)
    drain()
    return parts, files, problems


def _run_sections(out: str, ws, quick: bool, seed: int, progress, sections, workers: int = 1) -> list[str]:
    ctx = Context(out=out, ws=ws, quick=quick, seed=seed, progress=progress)
    sections = list(sections or SECTIONS)
    t0 = time.perf_counter()
    if workers > 1 and len(sections) > 1:
        parts, files, problems = _run_parallel(out, ws, quick, seed, progress, sections, workers)
    else:
        parts, files, problems = _run_group(out, ws, quick, seed, sections, progress)
    ctx.files = [f for fl in files for f in fl]
    ctx.problems = [p for pr in problems for p in pr]
    head = ("# fixedpoint_som — the paper regenerated\n\n"
            f"Brause, *Optimal Information Distribution and Performance in Neighbourhood-conserving Maps for "
            f"Robot Control*, recomputed for {'a PUMA 560 wrist centre' if ws.fast else 'the arm ' + ws.arm.name} "
            f"on the cube centre ({', '.join(f'{v:g}' for v in ws.centre)}) m, edge {ws.edge:g} m, {ws.branch}. "
            f"Mode: {'--quick (5 000 random test points, smaller grids)' if quick else 'full (10⁵ random test points)'}; "
            f"seed {seed}. Every number stands next to the paper's value or \"{NOT_IN_PAPER}\"; where we add a "
            f"comparison the paper does not make, it says \"ours\".\n\n"
            + (f"Figure check (no text outside the canvas, no legend over data, a title): every one of the "
               f"{sum(f.endswith('.png') for f in ctx.files)} figures passed.\n\n" if not ctx.problems else
               "Figure check FAILED: " + "; ".join(ctx.problems) + "\n\n"))
    report = head + "\n".join(parts)
    ctx.save_text("REPORT.md", report)
    ctx.data["seconds"] = time.perf_counter() - t0
    return list(dict.fromkeys(ctx.files))


PAPER_RESTRICTIONS = ("\"Movement restrictions such as minimal energy, minimal deviation of an expected angle can easily "
                      "be introduced by changing the learning equation (2.4) appropriately.\" — and learning gives fine "
                      "resolution at often used locations \"including obstacle avoiding\"; \"an easy control even of "
                      "multi-joint manipulators\" (the paper's discussion)")


def _draw_postures(ax, case, tb_list, x, styles, box=None):
    """Side view (x, z) of the arm's links at targets x for each table in ``tb_list``."""
    from matplotlib.patches import Rectangle
    if box is not None:
        c, h = np.asarray(box.centre), np.asarray(box.half)
        ax.add_patch(Rectangle((c[0] - h[0], c[2] - h[2]), 2 * h[0], 2 * h[2], color="0.6", alpha=0.5, lw=0,
                               label="box obstacle"))
    for tb, (col, label) in zip(tb_list, styles):
        q = tb.answer(x)
        p, o, _, _ = case.chain.kinematics(q)
        pts = np.concatenate([o, p[:, None, :]], axis=1)
        for i in range(len(x)):
            ax.plot(pts[i, :, 0], pts[i, :, 2], "-o", color=col, ms=2.5, lw=1.2, alpha=0.85,
                    label=label if i == 0 else None)
    ax.plot(x[:, 0], x[:, 2], "k.", ms=4, label="targets")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")


def section_redundancy(ctx: Context) -> str:
    """Beyond the paper's tables: its movement restrictions on a redundant arm (docs/redundancy.md)."""
    from fixedpoint_som.redundancy.claims import measure, panda4_case, px150_case
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    urdf = os.path.join(here, "tests", "redundancy", "px150.urdf")
    n, M = (5, 5_000) if ctx.quick else (8, ctx.n_random)
    cases = [px150_case(urdf)] + ([] if ctx.quick else [panda4_case()])
    rows, results = [], []
    for case in cases:
        # both arms' tables stored at 16/16/16 bits and answered by the integer lookup (the Panda's k-joint table
        # names its held arm, joints 1, 2, 4: docs/redundancy.md)
        r = measure(case, n=n, M=M, seed=ctx.seed, bits=(16, 16, 16),
                    claims=("expected", "limits", "energy", "obstacle") + (() if ctx.quick else ("post",)))
        results.append((case, r))
        h, e, m, u, o = r["held_table"], r["expected"], r["limits"], r["energy"], r["obstacle"]
        lvl = "float64" if r["bits"] is None else "/".join(map(str, r["bits"])) + " bits"
        rows += [{"arm": f"{case.name} ({lvl})", "claim": f"expected angle: {e['joint']} at {e['expected_rad']:g} rad, mean / max deviation (deg)",
                  "held table": f"{e['held_mean_deg']:.2f} / {e['held_max_deg']:.2f}",
                  "criterion's table": f"{e['mean_deg']:.2f} / {e['max_deg']:.2f}",
                  "ratio or change": f"{e['held_mean_deg'] / e['mean_deg']:.1f}× / {e['held_max_deg'] / e['max_deg']:.1f}× smaller; "
                                     f"e_max {e['e_max_mm'] / h['e_max_mm']:.2f}×"},
                 {"arm": f"{case.name} ({lvl})", "claim": "joint limits: smallest margin (deg)", "held table": f"{m['held_min_margin_deg']:.2f}",
                  "criterion's table": f"{m['min_margin_deg']:.2f}",
                  "ratio or change": f"limiting joint {max(m['limiting'], key=m['limiting'].get)}"},
                 {"arm": f"{case.name} ({lvl})", "claim": "energy: mean potential energy (J)", "held table": f"{u['held_mean_J']:.3f}",
                  "criterion's table": f"{u['mean_J']:.3f}", "ratio or change": f"{100 * (1 - u['mean_J'] / u['held_mean_J']):.1f} % less"},
                 {"arm": f"{case.name} ({lvl})", "claim": "obstacle: targets whose links meet the box", "held table": f"{o['held_meets']}",
                  "criterion's table": f"{o['answered_meets']} ({o['refused']} refused)",
                  "ratio or change": f"{100 * o['refused_fraction']:.2f} % of the cube refused"}]
        if "post" in r:
            pst = r["post"]
            rows.append({"arm": f"{case.name} ({lvl})", "claim": "obstacle inside the cube: targets whose links meet it",
                         "held table": f"{pst['held_meets']}",
                         "criterion's table": f"{pst['answered_meets']} ({pst['refused']} refused)",
                         "ratio or change": f"{100 * pst['refused_fraction']:.1f} % refused; about "
                                            f"{100 * pst['unreachable_fraction_estimate']:.1f} % unreachable without "
                                            "meeting it (searched: an upper estimate)"})
    ctx.tick()
    plt = pyplot()
    case, r = results[0]
    tabs = r["_tables"]
    ws = case.workspace
    t = np.linspace(0.05, 0.95, 6)
    line = np.asarray(ws.origin) + ws.edge * np.stack([t, np.full(6, 0.5), t], axis=1)
    fig, axes = figure(plt, 1, 2, figsize=(10, 5.6))
    _draw_postures(axes[0], case, [tabs["held"], tabs["expected"]], line,
                   [("C7", "held table (wrist at 0)"), ("C0", f"{r['expected']['joint']} expected at 0")])
    axes[0].set_title("postures along a line of targets")
    outside_legend(axes[0])
    _draw_postures(axes[1], case, [tabs["held"], tabs["obstacle"]], line,
                   [("C7", "held table"), ("C3", "clearance criterion")], box=case.box)
    axes[1].set_title("a box obstacle")
    outside_legend(axes[1])
    fig.suptitle(f"{case.name}: held wrist against a criterion's posture (n = {n})")
    f = ctx.save_png(fig, "redundancy_postures.png")
    text = ("## The paper's movement restrictions on a redundant arm (docs/redundancy.md)\n\n"
            f"The paper: {PAPER_RESTRICTIONS}. Measured here ({NOT_IN_PAPER} as numbers): an arm with one joint "
            "more than its point needs, the table whose postures a criterion chose on each neuron's self-motion "
            "(continuation across the lattice, A_c = J⁺) against today's three-joint table holding the extra joint, "
            f"both n = {n} and the same bits, answered by (4.1) at {M} random targets of the cube (seed {ctx.seed}); "
            "`python benchmarks/redundancy_claims.py` prints every figure"
            + (" (the quick run: the PincherX 150 only)" if ctx.quick else "") + ":\n\n"
            + md_table(rows) + f"\n![]({f})\n\nA target whose nearest neuron is blocked (a link capsule meets the "
            "obstacle at a corner or the centre of its cell) is refused, never answered; every answered target's "
            "links are checked against the box. The criteria here resolve the converged table's postures; the "
            "learned table with the changed (2.4) is in docs/redundancy.md.\n")
    return text


SECTIONS.append(("redundancy", section_redundancy))
