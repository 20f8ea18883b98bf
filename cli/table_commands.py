"""``fpsom workspace``, ``build``, ``evaluate``, ``lookup`` and ``storage``: one table at a time."""
from __future__ import annotations

import sys

import click

from .app import cli, fail
from .options import pose_options, LATTICE_HELP, kind_option, lattice, load, output_file, output_options, progress, \
    protocol_options, redundancy_options, redundant_kind, refuse_unused, resolution_options, sizes, sizes_options, \
    table_arm_option, workspace_options
from .output import emit, json_text, render
from .schema import provenance
from .units import Quantity, length_help

SEARCHES = ["auto", "grid", "exact", "brute"]
SEARCH_HELP = ("Winner search (2.1): grid = direct index on a regular lattice, exact = the accelerated "
               "exact nearest-prototype search (any table), brute = every prototype compared, auto = grid "
               "when the table is a regular lattice, else exact. All give the same winner.")


@cli.command()
@workspace_options
@click.option("--largest", is_flag=True, help="Also search all centres for the largest passing cube.")
@output_options
def workspace(ws, largest, fmt, out):
    """Validate the workspace cube and print its margins."""
    from fixedpoint_som.robot import workspace_report
    rows = workspace_report(ws, largest, stage=progress)   # the search over all centres: its own stage
    title = (f"workspace: cube centre ({', '.join(f'{v:g}' for v in ws.centre)}) m, edge {ws.edge:g} m, "
             f"{ws.branch}; origin ({', '.join(f'{v:g}' for v in ws.origin)}) m")
    if not ws.fast:
        title = f"arm {ws.arm.name}: " + title
    if fmt == "table":
        def show(v, sep, spec="g"):
            return sep.join(format(x, spec) for x in v) if isinstance(v, list) else v
        rows = [{**r, "value": show(r["value"], " .. ", ".2f"), "limit": show(r["limit"], " .. "),
                 "where_m": "(" + show(r["where_m"], ", ", ".4f") + ")" if r["where_m"] else None} for r in rows]
    emit(render(rows, fmt, title=title, provenance=provenance(ws=ws)), out)


@cli.command()
@click.option("-n", "--n", "n", default="10", show_default=True, help="Neurons per axis: " + LATTICE_HELP + ".")
@resolution_options
@workspace_options
@click.option("-o", "--output", "out", required=True, callback=output_file, help="Table file to write (.npz).")
@kind_option
@redundancy_options
def build(n, r_w, r_theta, r_A, ws, out, kind, joints, prefer, obstacle, gain):
    """Build the converged table of section 4 at the given resolutions and save it.

    With --joints naming more joints than three (a redundant arm, docs/redundancy.md) the table
    answers those joints, each neuron the posture the criterion (--prefer, --obstacle) chooses
    within the self-motion, on the cube of the arm with its extra joints held."""
    from fixedpoint_som.table import save_table
    shape = lattice(n, "-n")
    label = shape[0] if str(n).strip().isdigit() else shape
    ws, kind = redundant_kind(ws, kind, joints, prefer, obstacle, gain)
    tb = kind.build(ws, shape, r_w, r_theta, r_A)
    save_table(tb, out)
    click.echo(f"wrote {out}: {kind.describe_build(tb, label)}", err=True)


@cli.command()
@click.argument("table_file", metavar="TABLE")
@protocol_options
@click.option("--search", type=click.Choice(SEARCHES), default="auto", show_default=True, help=SEARCH_HELP)
@click.option("--bound/--no-bound", default=True, show_default=True,
              help="Also the certified bound over the whole cube, e_bound_mm (docs/certify.md).")
@table_arm_option
@click.option("--samples", "samples_file", default=None,
              help="Held-out robot log (q1,q2,q3,x,y,z; docs/learning.md): joint-space and locally linearised "
                   "Cartesian errors on its rows instead of the protocol (no arm model used). The joint columns "
                   "are in the file units of the table's own arm (radians, metres for a prismatic joint, for a "
                   "built-in arm or a table without an arm); x,y,z in metres.")
@click.option("--sensor-tolerance", type=Quantity("length", minimum=0.0), default=None,
              help=length_help("With --samples: rows outside the cube by at most this are used on its face, farther "
                               "ones skipped, both counted [default: 1e-4 m, 0.1 mm]."))
@pose_options(sampled=True)
@output_options
def evaluate(table_file, n_random, seed, search, bound, arm_name, samples_file, sensor_tolerance, pose, r_R,
             wrist_branch, singular_band, n_poses, orientations, cone, approach, fmt, out):
    """Measure a table's positioning error under the protocol, or on a held-out robot log (--samples).

    Test points: every cell corner, every cell centre and --random uniform random points
    (--seed); Cartesian error |FK(Theta(x)) - x| in mm (max, mean, RMS, 99th percentile) and
    the largest joint error in degrees.  With --samples HELDOUT.csv: the joint error and the
    locally linearised Cartesian error on the log's rows (docs/learning.md).  With --pose: the
    tool-point error (mm) and the orientation error (deg) over --poses poses of the cube x the
    orientation set, with worst-case candidates, and (--bound) certified over every pose the
    lookup answers unflagged (docs/pose.md).
    """
    from fixedpoint_som.kinds import kind_of
    tb = load(table_file, arm_name)
    _refuse_search(tb)
    if pose:
        from .certify_commands import pose_row
        row = pose_row(tb, r_R, wrist_branch, singular_band, bound, n_poses=n_poses, seed=seed,
                       orientations=orientations, cone=cone, approach=approach)
        emit(render([row], fmt, provenance=provenance(table=tb, seed=seed, n_random=n_poses, search=search,
                                                      pose=True)), out)
        return
    if samples_file is not None:
        from .learning_commands import evaluate_log
        emit(render([evaluate_log(tb, samples_file, search, sensor_tolerance)], fmt,
                    provenance=provenance(table=tb, samples=str(samples_file), search=search)), out)
        return
    from fixedpoint_som.certify import uncertifiable_reason
    # a table without an arm (learned from a log) fails below with its own one-line error
    why = uncertifiable_reason(tb) if getattr(tb.workspace, "arm", None) is not None else None
    if why:      # said, never silent: no certificate, and e_max over the sampled points only
        if bound and click.get_current_context().get_parameter_source("bound") is not click.core.ParameterSource.DEFAULT:
            fail(f"--bound: {why}")
        click.echo(f"fpsom: note: no certified bound and no worst-case ascent for this table ({why}); "
                   "e_max is over the protocol's sampled points", err=True)
        bound = False
    from fixedpoint_som.measure import evaluate_steps
    kind = kind_of(tb)
    steps = evaluate_steps(tb, bound)
    stages = ["test points"] + ["worst-case ascent"] * (steps - bool(bound) == 2) + ["certified bound"] * bool(bound)
    label = "evaluate: " + (", ".join(stages) if len(stages) == steps else " and ".join(stages))   # a vertex kind: 1
    with progress(steps, label) as bar:
        st = kind.evaluate(tb, n_random=n_random, seed=seed, search=search, bound=bound, progress=bar.update)
    f = tb.fmt
    cubic = len(set(tb.shape)) == 1
    row = {"n": tb.shape[0] if cubic else None, "shape": list(tb.shape), "N": tb.N, "r_w": f.r_w, "r_theta": f.r_theta,
           "r_A": f.r_A, "bits_per_neuron": f.bits_per_neuron, "storage_bits": tb.storage_bits,
           "storage_bytes": (tb.storage_bits + 7) // 8, **st}
    if kind.kind_column:   # e.g. a vertex kind (docs/kinds.md): N counts vertices
        row = {"kind": kind.name, **row}
    emit(render([row], fmt, provenance=provenance(table=tb, seed=seed, n_random=n_random, search=search)), out)


def _refuse_search(tb) -> None:
    """--search names the winner search of the paper's table; a vertex kind indexes its cell directly."""
    from fixedpoint_som.kinds import kind_of
    if not kind_of(tb).has_search:
        refuse_unused(f"with a {tb.kind} table (it indexes its cell directly: no winner search)", "search")


@cli.command()
@click.argument("table_file", metavar="TABLE")
@click.argument("points", required=False, metavar="[POINTS]")
@click.option("--raw", is_flag=True, help="Inputs and outputs are raw integer codes of the table's formats "
              "(columns x_code..theta3_code); default metres in, radians out.")
@click.option("--search", type=click.Choice(SEARCHES), default="auto", show_default=True, help=SEARCH_HELP)
@pose_options()
@table_arm_option
@output_options
def lookup(table_file, points, raw, search, pose, r_R, wrist_branch, singular_band, arm_name, fmt, out):
    """Joint angles for wrist positions x,y,z (m) read as CSV from POINTS or stdin.

    With --pose: flange poses, columns x_m,y_m,z_m,qw,qx,qy,qz (or r11..r33, a rotation matrix
    row by row), to six joints theta1_rad..theta6_rad and a status (bits: 1 wrist centre clamped,
    2 saturated, 4 singular wrist, 8 a joint 4-6 limit, 16 not an orientation; docs/pose.md).

    Columns x_m, y_m, z_m, theta1_rad..theta3_rad (a table of k joints: ..thetak_rad; with --raw:
    x_code..theta3_code) and
    status: bit 0 (1) = the point lay outside the cube and was clamped onto it, bit 1 (2) =
    an output saturated at the end of its joint-angle range, bit 3 (8) = BLOCKED: a table built
    with --obstacle whose winner neuron's cell lets a link meet an obstacle (the angles are not
    an answer); 0 = none.  How many points were clamped, saturated or blocked is reported on stderr.
    """
    from fixedpoint_som.fileio import read_points
    from fixedpoint_som.kinds import kind_of
    from fixedpoint_som.resources import BYTES_PER_OUTPUT_ROW, require_memory
    tb = load(table_file, arm_name)
    _refuse_search(tb)
    if pose:
        return _lookup_pose(tb, points, search, r_R, wrist_branch, singular_band, fmt, out)
    pts = read_points(sys.stdin if points in (None, "-") else points, integers=raw)
    require_memory(len(pts) * BYTES_PER_OUTPUT_ROW, f"the {len(pts)} rows of the lookup")
    if raw:
        codes, status = kind_of(tb).lookup_codes(tb, pts, search)
        rows = [{"x_code": int(a), "y_code": int(b), "z_code": int(c),
                 **{f"theta{i + 1}_code": int(v) for i, v in enumerate(t)}, "status": int(s)}
                for (a, b, c), t, s in zip(pts, codes, status)]
    else:
        th, status = kind_of(tb).lookup(tb, pts, search)
        rows = [{"x_m": float(p[0]), "y_m": float(p[1]), "z_m": float(p[2]),
                 **{f"theta{i + 1}_rad": float(v) for i, v in enumerate(t)}, "status": int(s)}
                for p, t, s in zip(pts, th, status)]
    import numpy as np
    from .points import outside_note
    st = np.asarray(status)
    clamped, saturated = int(np.count_nonzero(st & 1)), int(np.count_nonzero(st & 2))
    blocked = int(np.count_nonzero(st & 8))
    if blocked:   # a table built with obstacles: never an answer, always said
        click.echo(f"lookup: {blocked} of {len(st)} points refused: their winner neuron is blocked by an obstacle "
                   f"(status bit 3, BLOCKED; never drive the arm to those angles)", err=True)
    note = None if raw else outside_note(pts, tb.workspace.origin, tb.workspace.edge, "points")
    if note:   # one line: the share outside, its likely cause, and the saturated count
        click.echo(f"lookup: warning: {note}; clamped onto the cube (status bit 0), {saturated} saturated (status "
                   f"bit 1)", err=True)
    elif clamped or saturated:
        click.echo(f"lookup: {clamped} of {len(st)} points clamped onto the cube (status bit 0), "
                   f"{saturated} saturated (status bit 1)", err=True)
    emit(render(rows, fmt, provenance=provenance(table=tb, search=search, raw=raw), steps=_code_steps(tb)), out)


def _lookup_pose(tb, points, search, r_R, wrist_branch, singular_band, fmt, out):
    """lookup --pose: fixedpoint_som.pose.lookup_poses on the poses of POINTS (or stdin)."""
    import math

    from fixedpoint_som.pose import read_poses, lookup_poses, status_counts
    p, q = read_poses(sys.stdin if points in (None, "-") else points)
    q6, st = lookup_poses(tb, p, q, r_R, wrist_branch, math.degrees(singular_band), search)
    rows = [{"x_m": float(a[0]), "y_m": float(a[1]), "z_m": float(a[2]), "qw": float(b[0]), "qx": float(b[1]),
             "qy": float(b[2]), "qz": float(b[3]), **{f"theta{i + 1}_rad": float(t[i]) for i in range(6)},
             "status": int(s)} for a, b, t, s in zip(p, q, q6, st)]
    c = status_counts(st)
    flagged = len(st) - c["ok"]
    if flagged:
        click.echo(f"lookup: {flagged} of {len(st)} poses flagged: " + ", ".join(
            f"{k} {v}" for k, v in c.items() if k != "ok" and v) + " (status bits; docs/pose.md)", err=True)
    emit(render(rows, fmt, provenance=provenance(table=tb, search=search, pose=True, r_R=r_R,
                                                 wrist_branch=wrist_branch,
                                                 singular_band_deg=math.degrees(singular_band))), out)


def _code_steps(tb) -> dict:
    """{column: code step} of a table's positions (m) and joint angles (rad): the lookup table shows one step."""
    f = tb.fmt
    steps = {}
    for c, fx in zip(("x_m", "y_m", "z_m"), getattr(f, "positions", ()) or ()):
        steps[c] = float(fx.scale)
    for i, fx in enumerate(getattr(f, "joints", ()) or ()):
        steps[f"theta{i + 1}_rad"] = float(fx.scale)
    return steps


@cli.command()
@sizes_options("10,50,100,1000", "Lattice sizes n (an n^3 lattice each):")
@output_options
def storage(sizes_text, n_one, fmt, out):
    """Table 5a of the paper recomputed from formula (5.1), with disagreements noted."""
    from fixedpoint_som.table import table_5a
    rows = table_5a(sizes(sizes_text, n_one))
    if fmt == "table":   # the printed figures as the paper prints them
        cols = ["n", "N", "SE", "ours_10bit", "paper_10bit", "ours_12bit", "paper_12bit",
                "formula_bytes_10bit", "formula_bytes_12bit", "disagreement"]
        emit(render(rows, fmt, cols, title="Table 5a: 3SE = 4 byte (10-bit), 2SE = 4 byte (12-bit); "
                                           "formula (5.1) bytes for comparison"), out)
        return
    rows = [{col: r[key] for key, col in STORAGE_COLUMNS.items()} for r in rows]   # numbers, schema names
    emit(render(rows, fmt, provenance=provenance()), out)


# fpsom storage --format json/csv: table_5a's keys under the schema's names (cli/schema.py), numbers only
STORAGE_COLUMNS = {"n": "n", "N": "N", "SE": "storage_elements", "bytes_10bit_3per32": "packed_10bit_bytes",
                   "bytes_12bit_2per32": "packed_12bit_bytes", "formula_bytes_10bit": "formula_10bit_bytes",
                   "formula_bytes_12bit": "formula_12bit_bytes", "paper_SE_count": "paper_storage_elements",
                   "paper_10bit_bytes": "paper_packed_10bit_bytes", "paper_12bit_bytes": "paper_packed_12bit_bytes",
                   "disagreement": "disagreement"}


@cli.command()
@click.argument("table_file", metavar="TABLE")
@click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table", show_default=True,
              help="Output format: a summary with the formats table, or one JSON document.")
@click.option("-o", "--output", "out", default=None, callback=output_file,
              help="Write to FILE (atomically) instead of stdout; - for stdout.")
def info(table_file, fmt, out):
    """What TABLE holds: kind, arm, workspace, formats (scale/offset), sizes, provenance, checksum."""
    from fixedpoint_som.kinds import get_kind
    from fixedpoint_som.table import table_info
    d = table_info(table_file)
    if fmt == "json":   # the reading tool's provenance beside the table's own (package_version: its writer)
        from fixedpoint_som.table import load_table
        emit(json_text({"provenance": provenance(table=load_table(table_file)), **d}), out)
        return
    ws = d["workspace"]
    lines = [f"table {d['file']} ({d['file_bytes']} bytes), sha256 {d['checksum_sha256']}",
             f"kind {d['kind']}, arm {d['arm']}, source {d['source']}, seed {d['seed']}, "
             f"written by fixedpoint_som {d['package_version']}",
             f"workspace: cube centre ({', '.join(f'{v:g}' for v in ws['centre'])}) m, edge {ws['edge']:g} m, "
             + (f"configuration {ws['config']}" if ws["config"] else
              f"the branch of posture ({', '.join(f'{v:.4g}' for v in ws['posture'])})" if ws.get("posture")
              else "no arm (learned from a log without --arm)"),
             (f"lattice {'x'.join(map(str, d['shape']))} (N = {d['N']}); r_w = {d['r_w']}, r_theta = {d['r_theta']}, "
              f"r_A = {d['r_A']} bits: {d['bits_per_neuron']} bits per neuron, {d['storage_bits']} bits = "
              f"{d['storage_bytes']} bytes by (5.1)" if not get_kind(d["kind"]).kind_column else
              f"cells {'x'.join(map(str, d['shape']))} ({d['N']} vertices; docs/kinds.md); r_theta = {d['r_theta']}"
              + (f", r_A = {d['r_A']}" if d["r_A"] else "") + f" bits: {d['bits_per_neuron']} bits per vertex, "
              f"{d['storage_bits']} bits = {d['storage_bytes']} bytes by (5.1)'s counterpart; positions: r_w = "
              f"{d['r_w']} bits")
             + f"; arrays in memory {d['array_bytes']} bytes",
             _certificate_line(d["certificate"]),
             *_redundancy_lines(d["metadata"].get("redundancy")),
             *_held_lines((ws.get("arm") or {}) if isinstance(ws, dict) else {}),
             *_blocked_lines(d.get("blocked")),
             "a code q stands for offset + scale * q:", ""]
    rows = [{**r, "signed": "yes" if r["signed"] else "no", "fraction_bits": r.get("fraction_bits")} for r in d["formats"]]
    emit("\n".join(lines) + render(rows, "table", ["quantity", "bits", "signed", "scale", "offset", "unit", "dtype",
                                                  "fraction_bits"]), out)


def _redundancy_lines(r) -> list:
    """A redundant arm's table (fixedpoint_som.redundancy): which joints it answers and the criterion, in one line."""
    if r is None:
        return []
    import math
    if "learned" in r:        # fixedpoint_som.learning: the record of a table learned with the changed (2.4)
        return [f"joints: the table answers joints {','.join(str(i + 1) for i in r['joints'])} (the others held), "
                f"learned with criterion {r['criterion']} by the {r['learned']}"]
    return [f"joints: the table answers joints {','.join(str(i + 1) for i in r['joints'])} (the others held), each "
            f"neuron the posture of criterion {r['criterion']} (gain {r['gain']}, seed posture "
            f"{','.join(f'{v:.4g}' for v in r['seed'])}); largest joint step between neighbours "
            f"{math.degrees(r['neighbour_step_rad']):.3g} deg" +
            (f", {r['unconverged']} neurons still descending" if r["unconverged"] else "")]


def _held_lines(arm) -> list:
    """A k-joint table whose held arm is not its first three joints (the arm record's ``held_joints``), in one line."""
    h = arm.get("held_joints")
    if h is None:
        return []
    rest = [i for i in arm["table_joints"] if i not in h]
    holds = ", ".join(f"joint {i + 1} at {arm['joints'][i]['hold'] or 0.0:g}" for i in rest)
    return [f"held arm: joints {','.join(str(i + 1) for i in h)} ({holds}): the cube, the branch's posture and the "
            f"workspace checks are that three-joint arm's"]


def _blocked_lines(b) -> list:
    """A table built with obstacles: how many neurons are blocked (status bit 3) and the obstacles, in one line."""
    if b is None:
        return []
    import json
    obs = "; ".join(json.dumps(o, sort_keys=True) for o in b["obstacles"])
    return [f"blocked: {b['neurons']} of {b['of']} neurons ({100.0 * b['neurons'] / b['of']:.2f} %) let a link "
            f"(capsule radii {','.join(f'{r:g}' for r in b['radii_m'])} m) meet an obstacle: their targets are "
            f"refused (status bit 3, BLOCKED); obstacles {obs}"]


def _certificate_line(c) -> str:
    """The certificate stored in the table file (fixedpoint_som.table.fileformat), in one line."""
    if c is None:
        return "certificate: none stored (fpsom certify TABLE --write OUT.npz stores one)"
    joint = (f"{c['e_joint_bound_deg']:.6g} deg" if c["e_joint_bound_deg"] is not None else "not finite")
    return (f"certificate: e_bound {c['e_bound_mm']:.6g} mm over the whole cube (largest error found "
            f"{c['e_found_mm']:.6g} mm), joint bound {joint}; {c['method']}, protocol version "
            f"{c['protocol_version']}, gap {c['gap']:g}")

