"""The firmware commands on a redundant arm's 4-joint table: export-c writes NAME_JOINTS, the joints and the
criterion in the header and the certified bound; the generated C answers bit for bit on the host; chip and ranges
take it (the chip's errors by the table's own four-joint FK)."""
import os
import shutil

import numpy as np
import pytest

from naive.cli import run

PX150 = os.path.join(os.path.dirname(__file__), "..", "redundancy", "px150.dh")


@pytest.fixture(scope="module")
def k4_certified(tmp_path_factory):
    from cli.main import main
    d = tmp_path_factory.mktemp("k4fw")
    for argv in (["build", "--arm", PX150, "-n", "4", "--rw", "12", "--rth", "12", "--rA", "12", "--joints", "1,2,3,4",
                  "--prefer", "posture:shoulder=0", "-o", str(d / "k4.npz")],
                 ["certify", str(d / "k4.npz"), "--write", str(d / "k4c.npz")]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 0
    return d


def test_export_c_of_a_k_joint_table(k4_certified, capsys):
    from firmware_model import toolchain as tc
    from firmware_model.codegen import Export
    from fixedpoint_som.table import load_table
    d = k4_certified
    code, out, err = run(["export-c", str(d / "k4c.npz"), "-o", str(d / "c"), "--name", "px"], capsys)
    assert code == 0, err
    h = (d / "c" / "px.h").read_text()
    assert "#define PX_JOINTS 4 " in h and "int px_lookup(const int32_t x_raw[3], int32_t theta_raw[PX_JOINTS]);" in h
    assert " * joints:        theta1..4 are joints 1, 2, 3, 4 of the arm" in h and " * criterion:     posture" in h
    assert "#define PX_E_BOUND_M " in h and "#define PX_THETA4_TO_RAD(q)" in h and "PX_A4_FRAC_BITS" in h
    ex = Export(load_table(d / "k4c.npz"), "px")   # the emulated controller of the same table
    if not shutil.which("gcc"):
        pytest.skip("no host C compiler")
    exe = tc.host_build(str(d / "c"), "px")
    assert tc.host_run_golden(exe).strip().endswith(" passed, 0 failed")
    x = np.random.default_rng(0).integers(-100, (1 << 12) + 100, size=(5000, 3))
    got, st, _ = tc.host_lookup(exe, x)
    want, wst = ex.lookup(x)
    assert got.shape == (5000, 4)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)


def test_chip_and_ranges_take_a_k_joint_table(k4_certified, capsys):
    d = k4_certified
    code, out, err = run(["chip", str(d / "k4.npz")], capsys)
    assert code == 0, err
    assert "linear_4_1 19" in out                  # (4.1) for four joints: 3 + 4 * 4 cycles
    code, out, err = run(["ranges", str(d / "k4.npz")], capsys)
    assert code == 0 and "t_4 = theta + delta" in out


def test_header_of_a_learned_k_joint_table_names_the_rule():
    """A learned table's redundancy record has no gain or seed: the header says how the criterion entered."""
    import dataclasses
    from firmware_model.codegen import Export
    from naive.firmware_tables import k_joints
    tb = k_joints(4)
    tb = dataclasses.replace(tb, meta={"redundancy": {"criterion": "posture", "learned": "changed (2.4)",
                                                      "joints": [0, 1, 2, 3]}})
    h = Export(tb, "lk").files["lk.h"]
    assert " * criterion:     posture: each neuron's posture in the self-motion (learned by changed (2.4)" in h
    assert "gain None" not in h and "seed posture  rad" not in h
