"""One output schema: the name, unit and meaning of every column a command writes, and the provenance of a result.

The same quantity has the same column name in every command, and a name carries its unit
(``_mm``, ``_deg``, ``_rad``, ``_m``, ``_bits``, ``_bytes``; ``_code`` for raw integer
codes; no suffix for counts and labels).  A command that adds a column registers it here
(:func:`register`, or a row in :data:`COLUMNS`); ``tests/cli/test_grammar.py`` runs every command
that writes results, in JSON and CSV, and fails on a column that is not registered or a missing provenance.

A result file (``--format json`` or ``csv``) carries its provenance
(:func:`provenance`): tool and protocol version, seed and random points of the test set,
the arm, the workspace and the table kind.  JSON: ``{"provenance": {...}, "columns":
{name: unit}, "rows": [...]}``; CSV: short ``# key: value`` comment lines before the header
(null values left out, the workspace as a few keys; :func:`cli.output.provenance_lines`), one
table per file or stream, every vector a set of columns (:func:`vector_columns`).  A command
with several tables (fit-la: measurements and fits; certify: certificate and cells;
optimize) names them in JSON: ``{"provenance", "columns", NAME: [...], ...}``; in CSV the first
table goes to the stream and each other one to a file of its own (:func:`cli.output.emit_tables`).
"""
from __future__ import annotations

COLUMNS: dict[str, tuple[str, str]] = {
    # configuration
    "n": ("1", "neurons per axis of a cubic lattice (n^3 neurons)"),
    "shape": ("1", "neurons per axis, [n1, n2, n3]"),
    "N": ("1", "number of neurons"),
    "r_w": ("bit", "bits per position coordinate of w and x"),
    "r_theta": ("bit", "bits per joint angle of Theta"),
    "r_A": ("bit", "bits per gain coefficient of A"),
    "bits_per_neuron": ("bit", "3 r_w + 3 r_theta + 9 r_A"),
    "storage_bits": ("bit", "storage by (5.1)"),
    "storage_bytes": ("B", "storage by (5.1), whole bytes"),
    "image_bytes": ("B", "flash image bytes in the chosen layout"),
    # errors under the protocol
    "e_la_max_mm": ("mm", "maximum Cartesian error of the unquantised table (e^LA)"),
    "e_la_mean_mm": ("mm", "mean Cartesian error of the unquantised table"),
    "e_la_rms_mm": ("mm", "RMS Cartesian error of the unquantised table"),
    "e_la_p99_mm": ("mm", "99th percentile Cartesian error of the unquantised table"),
    "e_la_joint_max_deg": ("deg", "maximum joint error of the unquantised table"),
    "e_max_mm": ("mm", "maximum Cartesian error"),
    "e_mean_mm": ("mm", "mean Cartesian error"),
    "e_rms_mm": ("mm", "RMS Cartesian error"),
    "e_p99_mm": ("mm", "99th percentile Cartesian error"),
    "e_joint_max_deg": ("deg", "maximum joint error max_i |Theta_i - IK_i|"),
    "e_bound_mm": ("mm", "certified maximum Cartesian error over the whole cube (docs/certify.md)"),
    "blocked_points": ("1", "test points refused as blocked (status bit 3: the winner's cell lets a link meet an "
                            "obstacle); the error columns are over the others"),
    "blocked_fraction": ("1", "blocked_points / test points: the share of the cube the table refuses"),
    "blocked_neurons": ("1", "neurons whose cell lets a link meet an obstacle (their targets: status bit 3)"),
    "e_bound_answered_mm": ("mm", "certified bound over the unblocked neurons: every target the lookup answers"),
    "blocked": ("", "the neuron is blocked by an obstacle (its targets refused: status bit 3)"),
    "e_joint_bound_deg": ("deg", "certified maximum joint error over the whole cube (docs/certify.md)"),
    # lookup
    "x_m": ("m", "wrist position x"), "y_m": ("m", "wrist position y"), "z_m": ("m", "wrist position z"),
    "theta1_rad": ("rad", "joint angle 1"), "theta2_rad": ("rad", "joint angle 2"),
    "theta3_rad": ("rad", "joint angle 3"),
    "x_code": ("code", "position code x"), "y_code": ("code", "position code y"),
    "z_code": ("code", "position code z"),
    "theta1_code": ("code", "joint code 1"), "theta2_code": ("code", "joint code 2"),
    "theta3_code": ("code", "joint code 3"),
    # a redundant arm's table answers k > 3 joints (fpsom build --joints): its further joints (theta4..6_rad below)
    **{f"theta{i}_code": ("code", f"joint code {i}") for i in range(4, 10)},
    **{f"theta{i}_rad": ("rad", f"joint angle {i}") for i in range(7, 10)},
    # sweep --chip (firmware_model.chip.SWEEP_COLUMNS)
    "chips": ("1", "neuron chips needed"), "chip_cycles_per_lookup": ("cycle", "chip cycles per lookup"),
    "chip_us_per_lookup": ("us", "chip time per lookup"), "chip_e_max_mm": ("mm", "maximum Cartesian error on the chip"),
    "chip_e_mean_mm": ("mm", "mean Cartesian error on the chip"),
    # fpsom chip (firmware_model.chip.chip_report; docs/chip.md)
    "preset": ("", "the neuron chip"), "distance": ("", "the chip's per-unit distance"),
    "units_per_chip": ("1", "neurons per chip (null: unlimited)"), "components": ("1", "vector components per unit"),
    "component_bits": ("bit", "bits per component"), "field_bits_per_unit": ("bit", "table bits each unit holds"),
    "unit_components_used": ("1", "components a unit uses for the table"),
    "cycles_per_lookup": ("cycle", "chip cycles per lookup"), "cycles_broadcast": ("cycle", "cycles to broadcast x"),
    "cycles_distance": ("cycle", "cycles of the distance phase"), "cycles_winner": ("cycle", "cycles of the winner search"),
    "cycles_readout": ("cycle", "cycles to read the winner's fields"),
    "cycles_linear_4_1": ("cycle", "cycles of the linear map (4.1)"), "clock_mhz": ("MHz", "chip clock"),
    "us_per_lookup": ("us", "time per lookup"), "cycles_per_learning_step": ("cycle", "cycles per learning step"),
    "learning_neighbours": ("1", "neighbours updated per learning step"),
    "energy_uj_per_lookup": ("uJ", "energy per lookup (null: no published figure)"),
    "target": ("", "the microcontroller of firmware_model.targets the instructions are counted on"),
    "target_search": ("", "the microcontroller lookup's winner search"),
    "target_note": ("", "how target_instructions was measured"),
    "e_bound_note": ("", "where e_bound_mm comes from, or why the chip has none"),
    "protocol": ("", "how the errors were measured"),
    # fpsom arms (fixedpoint_som.robot): the catalogue and one arm's joints
    "name": ("", "name"), "joints": ("", "joint kinds, R revolute, P prismatic"), "convention": ("", "DH convention"),
    "tip_frame": ("1", "frame whose origin is the table's point"), "closed_form": ("", "closed-form IK, or numerical"),
    "posture": ("rad", "seed posture q1, q2, q3 (m for a prismatic joint)"), "centre_m": ("m", "default cube centre"),
    "edge_m": ("m", "default cube edge"), "source": ("", "where the model comes from"), "joint": ("1", "joint number"),
    "a_m": ("m", "DH link length a"), "alpha_deg": ("deg", "DH link twist alpha"), "d_m": ("m", "DH link offset d"),
    "theta_deg": ("deg", "DH joint angle offset theta"), "min": ("unit", "lower joint limit"),
    "max": ("unit", "upper joint limit"), "role": ("", "a table joint, or held at a value"),
    "redundant": ("1", "joints up to the tip frame that move the table's point, beyond the three a point needs "
                       "(> 0: a redundant arm)"),
    "moves_point": ("", "whether the joint moves the table's point"),
    # workspace (the unit of value, limit and slack is in the column "unit")
    "constraint": ("", "the constraint checked"), "value": ("unit", "its value over the cube (a joint range: [low, high])"),
    "limit": ("unit", "its limit"), "slack": ("unit", "value minus limit, positive when it passes"),
    "unit": ("", "the unit of value, limit and slack"), "where_m": ("m", "the point where the constraint is tightest"),
    "status": ("bits", "bit 0: the point was clamped into the cube; bit 1: an output saturated; bit 3: blocked "
                         "(the winner's cell lets a link meet an obstacle: not an answer)"),
    "kind": ("", "table kind (docs/kinds.md): llm, trilinear, blend or curvature"),
    # path (Fig. 4b)
    "step": ("1", "index of the visited neuron along the path"),
    "i": ("1", "lattice index along x"), "j": ("1", "lattice index along y"), "k": ("1", "lattice index along z"),
    "neuron": ("1", "neuron index"), "t_from": ("1", "path parameter where the path enters the cell (0..1)"),
    "t_to": ("1", "path parameter where the path leaves the cell (0..1)"),
    # the pose (evaluate --pose, certify --pose; docs/pose.md)
    "qw": ("1", "the flange orientation's unit quaternion: w"),
    "qx": ("1", "the flange orientation's unit quaternion: x"),
    "qy": ("1", "the flange orientation's unit quaternion: y"),
    "qz": ("1", "the flange orientation's unit quaternion: z"),
    "theta4_rad": ("rad", "joint 4 (the wrist)"), "theta5_rad": ("rad", "joint 5 (the wrist)"),
    "theta6_rad": ("rad", "joint 6 (the wrist)"),
    "r_R": ("bit", "bits per quaternion component"),
    "wrist_bits": ("bit", "bits per joint 4-6 code"),
    "wrist_branch": ("", "the wrist branch: sign of sin of joint 5 from the aligned wrist"),
    "singular_band_deg": ("deg", "half-width of the singular band of joint 5"),
    "poses": ("1", "random poses of the set"), "orientations": ("", "the orientation set: cone or all"),
    "cone_deg": ("deg", "half-angle of the orientation cone"),
    "candidates": ("1", "worst-case candidate poses around the worst"),
    "candidates_flagged": ("1", "candidate poses the lookup flagged"),
    "poses_ok": ("1", "poses answered unflagged"),
    "poses_clamped": ("1", "poses whose wrist centre was clamped"),
    "poses_saturated": ("1", "poses with a saturated joint 1-3"),
    "poses_singular": ("1", "poses in the singular band"),
    "poses_limit": ("1", "poses beyond a joint 4-6 limit on both branches"),
    "poses_orientation": ("1", "poses whose quaternion is not an orientation"),
    "e_tool_max_mm": ("mm", "largest tool-point error over the sampled unflagged poses"),
    "e_tool_mean_mm": ("mm", "mean tool-point error"), "e_tool_p99_mm": ("mm", "99th percentile tool-point error"),
    "e_orient_max_deg": ("deg", "largest orientation error (the angle of R_hat R^T) over the sampled poses"),
    "e_orient_mean_deg": ("deg", "mean orientation error"),
    "e_orient_p99_deg": ("deg", "99th percentile orientation error"),
    # evaluate --pose, and the pose columns of sweep --pose and optimize --pose
    "e_tool_worst_mm": ("mm", "largest tool-point error over the sampled poses and their worst-case candidates"),
    "e_orient_worst_deg": ("deg", "largest orientation error (the angle of R_hat R^T) over the sampled poses and "
                                  "their worst-case candidates"),
    "e_position_bound_mm": ("mm", "the position table's certified bound over its cube"),
    "e_tool_bound_mm": ("mm", "certified tool-point error of every unflagged pose (docs/pose.md)"),
    "e_orient_bound_deg": ("deg", "certified orientation error of every unflagged pose (docs/pose.md)"),
    "bound_quaternion_deg": ("deg", "certified bound term: the quaternion's quantisation"),
    "bound_wrist_abc_deg": ("deg", "certified bound term: the three wrist angles' arithmetic"),
    "bound_wrist_codes_deg": ("deg", "certified bound term: the joint 4-6 output codes"),
    "approach_x": ("1", "the cone's approach direction: x"), "approach_y": ("1", "the cone's approach direction: y"),
    "approach_z": ("1", "the cone's approach direction: z"),
    # fit-la (4.3, 4.4)
    "statistic": ("", "which error statistic the fit is of"), "a": ("1", "intercept of lg(e/mm) = a + b lg n"),
    "a_se": ("1", "standard error of a"), "b": ("1", "slope of lg(e/mm) = a + b lg n (4.3)"),
    "b_se": ("1", "standard error of b"), "C_mm": ("mm", "C of e = C n^b (4.4)"),
    "C_se_mm": ("mm", "standard error of C"), "r2": ("1", "coefficient of determination of the fit"),
    "taylor_b": ("1", "the slope first-order Taylor predicts (-2)"),
    # storage (Table 5a)
    "storage_elements": ("1", "15 N storage elements (SE) of (5.1)"),
    "packed_10bit_bytes": ("B", "10-bit elements three to a 32-bit word (3SE = 4 byte)"),
    "packed_12bit_bytes": ("B", "12-bit elements two to a 32-bit word (2SE = 4 byte)"),
    "formula_10bit_bytes": ("B", "(5.1) at r_w = r_theta = r_A = 10 bits, exact"),
    "formula_12bit_bytes": ("B", "(5.1) at r_w = r_theta = r_A = 12 bits, exact"),
    "paper_storage_elements": ("1", "the paper's printed SE (null where the paper has no row)"),
    "paper_packed_10bit_bytes": ("B", "the paper's printed 3SE = 4 byte figure"),
    "paper_packed_12bit_bytes": ("B", "the paper's printed 2SE = 4 byte figure"),
    "disagreement": ("", "where the printed figure differs from the formula, and why"),
    # ranges (firmware_model.ranges)
    "intermediate": ("", "an intermediate of the C lookup"), "min_code": ("code", "its smallest possible value"),
    "max_code": ("code", "its largest possible value"), "bits": ("bit", "bits its range needs"),
    "ctype": ("", "the C type chosen for it"),
    # certify (fixedpoint_som.certify)
    "e_found_mm": ("mm", "largest error a search found (a real code), a lower bound"),
    "bound_over_found": ("1", "e_bound_mm / e_found_mm"),
    "boxes": ("1", "boxes the certification refined"), "levels": ("1", "deepest refinement level"),
    "worst_code": ("code", "position code (x, y, z) of the largest error found"),
    # magnification (learning.quality)
    "dim": ("1", "dimension of the map"), "steps": ("1", "learning steps"), "seeds": ("1", "maps (seeds) averaged"),
    "density": ("", "input density p(x)"), "bins": ("1", "bins per axis of the density estimate"),
    "bins_used": ("1", "bins with enough units for the fit"), "alpha": ("1", "exponent of M(x) ~ p(x)^alpha"),
    "alpha_se": ("1", "standard error of alpha over the seeds"), "theory": ("1", "alpha the theory predicts"),
    # optimize (fixedpoint_som.optimum)
    "ID": ("1", "candidate number"), "flash_bytes": ("B", "image bytes plus the search index (and the code)"),
    "predicted_e_max_mm": ("mm", "e_max the error model (5.2) predicts"),
    "measured_e_max_mm": ("mm", "e_max measured under the protocol"),
    "certified_e_bound_mm": ("mm", "certified bound over the whole cube (docs/certify.md)"),
    "feasible": ("", "true when the candidate meets the budget or tolerance"),
    "pareto": ("", "true when no other candidate is both smaller and more accurate"), "note": ("", "remark"),
    "target_instructions": ("instruction", "instructions per lookup on the target (qemu; firmware_model.targets)"),
    "met": ("", "true when the measured e_max meets the tolerance"),
    # train --curve
    "steps_per_neuron": ("1", "learning steps per neuron"),
    # evaluate --samples (a held-out robot log)
    "rows": ("1", "rows of the log"), "joint_mean_mrad": ("mrad", "mean joint error on the log's rows"),
    "joint_max_mrad": ("mrad", "maximum joint error on the log's rows"),
    "cart_lin_mean_mm": ("mm", "mean locally linearised Cartesian error"),
    "cart_lin_max_mm": ("mm", "maximum locally linearised Cartesian error"),
    "cart_lin_p99_mm": ("mm", "99th percentile locally linearised Cartesian error"),
    "singular_A": ("1", "rows whose A could not be inverted for the linearised error"),
    "rows_clamped": ("1", "log rows outside the cube by at most the sensor tolerance, used on its face"),
    "rows_skipped": ("1", "log rows farther outside the cube than the sensor tolerance, not used"),
}

# Names a library row may still use for a quantity the schema names otherwise: rendered under the schema's name.
RENAMES = {"joint_err_max_deg": "e_joint_max_deg", "joint_bound_deg": "e_joint_bound_deg", "bytes_5_1": "storage_bytes"}


def register(name: str, unit: str, meaning: str) -> None:
    """Add a column (a command's own); a name already registered must keep its unit."""
    if name in COLUMNS and COLUMNS[name][0] != unit:
        raise ValueError(f"column {name!r} is registered with unit {COLUMNS[name][0]!r}, not {unit!r}")
    COLUMNS[name] = (unit, meaning)


def canonical(rows: list[dict], columns=None):
    """``rows`` and ``columns`` under the schema's names (:data:`RENAMES`)."""
    rows = [{RENAMES.get(k, k): v for k, v in r.items()} for r in rows]
    return rows, None if columns is None else [RENAMES.get(c, c) for c in columns]


UNIT_SUFFIXES = ("_mm", "_m", "_rad", "_deg", "_code", "_bits", "_bytes")


def vector_columns(name: str, size: int) -> list[str]:
    """The CSV columns of a vector column (registered here with its unit): ``where_m`` (3) ->
    ``where_x_m, where_y_m, where_z_m``; ``posture`` (3) -> ``posture_q1, ...``; a range (2) -> ``NAME_low,
    NAME_high``; else ``NAME_1 ... NAME_k``.  CSV holds one number per cell; JSON keeps the list."""
    suffix = next((u for u in UNIT_SUFFIXES if name.endswith(u)), "")
    base = name[:len(name) - len(suffix)] if suffix else name
    if size == 3:
        parts = ("q1", "q2", "q3") if base in ("posture", "rest_pose") else ("x", "y", "z")
    elif size == 2:
        parts = ("low", "high")
    else:
        parts = tuple(str(i + 1) for i in range(size))
    unit, meaning = COLUMNS.get(name, ("", name))
    out = []
    for part in parts:
        col = f"{base}_{part}{suffix}"
        if col not in COLUMNS:
            register(col, unit, f"{meaning}: {part}" if size != 2 else f"{meaning}: the {part} end")
        out.append(col)
    return out


def unregistered(columns) -> list[str]:
    """The names in ``columns`` that are not in the schema."""
    return sorted(c for c in columns if c not in COLUMNS)


def units(columns) -> dict:
    """{name: unit} of the registered ``columns`` (an unregistered one: ``None``)."""
    return {c: COLUMNS.get(c, (None,))[0] for c in columns}


def provenance(kind: str = "llm", ws=None, seed=None, n_random=None, table=None, arm=None, **extra) -> dict:
    """Where a result comes from: tool and protocol version, test set, arm, workspace, table kind.

    ``table`` (a loaded table) supplies the workspace, and the arm and kind from its
    metadata when present (``puma560`` and ``llm`` -- the linear local map of (4.1) --
    when absent).  A result of no workspace (``fpsom storage``, the 1-D chain) has arm and
    workspace null; an armless workspace (a table learned from a log without --arm) has arm null.  A table of
    k joints adds its ``redundancy`` record (the joints, the criterion); ``extra`` may state it for a table
    built by the command.
    """
    from fixedpoint_som import __version__
    from fixedpoint_som.measure import PROTOCOL_VERSION
    meta = dict(getattr(table, "meta", None) or {})
    if table is not None:
        ws = ws or table.workspace
    wsd = ws.to_dict() if ws is not None else None
    armless = bool(wsd and wsd.get("armless"))    # a table learned from a log without --arm: no arm
    if wsd is not None and not armless:
        arm = arm or getattr(getattr(ws, "arm", None), "name", None) or wsd.get("robot", {}).get("model")
    if (wsd is not None or meta) and not armless:
        arm = arm or meta.get("arm") or "puma560"
    out = {"tool": "fixedpoint_som", "tool_version": __version__, "protocol_version": PROTOCOL_VERSION,
           "seed": seed, "random_points": n_random, "arm": arm,
           "workspace": wsd, "kind": table.kind if table is not None else kind}
    if meta.get("redundancy"):       # a k-joint table: its joints and the criterion that chose its postures
        out["redundancy"] = meta["redundancy"]
    out.update(extra)
    return out
