"""``fpsom chip``: the table on a parallel neuron chip -- chips needed, cycles, errors -- beside a microcontroller."""
from __future__ import annotations

import click

from firmware_model.targets import DEFAULT as DEFAULT_TARGET, names as target_names

from .app import cli
from .options import load, output_options, protocol_options
from .output import emit, render
from .schema import provenance

PRESETS = ["nm500", "cm1k", "ideal"]
DISTANCES = ["l2", "l1", "linf"]
COLUMNS = ("preset", "distance", "N", "chips", "components", "component_bits", "r_w", "field_bits_per_unit",
           "unit_components_used", "cycles_per_lookup", "clock_mhz", "us_per_lookup", "cycles_per_learning_step",
           "e_max_mm", "e_bound_mm", "e_mean_mm", "target", "target_search", "target_instructions")


@cli.command("chip")
@click.argument("table_file", metavar="TABLE")
@click.option("--preset", type=click.Choice(PRESETS), default="nm500", show_default=True,
              help="The chip: NeuroMem NM500, CogniMem CM1K, or an ideal parallel chip.")
@click.option("--distance", type=click.Choice(DISTANCES), default=None,
              help="Per-unit distance [default: l1 on nm500/cm1k, l2 on ideal].")
@protocol_options
@click.option("--target", type=click.Choice(target_names()), default=DEFAULT_TARGET, show_default=True,
              help="Microcontroller whose instructions per lookup of the same table are counted beside the chip "
                   "(firmware_model.targets; needs its toolchain and qemu, n/a without).")
@click.option("--count/--no-count", default=True, show_default=True,
              help="Count the --target's instructions per lookup (--no-count: skip the qemu run).")
@output_options
def chip(table_file, preset, distance, n_random, seed, target, count, fmt, out):
    """TABLE on a neuron chip: chips, cycles and us per lookup, learning-step cycles, measured errors.

    One row, as `fpsom evaluate` prints one (JSON: provenance, columns and a list of one row).  Every phase's cycles are in
    the CSV and JSON (cycles_broadcast ... cycles_linear_4_1); the
    model and its sources: docs/chip.md.
    """
    from firmware_model.chip import CHIP_KINDS, chip_report
    from fixedpoint_som.kinds import require_kind
    tb = load(table_file)
    require_kind(tb, CHIP_KINDS, "fpsom chip")   # a neuron chip holds prototypes: the paper's table (docs/kinds.md)
    row = chip_report(tb, preset, distance, n_random=n_random, seed=seed, target=target, count=count)
    if fmt != "table":   # typed values: a count that is not there is null, never the string "n/a"
        row = {k: None if v in ("n/a", "unlimited") else v for k, v in row.items()}
    emit(render([row], fmt, COLUMNS if fmt == "table" else None,
                provenance=provenance(table=tb, seed=seed, n_random=n_random, preset=preset),
                title=f"{row['preset']} ({row['distance']}), cycles by phase: " + ", ".join(
                    f"{k[7:]} {row[k]}" for k in row if k.startswith("cycles_") and k not in
                    ("cycles_per_lookup", "cycles_per_learning_step")) if fmt == "table" else None), out)
