"""The Python example of docs/redundancy.md runs as written."""
import os
import re

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def test_redundancy_doc_example_runs(monkeypatch):
    text = open(os.path.join(ROOT, "docs", "redundancy.md"), encoding="utf-8").read()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(ROOT)
    exec(compile(blocks[0], "docs/redundancy.md", "exec"), {})
