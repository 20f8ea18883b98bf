"""Issue 10 point 3 on the issue's grid (a subset here; the whole grid: benchmarks/certify_arms.py).

n in {6, 10}, r in {8, 10, 12, 16} (five of the grid's tables) (r_w = r_theta = r_A), grid (converged) and learned prototypes:
every position code where r_w <= 9 and n <= 6, an adversarial search (hill climbs from random
codes, the protocol's worst points and the certificate's worst code) otherwise; no error found
exceeds e_bound.
"""
from __future__ import annotations

import numpy as np
import pytest

from fixedpoint_som.certify import adversarial_max, certify, exhaustive_cell_errors
from fixedpoint_som.lookup import encode_positions
from fixedpoint_som.measure import errors_fixed
from fixedpoint_som.measure import test_points as protocol_points


def _learned(ws, n, r):
    from fixedpoint_som.learning import config_from_options, train
    return train(ws, config_from_options((n, n, n), mode="int", r_w=r, r_theta=r, r_A=r)).table


def _adversarial(tb, cert, starts=400, seed=0):
    rng = np.random.default_rng(seed)
    ts = protocol_points(tb.workspace, tb.shape, 5000, seed)
    cart, _ = errors_fixed(tb, ts)
    q, _ = encode_positions(tb, ts.points[np.argsort(-cart)[:50]])
    e, _ = adversarial_max(tb, np.concatenate([rng.integers(0, 1 << tb.fmt.r_w, (starts, 3)), q,
                                               cert.found_code[None]]))
    return e


@pytest.mark.slow
@pytest.mark.parametrize("prototypes,n,r", [("grid", 6, 8), ("learned", 6, 8), ("grid", 10, 10), ("grid", 10, 16),
                                            ("learned", 10, 12)])
def test_grid_of_the_issue(ws, fixed_table, prototypes, n, r):
    tb = fixed_table(n, r, r, r) if prototypes == "grid" else _learned(ws, n, r)
    cert = certify(tb)
    if n <= 6 and r <= 9:
        exact = exhaustive_cell_errors(tb)
        assert np.all(exact <= cert.cell_bound), np.max(exact - cert.cell_bound)
        assert cert.found <= exact.max() <= cert.bound
    else:
        assert _adversarial(tb, cert) <= cert.bound
