"""The report's figure checks and small helpers, on small inputs (fast)."""
import math

import numpy as np
import pytest

from fixedpoint_som.measure import path_errors
from fixedpoint_som.robot import Workspace
from reproduce.report import (PATH_P, arm_points, pyplot, cell_la_error, figure, figure_problems, outside_legend,
                              path_point_p, versus_ik)

WS = Workspace()


def test_figure_problems_flags_clipped_labels_legends_over_data_and_missing_titles():
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(3, 2))               # no constrained layout: the big x label is cut
    ax.plot(np.arange(10), np.arange(10), label="data")
    ax.set_xlabel("x\nx\nx\nx\nx (m)", fontsize=20)
    ax.legend(loc="center")                              # sits on the line
    p = figure_problems(fig)
    assert any("outside the canvas" in s for s in p)
    assert any("legend covers data" in s for s in p)
    assert any("no title" in s for s in p)
    plt.close(fig)
    fig, ax = figure(plt, figsize=(4, 3))
    ax.plot(np.arange(10), np.arange(10), label="data")
    ax.scatter([2], [3], label="marker")
    ax.set_xlabel("x (m)")
    ax.set_title("fine")
    outside_legend(ax)
    assert figure_problems(fig) == []
    plt.close(fig)


def test_arm_drawing_reaches_the_wrist_centre_of_fk():
    th = WS.arm.ikine_a(WS.centre, WS.config)
    pts = arm_points(WS.arm, th)
    assert np.allclose(pts[-1], WS.arm.fk(th), atol=1e-12)
    assert math.isclose(np.linalg.norm(pts[1] - pts[0]), WS.arm.d1)


def test_cell_maximum_at_p_is_the_path_neurons_cell_maximum():
    rows = path_errors(WS, 10, samples_per_cell=5, over="cell")
    k = next(r for r in rows if r["t_from"] <= PATH_P <= r["t_to"])
    assert math.isclose(k["e_max_mm"], cell_la_error(WS, 10, path_point_p(WS), 5), rel_tol=1e-9)
    piece = path_errors(WS, 10, samples_per_cell=5, over="piece")
    assert all(c["e_max_mm"] >= p["e_max_mm"] * (1 - 1e-12) for c, p in zip(rows, piece))
    with pytest.raises(ValueError, match="cell or piece"):
        path_errors(WS, 10, over="corner")


def test_versus_ik_says_slower_when_the_lookup_costs_more():
    assert versus_ik(145.0) == "145.0× fewer instructions"
    assert "slower" in versus_ik(0.7) and "1.4×" in versus_ik(0.7)
