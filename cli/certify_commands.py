"""``fpsom certify``: the certified maximum error of a table over its whole cube (docs/certify.md)."""
from __future__ import annotations

import click

from .app import cli
from .options import load, output_file, output_options, progress
from .output import emit_tables
from .schema import provenance


@cli.command()
@click.argument("table_file", metavar="TABLE")
@click.option("--cells", is_flag=True, help="List every neuron's certified bound (default: the worst ones).")
@click.option("--worst", type=click.IntRange(0, 10 ** 9), default=10, show_default=True,
              help="How many of the worst cells to list (without --cells).")
@click.option("--gap", type=click.FloatRange(0.0, 10.0), default=0.03, show_default=True,
              help="Refine boxes while their bound exceeds (1 + gap) x the largest error found (effort only).")
@click.option("--write", "table_out", default=None, callback=output_file, metavar="OUT.npz",
              help="Also write the table with this certificate in its file (fpsom info shows it; export-c writes "
                   "NAME_E_BOUND_M from it).  OUT may be TABLE itself.")
@output_options
def certify(table_file, cells, worst, gap, table_out, fmt, out):
    """Certify an upper bound of the error over every position of the cube, per cell and in all.

    The bound covers every real sensor position (through the code it rounds to), the exact
    integer lookup (winner, rounding, saturation) and the arm's forward kinematics; the
    largest error a search found (a real code) is printed beside it.
    """
    from fixedpoint_som.certify import certificate_record
    from fixedpoint_som.certify.bound import MAX_LEVELS
    from fixedpoint_som.kinds import kind_of
    from fixedpoint_som.measure import PROTOCOL_VERSION
    tb = load(table_file)
    kind = kind_of(tb)
    with progress(MAX_LEVELS, f"certify: refinement levels (at most {MAX_LEVELS}; stops once the bound is within "
                              f"the gap)") as bar:
        cert = kind.certify(tb, gap=gap, progress=lambda *level: bar.update(1))
    row, rows = kind.certificate_report(tb, cert, cells, worst)
    if table_out:
        from fixedpoint_som.table import save_table
        save_table(tb, table_out, certificate=certificate_record(tb, cert, PROTOCOL_VERSION))
        click.echo(f"wrote {table_out} with its certificate: e_bound {cert.bound * 1e3:.6g} mm", err=True)
    if fmt != "table":   # typed values: the lattice and the code as lists, n as in evaluate
        cubic = len(set(tb.shape)) == 1
        row = {"n": tb.shape[0] if cubic else None, "shape": list(tb.shape),
               **{k: v for k, v in row.items() if k != "n"}}
        row["worst_code"] = [int(v) for v in str(row["worst_code"]).split(",")]
    title = ("every cell" if cells else f"the {len(rows)} worst cells") + ": certified bounds"
    emit_tables({"certificate": row, "cells": rows}, fmt, provenance(table=tb, gap=gap), out,
                titles={"cells": title})
