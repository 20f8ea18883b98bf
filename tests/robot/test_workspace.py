"""Workspace validation: each constraint refuses a cube with a message, and the largest edge hint."""
import math

import numpy as np
import pytest

from fixedpoint_som.robot import (DEFAULT_CENTRE, DEFAULT_EDGE, Workspace, WorkspaceError,
                                      cube_passes, largest_edge)


def test_default_cube_passes_with_positive_margins():
    ws = Workspace()
    assert ws.centre == DEFAULT_CENTRE and ws.edge == DEFAULT_EDGE
    rows = ws.margins()
    assert all(float(r["slack"]) > 0 for r in rows)


def test_papers_cube_is_refused():
    with pytest.raises(WorkspaceError) as e:
        Workspace(edge=0.717)
    msg = str(e.value)
    assert "refused" in msg and "largest cube that passes at this centre has edge" in msg
    assert "\n" not in msg


@pytest.mark.parametrize("kw, needle", [
    (dict(centre=(0.0, -0.3, 0.65), edge=0.25), "shoulder singularity"),
    (dict(centre=(0.05, 0.0, 0.65), edge=0.1), "cylinder of radius d3"),
    (dict(centre=(0.0, -0.7, 0.65), edge=0.3), "stretched arm"),
    (dict(centre=(0.0, -0.157, 0.672), edge=0.004, shoulder_margin=0.0), "folded arm"),
    (dict(centre=(0.0, -0.3, 0.75), edge=0.05), "joint limit: .* joint 3"),
])
def test_each_constraint_refuses(kw, needle):
    with pytest.raises(WorkspaceError, match=needle):
        Workspace(**kw)


def test_bad_parameters():
    with pytest.raises(WorkspaceError, match="edge"):
        Workspace(edge=-1)
    with pytest.raises(WorkspaceError, match="centre"):
        Workspace(centre=(0, float("nan"), 0))
    with pytest.raises(WorkspaceError, match="configuration"):
        Workspace(config="middle")


def test_largest_edge_is_the_boundary():
    e = largest_edge(DEFAULT_CENTRE)
    assert cube_passes(DEFAULT_CENTRE, e)
    assert not cube_passes(DEFAULT_CENTRE, e + 0.002)


def test_exact_checks_agree_with_dense_sampling():
    """The closed-form extremes of |r| and D bound every sampled point of the cube."""
    ws = Workspace()
    rb = ws.arm
    checks = {c.name: c for c in ws.checks()}
    p = ws.sample(31)
    r = np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2 - rb.d3 ** 2)
    D = np.sqrt(rb.reach_squared(p))
    assert r.min() >= checks["shoulder"].value - 1e-12
    assert D.max() <= checks["stretched"].value + 1e-12
    assert D.min() >= checks["folded"].value - 1e-12


def test_joint_angles_continuous_over_the_cube():
    ws = Workspace()
    g = 21
    th = ws.arm.ikine_a(ws.sample(g)[: g ** 3], ws.config).reshape(g, g, g, 3)
    for axis in range(3):
        assert np.abs(np.diff(th, axis=axis)).max() < math.radians(10)
    assert ws.arm.within_limits(th).all()


def test_round_trip_dict():
    ws = Workspace()
    assert Workspace.from_dict(ws.to_dict()) == ws
