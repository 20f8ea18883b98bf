"""``workspace --largest``: a cube from the arm's model alone, never smaller than the one at a start centre."""
import dataclasses
import json

import pytest

from fixedpoint_som.robot import (DEFAULT_CENTRE, Workspace, WorkspaceError, builtin, cube_passes, largest_cube,
                                  largest_edge, search_workspace)
from fixedpoint_som.robot.models import BUILTINS
from naive.cli import run, said

G = 13          # a coarse check grid keeps the searches quick; the property holds for any grid


def _margins(arm):
    ws = Workspace.for_arm(arm, check_grid=G)
    if ws.fast:
        return dict(shoulder_margin=ws.shoulder_margin, elbow_margin=ws.elbow_margin, check_grid=G)
    return ws._margins_kw()


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_largest_anywhere_is_at_least_the_largest_at_the_default_centre(name):
    arm = builtin(name)
    m = _margins(arm)
    at_centre = largest_edge(arm.cube[0], None, arm, m, tol=1e-3)
    c, e = largest_cube(None, arm, m, steps=5)
    assert c is not None and e >= at_centre > 0
    assert cube_passes(c, e, None, arm, **m)
    # from the model alone: the same arm without a stated cube still finds a passing cube
    bare = dataclasses.replace(arm, cube=None)
    c2, e2 = largest_cube(None, bare, m, steps=5)
    assert c2 is not None and e2 > 0 and cube_passes(c2, e2, None, bare, **m)


def test_a_start_centre_is_never_beaten_by_a_coarse_search():
    # steps=2 looks only at the reach box's corners, where nothing passes: the start centre still counts
    arm = builtin("puma560")
    m = dict(shoulder_margin=0.10, elbow_margin=0.05, check_grid=G)
    c, e = largest_cube(None, arm, m, steps=2, start=DEFAULT_CENTRE)
    assert e >= largest_edge(DEFAULT_CENTRE, None, arm, m, tol=1e-3) > 0.35


def test_search_workspace_from_the_model_alone_and_from_a_failing_cube():
    arm = dataclasses.replace(builtin("leg3"), cube=None)
    with pytest.raises(WorkspaceError, match="states no default cube"):
        Workspace.for_arm(arm)
    ws, note = search_workspace(arm, check_grid=G)
    assert ws.edge > 0 and all(ch.ok for ch in ws.checks())
    assert "states no cube" in note and "largest cube found anywhere" in note
    c = builtin("leg3").cube[0]
    ws2, note = search_workspace(arm, centre=c, edge=5.0, check_grid=G)     # refused as given: the largest there
    assert ws2.centre == tuple(c) and ws2.edge == largest_edge(c, None, arm, ws2._margins_kw())
    assert "refused" in note and "largest cube that passes at this centre" in note and "\n" not in note
    ws3, note = search_workspace(builtin("leg3"), check_grid=G)             # the stated cube passes: no note
    assert note is None and ws3.centre == tuple(c)


DH_NO_CUBE = """\
# written for this test: a PUMA-like arm with a 70 deg shoulder twist, no cube line
name: twisted
convention: standard
units: m deg
joint waist    revolute a=0    alpha=70  d=0.60 theta=0 min=-160 max=160
joint shoulder revolute a=0.40 alpha=0   d=0.08 theta=0 min=-45  max=225
joint elbow    revolute a=0.03 alpha=-90 d=0    theta=0 min=-225 max=45
joint wrist    revolute a=0    alpha=90  d=0.40 theta=0 min=-170 max=170 hold=0
tip: 4
posture: -69 52 -178
"""


@pytest.mark.slow
def test_workspace_largest_on_a_dh_file_without_a_cube(tmp_path, capsys):
    f = tmp_path / "twisted.dh"
    f.write_text(DH_NO_CUBE)
    code, out, err = run(["workspace", "--arm", str(f)], capsys)
    assert code == 2 and out == "" and "states no default cube" in err
    code, out, err = run(["workspace", "--arm", str(f), "--largest", "--kappa-max", "10", "--format", "json"],
                         capsys)
    assert code == 0, err
    rows = {r["constraint"]: r for r in json.loads(out)["rows"]}
    here, anywhere = rows["largest edge at this centre"]["value"], rows["largest cube anywhere"]["value"]
    assert anywhere >= here > 0.1 and "states no cube" in err and len(said(err)) == 1
    # a start cube that fails is no dead end either: the report is on the largest cube at its centre
    code, out, err = run(["workspace", "--arm", str(f), "--centre", "0,-0.5,0.55", "--edge", "0.9", "--largest",
                          "--format", "json"], capsys)
    assert code == 0, err
    assert "refused" in err and "reporting on the largest cube that passes at this centre" in err
    doc = json.loads(out)
    rows = {r["constraint"]: r for r in doc["rows"]}
    assert rows["largest cube anywhere"]["value"] >= rows["largest edge at this centre"]["value"] > 0
