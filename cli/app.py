"""The ``fpsom`` click group, defined once; the command modules add their commands to it.

Import order: ``cli.app`` (this group) <- ``cli.options`` <- the ``*_commands`` modules <-
``cli.main`` (imports them all, holds :func:`cli.main.main`).  No module imports one that
comes after it, so there is no import cycle.
"""
from __future__ import annotations

import click


class FpsomError(click.ClickException):
    """Bad input found by a command: one line on stderr, exit status 2."""

    exit_code = 2


def fail(msg: str):
    raise FpsomError(msg)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="fixedpoint_som")
def cli():
    """Fixed-point Kohonen-map inverse kinematics for the PUMA 560 (Brause).

    Builds (w, Theta, A) tables at chosen bit widths, measures their Cartesian
    positioning error and sets it next to the storage formula (5.1).
    """
