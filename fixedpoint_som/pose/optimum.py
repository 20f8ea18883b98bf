"""The smallest table for a pose tolerance: the kinds' optimum (``fixedpoint_som.optimum.kinds.choose_kind``)
constrained by the certified tool-point and orientation errors of the six-joint lookup (docs/pose.md).

The certified tool-point error is the position table's certificate plus the wrist's own share (the centre's
code and the lever of the orientation error over the wrist-to-tool offset, :func:`fixedpoint_som.pose.pose_bound`).
:func:`pose_optimum` asks the kinds' optimiser for a position tolerance, certifies the chosen table's pose and,
while the tool-point bound exceeds the tolerance, asks again with the position tolerance lowered by the
excess (while the orientation bound exceeds its tolerance: by the factor ``ORIENT_STEP``, which brings finer joint
codes), at most ``MAX_ROUNDS`` times; both bounds are certified on the table chosen, never assumed.
"""
from __future__ import annotations

from .core import PoseError
from .report import pose_figures

MAX_ROUNDS = 6
ORIENT_STEP = 0.85   # the position tolerance's factor per round while the orientation bound is too large


def pose_optimum(ws, kinds, budget_bytes: float | None = None, tolerance_mm: float | None = None,
                 orientation_tolerance_deg: float | None = None, n_random: int = 100_000, seed: int = 0,
                 quick_model: bool = False, instructions=None, round_progress=None, pose_set: dict | None = None,
                 max_rounds: int = MAX_ROUNDS) -> dict:
    """``choose_kind``'s result for a budget or a tool-point tolerance (mm, certified), the chosen row with its
    :func:`pose_figures` (sampled and certified; ``pose_set``: that function's pose-set arguments), plus
    ``pose_met`` (both pose tolerances certified on the chosen table), ``position_tolerance_mm`` (the position
    tolerance the kinds were optimised for), ``rounds`` and ``pose_note`` (why it is not met).
    ``orientation_tolerance_deg`` constrains the certified orientation error (only with a tolerance).
    ``round_progress(r)`` (a context manager per round r = 1, 2, ..., giving the ``progress(1)`` called once
    per kind optimised) reports the work."""
    import contextlib
    from fixedpoint_som.optimum.kinds import choose_kind
    if orientation_tolerance_deg is not None and tolerance_mm is None:
        raise PoseError("an orientation tolerance constrains the tolerance search: give a tool-point tolerance too")
    pose_set = dict(pose_set or {})
    models: dict = {}
    pos_tol = tolerance_mm
    rounds = 0
    while True:
        rounds += 1
        with (round_progress(rounds) if round_progress else contextlib.nullcontext(None)) as tick:
            res = choose_kind(ws, kinds, budget_bytes, pos_tol, n_random, seed, quick_model, instructions,
                              progress=tick, models=models)
        c = res["chosen"]
        out = {**res, "position_tolerance_mm": pos_tol, "rounds": rounds, "pose_met": False, "pose_note": None}
        if c is None:
            out["pose_note"] = ("no kind meets the budget" if tolerance_mm is None else
                                f"no kind meets the position tolerance {pos_tol:.6g} mm")
            return out
        kind = next(k for k in kinds if k.name == c["kind"])
        tb = kind.build(ws, c["n"], c["r_w"], c["r_theta"], c["r_A"] or 2)
        if c.get("e_bound_mm") is None:   # the position certificate the pose bound starts from
            c["e_bound_mm"] = kind.certify(tb).bound * 1e3
        fig = pose_figures(tb, bound=True, position_bound_mm=c["e_bound_mm"], **pose_set)
        c.update(fig)
        out["table"] = tb
        if tolerance_mm is None:
            out["pose_met"] = True
            return out
        tool, orient = fig["e_tool_bound_mm"], fig["e_orient_bound_deg"]
        orient_ok = orientation_tolerance_deg is None or orient <= orientation_tolerance_deg
        if tool <= tolerance_mm and orient_ok:
            out["pose_met"] = True
            return out
        wrist_share = tool - c["e_bound_mm"]
        nxt = pos_tol
        if tool > tolerance_mm:    # lower the position tolerance by the excess
            nxt = min(pos_tol - (tool - tolerance_mm), tolerance_mm - wrist_share) * (1.0 - 1e-3)
        if not orient_ok:          # a smaller table error brings finer joint codes, the orientation's R03 term
            nxt = min(nxt, pos_tol * ORIENT_STEP)
        if nxt > 0.0 and rounds < max_rounds:
            pos_tol = nxt
            continue
        why = []
        if tool > tolerance_mm:
            why.append(f"the certified tool-point error {tool:.6g} mm exceeds {tolerance_mm:g} mm (the wrist's own "
                       f"share is {wrist_share:.6g} mm)")
        if not orient_ok:
            why.append(f"the certified orientation error {orient:.6g} deg exceeds {orientation_tolerance_deg:g} deg "
                       f"(set by --rR, the singular band and the table's joint bits)")
        out["pose_note"] = "; ".join(why) + f", after {rounds} round(s)"
        return out
