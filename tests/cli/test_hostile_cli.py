"""Issue 15, points 3 and 5: work that cannot fit is refused first (D9, D12); options and points (D16-D19, notes)."""
from __future__ import annotations

import pytest

from fixedpoint_som.fileio import read_points, PointsError
from fixedpoint_som.resources import MemoryRefused, parse_size, require_memory, set_memory_limit
from naive.cli import run


def one_error(code, err, *needles):
    assert code == 2 and err.count("\n") == 1 and err.startswith("fpsom: error:"), err
    assert "Warning" not in err and "Traceback" not in err
    for n in needles:
        assert n in err, err


# -- D9: refused before allocating, with the estimate in the message --------------------------------
# --max-memory 16GiB makes the refusals independent of the test machine's memory.

@pytest.mark.parametrize("argv, what", [
    (["build", "-n", "1290", "-o", "x.npz"], "building the 1290x1290x1290 table"),
    (["build", "-n", "600", "-o", "x.npz"], "building the 600x600x600 table"),
    (["build", "-n", "2x2x500000000", "-o", "x.npz"], "building the 2x2x500000000 table"),
    (["train", "-n", "1290", "-o", "x.npz"], "learning the 1290x1290x1290 table"),
    (["fit-la", "--sizes", "4,8,1290"], "e^LA at n=1290"),
    (["sweep", "--sizes", "10,1000"], "the sweep at n=1000"),
    (["path", "-n", "2x2x500000000"], "the path through"),
    (["magnification", "--dim", "3", "-n", "1000", "--density", "hotspot"], "the 1000x1000x1000 map"),
])
def test_d9_refused_before_allocating(argv, what, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["--max-memory", "16GiB", *argv], capsys)
    one_error(code, err, what, "of memory", "16 GiB given by --max-memory", "refused before allocating")
    assert not (tmp_path / "x.npz").exists()


def test_d9_machine_limit_and_the_override(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("FPSOM_MAX_MEMORY", "1MB")
    code, out, err = run(["build", "-n", "20", "-o", "x.npz"], capsys)
    one_error(code, err, "given by FPSOM_MAX_MEMORY", "--max-memory")
    code, out, err = run(["--max-memory", "4GB", "build", "-n", "4", "-o", "x.npz"], capsys)
    assert code == 0 and (tmp_path / "x.npz").exists()
    code, out, err = run(["--max-memory", "lots", "build", "-n", "4", "-o", "x.npz"], capsys)
    one_error(code, err, "memory size")


def test_memory_helpers():
    assert parse_size("8GB") == 8 * 10 ** 9 and parse_size("512MiB") == 512 * 2 ** 20 and parse_size("100") == 100
    with pytest.raises(ValueError):
        parse_size("-1GB")
    set_memory_limit(1000)
    try:
        with pytest.raises(MemoryRefused, match="needs about 1.95 KiB"):
            require_memory(2000, "it")
        require_memory(900, "it")
    finally:
        set_memory_limit(None)


# -- D12: ranges validated from their endpoints before expansion ------------------------------------

@pytest.mark.parametrize("argv, needle", [
    (["sweep", "--rw", "2:2000000000"], "between 2 and 32"),
    (["sweep", "--sizes", "2:3000000"], "more than 2^31"),
    (["storage", "--sizes", "2:3000000"], "more than 2^31"),
    (["storage", "--sizes", "2:1200"], None),
    (["sweep", "--rth", "1:99999999999999999999999999999999999"], "malformed"),
    (["--max-memory", "64GiB", "fit-la", "--sizes", "2:1290"], "e^LA at n=1290"),
])
def test_d12_ranges_checked_before_expansion(argv, needle, capsys):
    if needle is None:          # 1199 values are fine: storage is a formula
        code, out, err = run(argv, capsys)
        assert code == 0 and out.count("\n") > 1199
        return
    code, out, err = run(argv, capsys)
    one_error(code, err, needle)


def test_d12_range_count_limit(capsys):
    from fixedpoint_som.sweep import parse_range
    with pytest.raises(ValueError, match="more than 10 values"):
        parse_range("1:1000000000000", "--x", max_values=10)
    assert parse_range("2:8:3,4", "--x") == [2, 4, 5, 8]


# -- D16: one stderr line for absurd geometry and a bad scheduler address ----------------------------

@pytest.mark.parametrize("argv, needle", [
    (["build", "--edge", "1e308", "-o", "x.npz"], "edge"),
    (["build", "--centre", "1e300,0,0", "-o", "x.npz"], "centre"),
    (["sweep", "--n", "3", "--executor", "dask", "--scheduler", "not a url é"], "--scheduler must be an address"),
])
def test_d16_one_line(argv, needle, capsys, tmp_path, monkeypatch, recwarn):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(argv, capsys)
    one_error(code, err, needle)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


# -- D17, D18: magnification, storage and path options ---------------------------------------------

@pytest.mark.parametrize("argv, needle", [
    (["magnification", "--steps", "1000", "--seeds", "0", "--trim", "0.6"], "trim"),
    (["magnification", "-n", "0"], "at least 10 units"),
    (["magnification", "--trim", "-1"], "trim"),
    (["storage", "--sizes", "-1,0,1"], "at least 2"),
    (["path", "--rw", "2", "--rth", "16", "--rA", "16"], "r_w=2"),
])
def test_d17_d18_refused(argv, needle, capsys):
    code, out, err = run(argv, capsys)
    one_error(code, err, needle)
    assert out == ""


# -- D19 and the minor notes on point files -------------------------------------------------------

def test_d19_number_with_a_typo_on_line_1_is_an_error(saved_table, capsys, monkeypatch):
    t = str(saved_table(3, 8, 8, 8))
    code, out, err = run(["lookup", t], capsys, stdin="0.0x,-0.55,0.65\n0.1,-0.5,0.7\n", monkeypatch=monkeypatch)
    one_error(code, err, "line 1", "0.0x")


def test_header_after_comments_and_blank_lines():
    import io
    pts = read_points(io.StringIO("# my points\n\nx, y, z\n0.1,-0.5,0.7\n"))
    assert pts.shape == (1, 3)
    with pytest.raises(PointsError, match="line 4"):
        read_points(io.StringIO("x,y,z\n0.1,-0.5,0.7\n\nx,y,z\n"))


def test_long_bad_line_is_shortened():
    import io
    with pytest.raises(PointsError) as e:
        read_points(io.StringIO("0,0,0\n" + "1," * 50_000 + "x,1\n"))
    assert len(str(e.value)) < 200 or "expected 3 values" in str(e.value)
    with pytest.raises(PointsError) as e:
        read_points(io.StringIO("0,0,0\n1,2," + "9" * 100_000 + "x\n"))
    assert len(str(e.value)) < 200 and "100005 characters" in str(e.value)


def test_raw_codes_beyond_int64_refused():
    import io
    with pytest.raises(PointsError, match="64 bits"):
        read_points(io.StringIO(f"{2 ** 70},0,0\n"), integers=True)
