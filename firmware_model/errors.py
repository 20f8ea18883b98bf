"""Errors of the firmware export, in domain terms.

Both carry ``parameter``: the name of the library parameter whose value is the
cause (``name``, ``layout``, ``word_bits``, ``search``, ``acc_bits``, or ``None``
when it is the table itself), so that a front end can point at its own option.
"""
from __future__ import annotations


class ParameterError(ValueError):
    """A parameter value the export cannot use (the message says why and what would work)."""

    def __init__(self, message: str, parameter: str | None = None):
        super().__init__(message)
        self.parameter = parameter


class RangeError(ParameterError):
    """A configuration that cannot be computed without overflow on the target."""
