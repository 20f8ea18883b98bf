"""``fpsom reproduce``: the whole paper regenerated, with REPORT.md beside the paper's numbers."""
from __future__ import annotations

import os

import click

from .app import cli
from .options import progress, workspace_options


@cli.command()
@click.option("-o", "--output", "out", default="reproduce", show_default=True,
              help="Output directory (REPORT.md, PNG figures, JSON data).")
@click.option("--quick", is_flag=True, help="Smaller measurement sets (5000 random test points, smaller grids): "
              "2.5 min instead of 12 min on a loaded shared 2-core host once the kernels are compiled; the "
              "first run also compiles them.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of every random choice.")
@click.option("--workers", type=click.IntRange(0, 64), default=0, show_default=True,
              help="Processes running independent sections side by side (0: one per core; 1: this process). "
              "The same files, byte for byte, for any number.")
@workspace_options
def reproduce(out, quick, seed, workers, ws):
    """Regenerate every table and figure of the paper into DIR (PNGs and REPORT.md)."""
    from reproduce.report import reproduce as run, sections_for, ticks
    with progress(ticks(quick), "reproduce") as bar:
        files = run(out, ws, quick=quick, seed=seed, progress=bar.update, sections=sections_for(ws),
                    workers=workers or os.cpu_count() or 1)
    click.echo(f"wrote {len(files)} files to {out}/: " + ", ".join(sorted(files)), err=True)
