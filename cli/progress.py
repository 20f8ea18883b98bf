"""Progress of a command's long stages, on stderr.

On a terminal: a bar per stage with its position, the stage's correct total and an ETA.  Not on a
terminal (a script, CI, ``2>log``): one plain line per stage (``fpsom: STAGE: TOTAL steps``), printed at
its first step (a stage of one step: as it starts), so input refused before any work stays one line.  ``--quiet`` (every command) silences both; errors still go to stderr.

A stage counts its steps; the library calls ``update(k)`` as it finishes k of them.  A stage whose
updates do not add up to its total is a bug of the total, and :data:`RECORD` (a list, when a test sets
it) collects every stage as a :class:`Stage` so the tests check them.
"""
from __future__ import annotations

import sys
import threading
import time
from typing import NamedTuple

import click


class Stage(NamedTuple):
    label: str
    total: int
    done: int


# a test sets this to a list: every finished stage is appended (tests/cli/test_progress.py)
RECORD: list | None = None
_LOCK = threading.Lock()


def quiet_option(ctx, param, value):
    """Callback of ``--quiet``: remember it on the context (every subcontext sees the root's meta)."""
    if value:
        ctx.meta["fpsom.quiet"] = True
    return value


def _quiet() -> bool:
    ctx = click.get_current_context(silent=True)
    return bool(ctx and ctx.meta.get("fpsom.quiet"))


class _Progress:
    """One stage: a click progress bar on a terminal, else one plain line at its start."""

    def __init__(self, total: int, label: str):
        self.total, self.label, self.done = int(total), label, 0
        self.bar = None

    def __enter__(self):
        self.t0 = time.perf_counter()
        self.waiting, self.announced = False, False
        if not _quiet():
            if sys.stderr.isatty():
                self.bar = click.progressbar(length=max(self.total, 1), label=self.label, file=sys.stderr,
                                             show_pos=True, show_eta=True, show_percent=True)
                self.bar.__enter__()
            elif self.total == 1:       # one long step: said as it starts
                self._announce()
            else:
                self.waiting = True     # said at the first step (input refused before any work stays one line)
        return self

    def _announce(self) -> None:
        """The stage's one plain line (not on a terminal), once."""
        with _LOCK:
            if not self.announced:
                self.announced = True
                click.echo(f"fpsom: {self.label}: {self.total} step{'s' if self.total != 1 else ''}", err=True)

    def update(self, n: int = 1) -> None:
        self.done += int(n)
        if self.bar is not None:
            self.bar.update(int(n))
        elif self.waiting:
            self.waiting = False
            self._announce()

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)
        if RECORD is not None:
            RECORD.append(Stage(self.label, self.total, self.done))
        return False


def progress(total: int, label: str) -> _Progress:
    """A stage of ``total`` steps named ``label`` (a context manager; its ``update(k)`` counts k steps)."""
    return _Progress(total, label)
