"""`fpsom reproduce --quick` produces every file it promises, and REPORT.md cites the paper."""
import os

import pytest

from naive.cli import run

pytestmark = [pytest.mark.slow, pytest.mark.toolchain]   # the M3 section runs arm-none-eabi-gcc and qemu


def test_reproduce_quick(tmp_path, capsys):
    out = tmp_path / "rep"
    code, _, err = run(["reproduce", "--quick", "-o", str(out)], capsys)
    assert code == 0, err
    from reproduce.report import SECTIONS  # noqa: F401
    promised = {"REPORT.md", "table_5a.json", "fig4b_path_error.png", "fit_la.png",
                "fig5b_optimal_parameters.png", "fig5c_error_vs_storage.png",
                "model_fit_measurements.json", "model_validation_sweep.json", "fig2a_unfolding.png",
                "fig1_robot_workspace.png", "fig4a_path.png", "fig2b_learned_map.png", "redundancy_postures.png"}
    have = set(os.listdir(out))
    assert promised <= have
    for f in promised:
        assert (out / f).stat().st_size > 100
        if f.endswith(".png"):
            assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rep = (out / "REPORT.md").read_text()
    for needle in ("Table 5a", "Fig. 4b", "C n^b", "5.6×", "18 %", "not in the paper", "0.201", "Fig. 2a", "2/3",
                   "same n", "(ours)", "12.12", "H / ln N", "2-D map: M ∝ p", "Fig. 1", "Fig. 4a", "Fig. 2b",
                   "figures passed", "Movement restrictions such as minimal energy", "expected angle: shoulder"):
        assert needle in rep
    assert not [f for f in have if f.startswith(".tmp")]
    assert os.listdir(tmp_path) == ["rep"]          # the hidden work directory is gone
