"""The neural-chip model holds a table of any number of joints: the payload carries J angles and a J x 3 gain,
the chip's lookup (l2 on full-width components: the table's own winner) answers exactly the table's lookup."""
import numpy as np
import pytest

from firmware_model.chip import ChipTable, linear_cycles
from fixedpoint_som.lookup import lookup_codes

from naive.firmware_tables import k_joints


@pytest.mark.parametrize("k", [3, 4, 5])
def test_chip_answers_a_k_joint_table_as_the_table(k):
    tb = k_joints(k, 11, 10, 9)
    chip = ChipTable(tb, "ideal", "l2")
    assert chip.field_bits == tb.fmt.bits_per_neuron == 33 + 10 * k + 27 * k
    x = np.random.default_rng(k).integers(-50, (1 << 11) + 50, size=(3000, 3))
    got, st = chip.lookup_codes(x)
    want, wst = lookup_codes(tb, x, "brute")
    assert got.shape == (3000, k)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)
    assert chip.cycles()["phases"]["linear_4_1"] == linear_cycles(k) == 3 + 4 * k
