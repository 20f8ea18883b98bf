"""The ``fpsom`` command: a thin click layer, one library call per command.

Data goes to stdout (or ``-o FILE``, written atomically), progress and errors to
stderr.  Any error -- bad options, bad input files, refused workspaces -- is one
line on stderr and exit status 2.
"""
from __future__ import annotations

import functools
import math
import os
import sys

import click

from .output import FORMATS, emit, render


class FpsomError(click.ClickException):
    exit_code = 2


def fail(msg: str):
    raise FpsomError(msg)


# -- shared options -------------------------------------------------------------------

def _triple(text: str, what: str) -> tuple:
    try:
        vals = tuple(float(v) for v in str(text).split(","))
    except ValueError:
        fail(f"{what} must be three comma-separated numbers, got {text!r}")
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        fail(f"{what} must be three finite comma-separated numbers, got {text!r}")
    return vals


def workspace_options(f):
    """--centre, --edge, --config and the margins; builds ``ws`` for the command."""
    from fixedpoint_som.robot import DEFAULT_CENTRE, DEFAULT_CONFIG, DEFAULT_EDGE

    @click.option("--centre", default=",".join(str(v) for v in DEFAULT_CENTRE), show_default=True,
                  help="Cube centre x,y,z in metres (base frame).")
    @click.option("--edge", type=float, default=DEFAULT_EDGE, show_default=True, help="Cube edge in metres.")
    @click.option("--config", "arm_config", default=DEFAULT_CONFIG, show_default=True,
                  help="Arm configuration: right-up, right-down, left-up, left-down.")
    @click.option("--shoulder-margin", type=float, default=0.10, show_default=True,
                  help="Minimum reach |r| from the shoulder singularity, m.")
    @click.option("--elbow-margin", type=float, default=0.05, show_default=True,
                  help="Minimum distance from the stretched/folded elbow singularity, m.")
    @functools.wraps(f)
    def wrapper(*args, centre, edge, arm_config, shoulder_margin, elbow_margin, **kw):
        from fixedpoint_som.robot import Workspace
        kw["ws"] = Workspace(centre=_triple(centre, "--centre"), edge=edge, config=arm_config,
                             shoulder_margin=shoulder_margin, elbow_margin=elbow_margin)
        return f(*args, **kw)
    return wrapper


def output_options(f):
    f = click.option("--format", "fmt", type=click.Choice(FORMATS), default="table", show_default=True,
                     help="Output format.")(f)
    f = click.option("-o", "--output", "out", default=None, help="Write to FILE instead of stdout.")(f)
    return f


def protocol_options(f):
    f = click.option("--random", "n_random", type=click.IntRange(0, 10 ** 8), default=100_000,
                     show_default=True, help="Uniform random test points (plus all cell corners and centres).")(f)
    f = click.option("--seed", type=int, default=0, show_default=True, help="Seed of the random test points.")(f)
    return f


def _bits(ctx, param, value):
    from fixedpoint_som.formats import check_bits
    try:
        return check_bits(value, param.name.replace("_", "-"))
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


def resolution_options(f):
    f = click.option("--rA", "r_A", type=int, default=16, show_default=True, callback=_bits,
                     help="Bits per gain coefficient of A (2..32).")(f)
    f = click.option("--rth", "r_theta", type=int, default=16, show_default=True, callback=_bits,
                     help="Bits per joint angle of Theta (2..32).")(f)
    f = click.option("--rw", "r_w", type=int, default=16, show_default=True, callback=_bits,
                     help="Bits per position coordinate of w and x (2..32).")(f)
    return f


class _NoProgress:
    """Stand-in for a progress bar when stderr is not a terminal (keeps stderr for errors)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n):
        pass


def _progress(total: int, label: str):
    """A progress bar on stderr when it is a terminal; silent otherwise."""
    if not sys.stderr.isatty():
        return _NoProgress()
    return click.progressbar(length=total, label=label, file=sys.stderr, show_pos=True)


# -- the group ------------------------------------------------------------------------

@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="fixedpoint_som")
def cli():
    """Fixed-point Kohonen-map inverse kinematics for the PUMA 560 (Brause).

    Builds (w, Theta, A) tables at chosen bit widths, measures their Cartesian
    positioning error and sets it next to the storage formula (5.1).
    """


@cli.command()
@workspace_options
@click.option("--largest", is_flag=True, help="Also search all centres for the largest passing cube.")
@output_options
def workspace(ws, largest, fmt, out):
    """Validate the workspace cube and print its margins."""
    import numpy as np
    from fixedpoint_som.robot import largest_cube, largest_edge
    rows = ws.margins()
    best = largest_edge(ws.centre, ws.config, ws.robot, dict(shoulder_margin=ws.shoulder_margin,
                                                                 elbow_margin=ws.elbow_margin))
    rows.append({"constraint": "largest edge at this centre", "value": best, "limit": "", "slack": "",
                 "unit": "m", "where": ""})
    if largest:
        c, e = largest_cube(ws.config, ws.robot, dict(shoulder_margin=ws.shoulder_margin,
                                                      elbow_margin=ws.elbow_margin))
        rows.append({"constraint": "largest cube anywhere", "value": e, "limit": "", "slack": "",
                     "unit": "m", "where": "(" + ", ".join(f"{v:.3f}" for v in np.asarray(c)) + ")"})
    title = (f"workspace: cube centre ({', '.join(f'{v:g}' for v in ws.centre)}) m, edge {ws.edge:g} m, "
             f"{ws.config}; origin ({', '.join(f'{v:g}' for v in ws.origin)}) m")
    emit(render(rows, fmt, title=title), out)


def _lattice(text: str):
    """n (meaning n x n x n) or n1xn2xn3."""
    parts = str(text).lower().split("x")
    try:
        vals = [int(p) for p in parts]
    except ValueError:
        fail(f"-n must be an integer or n1xn2xn3, got {text!r}")
    if len(vals) == 1:
        return vals[0]
    if len(vals) != 3:
        fail(f"-n must be an integer or n1xn2xn3, got {text!r}")
    return tuple(vals)


@cli.command()
@click.option("-n", "n", default="10", show_default=True,
              help="Neurons per axis (N = n^3), or a lattice n1xn2xn3 (i along x).")
@resolution_options
@workspace_options
@click.option("-o", "--output", "out", required=True, help="Table file to write (.npz).")
def build(n, r_w, r_theta, r_A, ws, out):
    """Build the converged table of section 4 at the given resolutions and save it."""
    from fixedpoint_som.table import build_table, save_table
    n = _lattice(n)
    tb = build_table(ws, n, r_w, r_theta, r_A)
    save_table(tb, out)
    click.echo(f"wrote {out}: n={n} (N={tb.N}), r_w={r_w} r_theta={r_theta} r_A={r_A}, "
               f"{tb.fmt.bits_per_neuron} bits/neuron, {tb.storage_bits} bits by (5.1), "
               f"accumulator {tb.accumulator_bits} bits", err=True)


def _load(path):
    from fixedpoint_som.table import load_table
    return load_table(path)


@cli.command()
@click.argument("table_file", metavar="TABLE")
@protocol_options
@click.option("--search", type=click.Choice(["auto", "grid", "exact", "brute"]), default="auto", show_default=True,
              help="Winner search: direct index on a lattice, exact bucket search, or brute force.")
@output_options
def evaluate(table_file, n_random, seed, search, fmt, out):
    """Measure a table's positioning error under the protocol (README)."""
    from fixedpoint_som.measure import evaluate as ev
    tb = _load(table_file)
    st = ev(tb, n_random=n_random, seed=seed, search=search)
    f = tb.fmt
    row = {"n": "x".join(str(v) for v in tb.shape), "N": tb.N, "r_w": f.r_w, "r_theta": f.r_theta,
           "r_A": f.r_A, "bits_per_neuron": f.bits_per_neuron, "storage_bits": tb.storage_bits,
           "storage_bytes": (tb.storage_bits + 7) // 8, **st}
    emit(render([row], fmt), out)


def _read_points(source, raw: bool):
    import numpy as np
    text = sys.stdin.read() if source in (None, "-") else _read_text(source)
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = [p.strip() for p in line.replace(";", ",").split(",")] if "," in line or ";" in line \
            else line.split()
        if lineno == 1 and not _numeric(parts[0]):
            continue  # header
        if len(parts) != 3:
            fail(f"line {lineno}: expected 3 values, got {len(parts)}")
        try:
            vals = [int(p) for p in parts] if raw else [float(p) for p in parts]
        except ValueError:
            fail(f"line {lineno}: not {'integers' if raw else 'numbers'}: {line!r}")
        if not raw and not all(math.isfinite(v) for v in vals):
            fail(f"line {lineno}: NaN or infinite coordinate: {line!r}")
        rows.append(vals)
    if not rows:
        fail("no input points")
    return np.array(rows, dtype=np.int64 if raw else np.float64)


def _numeric(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _read_text(path):
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        fail(f"{path}: cannot read ({exc.__class__.__name__}: {exc})")


@cli.command()
@click.argument("table_file", metavar="TABLE")
@click.argument("points", required=False, metavar="[POINTS]")
@click.option("--raw", is_flag=True, help="Inputs and outputs are raw integer codes of the table's formats.")
@click.option("--search", type=click.Choice(["auto", "grid", "exact", "brute"]), default="auto", show_default=True)
@output_options
def lookup(table_file, points, raw, search, fmt, out):
    """Joint angles for wrist positions x,y,z (m) read as CSV from POINTS or stdin."""
    from fixedpoint_som.lookup import api as L
    tb = _load(table_file)
    pts = _read_points(points, raw)
    if raw:
        codes, status = L.lookup_codes(tb, pts, search)
        rows = [{"x0": int(a), "x1": int(b), "x2": int(c), "theta1": int(t[0]), "theta2": int(t[1]),
                 "theta3": int(t[2]), "status": int(s)} for (a, b, c), t, s in zip(pts, codes, status)]
    else:
        th, status = L.lookup(tb, pts, search)
        rows = [{"x": float(p[0]), "y": float(p[1]), "z": float(p[2]), "theta1": float(t[0]),
                 "theta2": float(t[1]), "theta3": float(t[2]), "status": int(s)}
                for p, t, s in zip(pts, th, status)]
    emit(render(rows, fmt), out)


@cli.command()
@click.option("--n", "n_range", default="10:40:10", show_default=True,
              help="Neurons per axis: start:stop:step (stop included), a,b,c or one number.")
@click.option("--rw", "rw_range", default="12:16:4", show_default=True, help="r_w range.")
@click.option("--rth", "rth_range", default="12:16:4", show_default=True, help="r_theta range.")
@click.option("--rA", "ra_range", default="12:16:4", show_default=True, help="r_A range.")
@workspace_options
@protocol_options
@click.option("--layout", type=click.Choice(["bitpacked", "words", "native"]), default=None,
              help="Also give the flash image bytes in this memory layout (column image_bytes).")
@click.option("--word-bits", type=click.Choice(["8", "16", "32"]), default="32", show_default=True,
              help="Word size for --layout bitpacked/words.")
@output_options
@click.option("--store", "store_path", default=None,
              help="Results store (SQLite) [default: OUTPUT.sqlite next to -o; a temporary one for stdout].")
@click.option("--resume", is_flag=True, help="Continue an interrupted sweep from its (existing) store.")
@click.option("--workers", type=click.IntRange(0, 4096), default=1, show_default=True,
              help="Local worker processes (0: one per core).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="Run on local processes or on a Dask distributed cluster (--scheduler).")
@click.option("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://10.0.0.5:8786.")
def sweep(n_range, rw_range, rth_range, ra_range, ws, n_random, seed, layout, word_bits, fmt, out, store_path,
          resume, workers, executor, scheduler):
    """Measure e_max next to the storage (5.1) for every configuration of a grid.

    Each finished configuration is committed to a results store; running the
    same sweep again (or with --resume) computes only the missing rows.
    """
    from fixedpoint_som.sweep import ROW_FIELDS, configurations, parse_range
    from fixedpoint_som.sweep import sweep_rows
    cfgs = configurations(parse_range(n_range, "--n"), parse_range(rw_range, "--rw"),
                          parse_range(rth_range, "--rth"), parse_range(ra_range, "--rA"))
    with _progress(len(cfgs), "sweep") as bar:
        rows = sweep_rows(ws, cfgs, n_random, seed, out, store_path, resume, executor, workers, scheduler,
                          progress=bar.update, note=lambda m: click.echo(m, err=True))
    if layout:  # firmware_model.memory: exact flash image bytes next to (5.1)
        from firmware_model.memory import layout_bytes
        for row in rows:
            row["image_bytes"] = layout_bytes(row["N"], row["r_w"], row["r_theta"], row["r_A"], layout,
                                              int(word_bits))
    emit(render(rows, fmt, tuple(ROW_FIELDS) + (("image_bytes",) if layout else ())), out)


@cli.command()
@click.option("--n", "n_list", default="10,50,100,1000", show_default=True, help="Values of n.")
@output_options
def storage(n_list, fmt, out):
    """Table 5a of the paper recomputed from formula (5.1), with disagreements noted."""
    from fixedpoint_som.table import table_5a
    from fixedpoint_som.sweep import parse_range
    rows = table_5a(parse_range(n_list, "--n"))
    cols = ["n", "N", "SE", "ours_10bit", "paper_10bit", "ours_12bit", "paper_12bit",
            "formula_bytes_10bit", "formula_bytes_12bit", "disagreement"]
    emit(render(rows, fmt, cols if fmt == "table" else None,
                title="Table 5a: 3SE = 4 byte (10-bit), 2SE = 4 byte (12-bit); formula (5.1) bytes for comparison"),
         out)


@cli.command("fit-la")
@click.option("--n", "n_list", default="4,6,8,11,16,23,32,45,64", show_default=True, help="Values of n.")
@workspace_options
@protocol_options
@output_options
def fit_la(n_list, ws, n_random, seed, fmt, out):
    """Measure e^LA over a range of n and fit lg e = a + b lg n (4.3, 4.4)."""
    from fixedpoint_som.measure import fit_power_law, measure_la
    from fixedpoint_som.sweep import parse_range
    ns = parse_range(n_list, "--n")
    with _progress(len(ns), "e^LA") as bar:
        rows = measure_la(ws, ns, n_random, seed, progress=bar.update)
    fits = []
    for stat in ("max", "mean"):
        fr = fit_power_law([r["n"] for r in rows], [r[f"e_la_{stat}_mm"] for r in rows])
        fits.append({"statistic": f"e_la_{stat}", "a": fr["a"], "a_se": fr["a_se"], "b": fr["b"],
                     "b_se": fr["b_se"], "C_mm": fr["C"], "C_se_mm": fr["C_se"], "r2": fr["r2"],
                     "taylor_b": -2.0})
    if fmt == "json":
        import json
        emit(json.dumps({"measurements": rows, "fits": fits}, indent=1) + "\n", out)
    else:
        text = render(rows, fmt, ["n", "N", "e_la_max_mm", "e_la_mean_mm", "e_la_rms_mm", "e_la_p99_mm"])
        text += ("\n" if fmt == "table" else "") + render(fits, fmt, title=(
            "fit lg(e/mm) = a + b lg n (4.3); e = C n^b (4.4); first-order Taylor predicts b = -2"
            if fmt == "table" else None))
        emit(text, out)


@cli.command()
@click.option("-n", "n", type=int, default=10, show_default=True, help="Neurons per axis.")
@click.option("--from", "p_from", default=None, help="Path start x,y,z (m); default: a generic inset diagonal.")
@click.option("--to", "p_to", default=None, help="Path end x,y,z (m).")
@click.option("--samples", type=click.IntRange(2, 10000), default=33, show_default=True,
              help="Samples per visited cell, ends included.")
@click.option("--quantise", "quant", default=None, metavar="RW,RTH,RA",
              help="Also apply these integer formats (only visited neurons are built).")
@workspace_options
@output_options
def path(n, p_from, p_to, samples, quant, ws, fmt, out):
    """Maximum error per neuron along a straight path through the cube (Fig. 4a/4b)."""
    from fixedpoint_som.measure import path_errors
    if (p_from is None) != (p_to is None):
        fail("give both --from and --to, or neither")
    start = _triple(p_from, "--from") if p_from else None
    end = _triple(p_to, "--to") if p_to else None
    res = None
    if quant:
        try:
            res = tuple(int(v) for v in quant.split(","))
        except ValueError:
            fail(f"--quantise must be RW,RTH,RA integers, got {quant!r}")
        if len(res) != 3:
            fail(f"--quantise must be RW,RTH,RA integers, got {quant!r}")
    rows = path_errors(ws, n, start, end, samples, res)
    emit(render(rows, fmt), out)


from . import optimize_commands  # noqa: E402,F401  (registers `optimize`)
from . import reproduce_commands  # noqa: E402,F401  (registers `reproduce`)
from . import learning_commands  # noqa: E402,F401  (registers `train`, `magnification`)
from . import firmware_commands  # noqa: E402,F401  (registers `export-c`, `ranges`)


# -- entry point ------------------------------------------------------------------------


def main(argv=None):
    """Run the CLI; every error becomes one line on stderr and exit status 2."""
    try:
        rv = cli.main(args=argv, prog_name="fpsom", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("fpsom: aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        click.echo(f"fpsom: error: {exc.format_message()}", err=True)
        sys.exit(2)
    except (ValueError, OSError, ArithmeticError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        click.echo(f"fpsom: error: {msg}", err=True)
        sys.exit(2)
    except Exception as exc:  # a bug, not bad input: still one line, but exit status 1
        if os.environ.get("FPSOM_DEBUG"):
            raise
        msg = str(exc).splitlines()[0] if str(exc) else ""
        click.echo(f"fpsom: internal error: {exc.__class__.__name__}: {msg} (FPSOM_DEBUG=1 shows the traceback)",
                   err=True)
        sys.exit(1)
    sys.exit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":
    # ``python -m cli.main``: run the imported module's entry point, so that the command
    # modules (which register on ``cli.main.cli``) are on the group that runs
    from cli.main import main as _main
    _main()
