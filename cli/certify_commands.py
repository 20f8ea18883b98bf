"""``fpsom certify``: the certified maximum error of a table over its whole cube (docs/certify.md)."""
from __future__ import annotations

import click

from .app import cli
from .options import load, output_file, output_options, pose_approach, pose_options, progress
from .output import emit, emit_tables, render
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
@pose_options()
@output_options
def certify(table_file, cells, worst, gap, table_out, pose, r_R, wrist_branch, singular_band, fmt, out):
    """Certify an upper bound of the error over every position of the cube, per cell and in all.

    The bound covers every real sensor position (through the code it rounds to), the exact
    integer lookup (winner, rounding, saturation) and the arm's forward kinematics; the
    largest error a search found (a real code) is printed beside it.  With --pose: the
    certified tool-point (mm) and orientation (deg) errors of every flange pose the six-joint
    lookup answers unflagged, any orientation (docs/pose.md), its terms beside it.
    """
    from fixedpoint_som.certify import certificate_record
    from fixedpoint_som.certify.bound import MAX_LEVELS
    from fixedpoint_som.kinds import kind_of
    from fixedpoint_som.measure import PROTOCOL_VERSION
    tb = load(table_file)
    if pose:
        row = pose_row(tb, r_R, wrist_branch, singular_band, True, gap=gap, sampled=False)
        emit(render([row], fmt, provenance=provenance(table=tb, gap=gap, pose=True)), out)
        return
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




def pose_row(tb, r_R, wrist_branch, singular_band, bound, n_poses=None, seed=0, orientations="cone", cone=None,
             approach="natural", gap=0.03, sampled=True) -> dict:
    """evaluate --pose / certify --pose: fixedpoint_som.pose.pose_accuracy as one flat row of the schema."""
    import math
    from fixedpoint_som.pose import pose_accuracy
    steps = int(sampled) + int(bool(bound))
    with progress(steps, "pose: " + " and ".join(["sampled poses"] * sampled + ["certified bound"] * bool(bound))) as bar:
        r = pose_accuracy(tb, r_R, wrist_branch, math.degrees(singular_band),
                          **({"n_random": n_poses, "seed": seed, "orientations": orientations,
                              "cone_deg": math.degrees(cone), "approach": pose_approach(approach)} if sampled else {}),
                          sampled=sampled, bound=bool(bound), gap=gap, progress=lambda: bar.update(1))
    row = {"r_R": r["r_R"], "wrist_bits": r["wrist_bits"], "wrist_branch": "+" if r["branch"] > 0 else "-",
           "singular_band_deg": r["singular_deg"]}
    if sampled:
        row.update({k: r[k] for k in ("poses", "orientations", "cone_deg")})
        a = r.get("approach")
        row.update({"approach_x": a[0], "approach_y": a[1], "approach_z": a[2]} if a else {})
        row.update({f"poses_{k}": r[k] for k in ("ok", "clamped", "saturated", "singular", "limit", "orientation")})
        row.update({k: r[k] for k in ("e_tool_max_mm", "e_tool_mean_mm", "e_tool_p99_mm", "e_orient_max_deg",
                                      "e_orient_mean_deg", "e_orient_p99_deg", "candidates", "candidates_flagged",
                                      "e_tool_worst_mm", "e_orient_worst_deg") if k in r})
    if bound:
        row.update({k: r[k] for k in ("e_position_bound_mm", "e_tool_bound_mm", "e_orient_bound_deg")})
        row["bound_quaternion_deg"] = math.degrees(r["bound_quaternion_rad"])
        row["bound_wrist_abc_deg"] = math.degrees(r["bound_wrist_a_rad"] + r["bound_wrist_b_rad"]
                                                  + r["bound_wrist_c_rad"])
        row["bound_wrist_codes_deg"] = math.degrees(r["bound_wrist_codes_rad"])
    return row
