"""--help stays fast: it imports neither numpy nor numba (benchmarks/help_speed.py prints the times)."""
from __future__ import annotations

import subprocess
import sys

from cli.main import cli

CODE = """
import contextlib, io, sys
from cli.main import cli
for name in [None] + sorted(cli.commands):
    args = ([name] if name else []) + ["--help"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        try:
            cli.main(args=args, prog_name="fpsom", standalone_mode=False)
        except SystemExit:
            pass
    assert "Usage:" in buf.getvalue(), args
    print(" ".join(args), "HEAVY:" + ",".join(m for m in ("numpy", "numba") if m in sys.modules))
"""


def test_help_imports_no_numerics():
    """Every command's --help, one after another in one fresh interpreter: numpy and numba never imported."""
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True).stdout
    lines = out.strip().splitlines()
    assert len(lines) == len(cli.commands) + 1
    assert all(line.endswith("HEAVY:") for line in lines), lines


def test_quoted_robot_constants_are_the_robot_stage_s():
    import fixedpoint_som.robot as robot
    from cli import options
    assert options.PUMA_CONFIGS == tuple(robot.CONFIGS)
    assert options.PUMA_DEFAULT_CONFIG == robot.DEFAULT_CONFIG
    assert options.DEFAULT_KAPPA == robot.DEFAULT_KAPPA
