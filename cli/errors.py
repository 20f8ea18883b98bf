"""Library errors in the CLI's words: the one place that turns domain facts into flag language.

The library raises exceptions that carry facts (a path, a value, a limit) and speak of the
domain ("the dask executor needs a scheduler address"); :func:`translate` words them for the
command line ("--executor dask needs --scheduler ADDRESS ...").  An exception without an
entry here is shown as its own first line.

Each entry is (module, exception class name, formatter).  An exception of a class can only
have been raised once its module is imported, so only modules already in ``sys.modules`` are
looked at (nothing is imported here), and entries whose class does not exist are skipped: the
table costs nothing on the success path and may name classes of optional packages.
"""
from __future__ import annotations

import sys

SCHEDULE_FLAGS = {"gamma_w": "--gamma-w", "sigma_w": "--sigma-w", "gamma_o": "--gamma-o", "sigma_o": "--sigma-o"}

RULES = [
    # sweep (fixedpoint_som.sweep.execute)
    ("fixedpoint_som.sweep.execute", "SchedulerMissing",
     lambda e: "--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)"),
    ("fixedpoint_som.sweep.execute", "DaskMissing",
     lambda e: "--executor dask needs dask.distributed: pip install 'fixedpoint_som[dask]'"),
    ("fixedpoint_som.sweep.execute", "WorkerCountError", lambda e: f"--workers must be >= 0, got {e.workers}"),
    ("fixedpoint_som.sweep.execute", "WorkerDied",
     lambda e: "a sweep worker process died; the finished rows are in the store, rerun with --resume"),
    ("fixedpoint_som.sweep.execute", "StoreIsOutput", lambda e: f"--store and -o name the same file {e.path}"),
    ("fixedpoint_som.sweep.execute", "NoStoreToResume",
     lambda e: "--resume needs a store: give -o FILE (store FILE.sqlite) or --store PATH" if e.path is None else
     f"--resume: no results store at {e.path} (nothing to resume; run without --resume to start the sweep)"),
    ("fixedpoint_som.sweep.execute", "SweepStopped",
     lambda e: f"sweep stopped ({e.cause}); the finished rows are in the store, rerun with --resume"),
    # learning (fixedpoint_som.learning)
    ("fixedpoint_som.learning.motor", "ScheduleOptionError",
     lambda e: f"{SCHEDULE_FLAGS.get(e.parameter, e.parameter)}: {e.reason}"),
    ("fixedpoint_som.learning.quality", "NoMagnificationExponent",
     lambda e: f"a {e.density} density has no magnification exponent: choose --density hotspot or samples"),
    ("fixedpoint_som.learning.quality", "TooFewUnits", lambda e: f"-n must be at least {e.minimum}"),
    # firmware_model: the classes its helper defines for these facts (skipped while they do not exist)
    ("firmware_model.codegen", "BadIdentifier",
     lambda e: f"--name must be a C identifier (letters, digits, _; not starting with a digit), got {e.name!r}"),
    ("firmware_model.memory", "FieldTooWide",
     lambda e: f"layout words: a {e.bits}-bit {e.kind} field does not fit a {e.word_bits}-bit word (fields never "
               f"straddle words); use a wider --word-bits or the bitpacked layout"),
    ("firmware_model.ranges", "NotAProductLattice",
     lambda e: "grid search needs prototypes on a product lattice; use --search exact"),
]


def translate(exc: BaseException) -> str | None:
    """The command-line wording of a library error, or None when it has no entry (use ``str(exc)``)."""
    for module, name, fmt in RULES:
        cls = getattr(sys.modules.get(module), name, None)
        if isinstance(cls, type) and isinstance(exc, cls):
            return fmt(exc)
    return None
