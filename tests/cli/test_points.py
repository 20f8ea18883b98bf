"""The x,y,z point reader (fixedpoint_som.fileio.read_points) and its one-line errors."""
import io

import numpy as np
import pytest

from fixedpoint_som.fileio import NoPoints, PointsError, read_points
from fixedpoint_som.learning import make_density
from fixedpoint_som.robot import Workspace
from naive.cli import run


def rd(text, **kw):
    return read_points(io.StringIO(text), **kw)


def test_separators_header_comments_blank_lines():
    want = np.array([[0.1, -0.5, 0.7], [0.0, -0.55, 0.65], [1e-3, 2.0, 3.5]])
    for sep in (",", ";", " ", "\t", ", ", " ; "):
        text = "x{0}y{0}z\n# a comment\n\n0.1{0}-0.5{0}0.7\n  # indented comment\n0{0}-0.55{0}0.65\n1e-3{0}2{0}3.5\n"
        got = rd(text.format(sep))
        assert got.dtype == np.float64 and np.array_equal(got, want)
    assert np.array_equal(rd("0.1,-0.5,0.7\n"), want[:1])          # no header
    assert np.array_equal(rd('"0.1","-0.5","0.7"\n'), want[:1])    # CSV quoting


def test_integer_codes():
    got = rd("x0 x1 x2\n0 0 0\n4095,4095,4095\n-5;10;99999\n", integers=True)
    assert got.dtype == np.int64 and got.tolist() == [[0, 0, 0], [4095, 4095, 4095], [-5, 10, 99999]]


@pytest.mark.parametrize("text, msg", [
    ("1,2\n", "line 1: expected 3 values, got 2"),
    ("x,y,z\n1,2,3\n1,2,3,4\n", "line 3: expected 3 values, got 4"),
    ("1,2,3\nx,y,z\n", "line 2: not numbers: 'x,y,z'"),
    ("# c\n1 2 3\n1 2 nan\n", "line 3: NaN or infinite coordinate: '1 2 nan'"),
    ("1,2,inf\n", "line 1: NaN or infinite coordinate: '1,2,inf'"),
])
def test_bad_line_names_its_number(text, msg):
    with pytest.raises(PointsError) as e:
        rd(text)
    assert str(e.value) == msg and "\n" not in str(e.value)
    assert e.value.line == int(msg.split(":")[0].split()[1])


def test_integers_refuse_reals_and_empty_input():
    with pytest.raises(PointsError, match=r"^line 1: not integers: '1.5,2,3'$"):
        rd("1.5,2,3\n", integers=True)
    for text in ("", "# only a comment\n\n", "x,y,z\n"):
        with pytest.raises(NoPoints, match="^no input points$"):
            rd(text)


def test_unreadable_file(tmp_path):
    with pytest.raises(PointsError, match="cannot read"):
        read_points(tmp_path / "absent.csv")
    f = tmp_path / "p.csv"
    f.write_text("x,y,z\n0,-0.55,0.65\n")
    assert read_points(f).shape == (1, 3) and read_points(str(f)).shape == (1, 3)


def test_lookup_reports_the_line(capsys, monkeypatch, tmp_path):
    t = tmp_path / "t.npz"
    assert run(["build", "-n", "4", "--rw", "10", "-o", str(t)], capsys)[0] == 0
    code, out, err = run(["lookup", str(t)], capsys, "x,y,z\n0,-0.55,0.65\n0,1\n", monkeypatch)
    assert code == 2 and out == "" and err == "fpsom: error: line 3: expected 3 values, got 2\n"
    code, out, err = run(["lookup", str(t), str(tmp_path / "none.csv")], capsys)
    assert code == 2 and err.startswith("fpsom: error: ") and "none.csv: cannot read" in err


def test_samples_density_uses_the_same_reader(tmp_path):
    ws = Workspace()
    f = tmp_path / "s.csv"
    f.write_text("x;y;z\n0;-0.55;0.65\n0.01 -0.55 0.65\n")
    assert make_density(ws, "samples", path=f).points.shape == (2, 3)
    f.write_text("0,-0.55,0.65\n0,-0.55\n")
    with pytest.raises(ValueError, match=r"s.csv: line 2: expected 3 values, got 2$"):
        make_density(ws, "samples", path=f)
    f.write_text("# nothing\n")
    with pytest.raises(ValueError, match=r"s.csv: no sample points$"):
        make_density(ws, "samples", path=f)
