"""The ``fpsom`` command: a thin click layer, one library call per command.

Data goes to stdout (or ``-o FILE``, written atomically), progress and errors to
stderr.  Any error -- bad options, bad input files, refused workspaces -- is one
line on stderr and exit status 2.

Layout: the group is :data:`cli.app.cli`; shared options are in :mod:`cli.options`;
each ``*_commands`` module adds its commands to the group; library errors are worded
for the command line in :mod:`cli.errors`.  This module imports the command modules
and holds the entry point :func:`main` (console script ``fpsom``, or ``python -m cli.main``).
"""
from __future__ import annotations

import os
import sys

import click

from . import firmware_commands, learning_commands, measure_commands, optimize_commands  # noqa: F401
from . import reproduce_commands, table_commands  # noqa: F401  (each registers its commands)
from . import certify_commands  # noqa: F401,E402  (fpsom certify)
from . import arm_commands, chip_commands  # noqa: F401
from . import relearn_commands  # noqa: F401,E402  (fpsom relearn, issue 16)
from .app import FpsomError, cli, fail  # noqa: F401  (the group, re-exported)
from .errors import translate


def _first_line(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else ""


def main(argv=None):
    """Run the CLI; every error becomes one line on stderr and exit status 2."""
    try:
        rv = cli.main(args=argv, prog_name="fpsom", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("fpsom: aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        click.echo(f"fpsom: error: {exc.format_message()}", err=True)
        sys.exit(2)
    except (ValueError, OSError, ArithmeticError) as exc:
        msg = translate(exc) or _first_line(exc) or exc.__class__.__name__
        click.echo(f"fpsom: error: {msg}", err=True)
        sys.exit(2)
    except Exception as exc:  # a bug, not bad input: still one line, but exit status 1
        if os.environ.get("FPSOM_DEBUG"):
            raise
        click.echo(f"fpsom: internal error: {exc.__class__.__name__}: {_first_line(exc)} "
                   f"(FPSOM_DEBUG=1 shows the traceback)", err=True)
        sys.exit(1)
    sys.exit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":
    main()
