"""examples/: the example firmware (Makefile + main.c) built and run in qemu, checked against the emulator."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from firmware_model import targets
from firmware_model.controller import Controller, STATUS_OUTSIDE
from fixedpoint_som.table import load_table

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "examples")


@pytest.mark.slow
@pytest.mark.toolchain
@pytest.mark.parametrize("target", targets.names())
def test_example_firmware_runs_in_qemu(tmp_path, target):
    why = targets.get(target).available()
    if why or not shutil.which("make"):
        pytest.skip(why or "make not installed")
    build = str(tmp_path / "build")
    root = os.path.dirname(EXAMPLES)
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run(["make", "-C", EXAMPLES, "run", f"BUILD={build}", f"PYTHON={sys.executable}",
                        f"TARGET={target}"],
                       capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    lines = [ln.split() for ln in r.stdout.splitlines() if ln.startswith(("float ", "um "))]
    assert "example done" in r.stdout and len(lines) == 10
    ctl = Controller(load_table(os.path.join(build, "table.npz")), "native")
    for kind, *rest in lines:
        x_um = np.array([int(v) for v in rest[:3]], dtype=np.int64)
        st = int(rest[4])
        urad = np.array([int(v) for v in rest[6:9]])
        want_u, want_st = ctl.lookup_um(x_um[None])
        if kind == "um":
            np.testing.assert_array_equal(urad, want_u[0])
            assert st == want_st[0]
        if abs(x_um[0]) > 10 ** 6 or x_um[1] == 2 ** 31 - 1:          # 5 m away, NaN: unreachable
            assert st & STATUS_OUTSIDE and "UNREACHABLE" in " ".join(rest)
        else:
            assert st == 0
    # the float lines: main.c's targets in float32, the float emulation, main.c's rounding to urad
    f = ctl.table.fmt
    X = (1 << f.r_w) - 1
    f32 = np.float32
    c = [f32(0.5 * (p.offset + (p.offset + p.scale * X))) for p in f.positions]
    points = np.array([[c[0], c[1], c[2]], [c[0] + f32(0.05), c[1] - f32(0.03), c[2] + f32(0.02)],
                        [c[0] - f32(0.1), c[1] + f32(0.1), c[2] - f32(0.1)], [f32(5.0), c[1], c[2]],
                        [c[0], f32("nan"), c[2]]], dtype=f32)
    th, st = ctl.lookup_metres(points, "float")
    v = th * f32(1e6)
    want = np.where(v < 0, v - f32(0.5), v + f32(0.5)).astype(np.int64)       # (long)(v -+ 0.5f): truncation
    got = np.array([[int(x) for x in ln[7:10]] for ln in lines if ln[0] == "float"])
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal([int(ln[5]) for ln in lines if ln[0] == "float"], st)
