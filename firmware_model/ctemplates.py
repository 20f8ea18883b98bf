"""The C text of the firmware export lives in ``firmware_model/templates/`` (see its README.md).

A template is filled with :class:`string.Template` (``${key}``, every key given);
two conventions on top, so that a template reads as the C it produces:

* a line holding nothing but ``${key}`` whose value is ``""`` is removed (an
  optional statement or block);
* :func:`fragment` returns the filled text without its final newline, to be
  inserted as the value of such a key (the template's line break stays).
"""
from __future__ import annotations

import functools
import string
from importlib import resources


@functools.lru_cache(maxsize=None)
def _text(name: str) -> str:
    return resources.files(__package__).joinpath("templates", name).read_text(encoding="utf-8")


def fill(template: str, /, **values) -> str:
    """Template file ``template`` with every ``${key}`` replaced by ``str(values[key])``."""
    lines = [ln for ln in _text(template).split("\n")
             if not (ln.startswith("${") and ln.endswith("}") and values.get(ln[2:-1], None) == "")]
    return string.Template("\n".join(lines)).substitute({k: str(v) for k, v in values.items()})


def fragment(template: str, /, **values) -> str:
    """:func:`fill` without the final newline: a block to insert where its key stands on a line."""
    text = fill(template, **values)
    return text[:-1] if text.endswith("\n") else text
