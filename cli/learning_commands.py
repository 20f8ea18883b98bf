"""``fpsom train`` and ``fpsom magnification``: learning the map (issue 3)."""
from __future__ import annotations

import functools

import click

from .app import cli, fail
from .schema import provenance
from .options import LATTICE_HELP, density, density_options, given, lattice, output_file, output_options, progress, \
    redundancy_options, redundant_criterion, resolution_options, triple, workspace_options
from .output import emit, render
from .units import Quantity, length_help, vector_help

SCHEDULE_HELP = ("exp:START:END[:STEPS] (exponential, STEPS default the run length), "
                 "harm:START:TAU (START/(1+t/TAU), satisfies 2.3) or const:VALUE")


@cli.command()
@click.option("-n", "--n", "n", default="10", show_default=True, help="Neurons per axis: " + LATTICE_HELP + ".")
@click.option("--shape", default=None, help="The same as -n (kept for old scripts): " + LATTICE_HELP + ".")
@click.option("--steps", type=click.IntRange(1, None), default=None,
              help="Learning steps (default 500 per neuron).")
@click.option("--rule", type=click.Choice(["two-step", "paper"]), default="two-step", show_default=True,
              help="Estimate of A*: paper = (4.2) as written; two-step = Ritter-Martinetz-Schulten Widrow-Hoff.")
@click.option("--mode", type=click.Choice(["float", "int"]), default="int", show_default=True,
              help="float64 reference or integer codes throughout.")
@resolution_options
@click.option("--rounding", type=click.Choice(["nearest", "floor", "stochastic"]), default="stochastic",
              show_default=True, help="Rounding of every integer update (int mode).")
@click.option("--seed", type=click.IntRange(0, None), default=0, show_default=True, help="Seed of the run.")
@density_options
@click.option("--gamma-w", default=None, help="Schedule of gamma in (2.2): " + SCHEDULE_HELP)
@click.option("--sigma-w", default=None, help="Width (sigma or step radius) of the (2.2) neighbourhood.")
@click.option("--gamma-o", default=None, help="Schedule of gamma' in (2.4).")
@click.option("--sigma-o", default=None, help="Width of the (2.4) neighbourhood.")
@click.option("--nb", "nb_kind", type=click.Choice(["gaussian", "step"]), default="gaussian", show_default=True,
              help="Neighbourhood function (step: Chebyshev radius).")
@click.option("--cutoff", type=float, default=3.0, show_default=True, help="Gaussian cut-off in sigmas.")
@click.option("--init", "init_w", type=click.Choice(["grid", "random"]), default="grid", show_default=True,
              help="Initial prototypes: regular over the cube, or uniform random.")
@click.option("--rest-pose", default=None, metavar="Q1,Q2,Q3",
              help=vector_help("Rest pose of the table's joints (with --joints: one value per joint, the posture "
                               "every neuron starts from); default mid-range (with --joints: the held table's "
                               "posture at the cube centre).", "joint"))
@click.option("--a-init", type=float, default=0.2, show_default=True, help="Initial A entries uniform in +-a (rad/m).")
@click.option("--guard", "guard_abs", type=Quantity("length", positive=True), default=1e-5, show_default=True,
              help=length_help("Smallest divisor |dx_j| / |dv| of the A* estimates."))
@click.option("--sensor-tolerance", type=Quantity("length", minimum=0.0), default=None,
              help=length_help("Learning from a log: logged positions outside the cube by at most this are used on "
                               "its face, farther ones skipped, both counted [default: 1e-4 m, 0.1 mm]."))
@functools.partial(workspace_options, armless_log=True)
@redundancy_options(gain=False)
@click.option("-o", "--output", "out", required=True, callback=output_file, help="Table file to write (.npz).")
@click.option("--curve", "curve_file", default=None, callback=output_file,
              help="Also write error against steps (CSV) to FILE.")
@click.option("--curve-every", type=click.IntRange(1, None), default=None,
              help="Steps between curve points (default steps/20).")
@click.option("--curve-random", type=click.IntRange(0, 10 ** 7), default=5000, show_default=True,
              help="Random points of the fixed curve test set (plus cell corners and centres; seed 12345).")
def train(n, shape, steps, rule, mode, r_w, r_theta, r_A, rounding, seed, ws, out, curve_file, curve_every,
          curve_random, rest_pose, hot_centre, sensor_tolerance, joints, prefer, obstacle, **opts):
    """Learn a table with the robot in the loop (2.1, 2.2, 2.4, 4.2) and save it.

    With --joints naming more joints than three (a redundant arm, docs/redundancy.md) the table
    answers those joints and (2.4) is changed as the paper says: each neuron's posture follows the
    criterion (--prefer, and with --obstacle the links' clearance) within the self-motion; with
    --obstacle the neurons whose answers may bring a link within an obstacle are flagged in the
    table and their targets refused (docs/redundancy.md).

    With --samples LOG.csv (and no --density samples) the table is learned from a robot's log
    alone (columns q1,q2,q3,x,y,z; docs/learning.md): no robot moves, no arm model is used.
    """
    from fixedpoint_som.learning import config_from_options, train as run_train
    from fixedpoint_som.measure import test_points
    from fixedpoint_som.table import save_table
    dens_opts = {k: opts.pop(k) for k in ("density", "hot_sigma", "hot_weight", "samples_file")}
    if shape and given("n"):
        fail("give the lattice once: -n or --shape, not both")
    log_mode = dens_opts["samples_file"] is not None and dens_opts["density"] != "samples"   # options: cli.modes
    shp = lattice(shape, "--shape") if shape else lattice(n, "-n")
    ws, crit = (ws, None) if log_mode else redundant_criterion(ws, joints, prefer, obstacle, ("prefer", "obstacle"))
    if log_mode:
        from fixedpoint_som.learning import SENSOR_TOLERANCE, log_learning_steps, read_log
        tol = SENSOR_TOLERANCE if sensor_tolerance is None else sensor_tolerance
        log = read_log(dens_opts["samples_file"], ws.arm if given("arm_name") else None)
        used = _admitted(log[0], ws.origin, ws.edge, tol)[2].used       # told before learning, refused if none
        steps = steps or log_learning_steps(used, shp)
    cfg = config_from_options(shp, steps, rule, mode, r_w, r_theta, r_A, rounding, seed,
                              rest_pose=triple(rest_pose, "--rest-pose", "joint", 3 if crit is None else ws.arm.k)
                              if rest_pose else None, **opts)
    T = cfg.steps
    if log_mode:
        _train_from_log(ws, cfg, log, dens_opts["samples_file"], given("arm_name"), out, mode, rounding, tol)
        return
    dens = density(ws, hot_centre=hot_centre, **dens_opts)
    every = (curve_every or max(1, T // 20)) if curve_file else 0
    cset = test_points(ws, cfg.shape, curve_random, 12345) if curve_file else None
    with progress(T, "train") as bar:
        if crit is None:
            res = run_train(ws, cfg, dens, curve_every=every, curve_set=cset, progress=bar.update)
        else:
            from fixedpoint_som.redundancy import learn_resolved
            res = learn_resolved(ws, cfg, crit, density=dens, curve_every=every, curve_set=cset, progress=bar.update,
                                 **({"a_init": cfg.a_init} if given("a_init") else {}))
    save_table(res.table, out)
    if curve_file:
        emit(render(res.curve, "csv", provenance=provenance(table=res.table, seed=seed, n_random=curve_random,
                                                            test_seed=12345)), curve_file)
    tb = res.table
    click.echo(f"wrote {out}: learned {'x'.join(map(str, cfg.shape))} (N={tb.N}) in {T} steps "
               f"({T / tb.N:g} per neuron), rule {rule}, {mode} mode"
               + (f" ({rounding})" if mode == "int" else "")
               + f", r_w={r_w} r_theta={r_theta} r_A={r_A}, seed {seed}"
               + (f"; {tb.k} joints, criterion {tb.meta['redundancy']['criterion']} by the changed (2.4)"
                  if crit is not None else ""), err=True)


def _admitted(x, origin, edge, tolerance):
    """:func:`fixedpoint_som.learning.admit_to_cube` of a log's positions, told as the command line tells it: when
    many rows miss the cube, a line with the likely cause (in the refusal's line when none is left)."""
    from fixedpoint_som.fileio import PointsError
    from fixedpoint_som.learning import admit_to_cube
    from .points import outside_note
    note = outside_note(x, origin, edge, "rows of the log")
    try:
        res = admit_to_cube(x, origin, edge, tolerance)
    except PointsError as exc:
        if note:                      # every row out: the likely cause, in the same line
            fail(f"{exc}; {note}")
        raise
    if note and res[2].skipped:
        click.echo(note, err=True)
    return res


def _train_from_log(ws, cfg, log, path, arm_given, out, mode, rounding, tolerance):
    """``fpsom train --samples LOG.csv``: learn from the log, save, report (with --arm: the Cartesian error)."""
    from fixedpoint_som.learning import log_rest_steps, train_from_log
    from fixedpoint_som.table import save_table
    x, q = log
    rest = log_rest_steps(cfg.shape)
    with progress(cfg.steps + rest, "train (log)") as bar:
        res = train_from_log(ws, cfg, x, q, arm=ws.arm if arm_given else None, progress=bar.update,
                             source=str(path), tolerance=tolerance)
    save_table(res.table, out)
    tb = res.table
    click.echo(res.admission.line(), err=True)
    msg = (f"wrote {out}: learned {'x'.join(map(str, cfg.shape))} (N={tb.N}) from the log {path} "
           f"({len(x)} rows, {res.admission.used} used) in {cfg.steps} steps and {rest} with w at rest "
           f"({(cfg.steps + rest) / max(1, res.admission.used):.3g} epochs), {mode} mode"
           + (f" ({rounding})" if mode == "int" else ""))
    if arm_given:
        from fixedpoint_som.measure import evaluate
        st = evaluate(tb)
        msg += (f"; arm {ws.arm.name}: Cartesian error mean {st['e_mean_mm']:.4f} mm, "
                f"max {st['e_max_mm']:.4f} mm (protocol)")
    click.echo(msg, err=True)


@cli.command()
@click.option("--dim", type=click.Choice(["1", "3"]), default="1", show_default=True,
              help="1: a chain on [0,1] with p(x) ~ 1 + slope x; 3: a 3-D Kohonen map on the cube.")
@click.option("-n", "--n", "n", default=None, metavar="LATTICE",
              help="1-D: the chain's units n (default 100); 3-D: the lattice, " + LATTICE_HELP + " (default 10).")
@click.option("--steps", type=click.IntRange(1000, None), default=None,
              help="Learning steps (default 2000 per unit; at least 1000).")
@click.option("--seeds", default="0,1,2,3,4", show_default=True, help="Comma-separated seeds, one map each.")
@click.option("--slope", type=float, default=3.0, show_default=True,
              help="1-D only: slope of the density p(x) ~ 1 + slope x on [0, 1].")
@click.option("--trim", type=float, default=0.1, show_default=True,
              help="1-D only: fraction of the units dropped at each end.")
@click.option("--radius", type=float, default=1.0, show_default=True,
              help="1-D only: final radius of the step neighbourhood (units).")
@click.option("--bins", type=click.IntRange(2, 20), default=4, show_default=True,
              help="3-D only: bins per axis of the cube for the density estimate.")
@density_options
@workspace_options
@output_options
def magnification(dim, n, steps, seeds, slope, trim, radius, bins, ws, fmt, out, **dens_opts):
    """Exponent alpha of the magnification M(x) ~ p(x)^alpha, with its standard error."""
    from fixedpoint_som.learning import magnification as measure
    try:
        seed_list = tuple(int(s) for s in seeds.split(","))
    except ValueError:
        fail(f"--seeds must be comma-separated integers, got {seeds!r}")
    if n is not None and dim == "1":
        try:
            n = int(n)
        except ValueError:
            fail(f"-n with --dim 1 is the chain's number of units (one integer), got {n!r}")
    elif n is not None:
        n = lattice(n, "-n")
    dens = None if dim == "1" or dens_opts["density"] == "uniform" else density(ws, **dens_opts)
    row = measure(int(dim), seed_list, n, steps, slope=slope, trim=trim, radius=radius, ws=ws, density=dens,
                  bins=bins)
    emit(render([row], fmt, provenance=provenance(ws=ws if dim == "3" else None, seeds=list(seed_list))), out)


def evaluate_log(tb, path, search, tolerance=None) -> dict:
    """``fpsom evaluate TABLE --samples HELDOUT.csv``: the row of errors on held-out logged rows.

    The joint columns are in the file units of the table's own arm (radians, metres for a prismatic joint,
    for a table without an arm): never decided by another option.  Rows outside the cube:
    :func:`fixedpoint_som.learning.admit_to_cube` (within the sensor tolerance used on its face, farther ones
    skipped; both counted in the row and told in one line, with the likely cause when many are outside)."""
    import numpy as np

    from fixedpoint_som.learning import SENSOR_TOLERANCE, heldout_errors, read_log
    x, q = read_log(path, tb.workspace.arm)
    x, keep, adm = _admitted(x, tb.workspace.origin, tb.workspace.edge,
                             SENSOR_TOLERANCE if tolerance is None else tolerance)
    q = q[keep]
    click.echo(adm.line(), err=True)
    e = heldout_errors(tb, x, q, search)
    j, c = e["joint"], e["cart_lin"]
    ok = np.isfinite(c)
    return {"rows": int(len(keep)), "joint_mean_mrad": float(j.mean() * 1e3), "joint_max_mrad": float(j.max() * 1e3),
            "cart_lin_mean_mm": float(c[ok].mean() * 1e3) if ok.any() else float("nan"),
            "cart_lin_max_mm": float(c[ok].max() * 1e3) if ok.any() else float("nan"),
            "cart_lin_p99_mm": float(np.percentile(c[ok], 99) * 1e3) if ok.any() else float("nan"),
            "singular_A": e["singular"], "rows_clamped": adm.clamped, "rows_skipped": adm.skipped}
