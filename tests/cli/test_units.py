"""One unit grammar (cli/units.py): a bare number is the SI unit of its kind, every option of a kind says so;
vector options are one x,y,z argument; points that miss the cube are named with their likely cause;
one meaning per option name."""
from __future__ import annotations

import json
import math

import click
import pytest

from cli.app import cli
from cli.units import Quantity, parse_quantity, parse_vector
from naive.cli import run


@pytest.mark.parametrize("text,kind,si", [
    ("35cm", "length", 0.35), ("350mm", "length", 0.35), ("0.35m", "length", 0.35), ("0.35", "length", 0.35),
    ("0.2mm", "length", 2e-4), ("150um", "length", 1.5e-4), ("-48cm", "length", -0.48),
    ("5deg", "angle", math.radians(5)), ("0.1", "angle", 0.1), ("50mrad", "angle", 0.05),
    ("1.9MB", "memory", 1.9e6), ("2MiB", "memory", 2 ** 21), ("12Mbit", "memory", 1.5e6), ("8gb", "memory", 8e9),
    ("4096", "memory", 4096)])
def test_quantities(text, kind, si):
    assert parse_quantity(text, kind) == pytest.approx(si, rel=1e-12)


@pytest.mark.parametrize("text,kind", [("35cx", "length"), ("5 degrees", "angle"), ("1.9Mb", "memory"), ("", "length"),
                                       ("0.2mm0", "length"), ("nan", "length")])
def test_bad_quantities_name_the_units_and_the_bare_rule(text, kind):
    with pytest.raises(ValueError, match="bare number is") as e:
        parse_quantity(text, kind)
    assert "e.g." in str(e.value)


def test_vectors():
    assert parse_vector("0,-48cm,650mm", "length", "--centre") == pytest.approx((0.0, -0.48, 0.65))
    with pytest.raises(ValueError, match="x,y,z"):
        parse_vector("0,-0.48", "length", "--centre")


def _commands():
    for name, cmd in sorted(cli.commands.items()):
        yield name, cmd


def test_every_quantity_option_says_what_a_bare_number_means():
    """The same sentence for every option of a kind: metres, radians, bytes."""
    words = {"length": "a bare number is metres", "angle": "a bare number is radians", "memory": "a bare number is bytes"}
    seen = {"length": 0, "angle": 0, "memory": 0}
    for name, cmd in [("(group)", cli), *_commands()]:
        for p in cmd.params:
            if isinstance(p, click.Option) and isinstance(p.type, Quantity):
                assert words[p.type.kind] in p.help, (name, p.opts, p.help)
                seen[p.type.kind] += 1
            if isinstance(p, click.Option) and p.metavar in ("X,Y,Z", "Q1,Q2,Q3"):
                assert "One argument" in p.help and "bare" in p.help, (name, p.opts)
    assert all(seen.values()), seen
    # the options that take a length, angle or memory size are of that type (no plain float left for them)
    for name, cmd in _commands():
        opts = {o: p for p in cmd.params if isinstance(p, click.Option) for o in p.opts}
        for o in ("--edge", "--shoulder-margin", "--elbow-margin", "--hot-sigma", "--tolerance", "--budget", "--guard",
                  "--headroom"):
            if o in opts:
                assert isinstance(opts[o].type, Quantity), (name, o)


def test_edge_with_a_unit_is_the_same_cube(capsys):
    docs = []
    for edge, centre in (("35cm", "0,-55cm,650mm"), ("0.35", "0,-0.55,0.65")):
        code, out, err = run(["workspace", "--edge", edge, "--centre", centre, "--format", "json"], capsys)
        assert code == 0, err
        docs.append(json.loads(out)["provenance"]["workspace"])
    assert docs[0]["edge"] == pytest.approx(0.35) and docs[0]["centre"] == pytest.approx(docs[1]["centre"])


@pytest.mark.parametrize("args", [["--centre", "0", "-0.48", "0.24"], ["--centre", "0,", "-0.48,", "0.24"],
                                  ["--centre", "0", "0.48", "0.24"]])
def test_vector_given_as_separate_numbers_names_the_form(args, capsys):
    code, out, err = run(["workspace", *args], capsys)
    assert code == 2 and err.count("\n") == 1 and "x,y,z as one argument" in err and "--centre 0,-0.48,0.24" in \
        err.replace("0,0.48", "0,-0.48") and "No such option" not in err


def test_mm_points_are_warned_in_one_line(tmp_path, capsys, saved_table):
    t = saved_table((4, 4, 4), 10, 10, 10)
    p = tmp_path / "mm.csv"
    p.write_text("x,y,z\n0,-550,650\n100,-500,700\n")
    code, out, err = run(["lookup", str(t), str(p), "--format", "csv"], capsys)
    lines = [line for line in err.splitlines() if "lookup" in line]
    assert code == 0 and len(lines) == 1 and "millimetres" in lines[0] and "2 of 2" in lines[0]
    ok = tmp_path / "m.csv"
    ok.write_text("x,y,z\n0,-0.55,0.65\n")
    code, out, err = run(["lookup", str(t), str(ok)], capsys)
    assert code == 0 and "warning" not in err


def test_evaluate_samples_in_mm_names_the_cause(tmp_path, capsys, saved_table):
    t = saved_table((4, 4, 4), 10, 10, 10)
    log = tmp_path / "log.csv"
    log.write_text("q1,q2,q3,x,y,z\n-1.3,0.8,-2.7,0,-550,650\n-1.1,0.7,-2.6,100,-500,700\n")
    code, _, err = run(["evaluate", str(t), "--samples", str(log)], capsys)
    assert code == 2 and err.count("\n") == 1 and "millimetres" in err


def test_evaluate_samples_units_do_not_depend_on_arm(tmp_path, capsys, saved_table):
    """--arm is a check on evaluate: the log's joint columns are read the same with and without it."""
    from fixedpoint_som.learning import log_text, simulate_log
    from fixedpoint_som.robot import Workspace
    t = saved_table((4, 4, 4), 10, 10, 10)
    log = tmp_path / "held.csv"
    log.write_text(log_text(*simulate_log(Workspace(), 40, 0.0, seed=3)))
    outs = []
    for extra in ([], ["--arm", "puma560"]):
        code, out, err = run(["evaluate", str(t), "--samples", str(log), "--format", "json", *extra], capsys)
        assert code == 0, err
        outs.append(json.loads(out)["rows"][0])
    assert outs[0] == outs[1]


@pytest.mark.parametrize("args,needle", [
    (["sweep", "-n", "4,5"], "--sizes"), (["sweep", "-n", "4x4x5"], "cubic"), (["fit-la", "-n", "4,6,8"], "--sizes"),
    (["storage", "-n", "10", "--sizes", "10,20"], "not both")])
def test_a_list_of_sizes_is_sizes_and_n_is_one_lattice(args, needle, capsys):
    code, out, err = run(args, capsys)
    assert code == 2 and needle in err and err.count("\n") == 1 and out == ""


def test_sizes_and_n_mean_the_same_for_one_size(capsys):
    a = run(["storage", "--sizes", "10", "--format", "json"], capsys)
    b = run(["storage", "-n", "10", "--format", "json"], capsys)
    assert a[0] == b[0] == 0 and json.loads(a[1])["rows"] == json.loads(b[1])["rows"]


def test_export_c_onto_a_file_is_a_sentence(tmp_path, capsys, saved_table):
    t = saved_table((4, 4, 4), 10, 10, 10)
    f = tmp_path / "existing"
    f.write_text("x")
    code, _, err = run(["export-c", str(t), "-o", str(f), "--no-accuracy"], capsys)
    assert code == 2 and "Errno" not in err and "not a directory" in err and err.count("\n") == 1


def test_relearn_help_offers_no_prismatic_form(capsys):
    code, out, _ = run(["relearn", "--help"], capsys)
    out = " ".join(out.split())
    assert code == 0 and "J:MM" not in out and "J:ANGLE" in out and "bare number is radians" in out
