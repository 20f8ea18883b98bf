"""``fpsom export-c`` and ``fpsom ranges``: the table as C99 for a microcontroller."""
from __future__ import annotations

import click

from firmware_model.targets import names as target_names

from .app import cli, fail
from .options import load, output_options, pose_options, progress, refuse_unused, table_arm_option
from .output import emit, render
from .schema import provenance

# The C lookup's winner searches, each with the meaning it has in `evaluate --search`.
C_SEARCHES = ["auto", "grid", "exact", "brute"]
C_SEARCH_HELP = ("Winner search of the C lookup: grid = direct index + walk on a regular lattice, exact = a static "
                 "bucket index built now (brute force's winner, any table), brute = every prototype compared; "
                 "auto = grid on a lattice, else exact.")
ACC_HELP = "Widest integer the target may use, bits; 32 refuses tables that need int64."


def c_directory(path: str) -> str:
    """export-c's -o: a directory, new or existing; anything else already there is refused in a sentence."""
    import os
    if os.path.lexists(path) and not os.path.isdir(path):
        raise click.BadParameter(f"{path} exists and is not a directory: -o names the directory the C files are "
                                 f"written into (a new or an existing directory)")
    parent = os.path.dirname(os.path.abspath(path))
    while not os.path.lexists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise click.BadParameter(f"{path} cannot be made: {parent} is not a directory")
    return path


@cli.command("export-c")
@click.argument("table_file", metavar="TABLE")
@click.option("-o", "--output", "out_dir", required=True, callback=lambda ctx, param, v: c_directory(v),
              help="Directory to write the C files into (made if missing).")
@click.option("--name", default="fpsom_table", show_default=True,
              help="C identifier prefix: NAME.h, NAME.c, NAME_lookup().")
@click.option("--layout", type=click.Choice(["bitpacked", "words", "native"]), default="bitpacked",
              show_default=True, help="Memory image layout of the table arrays.")
@click.option("--word-bits", type=click.Choice(["8", "16", "32"]), default="32", show_default=True,
              help="Word size of the bitpacked and words layouts.")
@click.option("--search", type=click.Choice(C_SEARCHES), default="auto", show_default=True, help=C_SEARCH_HELP)
@click.option("--index-shift", type=click.IntRange(0, 31), default=None,
              help="Exact search: bucket edge 2^k codes (default: the coarsest index, from at most N buckets, whose "
                   "longest candidate list is at most 16). Smaller: faster, larger index.")
@click.option("--acc-bits", type=click.Choice(["32", "64"]), default="64", show_default=True, help=ACC_HELP)
@click.option("--golden", type=click.IntRange(1, 1_000_000), default=512, show_default=True,
              help="Number of golden vectors written to NAME_golden.h.")
@click.option("--no-accuracy", is_flag=True, help="Do not measure the largest error found for the header (faster).")
@click.option("--wcet", "wcet_targets", default=None, metavar="TARGETS",
              help="Count the lookup's instructions in qemu on these targets (comma-separated, or 'all': "
                   f"{', '.join(target_names())}) and write the worst case over every input code into the header "
                   "as NAME_WCET_INSTR_<TARGET>.")
@pose_options()
@table_arm_option
def export_c(table_file, out_dir, name, layout, word_bits, search, index_shift, acc_bits, golden, no_accuracy,
             wcet_targets, pose, r_R, wrist_branch, singular_band, arm_name):
    """Write TABLE (any kind) as C99: NAME.h, NAME.c, NAME_golden.h and NAME_test.c in DIR.

    The same API for every kind: NAME_lookup (raw codes), NAME_lookup_um (integer um),
    NAME_lookup_f (float metres; NAME_NO_FLOAT leaves it out), NAME_lookup_d (double,
    NAME_WITH_DOUBLE); NAME_E_BOUND_M when the table file carries a certificate.  Prints the
    image and search-index bytes next to formula (5.1) and the integer types the range
    analysis chose.  With --pose: also NAME_pose_lookup (tool-point and quaternion codes to six
    joint codes), NAME_pose_lookup_um and NAME_pose_lookup_f, with their golden vectors.
    """
    from firmware_model.codegen import NO_CERTIFICATE, Export, table_accuracy
    from firmware_model.kinds import firmware_kind
    tb = load(table_file, arm_name)
    fk = firmware_kind(tb)
    if not fk.searches:
        refuse_unused(f"with a {fk.name} table (it indexes its cell directly: no winner search)", "search",
                      "index_shift")
    pt = None
    if pose:
        import math
        from fixedpoint_som.pose import pose_table
        pt = pose_table(tb, r_R=r_R, branch=wrist_branch, singular_deg=math.degrees(singular_band))
    ex = Export(tb, name, layout=layout, word_bits=int(word_bits), search=search if fk.searches else "auto",
                acc_bits=int(acc_bits), golden=golden, index_shift=index_shift, pose=pt)
    if fk.searches and ex.index is None:
        refuse_unused(f"with the {ex.plan.search} search this table takes (--search auto: grid on a regular "
                      f"lattice; --index-shift sizes the exact search's index)", "index_shift")
    if tb.workspace.arm is None and not no_accuracy:
        fail(f"{table_file} has no arm (learned from a log without --arm): the header's measured error needs one; "
             f"give --no-accuracy")
    acc = None if no_accuracy else table_accuracy(tb)
    if acc is not None:
        ex.set_accuracy(acc)
    costs = _instruction_counts(ex, wcet_targets) if wcet_targets else []
    paths = ex.write(out_dir)
    click.echo(f"wrote {', '.join(paths)}")
    for line in ex.cli_lines():
        click.echo(line)
    if ex.pose is not None:
        click.echo(f"pose: {name}_pose_lookup (r_R = {r_R}, joints 4-6 at {pt.fmt.joints[0].bits} bits, branch "
                   f"{wrist_branch}), {ex.pose.golden_count + ex.pose.golden_f_count} golden poses")
    if acc is not None:
        click.echo(f"e_found: {acc['e_found_mm']:.6g} mm (largest error found, {acc['protocol']})")
        if acc["e_bound_mm"] is not None:
            click.echo(f"e_bound: {acc['e_bound_mm']:.6g} mm (certificate stored in {table_file})")
    if acc is None or acc["e_bound_mm"] is None:
        click.echo(f"note: {NO_CERTIFICATE}; the header has no {name.upper()}_E_BOUND_M", err=True)
    from firmware_model.wcet import describe, describe_pose
    for r in costs:
        click.echo(f"instructions per pose lookup, {describe_pose(r)}" if hasattr(r, "rest_worst")
                   else f"instructions per lookup, {describe(r)}")


def _instruction_counts(ex, text):
    """``--wcet``: firmware_model.wcet.certify_all on the named targets, written into the header (with the pose:
    the pose entry's too, firmware_model.wcet.certify_pose)."""
    from firmware_model.toolchain import ToolError, ToolMissing
    from firmware_model.wcet import annotate_header, annotate_pose_header, certify_all, certify_pose
    names = list(target_names()) if text.strip() == "all" else [v.strip() for v in text.split(",") if v.strip()]
    bad = [n for n in names if n not in target_names()]
    if bad or not names:
        fail(f"--wcet: unknown target {', '.join(bad) or repr(text)}; choose {', '.join(target_names())} or all")
    try:
        with progress(len(names) * (1 if ex.pose is None else 2),
                      "--wcet: counting the lookup's instructions on each target in qemu") as bar:
            costs = certify_all(ex, names, progress=bar.update)
            pose = []
            for c in costs if ex.pose is not None else []:
                pose.append(certify_pose(ex, c.target, lookup=c))
                bar.update(1)
    except (ToolMissing, ToolError) as exc:
        lines = str(exc).splitlines()
        full = [ln.split(": ", 1)[-1] for ln in lines if "overflowed by" in ln]   # the linker: the image is too big
        fail(f"--wcet: the program does not fit the target board's memory ({full[0]})" if full
             else f"--wcet: {lines[0]}")
    annotate_header(ex, costs)
    if pose:
        annotate_pose_header(ex, pose)
    return costs + pose


@cli.command("ranges")
@click.argument("table_file", metavar="TABLE")
@click.option("--search", type=click.Choice(C_SEARCHES), default="auto", show_default=True, help=C_SEARCH_HELP)
@click.option("--acc-bits", type=click.Choice(["32", "64"]), default="64", show_default=True, help=ACC_HELP)
@output_options
def ranges(table_file, search, acc_bits, fmt, out):
    """Worst-case bound and C type of every intermediate of the lookup of TABLE."""
    from firmware_model.kinds import firmware_kind
    tb = load(table_file)
    fk = firmware_kind(tb)
    if not fk.searches:
        refuse_unused(f"with a {fk.name} table (it indexes its cell directly: no winner search)", "search")
    prov = provenance(table=tb, search=search, acc_bits=int(acc_bits))
    title = (f"{fk.name} lookup intermediates" + (f" ({search} search" if fk.searches else " (")
             + f"{', ' if fk.searches else ''}up to int{acc_bits}_t)")
    emit(render(_code_columns(fk.plan_rows(tb, search, int(acc_bits))), fmt, provenance=prov,
                title=title if fmt == "table" else None), out)


def _code_columns(rows):
    """The range analysis's min/max under the schema's names: integers in the C code (min_code, max_code)."""
    names = {"min": "min_code", "max": "max_code"}
    return [{names.get(k, k): v for k, v in r.items()} for r in rows]

