"""One lattice syntax everywhere: n, n1xn2xn3 and n1,n2,n3 on build, train and path."""
import json

import pytest

from fixedpoint_som.table import ShapeError, load_table, parse_shape
from naive.cli import run


@pytest.mark.parametrize("text, shape", [("4", (4, 4, 4)), ("3x4x5", (3, 4, 5)), ("3,4,5", (3, 4, 5)),
                                         (" 3X4X5 ", (3, 4, 5)), (4, (4, 4, 4)), ((3, 4, 5), (3, 4, 5))])
def test_parse_shape_forms(text, shape):
    assert parse_shape(text) == shape


@pytest.mark.parametrize("text", ["3x4", "a", "3x4,5", "", "1,2,3,4", "3,,4"])
def test_parse_shape_bad_syntax(text):
    with pytest.raises(ShapeError) as e:
        parse_shape(text)
    assert e.value.text == text


def test_parse_shape_too_small_keeps_the_number():
    with pytest.raises(ValueError, match=r"at least 2 neurons per axis, got 1$"):
        parse_shape("1")


@pytest.mark.parametrize("text", ["3x4x5", "3,4,5"])
def test_build_accepts_every_form(text, capsys, tmp_path):
    t = tmp_path / "t.npz"
    code, _, err = run(["build", "-n", text, "--rw", "10", "-o", str(t)], capsys)
    assert code == 0 and "n=(3, 4, 5) (N=60)" in err
    assert load_table(t).shape == (3, 4, 5)
    code, _, err = run(["build", "-n", "4", "--rw", "10", "-o", str(t)], capsys)
    assert code == 0 and "n=4 (N=64)" in err


@pytest.mark.parametrize("argv, flag", [(["build", "-n", "3x4", "-o", "x.npz"], "-n"),
                                        (["path", "-n", "3,4"], "-n"),
                                        (["train", "-n", "3x", "-o", "x.npz"], "-n"),
                                        (["train", "--shape", "4,4", "-o", "x.npz"], "--shape")])
def test_bad_lattice_is_one_line_with_the_flag(argv, flag, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(argv, capsys)
    assert code == 2 and err.count("\n") == 1
    assert f"{flag} must be n, n1xn2xn3 or n1,n2,n3 (neurons per axis), got" in err


@pytest.mark.parametrize("flag, text", [("-n", "3"), ("-n", "3x3x3"), ("-n", "3,3,3"), ("--shape", "3,3,3"),
                                        ("--shape", "3x3x3")])
def test_train_accepts_every_form(flag, text, capsys, tmp_path):
    t = tmp_path / "l.npz"
    code, _, err = run(["train", flag, text, "--steps", "300", "--mode", "float", "-o", str(t)], capsys)
    assert code == 0 and "learned 3x3x3 (N=27)" in err
    assert load_table(t).shape == (3, 3, 3)


def test_path_accepts_every_form(capsys):
    outs = []
    for text in ("6", "6x6x6", "6,6,6"):
        code, out, _ = run(["path", "-n", text, "--samples", "5", "--format", "json"], capsys)
        assert code == 0
        outs.append(out)
    assert outs[0] == outs[1] == outs[2]
    code, out, _ = run(["path", "-n", "4x6x8", "--samples", "5", "--format", "json"], capsys)
    assert code == 0 and json.loads(out)
