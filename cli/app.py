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


class CheckedCommand(click.Command):
    """A command that refuses, before it runs, an option its mode does not use (the table in cli.modes)."""

    def invoke(self, ctx):
        from .modes import refusal
        msg = refusal(ctx)
        if msg:
            fail(msg)
        return super().invoke(ctx)


class FpsomGroup(click.Group):
    """The ``fpsom`` group: every command added with ``@cli.command()`` is a :class:`CheckedCommand`."""

    command_class = CheckedCommand


def _max_memory(ctx, param, value):
    from fixedpoint_som.resources import parse_size
    if value is None:
        return None
    try:
        return parse_size(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


@click.group(cls=FpsomGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="fixedpoint_som")
@click.option("--max-memory", default=None, callback=_max_memory, metavar="SIZE",
              help="Memory the command may use, e.g. 8GB or 512MiB [default: what the machine has "
                   "available, or FPSOM_MAX_MEMORY]; work estimated above it is refused before it starts.")
@click.pass_context
def cli(ctx, max_memory):
    """Fixed-point Kohonen-map inverse kinematics (Brause) for the PUMA 560 and other arms (fpsom arms).

    Builds (w, Theta, A) tables at chosen bit widths, measures their Cartesian
    positioning error and sets it next to the storage formula (5.1).
    """
    from fixedpoint_som.fileio import OutputsTransaction
    from fixedpoint_som.resources import set_memory_limit
    set_memory_limit(max_memory)
    ctx.call_on_close(lambda: set_memory_limit(None))
    ctx.obj = ctx.with_resource(OutputsTransaction().active())


@cli.result_callback()
@click.pass_context
def _commit_outputs(ctx, result, **params):
    """The command succeeded: write all of its outputs (fixedpoint_som.fileio.OutputsTransaction)."""
    ctx.obj.commit()
    return result
