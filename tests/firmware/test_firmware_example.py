"""examples/: the example firmware (Makefile + main.c) built and run in qemu for an llm and a trilinear table,
through the installed fpsom, checked against the emulation of the one C export."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from firmware_model import targets
from firmware_model.codegen import Export
from firmware_model.convert import STATUS_OUTSIDE
from fixedpoint_som.table import load_table

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "examples")


@pytest.mark.slow
@pytest.mark.toolchain
@pytest.mark.parametrize("target", targets.names())
@pytest.mark.parametrize("kind", ["llm", "trilinear"])
def test_example_firmware_runs_in_qemu(kind, target, tmp_path):
    why = targets.get(target).available()
    fpsom = os.path.join(os.path.dirname(sys.executable), "fpsom")     # the installed entry point
    if why or not shutil.which("make") or not os.path.exists(fpsom):
        pytest.skip(why or ("make not installed" if not shutil.which("make") else f"no {fpsom}"))
    build = str(tmp_path / "build")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHON")}
    r = subprocess.run(["make", "-C", EXAMPLES, "run", f"BUILD={build}", f"FPSOM={fpsom}", f"KIND={kind}",
                        f"TARGET={target}"], capture_output=True, text=True, timeout=600, env=env, cwd=str(tmp_path))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "python3 -m cli.main" not in r.stdout
    assert "--layout bitpacked" in r.stdout          # the layout the optimiser counts
    lines = [ln.split() for ln in r.stdout.splitlines() if ln.startswith(("float ", "um "))]
    assert "example done" in r.stdout and len(lines) == 10
    tb = load_table(os.path.join(build, "table.npz"))
    assert getattr(tb, "kind", "llm") == kind
    ctl = Export(tb, "arm", layout="bitpacked", golden=8)
    assert f'#define ARM_KIND "{kind}"' in open(os.path.join(build, "gen", "arm.h")).read()
    for what, *rest in lines:
        x_um = np.array([int(v) for v in rest[:3]], dtype=np.int64)
        st = int(rest[4])
        urad = np.array([int(v) for v in rest[6:9]])
        want_u, want_st = ctl.lookup_um(x_um[None])
        if what == "um":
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
