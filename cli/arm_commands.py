"""``fpsom arms``: the built-in arms with their sources, or one arm's joints (or its DH file)."""
from __future__ import annotations

import click

from .app import cli
from .options import arm_spec, output_options
from .output import emit, render
from .schema import provenance


@cli.command()
@click.argument("arm_name", metavar="[ARM]", required=False)
@click.option("--tip", default=None, help="URDF: the link whose origin is the table's point; DH: the tip frame.")
@click.option("--hold", default=None, help="URDF: values of the joints after the table's three, NAME=VALUE,...")
@click.option("--dh", "as_dh", is_flag=True, help="Print ARM as a DH file (m, deg) instead of a table.")
@output_options
def arms(arm_name, tip, hold, as_dh, fmt, out):
    """List the built-in arms, or show the joints of ARM (a built-in, a DH file or a URDF file)."""
    from fixedpoint_som.robot import arm_rows, arms_summary, dh_text
    if arm_name is None:
        if as_dh:
            raise click.UsageError("--dh needs an ARM")
        rows = arms_summary()
        if fmt != "table":   # typed values: the posture and the cube as numbers
            from fixedpoint_som.robot import builtin
            rows = [_typed(r, builtin(r["name"])) for r in rows]
        emit(render(rows, fmt, title="built-in arms (--arm NAME); sources in docs/arms.md",
                    provenance=provenance(kind=None)), out)
        return
    arm = arm_spec(arm_name, tip, hold)
    if as_dh:
        emit(dh_text(arm), out)
        return
    emit(render(arm_rows(arm), fmt, title=f"arm {arm.name} ({arm.convention}"
                + (", closed form" if arm.closed_form else "") + f"), tip frame {arm.tip_frame}, tool "
                + "(" + ", ".join(f"{v:g}" for v in arm.tool) + f") m; source: {arm.source}",
                provenance=provenance(kind=None, arm=arm.name)), out)


def _typed(row: dict, arm) -> dict:
    """A catalogue row with the posture as a list and the cube as centre_m (list) and edge_m."""
    out = {k: v for k, v in row.items() if k not in ("posture", "cube", "source")}
    out["posture"] = [float(v) for v in arm.posture] if arm.posture else None
    out["centre_m"] = [float(v) for v in arm.cube[0]] if arm.cube else None
    out["edge_m"] = float(arm.cube[1]) if arm.cube else None
    out["source"] = row["source"]
    return out
