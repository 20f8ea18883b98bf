"""``fpsom optimize``: the best split of a storage budget, or the smallest table for a tolerance (section 5)."""
from __future__ import annotations

import click

from .main import _progress, cli, emit, fail, output_options, protocol_options, render, workspace_options

COLUMNS = ["ID", "n", "r_w", "r_theta", "r_A", "bits_per_neuron", "bytes_5_1", "image_bytes",
           "predicted_e_max_mm", "measured_e_max_mm", "feasible", "pareto", "note"]


def fitted_model(ws, n_random, seed, quick=False):
    from fixedpoint_som.optimum import fit_error_model
    kw = dict(ns=(8, 16), bits=(8, 12, 16), la_ns=(6, 8, 11, 16, 23)) if quick else {}
    steps = (len(kw.get("ns", (8, 16, 32))) * 3 * len(kw.get("bits", (8, 10, 12, 14, 16))))
    with _progress(steps, "fitting the error model") as bar:
        model, _ = fit_error_model(ws, n_random=min(n_random, 20_000), seed=seed, progress=bar.update, **kw)
    return model


@cli.command()
@click.option("--budget", default=None, help="Storage budget, e.g. 1.9MB, 512kB, 2MiB (kB = 1000 B).")
@click.option("--tolerance", default=None, help="Required maximum Cartesian error, e.g. 0.2mm, 150um.")
@click.option("--max-n", type=click.IntRange(2, 1000), default=128, show_default=True,
              help="Largest n the tolerance search measures (the cap for an unattainable tolerance).")
@click.option("--write-table", "table_out", default=None, help="Build and save the chosen table (.npz).")
@click.option("--quick-model", is_flag=True, help="Fit the error model on a smaller grid (faster, coarser).")
@click.option("--layout", type=click.Choice(["bitpacked", "words", "native"]), default="bitpacked",
              show_default=True, help="Flash layout for the image-bytes column (firmware_model.memory).")
@click.option("--word-bits", type=click.Choice(["8", "16", "32"]), default="32", show_default=True)
@workspace_options
@protocol_options
@output_options
def optimize(budget, tolerance, max_n, table_out, quick_model, layout, word_bits, ws, n_random, seed, fmt, out):
    """Optimal n, r_w, r_theta, r_A for a budget, or the smallest storage meeting a tolerance."""
    from fixedpoint_som.optimum import optimise as O
    if (budget is None) == (tolerance is None):
        fail("give exactly one of --budget or --tolerance")
    budget_b = O.parse_bytes(budget) if budget is not None else None
    tol = O.parse_length_mm(tolerance) if tolerance is not None else None
    from firmware_model.memory import layout_bytes

    def image(c):
        try:
            return layout_bytes(c[0] ** 3, c[1], c[2], c[3], layout, int(word_bits))
        except ValueError:
            return "n/a"
    model = fitted_model(ws, n_random, seed, quick_model)
    notes = {}
    if budget_b is not None:
        with _progress(13, "measuring candidates") as bar:
            res = O.optimise_budget(ws, model, budget_b, n_random, seed, progress=bar.update)
        rows = O.candidate_table(model, res["candidates"], res["measured"], budget_bits=budget_b * 8,
                                 image_bytes=image)
        notes[res["rounded"]] = "rounded continuous optimum"
        best = res["best"]
        c, e = res["continuous"], res["equal"]
        head = (f"budget {budget_b:.6g} bytes: continuous optimum n={c['n']:.2f} r_w={c['r_w']:.2f} "
                f"r_theta={c['r_theta']:.2f} r_A={c['r_A']:.2f} (predicted {c['e_max_mm']:.4f} mm); "
                f"equal resolution n={e['n']:.2f} r={e['r_w']:.2f} (predicted {e['e_max_mm']:.4f} mm, "
                f"{e['e_max_mm'] / c['e_max_mm']:.3f}x)")
    else:
        with _progress(20, "measuring") as bar:
            res = O.optimise_tolerance(ws, model, tol, n_random, seed, n_cap=max_n, progress=bar.update)
        rows = O.candidate_table(model, res["candidates"], res["measured"], tolerance_mm=tol, image_bytes=image)
        best = res["best"]
        head = f"tolerance {tol:g} mm: smallest measured configuration meeting it"
    notes[best] = (notes.get(best, "") + "; " if best in notes else "") + "CHOSEN"
    for r in rows:
        r["note"] = notes.get((r["n"], r["r_w"], r["r_theta"], r["r_A"]), "")
    model_line = (f"model: e = {model.C:.4g} n^{model.b:.3f} + {model.k_w:.4g} 2^-r_w + "
                  f"{model.k_theta:.4g} 2^-r_theta + {model.k_A:.4g} 2^-r_A / n  (mm)")
    if fmt == "json":
        import json
        text = json.dumps({"summary": head, "model": model.to_dict(), "chosen": list(best),
                           "candidates": rows}, indent=1) + "\n"
    else:
        text = render(rows, fmt, COLUMNS, title=(head + "\n" + model_line) if fmt == "table" else None)
    if table_out:
        O.write_table(ws, best, table_out)
    emit(text, out)
