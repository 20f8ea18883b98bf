"""cli.errors: library errors (domain facts, no flags) worded as command-line flags in one place."""
import pytest

from cli.errors import RULES, translate
from fixedpoint_som.learning import NoMagnificationExponent, ScheduleOptionError, TooFewUnits
from fixedpoint_som.sweep import (DaskMissing, NoStoreToResume, SchedulerMissing, StoreIsOutput, SweepError,
                                  SweepStopped, WorkerCountError, WorkerDied)

CASES = [
    (SchedulerMissing(), "--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)"),
    (DaskMissing(), "--executor dask needs dask.distributed: pip install 'fixedpoint_som[dask]'"),
    (WorkerCountError(-1), "--workers must be >= 0, got -1"),
    (WorkerDied(), "a sweep worker process died; the finished rows are in the store, rerun with --resume"),
    (StoreIsOutput("a.csv"), "--store and -o name the same file a.csv"),
    (NoStoreToResume(), "--resume needs a store: give -o FILE (store FILE.sqlite) or --store PATH"),
    (NoStoreToResume("x.sqlite"), "--resume: no results store at x.sqlite (nothing to resume; run without "
                                  "--resume to start the sweep)"),
    (SweepStopped("KeyError: 'x'"), "sweep stopped (KeyError: 'x'); the finished rows are in the store, "
                                    "rerun with --resume"),
    (ScheduleOptionError("gamma_w", "weird:1", "expected something"), "--gamma-w: expected something"),
    (NoMagnificationExponent("uniform"), "a uniform density has no magnification exponent: choose --density "
                                         "hotspot or samples"),
    (TooFewUnits(1, 2), "-n must be at least 2"),
]


@pytest.mark.parametrize("exc, msg", CASES)
def test_translate(exc, msg):
    assert translate(exc) == msg


@pytest.mark.parametrize("exc, msg", CASES)
def test_library_messages_carry_facts_not_flags(exc, msg):
    assert "--" not in str(exc)
    if isinstance(exc, SweepError):
        assert isinstance(exc, ValueError)


def test_unknown_errors_are_left_alone():
    assert translate(ValueError("plain")) is None
    assert all(len(rule) == 3 for rule in RULES)
