"""Nothing silently ignored: the options each command's modes do not use, in one table.

Each entry of :data:`UNUSED` names a command, the options (parameter names) a mode does not
use, the test on the command's parsed values that selects that mode, and the reason.  Every
command of the ``fpsom`` group is a :class:`cli.app.CheckedCommand`, which asks :func:`refusal`
before it runs: an option given on the command line (not a default) that its mode does not
use is refused with one line on stderr and exit status 2.  Options that only a table's kind
makes unused (known after the table is read) are refused by the command with the same
:func:`cli.options.refuse_unused`.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

WORKSPACE = ("arm_name", "tip", "hold", "posture", "centre", "edge", "arm_config", "shoulder_margin",
             "elbow_margin", "kappa_max")
HOTSPOT = ("hot_centre", "hot_sigma", "hot_weight")


class Unused(NamedTuple):
    options: tuple          # parameter names of the options the mode does not use
    when: Callable          # params (dict) -> True in that mode
    reason: object          # "{is_} not used with ..." ({is_}: is/are), or params -> that text


def _gain_kinds():
    from fixedpoint_som.kinds import KINDS
    return [k.name for k in KINDS.values() if k.uses_r_A]


def _sweep_kinds(p):
    from fixedpoint_som.kinds import KindError, parse_kinds
    try:
        return parse_kinds(p["kinds_text"])
    except KindError:   # the command's own parsing says so, with the choices
        return []


def _optimised_kinds(p):
    """As :func:`cli.options.optimised_kinds` (None: the paper's table alone), from the library's parser (no
    import of cli.options here: app -> modes -> options -> app would be a cycle)."""
    from fixedpoint_som.kinds import DEFAULT_KIND, KINDS, KindError, get_kind, parse_kinds
    try:
        kinds = parse_kinds(p["kinds_text"]) if p["kinds_text"] is not None else list(KINDS.values())
    except KindError:   # an unknown kind: the command's own parsing says so, with the choices
        return None
    return None if kinds == [get_kind(DEFAULT_KIND)] else kinds


def _more_joints(p):
    """--joints naming more joints than three (a redundant arm's k-joint table; cli.options.redundant_criterion)."""
    j = p.get("joints")
    return j is not None and j.replace(" ", "") != "1,2,3"


def _nothing_random(p):
    return p.get("n_random") == 0


def _from_log(p):
    """train --samples LOG.csv without --density samples: learning from a robot's log."""
    return p["samples_file"] is not None and p["density"] != "samples"


def _not_hotspot(p):
    return f"{{is_}} not used with --density {p['density']} (only with --density hotspot)"


# options that learning from a log does not use (it moves no robot and draws from the log)
LOG_UNUSED = ("rule", "guard_abs") + HOTSPOT + ("curve_file", "curve_every", "curve_random")

SEED_RULE = Unused(("seed",), _nothing_random, "{is_} not used with --random 0 (no random test points to seed)")

# the --pose modes (cli.options.pose_options)
POSE = ("r_R", "wrist_branch", "singular_band")
POSE_SET = ("n_poses", "orientations", "cone", "approach")
NO_POSE = Unused(POSE, lambda p: not p["pose"], "{is_} used only with --pose (the flange pose's formats)")
NO_POSE_SET = Unused(POSE_SET, lambda p: not p["pose"], "{is_} used only with --pose (the pose set)")

UNUSED: dict[str, list[Unused]] = {
    "build": [Unused(("r_A",), lambda p: not p["kind"].uses_r_A,
                     lambda p: f"{{is_}} not used with --kind {p['kind'].name} (it stores no gains; "
                               f"{', '.join(_gain_kinds())} do)")],
    "evaluate": [Unused(("n_random", "seed", "bound"), lambda p: p["samples_file"] is not None,
                        "{is_} not used with --samples (the held-out rows are the test set; no certified bound on a log)"),
                 Unused(("sensor_tolerance",), lambda p: p["samples_file"] is None,
                        "{is_} used only with --samples (the tolerance of a held-out log's positions)"),
                 SEED_RULE, NO_POSE, NO_POSE_SET,
                 Unused(("samples_file", "n_random"), lambda p: p["pose"],
                        "{is_} not used with --pose (its test set is --poses poses of the cube x orientations)"),
                 Unused(("cone", "approach"), lambda p: p["pose"] and p["orientations"] == "all",
                        "{is_} not used with --orientations all (every rotation)")],
    "lookup": [NO_POSE, Unused(("raw",), lambda p: p["pose"],
                               "{is_} not used with --pose (poses in metres and unit quaternions)")],
    "sweep": [Unused(("word_bits",), lambda p: p["layout"] in (None, "native"),
                     "{is_} not used without --layout bitpacked or words (the word size of those layouts)"),
              Unused(("chip_distance",), lambda p: p["chip"] is None, "{is_} not used without --chip"),
              Unused(("ra_range",), lambda p: bool(_sweep_kinds(p)) and not any(k.uses_r_A for k in _sweep_kinds(p)),
                     lambda p: f"{{is_}} not used with --kind {','.join(k.name for k in _sweep_kinds(p))} (it stores "
                               f"no gains; its rows would repeat)"),
              Unused(("scheduler",), lambda p: p["executor"] != "dask", "{is_} not used without --executor dask"),
              NO_POSE, NO_POSE_SET,
              Unused(("cone", "approach"), lambda p: p["pose"] and p["orientations"] == "all",
                     "{is_} not used with --orientations all (every rotation)"),
              Unused(("workers",), lambda p: p["executor"] == "dask",
                     "{is_} not used with --executor dask (the cluster's workers run the sweep)"),
              SEED_RULE],
    "fit-la": [SEED_RULE],
    "chip": [SEED_RULE],
    "optimize": [Unused(("pose", "plot_path", "layout", "word_bits", "count_code", "no_model_cache", "max_n"),
                        _more_joints, "{is_} not used with --joints naming more joints than three (the paper's "
                                      "optimiser over the k-joint tables of the criterion, each costed as its "
                                      "bitpacked/32 image)"),
                 NO_POSE, NO_POSE_SET,
                 Unused(("orientation_tolerance",), lambda p: not p["pose"] or p["tolerance"] is None,
                        "{is_} used only with --pose --tolerance (the certified orientation error it constrains)"),
                 Unused(("cone", "approach"), lambda p: p["pose"] and p["orientations"] == "all",
                        "{is_} not used with --orientations all (every rotation)"),
                 Unused(("max_instructions", "plot_path", "layout", "word_bits", "count_code", "no_model_cache", "max_n"),
                        lambda p: p["pose"],
                        "{is_} not used with --pose (each kind costed as its bitpacked/32 image by its own model)"),
                 Unused(("max_n",), lambda p: p["budget"] is not None,
                        "{is_} not used with --budget (--max-n caps the tolerance search)"),
                 Unused(("layout", "word_bits", "count_code", "no_model_cache", "max_n"),
                        lambda p: _optimised_kinds(p) is not None or p.get("max_instructions") is not None,
                        "{is_} used only with --kinds llm (the paper's table by its own optimiser) without "
                        "--max-instructions; over several kinds each is costed as its bitpacked/32 image by its own model"),
                 Unused(("word_bits",), lambda p: p["layout"] == "native",
                        "{is_} not used with --layout native (the word size of the bitpacked and words layouts)"),
                 Unused(("target",), lambda p: (not p["count_code"] and _optimised_kinds(p) is None
                                                and p.get("max_instructions") is None),
                        "{is_} not used without --count-code or --max-instructions when --kinds llm (the core whose "
                        "code size it measures); over several kinds it is the core whose instructions per lookup are counted"),
                 SEED_RULE],
    "certify": [Unused(("worst",), lambda p: p["cells"], "{is_} not used with --cells (every cell is listed)"),
                NO_POSE, Unused(("cells", "worst", "table_out"), lambda p: p["pose"],
                                "{is_} not used with --pose (one certificate over every unflagged pose)")],
    "export-c": [NO_POSE, Unused(("index_shift",), lambda p: p["search"] in ("grid", "brute"),
                        "{is_} not used with --search grid or brute (it sizes the exact search's bucket index)"),
                 Unused(("word_bits",), lambda p: p["layout"] == "native",
                        "{is_} not used with --layout native (the word size of the bitpacked and words layouts)")],
    "train": [Unused(LOG_UNUSED, _from_log, "{is_} not used when learning from a log (--samples LOG.csv): no robot "
                                            "moves"),
              Unused(("density",), _from_log, "{is_} not used when learning from a log: the log's rows are the inputs "
                                              "(--density samples --samples FILE draws x,y,z positions for robot "
                                              "learning)"),
              Unused(("joints", "prefer", "obstacle"), _from_log,
                     "{is_} not used when learning from a log (--samples LOG.csv): a log has no fine moves to learn "
                     "the self-motion from (the changed (2.4) needs the robot in the loop)"),
              Unused(("sensor_tolerance",), lambda p: not _from_log(p),
                     "{is_} used only when learning from a log (--samples LOG.csv without --density samples)"),
              Unused(("rounding",), lambda p: p["mode"] == "float",
                     "{is_} not used with --mode float (the rounding of integer updates, --mode int)"),
              Unused(("curve_every", "curve_random"), lambda p: p["curve_file"] is None, "{is_} used only with --curve"),
              Unused(HOTSPOT, lambda p: p["density"] != "hotspot", _not_hotspot)],
    "magnification": [
        Unused(("bins", "density", "samples_file") + HOTSPOT + WORKSPACE, lambda p: p["dim"] == "1",
               "{is_} not used with --dim 1 (the 1-D chain on [0, 1] has its own density, --slope)"),
        Unused(("slope", "trim", "radius"), lambda p: p["dim"] == "3", "{is_} not used with --dim 3 (they shape the 1-D chain)"),
        Unused(HOTSPOT, lambda p: p["density"] != "hotspot", _not_hotspot),
        Unused(("samples_file",), lambda p: p["density"] != "samples", "{is_} not used without --density samples")],
    "arms": [Unused(("tip", "hold"), lambda p: p["arm_name"] is None, "{is_} not used without an ARM (they shape one arm)"),
             Unused(("fmt",), lambda p: p["as_dh"], "{is_} not used with --dh (the DH file is its own format)")],
}


def flag(command, name: str) -> str:
    """The long option of parameter ``name`` of ``command`` (``--hot-sigma``)."""
    for p in command.params:
        if p.name == name:
            longs = [o for o in p.opts if o.startswith("--")]
            return longs[0] if longs else p.opts[0]
    return "--" + name.replace("_", "-")


def unused_given(ctx) -> list[tuple[list[str], str]]:
    """[(flags, reason)] of the options given to ``ctx``'s command that its mode does not use."""
    from click.core import ParameterSource
    out = []
    for rule in UNUSED.get(ctx.command.name, ()):
        if not rule.when(ctx.params):
            continue
        names = [n for n in rule.options if ctx.get_parameter_source(n) not in (None, ParameterSource.DEFAULT)]
        if names:
            reason = rule.reason(ctx.params) if callable(rule.reason) else rule.reason
            out.append(([flag(ctx.command, n) for n in names], reason.format(is_="is" if len(names) == 1 else "are")))
    return out


def refusal(ctx) -> str | None:
    """The one-line refusal of the first rule an option given to ``ctx``'s command breaks, or None."""
    for flags, reason in unused_given(ctx)[:1]:
        return f"{', '.join(flags)} {reason}"
    return None
