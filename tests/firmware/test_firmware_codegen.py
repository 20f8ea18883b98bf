"""The C export: deterministic bytes, integer-only C99 text, the CLI command."""
import os
import re
import subprocess
import sys

import pytest

from firmware_model.codegen import Export, check_name
from fixedpoint_som.table import save_table

from naive.firmware_tables import converged, wild


def _strip_comments(c: str) -> str:
    return re.sub(r"/\*.*?\*/", "", c, flags=re.S)


def _integer_build(c: str, name: str) -> str:
    """The C a build with NAME_NO_FLOAT (and without NAME_WITH_DOUBLE) compiles."""
    N = name.upper()
    return re.sub(rf"#(ifndef {N}_NO_FLOAT|ifdef {N}_WITH_DOUBLE)\n.*?#endif", "", c, flags=re.S)


@pytest.mark.parametrize("layout,W,search", [("bitpacked", 32, "grid"), ("words", 32, "exact"),
                                             ("native", 32, "grid"), ("bitpacked", 8, "exact")])
def test_deterministic_and_integer_only(layout, W, search):
    tb = converged(13, 11, 17)
    a = Export(tb, "arm", layout=layout, word_bits=W, search=search, golden=64).files
    b = Export(converged(13, 11, 17), "arm", layout=layout, word_bits=W, search=search, golden=64).files
    assert a == b
    for text in a.values():
        assert "do not edit" in text.splitlines()[0]
        assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text)      # no timestamps
    assert "#ifndef ARM_NO_FLOAT" in a["arm.c"] and "int arm_lookup_f(const float x_m[3]" in a["arm.c"]
    code = _strip_comments(_integer_build(a["arm.c"], "arm"))
    assert "arm_lookup_um" in code and "float" not in code
    assert not re.search(r"\b(float|double|malloc|free|math\.h|sqrt|sin|cos)\b", code)
    nohex = re.sub(r"0x[0-9A-Fa-f]+u?", "0", code)
    assert not re.search(r"\d\.\d|\d[eE][-+]?\d", nohex)                 # no floating literals
    # every file-scope object is static const (no writable globals)
    for m in re.finditer(r"^(static\s+)?(const\s+)?\w+_t\s+\w+\s*\[", code, flags=re.M):
        assert m.group(1) and m.group(2), m.group(0)
    # '/' and '%' only on unsigned indices by unsigned constants; '>>' only of unsigned values
    for m in re.finditer(r"[^/*]([/%])[^/*=]", code):
        line = code[code.rfind("\n", 0, m.start()) + 1:code.find("\n", m.start())]
        assert re.search(r"[/%] (WB|\d+u)\b", line), line
    for line in code.splitlines():
        if ">>" in line:
            assert re.search(r"\(\(uint(32|64)_t\)|\(uint32_t\)|u >>|q \* \d+u\)|\(uint64_t\)q"
                             r"|\b(a|q0|q1|q2) >> \d+", line) or "(uint32_t)" in line, line


def test_header_formats_and_sizes():
    tb = wild(20, 20, 24)
    ex = Export(tb, "big", layout="native", golden=16)
    h = ex.files["big.h"]
    for tag in ("POS_SCALE", "X_OFFSET", "THETA1_SCALE", "THETA3_OFFSET"):
        assert f"BIG_{tag}_NUM INT64_C(" in h and f"BIG_{tag}_LOG2DEN" in h
    assert f"#define BIG_IMAGE_BYTES {ex.image_bytes}u" in h
    assert "int big_lookup(const int32_t x_raw[3], int32_t theta_raw[BIG_JOINTS]);" in h
    assert "#define BIG_JOINTS 3  " in h
    assert "UQ20.0" in h and re.search(r"Q\d+\.22", h)
    assert "int64_t" in ex.files["big.c"]                # the 64-bit rows


def test_rationals_are_exact():
    ex = Export(converged(13, 11, 17), "t", golden=8)
    h = ex.files["t.h"]
    f = converged(13, 11, 17).fmt
    num = int(re.search(r"T_THETA2_OFFSET_NUM INT64_C\((-?\d+)\)", h).group(1))
    k = int(re.search(r"T_THETA2_OFFSET_LOG2DEN (\d+)", h).group(1))
    assert num / 2 ** k == f.joints[1].offset
    hexlit = re.search(r"#define T_POS_SCALE (\S+)", h).group(1)
    assert float.fromhex(hexlit) == f.positions[0].scale


def test_names_checked():
    assert check_name("arm_ik") == "arm_ik"
    for bad in ("9x", "a-b", "", "int", "x" * 70):
        with pytest.raises(ValueError, match="C identifier"):
            check_name(bad)


def _fpsom(*args):
    return subprocess.run([sys.executable, "-c", "from cli.main import main; main()", *args],
                          capture_output=True, text=True, cwd=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


@pytest.mark.slow
def test_cli_export_c(tmp_path):
    tbl = tmp_path / "t.npz"
    save_table(converged(13, 11, 17), tbl)
    out = tmp_path / "c"
    p = _fpsom("export-c", str(tbl), "-o", str(out), "--name", "puma", "--layout", "bitpacked")
    assert p.returncode == 0, p.stderr
    assert sorted(os.listdir(out)) == ["puma.c", "puma.h", "puma_golden.h", "puma_test.c"]
    bits = converged(13, 11, 17).storage_bits
    assert f"formula (5.1): {bits} bits" in p.stdout
    assert f"image: {-(-bits // 32) * 4} bytes" in p.stdout
    assert "e_found: " in p.stdout and "#define PUMA_E_FOUND_M " in (out / "puma.h").read_text()
    assert "no certified bound stored" in p.stderr and "fpsom certify" in p.stderr     # says how to get one
    first = (out / "puma.c").read_bytes()
    p2 = _fpsom("export-c", str(tbl), "-o", str(out), "--name", "puma", "--layout", "bitpacked", "--no-accuracy")
    assert p2.returncode == 0 and (out / "puma.c").read_bytes() == first
    for args, msg in ((["--name", "1x"], "C identifier"), (["--layout", "words", "--word-bits", "8"], "does not fit"),
                      (["--search", "grid", "--acc-bits", "32", "--no-accuracy"], None)):
        p = _fpsom("export-c", str(tbl), "-o", str(tmp_path / "d"), *args)
        if msg is None:
            assert p.returncode == 0, p.stderr
        else:
            assert p.returncode == 2 and msg in p.stderr and "Traceback" not in p.stderr
            assert len(p.stderr.strip().splitlines()) == 1
    p = _fpsom("export-c", str(tmp_path / "missing.npz"), "-o", str(tmp_path / "e"))
    assert p.returncode == 2 and "no such file" in p.stderr
    save_table(wild(20, 20, 24), tmp_path / "w.npz")
    p = _fpsom("export-c", str(tmp_path / "w.npz"), "-o", str(tmp_path / "f"), "--acc-bits", "32")
    assert p.returncode == 2 and "needs 64-bit" in p.stderr
    assert not (tmp_path / "f").exists()


def test_cli_ranges(tmp_path):
    save_table(converged(13, 11, 17), tmp_path / "t.npz")
    p = _fpsom("ranges", str(tmp_path / "t.npz"), "--format", "csv")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()   # provenance lines (cli/schema.py), then the header
    assert lines[0] == "# tool: fixedpoint_som"
    assert next(ln for ln in lines if not ln.startswith("#")) == "intermediate,min_code,max_code,bits,ctype"


def test_header_an_integrator_can_trust():
    """Arm, configuration, frame and angle convention, cube bounds in m, the largest error found, e_bound,
    status bits and their meaning, the NAME_SECTION hook; no duplicate defines, no unfilled placeholder."""
    from naive.firmware_tables import learned_like
    for tb, layout in ((converged(13, 11, 17), "bitpacked"), (learned_like(), "native")):
        ws = tb.workspace
        ex = Export(tb, "arm", layout=layout, golden=8, accuracy={"e_found_mm": 0.25, "protocol": "test"})
        h = ex.files["arm.h"]
        assert f"arm:           {ws.arm.title}" in h
        assert f"configuration: {ws.config}" in h
        assert "frame:" in h and "base frame" in h and "angles:" in h and "joint limits theta1 in [" in h
        for ax in "XYZ":
            assert re.search(rf"#define ARM_{ax}_MIN_M -?0x1\.[0-9a-f]+p[-+]\d+", h)
            assert re.search(rf"#define ARM_{ax}_MAX_M -?0x1\.[0-9a-f]+p[-+]\d+", h)
        assert f"x in [{tb.fmt.positions[0].offset:.9g}, " in h
        assert "e_found = 0.25 mm" in h and "#define ARM_E_FOUND_M " in h and "E_MAX_M" not in h
        assert "ARM_E_BOUND_M: no certified bound stored in this table file; `fpsom certify" in h
        for bit, val in (("CLAMPED", 1), ("SATURATED", 2), ("OUTSIDE", 4)):
            assert f"#define ARM_STATUS_{bit} {val}" in h and f" * {bit} " in h
        assert "belong to the clamped point" in h
        assert "#ifndef ARM_SECTION\n#define ARM_SECTION\n#endif" in h
        assert re.search(r"static const \w+ arm_\w+\[\d+\] ARM_SECTION = \{", ex.files["arm.c"])
        assert f"#define ARM_INDEX_BYTES {ex.index_bytes}u" in h and f"#define ARM_IMAGE_BYTES {ex.image_bytes}u" in h
        for text in ex.files.values():
            defines = re.findall(r"^#define (\w+)", text, flags=re.M)
            assert len(defines) == len(set(defines)), [d for d in defines if defines.count(d) > 1]
            assert "${" not in text and "NAME" not in text.replace("ARM_NO_FLOAT", "")
        for proto in ("int arm_lookup(const int32_t x_raw[3], int32_t theta_raw[ARM_JOINTS]);",
                      "int arm_lookup_um(const int32_t x_um[3], int32_t theta_urad[ARM_JOINTS]);",
                      "int arm_lookup_f(const float x_m[3], float theta_rad[ARM_JOINTS]);",
                      "int arm_lookup_d(const double x_m[3], double theta_rad[ARM_JOINTS]);"):
            assert proto in h
    plain = Export(converged(13, 11, 17), "arm", golden=8).files["arm.h"]
    assert "largest error not measured" in plain and "/* ARM_E_FOUND_M: not measured */" in plain
    bound = Export(converged(13, 11, 17), "arm", golden=8,
                   accuracy={"e_found_mm": 0.3, "e_bound_mm": 0.4}).files["arm.h"]
    assert "#define ARM_E_BOUND_M " in bound and "e_bound = 0.4 mm" in bound
