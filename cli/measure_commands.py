"""``fpsom sweep``, ``fit-la`` and ``path``: measurements over many configurations or along a path."""
from __future__ import annotations

import click

from .app import cli, fail
from .options import (LATTICE_HELP, kinds_help, lattice, optional_bits, output_options, parse_kind_list, pose_options,
                      pose_provenance, pose_set, progress, protocol_options, redundancy_options, redundant_kind, sizes,
                      sizes_options, triple, workspace_options)
from .output import emit, emit_tables, render, render_tables
from .schema import provenance
from .units import vector_help

# sweep's and fit-la's --sizes are lists of single numbers n (an n^3 lattice each): every sweep row,
# its results-store key and the fit lg e = a + b lg n (4.3) take one n per configuration; -n is one lattice.


@cli.command()
@sizes_options("10:40:10", "Lattice sizes n (an n^3 lattice each):")
@click.option("--rw", "rw_range", default="12:16:4", show_default=True,
              help="Bits per position coordinate r_w (2..32): a range as for --sizes.")
@click.option("--rth", "rth_range", default="12:16:4", show_default=True,
              help="Bits per joint angle r_theta (2..32): a range as for --sizes.")
@click.option("--rA", "ra_range", default="12:16:4", show_default=True,
              help="Bits per gain coefficient r_A (2..32): a range as for --sizes.")
@workspace_options
@protocol_options
@click.option("--layout", type=click.Choice(["bitpacked", "words", "native"]), default=None,
              help="Also give the flash image bytes in this memory layout (column image_bytes).")
@click.option("--word-bits", type=click.Choice(["8", "16", "32"]), default="32", show_default=True,
              help="Word size for --layout bitpacked/words.")
@click.option("--bound", is_flag=True,
              help="Also the certified bound over the whole cube per row, e_bound_mm (docs/certify.md; seconds a row).")
@output_options
@click.option("--store", "store_path", default=None,
              help="Results store (SQLite) [default: OUTPUT.sqlite next to -o; a temporary one for stdout].")
@click.option("--resume", is_flag=True, help="Continue an interrupted sweep from its (existing) store.")
@click.option("--workers", type=click.IntRange(0, 4096), default=1, show_default=True,
              help="Local worker processes (0: one per core).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="Run on local processes or on a Dask distributed cluster (--scheduler).")
@click.option("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://10.0.0.5:8786.")
@click.option("--chip", "chip", type=click.Choice(["nm500", "cm1k", "ideal"]), default=None,
              help="Also give chips, cycles/lookup and the errors on this neuron chip (docs/chip.md).")
@click.option("--chip-distance", type=click.Choice(["l2", "l1", "linf"]), default=None,
              help="The chip's distance [default: the preset's first].")
@click.option("--kind", "kinds_text", default="llm", show_default=True,
              help=kinds_help("with more than the paper's table the rows carry a kind column; a vertex kind's rows "
                              "are computed in this process (stored and resumed like the llm rows)."))
@pose_options(sampled=True)
@redundancy_options
def sweep(sizes_text, n_one, rw_range, rth_range, ra_range, ws, n_random, seed, layout, word_bits, bound, fmt, out,
          store_path,
          resume, workers, executor, scheduler, chip, chip_distance, kinds_text, pose, r_R, wrist_branch,
          singular_band, n_poses, orientations, cone, approach, joints, prefer, obstacle, gain):
    """Measure e_max next to the storage (5.1) for every configuration of a grid.

    Each finished configuration is committed to a results store; running the
    same sweep again (or with --resume) computes only the missing rows.  With --pose: each row
    also gives the tool-point (mm) and orientation (deg) errors over --poses poses of the cube x
    the orientation set (worst-case candidates included; seeded by --seed), and with --bound
    their certified counterparts (docs/pose.md); computed in this process, not stored.  With
    --joints naming more joints than three (docs/redundancy.md) each row is the converged k-joint
    table of the criterion (--prefer, --obstacle; as fpsom build), computed in this process.
    """
    from fixedpoint_som.sweep import ROW_FIELDS, configurations, parse_range, range_of_bits
    from fixedpoint_som.sweep import sweep_rows
    if chip:  # refused before the sweep runs: a distance the chip does not compute
        from firmware_model.chip import check_distance
        check_distance(chip, chip_distance)
    cfgs = configurations(sizes(sizes_text, n_one), parse_range(rw_range, "--rw", range_of_bits),
                          parse_range(rth_range, "--rth", range_of_bits), parse_range(ra_range, "--rA", range_of_bits))
    from fixedpoint_som.kinds import KINDS
    order = list(KINDS.values())
    kinds = sorted(parse_kind_list(kinds_text, "--kind"), key=order.index)   # rows in the registry's order
    if chip:   # firmware_model.chip: the paper's table on a neuron chip
        from firmware_model.chip import CHIP_KINDS
        others = [k.name for k in kinds if k.name not in CHIP_KINDS]
        if others:
            fail(f"--chip models the paper's table on a neuron chip: it takes --kind {','.join(CHIP_KINDS)} only, "
                 f"not {', '.join(others)}")
    redundancy = {}
    if len(kinds) == 1:       # --joints: the k-joint kind of the criterion (cli.options.redundant_kind)
        plain = kinds[0]
        ws, kinds[0] = redundant_kind(ws, plain, joints, prefer, obstacle, gain)
        if kinds[0] is not plain:
            for flag, value in (("--layout", layout), ("--chip", chip), ("--pose", pose)):
                if value:
                    fail(f"{flag} is not used with --joints naming more joints than three (it models a table of "
                         f"three joints)")
            redundancy = {"redundancy": {"joints": [i + 1 for i in ws.arm.table_joint_indices],
                                         "criterion": getattr(kinds[0].crit, "name", "user"), "gain": kinds[0].gain}}
    elif any(v is not None for v in (joints, prefer, obstacle, gain)):
        fail("--joints, --prefer, --obstacle and --gain take one kind, the paper's table (--kind llm)")
    tagged = len(kinds) > 1 or any(k.kind_column for k in kinds)   # rows of several kinds carry a kind column
    rows = []
    for k in kinds:   # each kind's rows: fixedpoint_som.sweep (same store, each kind its own context)
        with progress(len(cfgs), "sweep" if len(kinds) == 1 else f"sweep {k.name}") as bar:
            mine = sweep_rows(ws, cfgs, n_random, seed, out, store_path, resume, executor, workers, scheduler,
                              progress=bar.update, note=lambda m: click.echo(m, err=True), kind=k)
        if bound and mine:  # fixedpoint_som.certify: the certified maximum error beside the sampled e_max
            from fixedpoint_som.sweep import with_bounds
            with progress(len(mine), "certify") as bar:
                mine = with_bounds(ws, mine, k, progress=bar.update)
        if pose and mine:  # fixedpoint_som.pose: the six-joint lookup's errors of each configuration
            from fixedpoint_som.pose import with_pose_columns
            with progress(len(mine), "pose" if len(kinds) == 1 else f"pose {k.name}") as bar:
                mine = with_pose_columns(ws, mine, k, bound=bound, progress=bar.update,
                                         **pose_set(r_R, wrist_branch, singular_band, seed, n_poses, orientations,
                                                    cone, approach))
        if layout:  # firmware_model: one image-bytes rule for every kind; n/a: a layout the kind's C does not read
            from firmware_model.kinds import firmware_kind
            fk = firmware_kind(k.name)
            for row in mine:
                row["image_bytes"] = (fk.image_bytes(row["n"], row["r_w"], row["r_theta"], row["r_A"] or 0, layout,
                                                     int(word_bits)) if layout in fk.layouts else "n/a")
        rows += [{"kind": k.name, **r} for r in mine] if tagged else mine
    if chip:  # firmware_model.chip: the same rows on a neuron chip
        from firmware_model.chip import SWEEP_COLUMNS, sweep_chip_columns
        rows = sweep_chip_columns(ws, rows, chip, n_random, seed, chip_distance)
    from fixedpoint_som.pose import POSE_BOUND_COLUMNS, POSE_ROW_COLUMNS
    emit(render(rows, fmt, (("kind",) if tagged else ()) + tuple(ROW_FIELDS) + (("e_bound_mm",) if bound else ())
                + ((POSE_ROW_COLUMNS + (POSE_BOUND_COLUMNS if bound else ())) if pose else ())
                + (("image_bytes",) if layout else ())
                + (SWEEP_COLUMNS if chip else ()), provenance=provenance(ws=ws, seed=seed, n_random=n_random,
                                                                         **redundancy,
                                                          **(pose_provenance(r_R, wrist_branch, singular_band, n_poses,
                                                                             orientations, cone, approach)
                                                             if pose else {}))), out)


@cli.command("fit-la")
@sizes_options("4,6,8,11,16,23,32,45,64", "Lattice sizes n (an n^3 lattice each) to fit over:")
@workspace_options
@protocol_options
@output_options
def fit_la(sizes_text, n_one, ws, n_random, seed, fmt, out):
    """Measure e^LA over a range of n and fit lg e = a + b lg n (4.3, 4.4)."""
    from fixedpoint_som.measure import fit_la as run_fit
    ns = sizes(sizes_text, n_one)
    with progress(len(ns), "e^LA") as bar:
        rows, fits = run_fit(ws, ns, n_random, seed, progress=bar.update)
    emit_tables({"measurements": rows, "fits": fits}, fmt, provenance(ws=ws, seed=seed, n_random=n_random), out,
                columns={"measurements": ["n", "N", "e_la_max_mm", "e_la_mean_mm", "e_la_rms_mm", "e_la_p99_mm"]},
                titles={"fits": "fit lg(e/mm) = a + b lg n (4.3); e = C n^b (4.4); first-order Taylor "
                                "predicts b = -2"})


@cli.command()
@click.option("-n", "--n", "n", default="10", show_default=True, help="Neurons per axis: " + LATTICE_HELP + ".")
@click.option("--from", "p_from", default=None, metavar="X,Y,Z",
              help=vector_help("Path start; default: a generic inset diagonal."))
@click.option("--to", "p_to", default=None, metavar="X,Y,Z", help=vector_help("Path end; required with --from."))
@click.option("--over", type=click.Choice(["cell", "piece"]), default="cell", show_default=True,
              help="Each neuron's maximum over its whole cell (the paper's Fig. 4b) or over the path's piece in it.")
@click.option("--samples", type=click.IntRange(2, 10000), default=None,
              help="Samples per visited cell, ends included: per axis with --over cell (default 9, so 9^3), "
                   "along the piece with --over piece (default 33).")
@click.option("--rw", "r_w", type=int, default=None, callback=optional_bits,
              help="With --rth and --rA: also apply these integer formats (bits, 2..32; only visited neurons "
                   "are built). Default: the unquantised table.")
@click.option("--rth", "r_theta", type=int, default=None, callback=optional_bits,
              help="Bits per joint angle (2..32), with --rw and --rA.")
@click.option("--rA", "r_A", type=int, default=None, callback=optional_bits,
              help="Bits per gain coefficient (2..32), with --rw and --rth.")
@workspace_options
@output_options
def path(n, p_from, p_to, over, samples, r_w, r_theta, r_A, ws, fmt, out):
    """Maximum error per neuron along a straight path through the cube (Fig. 4a/4b)."""
    from fixedpoint_som.measure import path_errors
    shape = lattice(n, "-n")
    if (p_from is None) != (p_to is None):
        fail("give both --from and --to, or neither")
    start = triple(p_from, "--from") if p_from else None
    end = triple(p_to, "--to") if p_to else None
    given = [v is not None for v in (r_w, r_theta, r_A)]
    if any(given) and not all(given):
        fail("give all three of --rw, --rth and --rA, or none")
    res = (r_w, r_theta, r_A) if all(given) else None
    samples = samples or (9 if over == "cell" else 33)
    rows = path_errors(ws, shape, start, end, samples, res, over=over)
    emit(render(rows, fmt, provenance=provenance(ws=ws, over=over, samples=samples,
                                                 resolutions=list(res) if res else None)), out)
