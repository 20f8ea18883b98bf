"""``fpsom train`` and ``fpsom magnification``: learning the map (issue 3)."""
from __future__ import annotations

import math

import click

from .main import _progress, _triple, cli, fail, output_options, resolution_options, workspace_options
from .output import emit, render

SCHEDULE_HELP = ("exp:START:END[:STEPS] (exponential, STEPS default the run length), "
                 "harm:START:TAU (START/(1+t/TAU), satisfies 2.3) or const:VALUE")


def parse_schedule(text: str, what: str, default_steps: int):
    """A :class:`Schedule` from 'exp:a:b[:T]', 'harm:a:tau' or 'const:v'."""
    from fixedpoint_som.learning import Schedule
    parts = str(text).split(":")
    try:
        nums = [float(p) for p in parts[1:]]
    except ValueError:
        fail(f"{what}: expected {SCHEDULE_HELP}; got {text!r}")
    kind = parts[0].strip().lower()
    try:
        if kind in ("exp", "exponential") and len(nums) in (2, 3):
            T = int(nums[2]) if len(nums) == 3 else default_steps
            return Schedule("exponential", nums[0], nums[1], steps=max(1, T))
        if kind in ("harm", "harmonic") and len(nums) == 2:
            return Schedule("harmonic", nums[0], tau=nums[1])
        if kind in ("const", "constant") and len(nums) == 1:
            return Schedule("constant", nums[0])
    except ValueError as exc:
        fail(f"{what}: {exc}")
    fail(f"{what}: expected {SCHEDULE_HELP}; got {text!r}")


def _shape(n, shape):
    if shape:
        try:
            s = tuple(int(v) for v in shape.split(","))
        except ValueError:
            fail(f"--shape must be n1,n2,n3 integers, got {shape!r}")
        if len(s) != 3:
            fail(f"--shape must be n1,n2,n3 integers, got {shape!r}")
        return s
    return (n, n, n)


def density_options(f):
    f = click.option("--samples", "samples_file", default=None, help="CSV of x,y,z points (m) for --density samples.")(f)
    f = click.option("--hot-weight", type=float, default=0.5, show_default=True,
                     help="Mixture weight of the Gaussian hot spot.")(f)
    f = click.option("--hot-sigma", type=float, default=0.03, show_default=True, help="Hot-spot std (m).")(f)
    f = click.option("--hot-centre", default=None, help="Hot-spot centre x,y,z (m); default the cube centre.")(f)
    f = click.option("--density", type=click.Choice(["uniform", "hotspot", "samples"]), default="uniform",
                     show_default=True, help="Input density p(x).")(f)
    return f


def _density(ws, density, hot_centre, hot_sigma, hot_weight, samples_file):
    from fixedpoint_som.learning import make_density
    c = _triple(hot_centre, "--hot-centre") if hot_centre else None
    return make_density(ws, density, centre=c, sigma=hot_sigma, weight=hot_weight, path=samples_file)


@cli.command()
@click.option("-n", "n", type=int, default=10, show_default=True, help="Neurons per axis (N = n^3).")
@click.option("--shape", default=None, help="Lattice n1,n2,n3 instead of -n.")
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
@click.option("--rest-pose", default=None, help="Rest pose theta1,theta2,theta3 (rad); default mid-range.")
@click.option("--a-init", type=float, default=0.2, show_default=True, help="Initial A entries uniform in +-a (rad/m).")
@click.option("--guard", "guard_abs", type=float, default=1e-5, show_default=True,
              help="Smallest divisor |dx_j| / |dv| (m) of the A* estimates.")
@workspace_options
@click.option("-o", "--output", "out", required=True, help="Table file to write (.npz).")
@click.option("--curve", "curve_file", default=None, help="Also write error against steps (CSV) to FILE.")
@click.option("--curve-every", type=click.IntRange(1, None), default=None,
              help="Steps between curve points (default steps/20).")
@click.option("--curve-random", type=click.IntRange(0, 10 ** 7), default=5000, show_default=True,
              help="Random points of the fixed curve test set (plus cell corners and centres; seed 12345).")
def train(n, shape, steps, rule, mode, r_w, r_theta, r_A, rounding, seed, density, hot_centre, hot_sigma,
          hot_weight, samples_file, gamma_w, sigma_w, gamma_o, sigma_o, nb_kind, cutoff, init_w, rest_pose,
          a_init, guard_abs, ws, out, curve_file, curve_every, curve_random):
    """Learn a table with the robot in the loop (2.1, 2.2, 2.4, 4.2) and save it."""
    import numpy as np
    from fixedpoint_som.learning import LearnConfig, default_schedules, train as run_train
    from fixedpoint_som.learning import Neighbourhood
    from fixedpoint_som.measure import test_points
    from fixedpoint_som.table import save_table
    shp = _shape(n, shape)
    T = steps or 500 * math.prod(shp)
    d = default_schedules(shp, T)
    gw = parse_schedule(gamma_w, "--gamma-w", T) if gamma_w else d["gamma_w"]
    go = parse_schedule(gamma_o, "--gamma-o", T) if gamma_o else d["gamma_o"]
    sw = parse_schedule(sigma_w, "--sigma-w", T) if sigma_w else d["nb_w"].width
    so = parse_schedule(sigma_o, "--sigma-o", T) if sigma_o else d["nb_o"].width
    cfg = LearnConfig(shape=shp, steps=T, rule=rule, mode=mode, r_w=r_w, r_theta=r_theta, r_A=r_A,
                      rounding=rounding, gamma_w=gw, nb_w=Neighbourhood(nb_kind, sw, cutoff), gamma_o=go,
                      nb_o=Neighbourhood(nb_kind, so, cutoff), init_w=init_w,
                      rest_pose=_triple(rest_pose, "--rest-pose") if rest_pose else None, a_init=a_init,
                      guard_abs=guard_abs, seed=seed)
    dens = _density(ws, density, hot_centre, hot_sigma, hot_weight, samples_file)
    every = 0
    cset = None
    if curve_file:
        every = curve_every or max(1, T // 20)
        cset = test_points(ws, shp, curve_random, 12345)
    with _progress(T, "train") as bar:
        res = run_train(ws, cfg, dens, curve_every=every, curve_set=cset, progress=bar.update)
    save_table(res.table, out)
    if curve_file:
        emit(render(res.curve, "csv"), curve_file)
    tb = res.table
    click.echo(f"wrote {out}: learned {'x'.join(map(str, shp))} (N={tb.N}) in {T} steps "
               f"({T / tb.N:g} per neuron), rule {rule}, {mode} mode"
               + (f" ({rounding})" if mode == "int" else "")
               + f", r_w={r_w} r_theta={r_theta} r_A={r_A}, seed {seed}", err=True)
    del np


@cli.command()
@click.option("--dim", type=click.Choice(["1", "3"]), default="1", show_default=True,
              help="1: a chain on [0,1] with p(x) ~ 1 + slope x; 3: a 3-D Kohonen map on the cube.")
@click.option("-n", "n", type=int, default=None, help="Units (1-D, default 100) or per axis (3-D, default 10).")
@click.option("--steps", type=click.IntRange(1000, None), default=None, help="Steps (default 2000 per unit).")
@click.option("--seeds", default="0,1,2,3,4", show_default=True, help="Comma-separated seeds.")
@click.option("--slope", type=float, default=3.0, show_default=True, help="1-D density slope.")
@click.option("--trim", type=float, default=0.1, show_default=True, help="1-D: fraction of end units dropped.")
@click.option("--radius", type=float, default=1.0, show_default=True, help="1-D: final step-neighbourhood radius.")
@click.option("--bins", type=click.IntRange(2, 20), default=4, show_default=True, help="3-D: bins per axis.")
@density_options
@workspace_options
@output_options
def magnification(dim, n, steps, seeds, slope, trim, radius, bins, density, hot_centre, hot_sigma, hot_weight,
                  samples_file, ws, fmt, out):
    """Exponent alpha of the magnification M(x) ~ p(x)^alpha, with its standard error."""
    import numpy as np
    from fixedpoint_som.learning import kohonen, magnification_1d, magnification_3d
    from fixedpoint_som.learning import Lattice, Neighbourhood, Schedule
    from fixedpoint_som.table import lattice_centres
    try:
        seed_list = tuple(int(s) for s in seeds.split(","))
    except ValueError:
        fail(f"--seeds must be comma-separated integers, got {seeds!r}")
    if dim == "1":
        n = n or 100
        r = magnification_1d(n=n, steps=steps or 2000 * n, slope=slope, seeds=seed_list, trim=trim, radius=radius)
        row = {"dim": 1, "n": n, "steps": r["steps"], "seeds": len(seed_list), "density": f"1+{slope:g}x",
               "alpha": r["alpha"], "alpha_se": r["alpha_se"], "theory": r["theory"]}
    else:
        if density == "uniform":
            fail("a uniform density has no magnification exponent: choose --density hotspot or samples")
        n = n or 10
        if n < 2:
            fail("-n must be at least 2")
        dens = _density(ws, density, hot_centre, hot_sigma, hot_weight, samples_file)
        lat = Lattice((n, n, n))
        T = steps or 2000 * lat.N
        alphas = []
        for s in seed_list:
            rng = np.random.default_rng([s, 9])
            nb = Neighbourhood("gaussian", Schedule("exponential", max(n / 4, 1.0), 0.5, steps=T))
            w = kohonen(lambda m: dens.sample(rng, m), lat, T, Schedule("exponential", 0.5, 0.005, steps=T),
                        nb, lattice_centres(ws, lat.shape), ws.origin, [ws.edge] * 3)
            alphas.append(magnification_3d(w, ws, dens, bins))
        a = np.array([v["alpha"] for v in alphas])
        se = float(a.std(ddof=1) / math.sqrt(len(a))) if len(a) > 1 else alphas[0]["alpha_se"]
        row = {"dim": 3, "n": n, "steps": T, "seeds": len(seed_list), "density": density, "bins": bins,
               "alpha": float(a.mean()), "alpha_se": se, "theory": ""}
    emit(render([row], fmt), out)


def _register_on_script_group() -> None:
    """Also register on ``__main__``'s group when run as ``python -m cli.main``.

    Run that way, cli/main.py is executed as the module ``__main__`` while
    ``from .main import cli`` above imports a second copy ``cli.main``; the
    commands would land on the copy's group only.  (The ``fpsom`` entry point
    is unaffected.)
    """
    import sys
    main_mod = sys.modules.get("__main__")
    group = getattr(main_mod, "cli", None)
    if isinstance(group, click.Group) and group is not cli:
        for cmd in (train, magnification):
            group.add_command(cmd)


_register_on_script_group()
