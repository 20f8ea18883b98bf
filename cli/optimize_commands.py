"""``fpsom optimize``: the best split of a storage budget, or the smallest table for a tolerance (section 5)."""
from __future__ import annotations

import click

from firmware_model.targets import DEFAULT as DEFAULT_TARGET, names as target_names

from .app import cli, fail
from .options import kinds_help, optimised_kinds, output_file, output_options, pose_options, pose_provenance, pose_set, \
    progress, protocol_options, redundancy_options, redundant_kind, workspace_options
from .output import emit, render, render_tables
from .schema import provenance
from .units import Quantity, angle_help, length_help, memory_help


@cli.command()
@click.option("--budget", type=Quantity("memory", positive=True), default=None,
              help=memory_help("Storage budget: the flash image bytes."))
@click.option("--tolerance", type=Quantity("length", positive=True), default=None,
              help=length_help("Required maximum Cartesian error, e.g. 0.2mm or 150um."))
@click.option("--max-n", type=click.IntRange(2, 1000), default=128, show_default=True,
              help="Largest n the tolerance search measures (the cap for an unattainable tolerance).")
@click.option("--write-table", "table_out", default=None, callback=output_file,
              help="Also build and save the chosen table to FILE (.npz).")
@click.option("--quick-model", is_flag=True, help="Fit the error model on a smaller grid (faster, coarser).")
@click.option("--layout", type=click.Choice(["bitpacked", "words", "native"]), default="bitpacked",
              show_default=True, help="Flash layout for the image-bytes column (firmware_model.memory).")
@click.option("--word-bits", type=click.Choice(["8", "16", "32"]), default="32", show_default=True,
              help="Word size of the bitpacked and words layouts, bits.")
@click.option("--count-code", is_flag=True,
              help="Count the measured .text of the lookup and conversions (the --target's compiler, -Os) in the budget.")
@click.option("--target", type=click.Choice(target_names()), default=DEFAULT_TARGET,
              show_default=True, help="Core whose code size --count-code measures, and (with --kinds) whose "
                                      "instructions per lookup are counted (firmware_model.targets).")
@click.option("--no-model-cache", is_flag=True, help="Refit the error model instead of reading the on-disk cache.")
@click.option("--kinds", "kinds_text", default=None,
              help=kinds_help("the kinds the optimiser chooses among [default: every one], ranked by flash bytes "
                              "(the bitpacked/32 image; a budget: by e_max), with the --target's instructions per lookup "
                              "(native layout) beside them. --kinds llm: the paper's table alone, by its own "
                              "optimiser (5.3) and its candidate table (--layout, --count-code, --max-n)."))
@click.option("--max-instructions", type=click.IntRange(1, None), default=None, metavar="K",
              help="Only tables whose lookup takes at most K instructions on --target (the certified worst case "
                   "of firmware_model.wcet, else the largest measured count; native layout), shown in an instructions column.")
@click.option("--plot", "plot_path", default=None, help="Write e_max against flash bytes of each kind (PNG; not with "
              "--kinds llm).")
@click.option("--orientation-tolerance", "orientation_tolerance", type=Quantity("angle", positive=True), default=None,
              help=angle_help("With --pose --tolerance: required certified orientation error, e.g. 0.05deg."))
@pose_options(sampled=True)
@redundancy_options
@workspace_options
@protocol_options
@output_options
def optimize(budget, tolerance, max_n, table_out, quick_model, layout, word_bits, count_code, target,
             no_model_cache, ws, n_random, seed, fmt, out, kinds_text, plot_path, max_instructions,
             orientation_tolerance, pose, r_R, wrist_branch, singular_band, n_poses, orientations, cone, approach,
             joints, prefer, obstacle, gain):
    """Optimal n, r_w, r_theta, r_A for a budget, or the smallest storage meeting a tolerance.

    A budget counts the flash image: the layout's image bytes plus the search index (0 for the
    grid search of a converged table), and with --count-code the code; over budget is never feasible.
    With --pose: --tolerance constrains the certified tool-point error of the six-joint lookup
    (the position table's certificate plus the wrist's share) and --orientation-tolerance its
    certified orientation error; the chosen table's pose errors (sampled over --poses poses,
    and certified) are shown (docs/pose.md).  With --joints naming more joints than three (a
    redundant arm, docs/redundancy.md) the paper's optimiser runs over the k-joint tables of the
    criterion (--prefer, --obstacle, --gain; as fpsom build): (5.1) over k, each candidate built,
    measured and certified.
    """
    from firmware_model.budget import FlashCost
    from fixedpoint_som.optimum import find_optimum, fit_model, model_fit_ticks, optimum_steps
    from fixedpoint_som.table import build_table
    if (budget is None) == (tolerance is None):
        fail("give exactly one of --budget or --tolerance")
    budget_b = budget                                            # bytes (cli.units)
    tol = tolerance * 1e3 if tolerance is not None else None     # the library takes mm
    kinds = optimised_kinds(kinds_text)
    if joints is not None or any(v is not None for v in (prefer, obstacle, gain)):
        from fixedpoint_som.kinds import DEFAULT_KIND, get_kind
        plain = get_kind(DEFAULT_KIND)
        if kinds_text is not None and kinds is not None:
            fail(f"--joints: a table of more joints than three is the paper's table (--kinds {DEFAULT_KIND})")
        ws, resolved = redundant_kind(ws, plain, joints, prefer, obstacle, gain)
        if resolved is not plain:     # (the options it does not use are refused by cli.modes)
            extra = {"redundancy": {"joints": [i + 1 for i in ws.arm.table_joint_indices],
                                    "criterion": getattr(resolved.crit, "name", "user"), "gain": resolved.gain}}
            _optimize_kinds([resolved], budget_b, tol, quick_model, ws, n_random, seed, fmt, out, table_out, None,
                            max_instructions, target, extra_provenance=extra)
            return
    if kinds is None and max_instructions is not None:     # the constraint is checked by the kinds' optimiser
        from fixedpoint_som.kinds import parse_kinds
        kinds = parse_kinds(kinds_text)
    if pose:   # the kinds' optimiser under the pose's certified errors: fixedpoint_som.pose.pose_optimum
        import math
        from fixedpoint_som.kinds import parse_kinds
        kinds = kinds if kinds is not None else parse_kinds(kinds_text)
        pose_args = {"pose_set": pose_set(r_R, wrist_branch, singular_band, seed, n_poses, orientations, cone,
                                          approach),
                     "orientation_tolerance_deg": (math.degrees(orientation_tolerance)
                                                   if orientation_tolerance is not None else None),
                     "provenance": pose_provenance(r_R, wrist_branch, singular_band, n_poses, orientations, cone,
                                                   approach)}
        _optimize_kinds(kinds, budget_b, tol, quick_model, ws, n_random, seed, fmt, out, table_out, plot_path,
                        max_instructions, target, pose_args)
        return
    if kinds is not None:
        _optimize_kinds(kinds, budget_b, tol, quick_model, ws, n_random, seed, fmt, out, table_out, plot_path,
                        max_instructions, target)
        return
    if plot_path:
        fail("--plot compares kinds: not with --kinds llm")
    flash = FlashCost(ws, layout, int(word_bits), count_code, target)

    def image(c):
        return flash(c)["image_bytes"]
    with progress(model_fit_ticks(quick_model), "fitting the error model") as bar:
        model = fit_model(ws, n_random, seed, quick_model, progress=bar.update, cache=not no_model_cache)
    steps = optimum_steps(model, budget_b, tol, n_cap=max_n, cost=flash.bytes)
    with progress(steps, "measuring candidates" if budget_b is not None else
                  "measuring candidates (at most; stops at the first that meets the tolerance)") as bar:
        opt = find_optimum(ws, model, budget_b, tol, n_random, seed, n_cap=max_n, image_bytes=image,
                           progress=bar.update, cost=flash.bytes)
    prov = provenance(ws=ws, seed=seed, n_random=n_random, quick_model=quick_model)
    if fmt == "json":   # the candidates as a table, beside the summary, the fitted model and the choice
        import math
        doc = opt.to_dict()
        cands = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
                 for r in doc.pop("candidates")]
        text = render_tables({"candidates": cands}, fmt, prov, columns={"candidates": opt.COLUMNS}, extra=doc)
    else:
        text = render(opt.rows, fmt, opt.COLUMNS, title=opt.title() if fmt == "table" else None,
                      provenance=prov if fmt == "csv" else None)
    if table_out:   # certified now: the certificate travels in the table file (fpsom info, export-c)
        from fixedpoint_som.certify import save_certified
        n, rw, rth, ra = opt.best
        from fixedpoint_som.kinds import DEFAULT_KIND, get_kind
        from fixedpoint_som.measure import PROTOCOL_VERSION
        rec = save_certified(build_table(ws, *opt.best), table_out, get_kind(DEFAULT_KIND).certify, PROTOCOL_VERSION)
        click.echo(f"wrote {table_out}: n={n} (N={n ** 3}), r_w={rw} r_theta={rth} r_A={ra}, "
                   f"certified e_bound {rec['e_bound_mm']:.6g} mm", err=True)
    emit(text, out)


def _optimize_kinds(kinds, budget_b, tol, quick_model, ws, n_random, seed, fmt, out, table_out, plot_path,
                    max_instructions=None, target=None, pose_args=None, extra_provenance=None):
    """``optimize`` over several kinds: fixedpoint_som.optimum.kinds.choose_kind, the best row of each kind
    (with ``pose_args``: fixedpoint_som.pose.pose_optimum, the chosen row with its pose errors;
    ``extra_provenance``: more provenance fields, e.g. a k-joint table's joints and criterion)."""
    from firmware_model.kinds import lookup_instructions, worst_instructions
    from firmware_model.targets import get as get_target
    from firmware_model.toolchain import ToolMissing
    from fixedpoint_som.optimum.kinds import choose_kind

    def instructions(tb):
        try:
            return lookup_instructions(tb, target=target)
        except ToolMissing:
            return "n/a"

    def worst(tb):
        try:
            return worst_instructions(tb, target)
        except ToolMissing as exc:
            fail(f"--max-instructions counts the lookup on {target}: {str(exc).splitlines()[0]}")
    if pose_args is None:
        with progress(len(kinds), "optimising each kind") as bar:
            res = choose_kind(ws, kinds, budget_b, tol, n_random, seed, quick_model, instructions,
                              progress=bar.update, max_instructions=max_instructions, worst_instructions=worst)
    else:
        import contextlib
        from fixedpoint_som.pose import pose_optimum

        @contextlib.contextmanager
        def per_round(r):
            with progress(len(kinds), "optimising each kind" + (f" (round {r}: a lower position tolerance)"
                                                                 if r > 1 else "")) as bar:
                yield bar.update
        res = pose_optimum(ws, kinds, budget_b, tol, pose_args["orientation_tolerance_deg"], n_random, seed,
                           quick_model, instructions, round_progress=per_round, pose_set=pose_args["pose_set"])
    cols = ["kind", "n", "r_w", "r_theta", "r_A", "storage_bits", "image_bytes", "e_max_mm", "e_bound_mm", "target_instructions",
            "note"]
    if max_instructions is not None:
        cols[-1:-1] = ["instructions", "certified"]
    if pose_args is not None:
        from fixedpoint_som.pose import POSE_BOUND_COLUMNS, POSE_ROW_COLUMNS
        cols[-1:-1] = list(POSE_ROW_COLUMNS + POSE_BOUND_COLUMNS)
    rows = res["rows"] if fmt == "table" else [   # typed: an instruction count not measured is null, not "n/a"
        {k: None if v == "n/a" else v for k, v in r.items()} for r in res["rows"]]
    what = f"budget {budget_b:g} bytes" if budget_b is not None else f"tolerance {tol:g} mm"
    extra = {}
    if pose_args is not None:
        o = pose_args["orientation_tolerance_deg"]
        what = (what if tol is None else f"certified tool-point tolerance {tol:g} mm"
                + (f", orientation {o:g} deg" if o is not None else ""))
        extra = {**pose_args["provenance"], "position_tolerance_mm": res["position_tolerance_mm"],
                 "rounds": res["rounds"], "pose_met": res["pose_met"]}
    c = res["chosen"]
    prov = provenance(c["kind"] if c is not None else None, ws=ws, seed=seed, n_random=n_random,
                      quick_model=quick_model, target=what, kinds=[k.name for k in kinds], **extra,
                      **(extra_provenance or {}))
    if fmt == "json":
        text = render_tables({"kinds": rows, "measured": res["measured"]}, fmt, prov,
                             columns={"kinds": cols[:-1] + ["met", "note"]}, extra={"target": what, **extra})
    else:
        text = render(rows, fmt, cols, provenance=prov if fmt == "csv" else None,
                      title=(f"{what}: each kind optimised by its own model, measured, "
                             + ("ranked by flash bytes" if tol is not None else "ranked by e_max")
                             + f"; bytes = bitpacked/32 image, {get_target(target).title} instructions per lookup "
                             + "(native layout); "
                             + (f"at most {max_instructions} instructions per lookup on {target} (worst case; "
                                "certified: the wcet model's); " if max_instructions is not None else "")
                             + (f"chosen: {c['kind']}" if c is not None else "no kind meets it")
                             + (f"; position tolerance {res['position_tolerance_mm']:.6g} mm after {res['rounds']} "
                                f"round(s), pose {'met' if res['pose_met'] else 'NOT met'}"
                                if pose_args is not None and tol is not None else ""))
                      if fmt == "table" else None)
    if plot_path:
        from reproduce.kinds import plot_pareto
        plot_pareto(res["measured"], plot_path, target_mm=tol, budget_bytes=budget_b)
    pose_failed = pose_args is not None and not res["pose_met"]
    if table_out:
        if c is None or pose_failed:
            fail("no kind meets the target: no table written" if c is None else
                 f"{res['pose_note']}: no table written")
        from fixedpoint_som.certify import save_certified
        from fixedpoint_som.measure import PROTOCOL_VERSION
        kind = next(k for k in kinds if k.name == c["kind"])
        tb = kind.build(ws, c["n"], c["r_w"], c["r_theta"], c["r_A"] or 2)
        rec = save_certified(tb, table_out, kind.certify, PROTOCOL_VERSION)
        click.echo(f"wrote {table_out}: {kind.describe_build(tb, c['n'])}, certified e_bound "
                   f"{rec['e_bound_mm']:.6g} mm", err=True)
    emit(text, out)
    if c is None:
        fail(f"no kind meets the {what}")
    if pose_failed:
        fail(res["pose_note"])
