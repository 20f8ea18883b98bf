"""The ``fpsom`` click group, defined once; the command modules add their commands to it.

Import order: ``cli.app`` (this group) <- ``cli.options`` <- the ``*_commands`` modules <-
``cli.main`` (imports them all, holds :func:`cli.main.main`).  No module imports one that
comes after it, so there is no import cycle.
"""
from __future__ import annotations

import re

import click

from .progress import quiet_option
from .units import Quantity, memory_help


class FpsomError(click.ClickException):
    """Bad input found by a command: one line on stderr, exit status 2."""

    exit_code = 2


def fail(msg: str):
    raise FpsomError(msg)


_NUMBERISH = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?[A-Za-zµ°]*,?")


def split_vector(command, args) -> str | None:
    """The sentence for a vector option given as separate numbers (``--centre 0 -0.48 0.24``), or None."""
    vectors = {o: p for p in command.params if isinstance(p, click.Option) and p.metavar in VECTOR_METAVARS
               for o in p.opts}
    for i, a in enumerate(args[:-1]):
        if a in vectors and _NUMBERISH.fullmatch(args[i + 1]) and "," not in args[i + 1].rstrip(","):
            following = [t for t in args[i + 1:i + 4] if _NUMBERISH.fullmatch(t)]
            if len(following) > 1:
                form = vectors[a].metavar.lower()
                return (f"{a} takes {form} as one argument, comma-separated without spaces, e.g. {a} "
                        f"{','.join(t.rstrip(',') for t in following)}; got {' '.join(following)!r}")
    return None


VECTOR_METAVARS = ("X,Y,Z", "Q1,Q2,Q3")


QUIET_HELP = "No progress on stderr (errors and warnings are still shown)."


class CheckedCommand(click.Command):
    """A command that refuses, before it runs, an option its mode does not use (the table in cli.modes);
    every command has ``--quiet`` (cli.progress)."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.params.append(click.Option(["--quiet"], is_flag=True, expose_value=False, is_eager=True,
                                        callback=quiet_option, help=QUIET_HELP))

    def parse_args(self, ctx, args):
        given = list(args)
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as exc:
            msg = split_vector(self, given)
            if msg:
                raise click.UsageError(msg, ctx) from None
            raise

    def invoke(self, ctx):
        from .modes import refusal
        msg = refusal(ctx)
        if msg:
            fail(msg)
        return super().invoke(ctx)


class FpsomGroup(click.Group):
    """The ``fpsom`` group: every command added with ``@cli.command()`` is a :class:`CheckedCommand`."""

    command_class = CheckedCommand


@click.group(cls=FpsomGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="fixedpoint_som")
@click.option("--quiet", is_flag=True, expose_value=False, is_eager=True, callback=quiet_option, help=QUIET_HELP)
@click.option("--max-memory", type=Quantity("memory", minimum=1), default=None,
              help=memory_help("Memory the command may use, e.g. 8GB or 512MiB [default: what the machine has "
                               "available, or FPSOM_MAX_MEMORY]; work estimated above it is refused before it starts."))
@click.pass_context
def cli(ctx, max_memory):
    """Fixed-point Kohonen-map inverse kinematics (Brause) for the PUMA 560 and other arms (fpsom arms).

    Builds (w, Theta, A) tables at chosen bit widths, measures their Cartesian
    positioning error and sets it next to the storage formula (5.1).
    """
    from fixedpoint_som.fileio import OutputsTransaction
    from fixedpoint_som.resources import set_memory_limit
    set_memory_limit(None if max_memory is None else int(max_memory))
    ctx.call_on_close(lambda: set_memory_limit(None))
    ctx.obj = ctx.with_resource(OutputsTransaction().active())


@cli.result_callback()
@click.pass_context
def _commit_outputs(ctx, result, **params):
    """The command succeeded: write all of its outputs (fixedpoint_som.fileio.OutputsTransaction)."""
    ctx.obj.commit()
    return result
