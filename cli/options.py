"""Options shared by several commands, and the parsing of option values into library values."""
from __future__ import annotations

import functools
import math

import click

from .app import fail
from .output import FORMATS
from .progress import progress  # noqa: F401  (re-exported: the command modules' stages)


def triple(text: str, what: str, kind: str = "length", size: int = 3) -> tuple:
    """Three (``size``) finite SI values from one argument 'a,b,c' of option ``what`` (cli.units: each with a unit
    or bare; ``kind`` 'length' (m), 'angle' (rad) or 'joint' (rad, m for a prismatic joint))."""
    from .units import parse_vector
    try:
        return parse_vector(text, kind, what, size)
    except ValueError as exc:
        fail(str(exc))


# The robot stage's constants that --help quotes, written here because importing that stage (numpy, numba)
# takes longer than --help may (tests/cli/test_help_speed.py checks they equal fixedpoint_som.robot's).
PUMA_CONFIGS = ("right-up", "right-down", "left-up", "left-down")      # fixedpoint_som.robot.CONFIGS
PUMA_DEFAULT_CONFIG = "right-up"                                         # fixedpoint_som.robot.DEFAULT_CONFIG
DEFAULT_KAPPA = 10.0                                                     # fixedpoint_som.robot.DEFAULT_KAPPA


def lattice(text: str, what: str) -> tuple:
    """The lattice (n1, n2, n3) of option ``what``: n, n1xn2xn3 or n1,n2,n3 (``table.parse_shape``)."""
    from fixedpoint_som.table import ShapeError, parse_shape
    try:
        return parse_shape(str(text))
    except ShapeError:
        fail(f"{what} must be n, n1xn2xn3 or n1,n2,n3 (neurons per axis), got {text!r}")


LATTICE_HELP = "n (N = n^3), n1xn2xn3 or n1,n2,n3 (i along x)"


def sizes_options(default: str, help_text: str):
    """``--sizes LIST`` (a list of lattice sizes n, each an n^3 lattice) and ``-n/--n N`` (one cubic lattice, the
    same as ``--sizes N``: -n is a lattice shape in every command, never a list)."""
    def deco(f):
        f = click.option("-n", "--n", "n_one", default=None, metavar="N",
                         help="One cubic lattice n (the same as --sizes N); a list of sizes is --sizes.")(f)
        return click.option("--sizes", "sizes_text", default=default, show_default=True, metavar="LIST",
                            help=help_text + " start:stop:step (stop included), a,b,c or one number.")(f)
    return deco


def sizes(sizes_text: str, n_one: str | None) -> list[int]:
    """The lattice sizes of :func:`sizes_options` (``fixedpoint_som.sweep.parse_range``)."""
    from fixedpoint_som.sweep import parse_range, range_of_n
    if n_one is None:
        return parse_range(sizes_text, "--sizes", range_of_n)
    if given("sizes_text"):
        fail("give the sizes once: --sizes LIST or -n N, not both")
    from fixedpoint_som.table import ShapeError, parse_shape
    try:
        shape = parse_shape(str(n_one))
    except ShapeError:
        fail(f"-n is one lattice (n, n1xn2xn3 or n1,n2,n3), got {n_one!r}; a list of sizes is --sizes, "
             f"e.g. --sizes 4,5 or --sizes 10:40:10")
    if len(set(shape)) != 1:
        fail(f"this command measures cubic lattices n^3: -n takes one n, not the shape {'x'.join(map(str, shape))}; "
             f"a list of sizes is --sizes, e.g. --sizes 4,5")
    return parse_range(str(shape[0]), "-n", range_of_n)


def arm_spec(spec: str, tip: str | None = None, hold: str | None = None):
    """The arm of ``--arm NAME|FILE`` (with ``--tip``, ``--hold NAME=VALUE,...``): a built-in, a DH file or a
    URDF file."""
    from fixedpoint_som.robot import load_arm
    values = {}
    for item in (hold or "").split(","):
        if not item.strip():
            continue
        name, eq, v = item.partition("=")
        from .units import parse_joint_value
        try:
            values[name.strip()] = parse_joint_value(v, f"--hold {name.strip()}")
        except ValueError as exc:
            fail(f"--hold is NAME=VALUE,... ({exc})" if eq else f"--hold is NAME=VALUE,..., got {item.strip()!r}")
        if not eq or not name.strip() or not math.isfinite(values[name.strip()]):
            fail(f"--hold is NAME=VALUE,... with finite values, got {item.strip()!r}")
    return load_arm(spec, tip, values or None)


def workspace_options(f, armless_log: bool = False):
    """--arm, --tip, --posture, --centre, --edge, --config and the margins; builds ``ws`` for the command.

    A command with :func:`redundancy_options` has --held too (consumed here): the cube is then built on the arm
    whose table answers --joints and whose held arm answers --held (``ArmModel.with_table_joints``), so its
    checks and --posture are that held arm's.

    ``armless_log`` (train): learning from a log (--samples without --density samples) without --arm
    gets the cube alone (``Workspace.armless``, no arm checks); the arm's options are refused then."""
    from .units import Quantity, length_help, vector_help

    @click.option("--arm", "arm_name", default="puma560", show_default=True,
                  help="The arm: a built-in (fpsom arms), a DH file or a URDF file (docs/arms.md).")
    @click.option("--tip", default=None, help="URDF: the link whose origin is the table's point; DH: the tip frame.")
    @click.option("--hold", default=None, help="URDF: values of the joints after the table's three, NAME=VALUE,... "
                  "(each with a unit or bare: radians, metres for a prismatic joint; default 0).")
    @click.option("--posture", default=None, metavar="Q1,Q2,Q3",
                  help=vector_help("Seed posture naming the solution branch; default the arm's. The PUMA takes "
                                   "--config instead (or --posture for the generic path).", "joint"))
    @click.option("--centre", default=None, metavar="X,Y,Z",
                  help=vector_help("Cube centre in the base frame [default: the arm's, as fpsom arms lists]."))
    @click.option("--edge", type=Quantity("length", positive=True), default=None,
                  help=length_help("Cube edge [default: the arm's, as fpsom arms lists]."))
    @click.option("--config", "arm_config", type=click.Choice(PUMA_CONFIGS), default=None,
                  help=f"PUMA 560 configuration: right/left = sign of the reach in the arm plane, up/down = elbow "
                       f"above/below the shoulder-wrist line [default: {PUMA_DEFAULT_CONFIG}].")
    @click.option("--shoulder-margin", type=Quantity("length", minimum=0.0), default=0.10, show_default=True,
                  help=length_help("PUMA: minimum reach |r| from the shoulder singularity."))
    @click.option("--elbow-margin", type=Quantity("length", minimum=0.0), default=0.05, show_default=True,
                  help=length_help("PUMA: minimum distance from the stretched/folded elbow singularity."))
    @click.option("--kappa-max", type=float, default=DEFAULT_KAPPA, show_default=True,
                  help="Any other arm: largest condition number of the Jacobian in the cube.")
    @functools.wraps(f)
    def wrapper(*args, arm_name, tip, hold, posture, centre, edge, arm_config, shoulder_margin, elbow_margin,
                kappa_max, **kw):
        from fixedpoint_som.robot import DEFAULT_CENTRE, DEFAULT_EDGE, Workspace, search_workspace
        held = kw.pop("held", None)
        if held is not None and armless_log and kw.get("samples_file") is not None:
            fail("--held is not used when learning from a log (a table of more joints than three is learned with "
                 "the robot in the loop)")
        if armless_log and kw.get("samples_file") is not None and kw.get("density") != "samples" \
                and not given("arm_name"):
            for name, flag in (("tip", "--tip"), ("hold", "--hold"), ("posture", "--posture"), ("arm_config", "--config"),
                               ("shoulder_margin", "--shoulder-margin"), ("elbow_margin", "--elbow-margin"),
                               ("kappa_max", "--kappa-max")):
                if given(name):
                    fail(f"{flag} is not used when learning from a log without --arm (the cube has no arm)")
            kw["ws"] = Workspace.armless(triple(centre, "--centre") if centre else DEFAULT_CENTRE,
                                         DEFAULT_EDGE if edge is None else edge)
            return f(*args, **kw)
        arm = arm_spec(arm_name, tip, hold)
        if held is not None:
            arm = held_arm_of(arm, kw.get("joints"), held)
        kw_ws = {"posture": triple(posture, "--posture", "joint") if posture else None}
        fast = bool(arm.configs) and not posture
        if fast:
            refuse_unused("with the PUMA 560's closed form (its margins are --shoulder-margin and --elbow-margin; "
                          "--posture takes the generic path)", "kappa_max")
            kw_ws.update(config=arm_config, shoulder_margin=shoulder_margin, elbow_margin=elbow_margin)
        else:
            refuse_unused(f"with arm {arm.name!r}" + (" and --posture" if posture else "") +
                          " (the PUMA 560's closed-form margins; this path bounds --kappa-max)",
                          "shoulder_margin", "elbow_margin")
            if arm_config is not None:
                fail(f"--config names the PUMA 560's configurations; arm {arm.name!r} takes --posture")
            kw_ws["kappa_max"] = kappa_max
        c = triple(centre, "--centre") if centre else None
        if kw.get("largest"):   # `workspace --largest` searches from the arm's model alone: no cube is no error
            kw["ws"], note = search_workspace(arm, centre=c, edge=edge, stage=progress, **kw_ws)
            if note:
                click.echo(f"fpsom: {note}", err=True)
        else:
            kw["ws"] = Workspace.for_arm(arm, centre=c, edge=edge, **kw_ws)
        return f(*args, **kw)
    return wrapper


def redundancy_options(f=None, *, gain: bool = True):
    """--joints, --prefer, --obstacle and (``gain``: a converged table's) --gain: a table answering more joints
    than three (docs/redundancy.md)."""
    if f is None:
        return functools.partial(redundancy_options, gain=gain)
    if gain:
        f = click.option("--gain", type=click.Choice(["pinv", "derivative"]), default=None,
                         help="With --joints: the gain A_c of each neuron, J^+ at its posture (pinv, the default: the "
                              "smaller error) or the derivative of the criterion's posture along the cube.")(f)
    f = click.option("--obstacle", default=None, metavar="FILE",
                     help="With --joints: obstacles (JSON boxes, spheres, capsules in the base frame, m) the links keep "
                          "clear of (the clearance criterion; beside --prefer, their sum).")(f)
    f = click.option("--prefer", default=None, metavar="NAME[:ARGS]",
                     help="With --joints: the criterion choosing each posture in the self-motion, e.g. posture:"
                          "shoulder=0, limits, margin:beta=50, energy:masses=0,0.1,0.09,0.12 (docs/redundancy.md).")(f)
    f = click.option("--held", default=None, metavar="J1,J2,J3",
                     help="With --joints: the three of its joints the held arm answers (1-based, e.g. 1,2,4; the others "
                          "of --joints held at their hold values, 0 if none): the arm whose cube, branch and checks "
                          "the table shares, and whose joints --posture names [default: 1,2,3].")(f)
    f = click.option("--joints", default=None, metavar="J1,J2,...",
                     help="The joints the table answers (1-based; 1,2,3 and any held ones, e.g. 1,2,3,4); the rest "
                          "stay held [default: 1,2,3].")(f)
    return f


def _joint_numbers(text, flag, example):
    try:
        return tuple(int(v) - 1 for v in text.split(","))
    except ValueError:
        fail(f"{flag} is a list of joint numbers, e.g. {example}; got {text!r}")


def held_arm_of(arm, joints, held):
    """The arm whose table answers ``--joints`` and whose held arm answers ``--held`` (1-based lists)."""
    from fixedpoint_som.robot import ArmError
    if joints is None:
        fail("--held names three of the joints --joints names (a table of more joints than three, e.g. "
             "--joints 1,2,3,4 --held 1,2,4)")
    idx, h = _joint_numbers(joints, "--joints", "1,2,3,4"), _joint_numbers(held, "--held", "1,2,4")
    if idx == (0, 1, 2):
        fail("--held names three of the joints --joints names, and a table of three joints is its own held arm")
    try:
        return arm.with_table_joints(idx, h)
    except (ArmError, ValueError) as exc:
        fail(f"--held: {exc}")


def redundant_criterion(ws, joints, prefer, obstacle, unused=("prefer", "obstacle", "gain")):
    """(ws, criterion) of the --joints options: the workspace's arm answering those joints and, for more than three,
    the criterion of --prefer / --obstacle (fixedpoint_som.redundancy.preference); without them (ws, None), the
    options ``unused`` refused if given."""
    idx = None
    if joints is not None:
        try:
            idx = tuple(int(v) - 1 for v in joints.split(","))
        except ValueError:
            fail(f"--joints is a list of joint numbers, e.g. 1,2,3,4; got {joints!r}")
    if idx is None or idx == (0, 1, 2):
        refuse_unused("without --joints naming more joints than three", *unused)
        return ws, None
    from fixedpoint_som.redundancy import preference
    from fixedpoint_som.robot import ArmError, WorkspaceError
    try:
        if ws.arm is None or ws.arm.table_joint_indices != idx:     # not yet the arm of --joints (and --held: workspace_options)
            ws = ws.with_table_joints(idx)
    except (ArmError, WorkspaceError) as exc:
        fail(f"--joints: {exc}")
    try:
        crit = preference(ws.arm.table_chain, prefer, obstacle)
    except ValueError as exc:
        fail(f"--prefer/--obstacle: {exc}" if (prefer or obstacle) else str(exc))
    return ws, crit


def redundant_kind(ws, kind, joints, prefer, obstacle, gain):
    """(ws, kind) of the --joints options: the workspace's arm answering those joints, and for more than three the
    k-joint kind of the criterion (fixedpoint_som.redundancy.ResolvedKind); without them ``ws``, ``kind``."""
    from fixedpoint_som.kinds import DEFAULT_KIND
    if joints is not None and kind.name != DEFAULT_KIND and joints.replace(" ", "") != "1,2,3":
        fail(f"--joints: a table of more joints than three is the paper's table (--kind {DEFAULT_KIND})")
    ws, crit = redundant_criterion(ws, joints, prefer, obstacle)
    if crit is None:
        return ws, kind
    from fixedpoint_som.redundancy import ResolvedKind
    return ws, ResolvedKind(ws.arm.k, crit, gain=gain or "pinv")


def table_arm_option(f):
    """--arm on a command that reads a table: the table is used with the arm it was built for; naming
    another arm is refused."""
    return click.option("--arm", "arm_name", default=None,
                        help="Check that the table was built for this arm (the table's own arm is always used).")(f)


def output_file(ctx, param, value):
    """Option callback: declare the file an output of the command's outputs transaction, refusing
    now a path that can never be written (a missing directory, a directory, a block device;
    fixedpoint_som.fileio.declare_output).  The transaction checks it again, with the inputs,
    when the command writes it, and writes it when the command has succeeded."""
    from fixedpoint_som.fileio import OutputError, declare_output
    if value is not None and value != "-":
        try:
            declare_output(value)
        except OutputError as exc:
            raise click.BadParameter(str(exc)) from None
    return value


def output_options(f):
    from .output import wide_option
    f = click.option("--wide", is_flag=True, expose_value=False, callback=wide_option,
                     help="Tables keep every column whole (default: long text columns are shortened to fit the "
                          "terminal).")(f)
    f = click.option("--format", "fmt", type=click.Choice(FORMATS), default="table", show_default=True,
                     help="Output format: an aligned table, CSV (one table, for pandas.read_csv(f, comment='#')) "
                          "or JSON.")(f)
    f = click.option("-o", "--output", "out", default=None, callback=output_file,
                     help="Write to FILE (atomically) instead of stdout; - for stdout.")(f)
    return f


def protocol_options(f):
    f = click.option("--random", "n_random", type=click.IntRange(0, 10 ** 8), default=100_000,
                     show_default=True, help="Uniform random test points (plus all cell corners and centres).")(f)
    f = click.option("--seed", type=int, default=0, show_default=True, help="Seed of the random test points.")(f)
    return f


def _bits(ctx, param, value):
    from fixedpoint_som.formats import check_bits
    try:
        return check_bits(value, param.opts[0])
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


def optional_bits(ctx, param, value):
    """A bit width option that may be left out (None)."""
    return None if value is None else _bits(ctx, param, value)


def resolution_options(f):
    f = click.option("--rA", "r_A", type=int, default=16, show_default=True, callback=_bits,
                     help="Bits per gain coefficient of A (2..32).")(f)
    f = click.option("--rth", "r_theta", type=int, default=16, show_default=True, callback=_bits,
                     help="Bits per joint angle of Theta (2..32).")(f)
    f = click.option("--rw", "r_w", type=int, default=16, show_default=True, callback=_bits,
                     help="Bits per position coordinate of w and x (2..32).")(f)
    return f


def _kind(ctx, param, value):
    from fixedpoint_som.kinds import get_kind
    return get_kind(value)


def kind_option(f):
    """``--kind``: one table kind, its choices read from the registry (fixedpoint_som.kinds.KINDS); a TableKind."""
    from fixedpoint_som.kinds import DEFAULT_KIND, KINDS
    return click.option("--kind", type=click.Choice(list(KINDS)), default=DEFAULT_KIND, show_default=True,
                        callback=_kind, help="Table kind (docs/kinds.md): the paper's table, or Theta (and gradients) "
                        "at the cell corners; for a vertex kind -n counts cells per axis.")(f)


def parse_kind_list(text, flag: str):
    """The TableKinds of a comma-separated list; an unknown name: one line naming ``flag`` and the choices."""
    from fixedpoint_som.kinds import KindError, parse_kinds
    try:
        return parse_kinds(text)
    except KindError as exc:
        raise click.BadParameter(str(exc), param_hint=flag) from None


def optimised_kinds(kinds_text):
    """The kinds ``fpsom optimize`` chooses among (default: every registered kind); None: the paper's table
    alone (``--kinds llm``), by its own optimiser (5.3) and candidate table."""
    from fixedpoint_som.kinds import DEFAULT_KIND, KINDS, get_kind
    kinds = parse_kind_list(kinds_text, "--kinds") if kinds_text is not None else list(KINDS.values())
    return None if kinds == [get_kind(DEFAULT_KIND)] else kinds


def kinds_help(what: str) -> str:
    """A --kinds help text listing the registered kinds."""
    from fixedpoint_som.kinds import KINDS
    return f"Table kinds, comma separated ({', '.join(KINDS)}; docs/kinds.md): {what}"


def density_options(f):
    from .units import Quantity, length_help, vector_help
    f = click.option("--samples", "samples_file", default=None,
                     help="CSV of x,y,z points, m (--density samples); train without --density samples: a robot log "
                          "q1,q2,q3,x,y,z to learn from (docs/learning.md).")(f)
    f = click.option("--hot-weight", type=float, default=0.5, show_default=True,
                     help="Mixture weight of the Gaussian hot spot, 0..1 (--density hotspot only).")(f)
    f = click.option("--hot-sigma", type=Quantity("length", positive=True), default=0.03, show_default=True,
                     help=length_help("Hot-spot standard deviation (--density hotspot only)."))(f)
    f = click.option("--hot-centre", default=None, metavar="X,Y,Z",
                     help=vector_help("Hot-spot centre (--density hotspot only); default the cube centre."))(f)
    f = click.option("--density", type=click.Choice(["uniform", "hotspot", "samples"]), default="uniform",
                     show_default=True, help="Input density p(x).")(f)
    return f


def given(name: str) -> bool:
    """Whether the option (parameter ``name``) of the running command was given on the command line."""
    from click.core import ParameterSource
    ctx = click.get_current_context(silent=True)
    return bool(ctx) and ctx.get_parameter_source(name) not in (None, ParameterSource.DEFAULT)


def refuse_unused(reason: str, *names: str) -> None:
    """One line on stderr (exit 2) if any of the options ``names`` was given although ``reason`` makes it unused."""
    used = [n for n in names if given(n)]
    if used:
        opts = ", ".join("--" + n.replace("_", "-") for n in used)
        fail(f"{opts} {'is' if len(used) == 1 else 'are'} not used {reason}")


def density(ws, density, hot_centre, hot_sigma, hot_weight, samples_file):
    """The input density of the --density options (options of another density are refused by cli.modes)."""
    from fixedpoint_som.learning import make_density   # options of another density: refused by cli.modes
    c = triple(hot_centre, "--hot-centre") if hot_centre else None
    return make_density(ws, density, centre=c, sigma=hot_sigma, weight=hot_weight, path=samples_file)


def load(path, arm_name=None):
    """The table file ``path``; with ``arm_name`` (``--arm``) refused unless the table was built for that arm."""
    from fixedpoint_som.table import load_table
    tb = load_table(path)
    if arm_name is not None and arm_spec(arm_name) != tb.workspace.arm:
        fail(f"{path} was built for the arm {tb.workspace.arm.name!r}, not --arm {arm_name}; "
             f"a table is used with the arm it was built for")
    return tb


def pose_options(sampled: bool = False):
    """The options of a command's --pose mode (the flange pose: position and orientation, six joints out):
    --pose, --rR, --wrist-branch, --singular-band; with ``sampled`` also the pose set (--poses, --orientations,
    --cone, --approach)."""
    from .units import Quantity, angle_help, vector_help

    def deco(f):
        if sampled:
            f = click.option("--approach", default="natural", show_default=True, metavar="X,Y,Z",
                             help=vector_help("With --pose --orientations cone: the cone's axis (a direction, any "
                                              "length), or 'natural' (the first of straight down, radial, +-x, +-y, "
                                              "+z with the most answered poses)."))(f)
            f = click.option("--cone", "cone", type=Quantity("angle", minimum=0.0), default="30deg",
                             show_default=True,
                             help=angle_help("With --pose: the half-angle of the orientation cone about --approach."))(f)
            f = click.option("--orientations", type=click.Choice(["cone", "all"]), default="cone", show_default=True,
                             help="With --pose: orientations within --cone of --approach, or all rotations (flagged "
                                  "singular ones counted and kept out of the errors).")(f)
            f = click.option("--poses", "n_poses", type=click.IntRange(1, 10 ** 8), default=100_000,
                             show_default=True, help="With --pose: random poses of the set (plus worst-case "
                                                     "candidates around the worst).")(f)
        f = click.option("--singular-band", type=Quantity("angle", minimum=0.0), default="1deg", show_default=True,
                         help=angle_help("With --pose: joint 5 within this of its aligned position is flagged "
                                         "singular (status bit 2)."))(f)
        f = click.option("--wrist-branch", type=click.Choice(["+", "-"]), default="+", show_default=True,
                         help="With --pose: the wrist branch, the sign of sin of joint 5 from the aligned wrist (the "
                              "other one is taken where this one leaves a joint 4-6 limit).")(f)
        f = click.option("--rR", "r_R", type=click.IntRange(4, 24), default=16, show_default=True,
                         help="With --pose: bits per quaternion component (signed Q1.(rR-1)).")(f)
        f = click.option("--pose", "pose", is_flag=True,
                         help="The tool's pose: position and orientation in, all six joints of a spherical-wrist arm "
                              "out (docs/pose.md).")(f)
        return f
    return deco


POSE_OPTIONS = ("r_R", "wrist_branch", "singular_band")
POSE_SET_OPTIONS = ("n_poses", "orientations", "cone", "approach")


def pose_approach(text: str):
    """--approach: 'natural' or a direction x,y,z."""
    return "natural" if text.strip() == "natural" else triple(text, "--approach")


def pose_set(r_R, wrist_branch, singular_band, seed, n_poses, orientations, cone, approach) -> dict:
    """The pose options as the keyword arguments of fixedpoint_som.pose.pose_figures (angles from cli.units' rad)."""
    import math
    return {"r_R": r_R, "branch": 1 if wrist_branch == "+" else -1, "singular_deg": math.degrees(singular_band),
            "n_random": n_poses, "seed": seed, "orientations": orientations, "cone_deg": math.degrees(cone),
            "approach": pose_approach(approach)}


def pose_provenance(r_R, wrist_branch, singular_band, n_poses, orientations, cone, approach) -> dict:
    """The pose set in a command's provenance (typed: bits, deg, a count)."""
    import math
    return {"pose": True, "r_R": r_R, "wrist_branch": wrist_branch, "singular_band_deg": math.degrees(singular_band),
            "poses": n_poses, "orientations": orientations,
            **({"cone_deg": math.degrees(cone), "approach": approach} if orientations == "cone" else {})}
