"""The certificate travels with the table: certify --write stores it in the file's checksummed metadata,
info shows it, export-c writes NAME_E_BOUND_M from it; other contents drop it; bad records are refused."""
import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from firmware_model.codegen import Export, table_accuracy
from fixedpoint_som.table import certificate_of, load_table, save_table, table_digest
from fixedpoint_som.table.fileformat import MetadataError, validate_certificate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _fpsom(*args):
    return subprocess.run([sys.executable, "-c", "from cli.main import main; main()", *args],
                          capture_output=True, text=True, cwd=ROOT)


@pytest.fixture(scope="module")
def certified(tmp_path_factory, request):
    """(plain path, certified path) of a small converged table, certified once by the CLI."""
    from fixedpoint_som.robot import Workspace
    from fixedpoint_som.table.kinds import build_kind_table
    d = tmp_path_factory.mktemp("cert")
    plain = d / "t.npz"
    save_table(build_kind_table(Workspace(), "llm", 4, 10, 10, 8), plain)
    out = d / "t_cert.npz"
    p = _fpsom("certify", str(plain), "--write", str(out), "--worst", "1")
    assert p.returncode == 0, p.stderr
    assert f"wrote {out} with its certificate: e_bound " in p.stderr
    return plain, out


def test_certify_write_info_and_export(certified, tmp_path):
    plain, out = certified
    tb = load_table(out)
    c = certificate_of(tb)
    assert c is not None and c["table_sha256"] == table_digest(tb) == table_digest(load_table(plain))
    assert c["e_found_mm"] <= c["e_bound_mm"] and c["protocol_version"] >= 1 and "certify" in c["method"]
    info = json.loads(_fpsom("info", str(out), "--format", "json").stdout)
    assert info["certificate"] == c
    text = _fpsom("info", str(out)).stdout
    assert f"certificate: e_bound {c['e_bound_mm']:.6g} mm" in text
    assert "certificate: none stored (fpsom certify TABLE --write" in _fpsom("info", str(plain)).stdout
    p = _fpsom("export-c", str(out), "-o", str(tmp_path / "c"), "--name", "arm", "--golden", "8")
    assert p.returncode == 0, p.stderr
    h = (tmp_path / "c" / "arm.h").read_text()
    assert "#define ARM_E_BOUND_M " + float(c["e_bound_mm"] * 1e-3).hex() in h
    assert "#define ARM_E_FOUND_M " in h and "E_MAX_M" not in h
    assert f"e_bound: {c['e_bound_mm']:.6g} mm" in p.stdout and "no certified bound" not in p.stderr
    p = _fpsom("export-c", str(plain), "-o", str(tmp_path / "d"), "--name", "arm", "--golden", "8", "--no-accuracy")
    assert p.returncode == 0 and "no certified bound stored in this table file; `fpsom certify" in p.stderr
    assert "/* ARM_E_BOUND_M: no certified bound stored" in (tmp_path / "d" / "arm.h").read_text()


def test_other_contents_drop_the_certificate(certified, tmp_path):
    tb = load_table(certified[1])
    assert certificate_of(tb) is not None
    theta = tb.theta.copy()
    theta[0, 0] ^= 1
    other = dataclasses.replace(tb, theta=theta) if dataclasses.is_dataclass(tb) else type(tb)(
        tb.workspace, tb.shape, tb.fmt, tb.w, theta, tb.A, dict(tb.meta))
    assert "certificate" in other.meta and certificate_of(other) is None
    save_table(other, tmp_path / "o.npz")
    assert "certificate" not in load_table(tmp_path / "o.npz").meta
    assert table_accuracy(other)["e_bound_mm"] is None
    assert "ARM_E_BOUND_M: no certified bound" in Export(other, "arm", golden=4).files["arm.h"]
    with pytest.raises(ValueError, match="other table contents"):
        save_table(other, tmp_path / "p.npz", certificate=certificate_of(tb))


def test_certificate_record_validated():
    good = {"e_bound_mm": 1.0, "e_found_mm": 0.9, "e_joint_bound_deg": None, "method": "m", "protocol_version": 3,
            "gap": 0.03, "table_sha256": "0" * 64}
    validate_certificate(good, {})
    for bad in ({"e_found_mm": 2.0}, {"e_bound_mm": float("nan")}, {"table_sha256": "x"}, {"method": ""},
                {"protocol_version": 1.5}, {"extra": 1}):
        with pytest.raises(MetadataError):
            validate_certificate({**good, **bad}, {})
    with pytest.raises(MetadataError):
        validate_certificate({k: v for k, v in good.items() if k != "gap"}, {})
    assert np.isfinite(good["e_bound_mm"])
