"""The table kinds through the CLI: build --kind, and every command that takes a table dispatches on it."""
import json
import os
import shutil

import pytest
from naive.cli import run


@pytest.fixture(scope="module")
def vertex_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("kcli")
    from fixedpoint_som.robot import Workspace
    from fixedpoint_som.table import save_table
    from fixedpoint_som.kinds import build_kind_table
    ws = Workspace()
    paths = {}
    for kind, n in (("trilinear", 5), ("blend", 3), ("curvature", 3)):
        p = str(d / f"{kind}.npz")
        save_table(build_kind_table(ws, kind, n, 12, 12, 8), p)
        paths[kind] = p
    return paths


def test_build_kind_writes_a_kind_table(tmp_path, capsys):
    p = str(tmp_path / "t.npz")
    code, _, err = run(["build", "--kind", "trilinear", "-n", "4", "--rw", "12", "--rth", "10", "-o", p], capsys)
    assert code == 0 and "trilinear" in err and "125 vertices" in err
    from fixedpoint_som.table import load_table
    tb = load_table(p)
    assert tb.kind == "trilinear" and tb.storage_bits == 125 * 30
    code, _, err = run(["build", "--kind", "spline", "-o", p], capsys)
    assert code == 2 and "spline" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("kind", ["trilinear", "blend", "curvature"])
def test_evaluate_lookup_ranges_export(vertex_files, kind, capsys, monkeypatch, tmp_path):
    p = vertex_files[kind]
    fast = kind == "trilinear"     # blend/curvature certificates at gap 0.03 take tens of seconds: gap 1 here
    code, out, err = run(["evaluate", p, "--random", "500", "--format", "json"] + ([] if fast else ["--no-bound"]),
                         capsys)
    assert code == 0, err
    row = json.loads(out)["rows"][0]
    assert row["kind"] == kind and row["e_max_mm"] > 0
    code, out, err = run(["certify", p, "--worst", "2", "--format", "json"] + ([] if fast else ["--gap", "1"]), capsys)
    assert code == 0, err
    cert = json.loads(out)
    assert cert["certificate"]["kind"] == kind and cert["certificate"]["e_bound_mm"] >= row["e_max_mm"]
    if fast:                        # certified (docs/certify.md section 9), the same bound both ways
        assert cert["certificate"]["e_bound_mm"] == pytest.approx(row["e_bound_mm"])
    assert len(cert["cells"]) == 2 and {"i", "j", "k", "e_bound_mm"} <= set(cert["cells"][0])
    code, out, _ = run(["lookup", p, "--raw", "--format", "csv"], capsys, stdin="0,0,0\n4095,4095,4095\n-1,5,5\n",
                       monkeypatch=monkeypatch)
    assert code == 0
    lines = [ln for ln in out.strip().splitlines() if not ln.startswith("#")]   # "# key: value" provenance
    assert len(lines) == 4 and lines[3].endswith(",1")           # the clamped input says so
    from fixedpoint_som.table import load_table
    from fixedpoint_som.lookup import vertex_lookup_codes as lookup_codes
    codes, _ = lookup_codes(load_table(p), [[0, 0, 0]])
    assert lines[1].split(",")[3:6] == [str(int(v)) for v in codes[0]]
    code, out, _ = run(["ranges", p, "--format", "csv"], capsys)
    assert code == 0 and "c (z lerp)" in out
    d = str(tmp_path / "c")
    code, out, err = run(["export-c", p, "-o", d, "--layout", "native", "--golden", "16"], capsys)
    assert code == 0, err
    assert "(5.1)'s counterpart" in out and os.path.exists(os.path.join(d, "fpsom_table.c"))
    code, _, err = run(["export-c", p, "-o", d, "--layout", "words"], capsys)
    assert code == 2 and "layouts bitpacked, native" in err


def test_sweep_kinds(capsys):
    code, out, err = run(["sweep", "--n", "3", "--rw", "12", "--rth", "10", "--rA", "8", "--kind",
                          "trilinear,blend,llm", "--random", "300", "--format", "csv", "--layout", "bitpacked"],
                         capsys)
    assert code == 0, err
    lines = [ln for ln in out.strip().splitlines() if not ln.startswith("#")]
    assert lines[0].startswith("kind,n,N,") and lines[0].endswith("image_bytes")
    kinds = [ln.split(",")[0] for ln in lines[1:]]
    assert kinds == ["llm", "trilinear", "blend"]
    tri = lines[2].split(",")
    assert tri[2] == "64" and tri[-1] == str(-(-64 * 30 // 32) * 4)


@pytest.mark.slow
@pytest.mark.toolchain
def test_optimize_kinds_tolerance(capsys, tmp_path):
    if not (shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm")):
        pytest.skip("arm-none-eabi-gcc or qemu-system-arm not installed")
    png = str(tmp_path / "p.png")
    tb = str(tmp_path / "best.npz")
    code, out, err = run(["optimize", "--tolerance", "2mm", "--kinds", "trilinear,blend", "--random", "2000",
                          "--format", "json", "--plot", png, "--write-table", tb], capsys)
    assert code == 0, err
    res = json.loads(out)
    rows = {r["kind"]: r for r in res["kinds"]}
    assert set(rows) == {"trilinear", "blend"}
    chosen = [r for r in rows.values() if r["note"].startswith("CHOSEN")]
    assert res["provenance"]["kind"] == chosen[0]["kind"] and res["kinds"][0] is not None
    assert len(chosen) == 1 and chosen[0]["e_max_mm"] <= chosen[0]["e_bound_mm"] <= 2.0   # certified tolerance
    for r in rows.values():   # a kind searched only up to the chosen's bytes has no table (and says so)
        assert (isinstance(r.get("target_instructions"), int) and r["target_instructions"] > 50) or \
            r["note"].startswith("not chosen: searched only up to")
    assert isinstance(chosen[0]["target_instructions"], int)
    assert chosen[0]["image_bytes"] == min(r["image_bytes"] for r in rows.values() if r["met"])
    assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    from fixedpoint_som.table import load_table
    assert load_table(tb).kind == chosen[0]["kind"]


def test_optimize_max_instructions(capsys):
    if not (shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm")):
        pytest.skip("arm-none-eabi-gcc or qemu-system-arm not installed")
    code, out, err = run(["optimize", "--tolerance", "2mm", "--kinds", "trilinear,curvature", "--random", "2000",
                          "--max-instructions", "250", "--format", "json"], capsys)
    assert code == 0, err
    rows = {r["kind"]: r for r in json.loads(out)["kinds"]}
    assert rows["trilinear"]["note"].startswith("CHOSEN") and rows["trilinear"]["instructions"] <= 250
    assert rows["curvature"]["met"] is False and rows["curvature"]["instructions"] > 250
    assert "instructions per lookup (certified worst case) > 250" in rows["curvature"]["note"]
    assert rows["trilinear"]["certified"] is True and rows["curvature"]["certified"] is True


def test_optimize_plot_needs_several_kinds(capsys):
    code, _, err = run(["optimize", "--tolerance", "1mm", "--kinds", "llm", "--plot", "x.png"], capsys)
    assert code == 2 and "--plot compares kinds: not with --kinds llm" in err


def test_chip_and_sweep_chip_refuse_vertex_kinds(vertex_files, capsys):
    code, _, err = run(["chip", vertex_files["trilinear"], "--no-count"], capsys)
    assert code == 2 and "fpsom chip takes only llm tables, not 'trilinear'" in err
    assert len(err.strip().splitlines()) == 1
    code, _, err = run(["sweep", "--n", "3", "--kind", "llm,blend", "--chip", "nm500"], capsys)
    assert code == 2 and "--chip" in err and "blend" in err


def test_export_c_wcet_of_a_vertex_kind_writes_the_macros(vertex_files, tmp_path, capsys):
    """--wcet on a vertex table: the certified worst case (firmware_model.wcet) printed and in NAME.h, the M0's
    certified too (CELL divides by no helper call)."""
    if not (shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm")):
        pytest.skip("arm-none-eabi-gcc or qemu-system-arm not installed")
    out_dir = tmp_path / "c"
    code, out, err = run(["export-c", vertex_files["blend"], "-o", str(out_dir), "--name", "vb", "--golden", "16",
                          "--wcet", "cortex-m0,cortex-m3"], capsys)
    assert code == 0, err
    import re
    m = re.search(r"instructions per lookup, cortex-m3: worst (\d+) instructions \(adversarial max (\d+)\), "
                  r"median (\d+)", out)
    assert m and int(m.group(3)) <= int(m.group(2)) <= int(m.group(1)), out
    h = (out_dir / "vb.h").read_text()
    assert f"#define VB_WCET_INSTR_CORTEX_M3 {m.group(1)}u" in h and "#define VB_MEDIAN_INSTR_CORTEX_M3" in h
    m0 = re.search(r"instructions per lookup, cortex-m0: worst (\d+) instructions \(adversarial max (\d+)\), "
                   r"median (\d+)", out)
    assert m0 and int(m0.group(3)) <= int(m0.group(2)) <= int(m0.group(1)), out
    assert f"#define VB_WCET_INSTR_CORTEX_M0 {m0.group(1)}u" in h and "not certified" not in h
