"""``fpsom export-c`` and ``fpsom ranges``: the table as C99 for a microcontroller."""
from __future__ import annotations

import click

from firmware_model.targets import names as target_names

from .app import cli, fail
from .options import load, output_options, refuse_unused, table_arm_option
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
              help="Exact search: bucket edge 2^k codes (default: at most N buckets). Smaller: faster, larger index.")
@click.option("--acc-bits", type=click.Choice(["32", "64"]), default="64", show_default=True, help=ACC_HELP)
@click.option("--golden", type=click.IntRange(1, 1_000_000), default=512, show_default=True,
              help="Number of golden vectors written to NAME_golden.h.")
@click.option("--no-accuracy", is_flag=True, help="Do not measure e_max for the header (faster).")
@click.option("--wcet", "wcet_targets", default=None, metavar="TARGETS",
              help="Count the lookup's instructions in qemu on these targets (comma-separated, or 'all': "
                   f"{', '.join(target_names())}) and write the worst case over every input code into the header "
                   "as NAME_WCET_INSTR_<TARGET>.")
@table_arm_option
def export_c(table_file, out_dir, name, layout, word_bits, search, index_shift, acc_bits, golden, no_accuracy,
             wcet_targets, arm_name):
    """Write TABLE as C99: NAME.h, NAME.c, NAME_golden.h and NAME_test.c in DIR.

    Prints the image and search-index bytes next to formula (5.1), the integer types the
    range analysis chose and, for every int64, which intermediate needs it and why.
    """
    from firmware_model.codegen import table_accuracy
    from firmware_model.kinds_export import export_for   # chooses by the table's kind
    tb = load(table_file, arm_name)
    vertex = getattr(tb, "kind", "llm") != "llm"
    if vertex:
        refuse_unused(f"with a {tb.kind} table (no winner search; its header carries no e_max)", "search",
                      "index_shift", "no_accuracy")
    ex = export_for(tb, name, layout=layout, word_bits=int(word_bits), search=search, acc_bits=int(acc_bits),
                    golden=golden, index_shift=index_shift)
    if not vertex and ex.index is None:
        refuse_unused(f"with the {ex.plan.search} search this table takes (--search auto: grid on a regular "
                      f"lattice; --index-shift sizes the exact search's index)", "index_shift")
    if tb.workspace.arm is None and not no_accuracy:
        fail(f"{table_file} has no arm (learned from a log without --arm): the header's measured e_max needs one; "
             f"give --no-accuracy")
    acc = None if no_accuracy or getattr(tb, "kind", "llm") != "llm" else table_accuracy(tb)
    if acc is not None:
        ex.set_accuracy(acc)
    costs = _instruction_counts(ex, wcet_targets, vertex) if wcet_targets else []
    paths = ex.write(out_dir)
    if getattr(tb, "kind", "llm") != "llm":
        click.echo(f"wrote {', '.join(paths)}")
        click.echo(f"image: {ex.image_bytes} bytes ({ex.describe()})")
        click.echo(f"(5.1)'s counterpart: {ex.image.formula_bits} bits = {ex.formula_bytes:g} bytes; "
                   f"image / formula = {ex.image_bytes / ex.formula_bytes:.4f}")
        return
    lay = ex.lay
    click.echo(f"wrote {', '.join(paths)}")
    click.echo(f"image: {ex.image_bytes} bytes ({lay.describe()})")
    if ex.index is not None:
        ix = ex.index
        click.echo(f"search index: {ex.index_bytes} bytes ({ix.n_buckets} buckets of 2^{ix.shift} codes, "
                   f"{ix.mean_candidates:.2f} candidates per bucket on average, at most {ix.max_candidates})")
    else:
        click.echo(f"search: {ex.plan.search}, no index (0 bytes)")
    click.echo(f"flash (image + index): {ex.flash_bytes} bytes")
    click.echo(f"formula (5.1): {lay.formula_bits} bits = {ex.formula_bytes:g} bytes; "
               f"image / formula = {ex.image_bytes / ex.formula_bytes:.4f}")
    rows = ", ".join(f"row {i + 1}: int{r.bits}" for i, r in enumerate(ex.plan.rows))
    click.echo(f"accumulators: {rows} (|d| <= {ex.plan.max_d} position LSB)")
    for what, why in ex.plan.wide:
        click.echo(f"int64 needed: {what}: {why}")
    if acc is not None:
        click.echo(f"e_max: {acc['e_max_mm']:.6g} mm ({acc['protocol']})")
    from firmware_model.wcet import describe
    for r in costs:
        click.echo(f"instructions per lookup, {describe(r)}")


def _instruction_counts(ex, text, vertex):
    """``--wcet``: firmware_model.wcet.certify_all on the named targets, written into the header."""
    from firmware_model.toolchain import ToolError, ToolMissing
    from firmware_model.wcet import annotate_header, certify_all
    if vertex:
        fail("--wcet: the worst-case count is modelled for the winner-search lookup only, not a vertex kind")
    names = list(target_names()) if text.strip() == "all" else [v.strip() for v in text.split(",") if v.strip()]
    bad = [n for n in names if n not in target_names()]
    if bad or not names:
        fail(f"--wcet: unknown target {', '.join(bad) or repr(text)}; choose {', '.join(target_names())} or all")
    try:
        costs = certify_all(ex, names)
    except (ToolMissing, ToolError) as exc:
        fail(f"--wcet: {str(exc).splitlines()[0]}")
    annotate_header(ex, costs)
    return costs


@cli.command("ranges")
@click.argument("table_file", metavar="TABLE")
@click.option("--search", type=click.Choice(C_SEARCHES), default="auto", show_default=True, help=C_SEARCH_HELP)
@click.option("--acc-bits", type=click.Choice(["32", "64"]), default="64", show_default=True, help=ACC_HELP)
@output_options
def ranges(table_file, search, acc_bits, fmt, out):
    """Worst-case bound and C type of every intermediate of the lookup of TABLE."""
    from firmware_model.ranges import analyse, describe
    tb = load(table_file)
    if getattr(tb, "kind", "llm") != "llm":
        refuse_unused(f"with a {tb.kind} table (it indexes its cell directly: no winner search)", "search")
    prov = provenance(table=tb, search=search, acc_bits=int(acc_bits))
    if getattr(tb, "kind", "llm") != "llm":
        from firmware_model.kinds_export import describe_plan, vertex_plan
        emit(render(_code_columns(describe_plan(vertex_plan(tb, int(acc_bits)))), fmt, provenance=prov,
                    title=f"{tb.kind} lookup intermediates (up to int{acc_bits}_t)" if fmt == "table" else None), out)
        return
    plan = analyse(tb, search, int(acc_bits))
    emit(render(_code_columns(describe(plan)), fmt, provenance=prov,
                title=f"lookup intermediates ({search} search, up to int{acc_bits}_t)" if fmt == "table" else None),
         out)


def _code_columns(rows):
    """The range analysis's min/max under the schema's names: integers in the C code (min_code, max_code)."""
    names = {"min": "min_code", "max": "max_code"}
    return [{names.get(k, k): v for k, v in r.items()} for r in rows]

