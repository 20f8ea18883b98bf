"""Run the fpsom CLI in-process: exit status, stdout, stderr."""
import io
import re
import sys

import pytest

from cli.main import main


def run(argv, capsys, stdin=None, monkeypatch=None):
    if stdin is not None:
        monkeypatch.setattr(sys, "stdin", io.StringIO(stdin))
    with pytest.raises(SystemExit) as e:
        main(argv)
    out, err = capsys.readouterr()
    return e.value.code, out, err


# cli/progress.py's one plain line per stage when stderr is not a terminal ("fpsom: STAGE: TOTAL steps")
STAGE_LINE = re.compile(r"fpsom: .+: \d+ steps?")


def said(err: str) -> list[str]:
    """The lines of ``err`` other than progress stage lines: what the command said (notes, warnings, errors)."""
    return [line for line in err.splitlines() if not STAGE_LINE.fullmatch(line)]
