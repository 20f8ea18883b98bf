"""Vertex-kind sweep rows in the results store: committed per configuration, resumable, kinds never mixed."""
from __future__ import annotations

import pytest

from fixedpoint_som.kinds import get_kind
from fixedpoint_som.robot import Workspace
from fixedpoint_som.sweep import sweep_rows
from fixedpoint_som.sweep.kinds import kind_context, kind_into_store
from fixedpoint_som.sweep.store import ResultsStore, context_key, sweep_context

CFGS = [(3, 10, 8, 4), (3, 10, 10, 4), (4, 10, 8, 4), (4, 10, 10, 4)]


class Stop(Exception):
    pass


def test_resume_after_a_partial_run_gives_identical_rows(tmp_path):
    ws = Workspace()
    full = sweep_rows(ws, CFGS, 300, 0, store_path=str(tmp_path / "fresh.sqlite"), kind=get_kind("curvature"))
    path = tmp_path / "part.sqlite"
    done = []

    def stop_after_two(k):
        done.append(k)
        if len(done) == 2:
            raise Stop()
    with ResultsStore(path) as st, pytest.raises(Stop):
        kind_into_store(st, ws, get_kind("curvature"), CFGS, 300, 0, progress=stop_after_two)
    with ResultsStore(path) as st:
        assert st.count(context_key(kind_context(ws, get_kind("curvature"), 300, 0))) == 2     # the rows finished
    notes = []
    again = sweep_rows(ws, CFGS, 300, 0, store_path=str(path), resume=True, kind=get_kind("curvature"), note=notes.append)
    assert again == full
    assert "curvature: 2 of 4 configurations already finished, 2 computed" in notes[0]
    assert all(r["kind"] == "curvature" for r in again) and [r["n"] for r in again] == [3, 3, 4, 4]


def test_kinds_never_mix_in_one_store(tmp_path):
    ws = Workspace()
    path = str(tmp_path / "s.sqlite")
    tri = sweep_rows(ws, CFGS[:2], 300, 0, store_path=path, kind=get_kind("trilinear"))
    cur = sweep_rows(ws, CFGS[:2], 300, 0, store_path=path, kind=get_kind("curvature"))
    keys = {context_key(kind_context(ws, get_kind(k), 300, 0)) for k in ("trilinear", "curvature")}
    keys.add(context_key(sweep_context(ws, 300, 0)))
    assert len(keys) == 3
    assert [r["kind"] for r in tri] == ["trilinear"] * 2 and [r["kind"] for r in cur] == ["curvature"] * 2
    assert tri[0]["storage_bits"] != cur[0]["storage_bits"]
    with ResultsStore(path) as st:
        assert st.count(context_key(sweep_context(ws, 300, 0))) == 0      # no llm row was written
        assert st.count() == 4
