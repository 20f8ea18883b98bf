"""Every registered table kind against the kind contract (tests/kind_contract.py: one check per function)."""
from __future__ import annotations

import pytest
from kind_contract import KIND_CHECKS

from fixedpoint_som.kinds import KINDS


@pytest.mark.parametrize("check", KIND_CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("kind", list(KINDS.values()), ids=lambda k: k.name)
def test_kind_contract(kind, check, ws, tmp_path):
    check(kind, ws, tmp_path)


def test_every_kind_is_checked():
    assert len(KIND_CHECKS) >= 5 and set(KINDS) >= {"llm", "trilinear", "blend", "curvature"}
