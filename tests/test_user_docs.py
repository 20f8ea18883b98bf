"""The user docs speak of the tool, not of its history: no issue numbers, protocol versions or
"earlier version" remarks in README.md, docs/ or the REPORT.md that ``fpsom reproduce`` writes
(its text is in reproduce/); no working notes among the docs; every relative link resolves."""
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
USER_TEXT = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md")), *sorted((ROOT / "reproduce").glob("*.py"))]
HISTORY = [
    (re.compile(r"\bissues? ?#?\d", re.I), "an issue number"),
    (re.compile(r"\bprotocol (version |v)?\d", re.I), "a protocol version (it lives in the provenance)"),
    (re.compile(r"\bearlier version", re.I), "an 'earlier version' remark"),
    (re.compile(r"docs/notes|\bnotes/issue", re.I), "a working note"),
]


@pytest.mark.parametrize("path", USER_TEXT, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_history_in_user_text(path):
    found = [f"{path.name}:{i}: {what}: {line.strip()[:100]}"
             for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             for rx, what in HISTORY if rx.search(line)]
    assert not found, "\n".join(found)


def test_the_patterns_catch_what_they_are_for():
    for text in ("issue 17 note", "(issues 4, 11)", "protocol 3", "protocol version 2", "e_max, protocol v2",
                 "an earlier version of this README", "docs/notes/issue10.md"):
        assert any(rx.search(text) for rx, _ in HISTORY), text
    for text in ("the protocol's version is in the provenance", "table file version 1", "an issue with the cube"):
        assert not any(rx.search(text) for rx, _ in HISTORY), text


def test_no_working_notes_among_the_docs():
    assert not (ROOT / "docs" / "notes").exists()


LINK = re.compile(r"\]\(([^)#\s]+)(#[^)\s]*)?\)")


@pytest.mark.parametrize("path", [p for p in USER_TEXT if p.suffix == ".md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path):
    text = path.read_text(encoding="utf-8")
    missing = [m.group(1) for m in LINK.finditer(text)
               if not m.group(1).startswith(("http://", "https://", "mailto:"))
               and not (path.parent / m.group(1)).exists()]
    assert not missing, missing
