"""``fpsom relearn``: relearn a table for a worn or changed arm with the robot in the loop (issue 16, point 5)."""
from __future__ import annotations

import math

import click

from .app import cli, fail
from .options import arm_spec, given, load, output_file, progress
from .units import Quantity, angle_help, parse_quantity


def _changes(items, what, parse):
    """[(joint, value)] of repeated ``J:VALUE`` options (``what`` names the option; ``parse`` reads VALUE)."""
    out = []
    for item in items:
        j, sep, v = str(item).partition(":")
        try:
            jj = int(j)
        except ValueError:
            jj = None
        if not sep or jj not in (1, 2, 3):
            fail(f"{what} is J:VALUE with J the joint 1, 2 or 3, got {item!r}")
        try:
            vv = parse(v)
        except ValueError as exc:
            fail(f"{what} {item}: {exc}")
        if not math.isfinite(vv):
            fail(f"{what} is J:VALUE with a finite value, got {item!r}")
        out.append((jj, vv))
    return out


def _factor(text) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"the factor is a plain number (1.01 = 1 % longer), got {text!r}") from None


@cli.command()
@click.argument("table_file", metavar="TABLE")
@click.option("--arm", "arm_name", default=None,
              help="The changed arm (a built-in, DH or URDF file; docs/arms.md) [default: the table's arm].")
@click.option("--tip", default=None, help="URDF: the link whose origin is the table's point (with --arm).")
@click.option("--hold", default=None, help="URDF: values of the joints after the table's three, NAME=VALUE,... (with --arm).")
@click.option("--joint-offset", "offsets", multiple=True, metavar="J:ANGLE",
              help=angle_help("Joint J's zero moved by ANGLE, e.g. 2:0.5deg; repeatable (ArmModel.with_offset)."))
@click.option("--link-scale", "scales", multiple=True, metavar="J:FACTOR",
              help="Joint J's link lengths times FACTOR (1.01 = 1 % longer); repeatable (ArmModel.with_link_scale).")
@click.option("--moves", type=click.IntRange(1, 10 ** 6), default=20, show_default=True,
              help="Robot moves per neuron (one move per learning step).")
@click.option("--mode", type=click.Choice(["float", "int"]), default="int", show_default=True,
              help="float64 reference or the table's integer codes throughout (the device's arithmetic).")
@click.option("--rounding", type=click.Choice(["nearest", "floor", "stochastic"]), default="nearest",
              show_default=True, help="Rounding of every integer update (int mode only).")
@click.option("--seed", type=click.IntRange(0, None), default=0, show_default=True, help="Seed of the run.")
@click.option("--headroom", "headroom", type=Quantity("angle", minimum=0.0), default="10deg", show_default=True,
              help=angle_help("Joint range added on each side before relearning (0: keep the table's ranges); a "
                              "table that already has headroom keeps it."))
@click.option("-o", "--output", "out", required=True, callback=output_file, help="Table file to write (.npz).")
def relearn(table_file, arm_name, tip, hold, offsets, scales, moves, mode, rounding, seed, headroom, out):
    """Relearn TABLE for a changed arm (worn joint, longer link) with the robot in the loop.

    The arm's three table joints must be revolute (a prismatic one is refused).

    The recipe of docs/learning.md ("Relearning"): Theta by (4.2) towards the winner's correction with
    the prototypes frozen, then A from the correction's lattice gradient. The written table records
    the changed arm (evaluate and export-c use it).
    """
    from fixedpoint_som.learning import relearn as run_relearn
    from fixedpoint_som.measure import evaluate
    from fixedpoint_som.table import save_table
    if mode == "float" and given("rounding"):
        fail("--rounding is not used with --mode float (it rounds the integer updates)")
    if arm_name is None:
        for k in ("tip", "hold"):
            if given(k):
                fail(f"--{k} is used only with --arm (the table's own arm is used without it)")
    tb = load(table_file)
    if given("headroom") and "headroom" in tb.meta:
        fail(f"--headroom is not used: {table_file} already has {math.degrees(tb.meta['headroom']):g} deg of joint "
             f"headroom (it is kept)")
    if tb.workspace.arm is None:
        fail(f"{table_file} has no arm (learned from a log without --arm): relearning starts from a table of an arm")
    arm = arm_spec(arm_name, tip, hold) if arm_name is not None else tb.workspace.arm
    if any(j.prismatic for j in arm.table_joints):
        fail("relearning an arm with a prismatic table joint needs a headroom in metres for that joint, which "
             "--headroom (one angle) cannot give; use the library (fixedpoint_som.learning.relearn)")
    for j, v in _changes(offsets, "--joint-offset", lambda t: parse_quantity(t, "angle", "the offset")):
        arm = arm.with_offset(j, v)
    for j, v in _changes(scales, "--link-scale", _factor):
        if not v > 0:
            fail(f"--link-scale needs a positive factor, got {j}:{v:g}")
        arm = arm.with_link_scale(j, v)
    if arm == tb.workspace.arm:
        fail("nothing to relearn: the arm is the table's own (give --arm of the changed arm, --joint-offset "
             "or --link-scale)")
    head = headroom
    with progress(moves * tb.N, "relearn") as bar:
        res = run_relearn(tb, arm, moves, mode=mode, rounding=rounding, seed=seed, headroom=head,
                          progress=bar.update)
    before = evaluate(tb)
    after = evaluate(res)
    save_table(res, out)
    click.echo(f"wrote {out}: relearned {'x'.join(map(str, tb.shape))} (N={tb.N}) for arm {arm.name} in "
               f"{moves * tb.N} moves ({moves} per neuron), {mode} mode" + (f" ({rounding})" if mode == "int" else "")
               + f", seed {seed}; nominal table on its arm: mean {before['e_mean_mm']:.4f} mm, max "
               f"{before['e_max_mm']:.4f} mm; relearned on the changed arm: mean {after['e_mean_mm']:.4f} mm, "
               f"max {after['e_max_mm']:.4f} mm (protocol)", err=True)
