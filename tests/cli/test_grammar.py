"""One CLI grammar and one output schema, over whatever commands exist.

Walks every command of the ``fpsom`` group: each option has help text, a closed set is a
choice list, lattice options take -n and --n; evaluate's and sweep's columns are in the
schema (cli/schema.py) with units in their names; refused options and the lookup's report.
"""
import json

import click
import pytest

from cli.app import cli
from cli.main import main
from cli.schema import COLUMNS, unregistered
from naive.cli import run


def commands(group=cli, prefix=()):
    for name, cmd in sorted(group.commands.items()):
        if isinstance(cmd, click.Group):
            yield from commands(cmd, prefix + (name,))
        else:
            yield prefix + (name,), cmd


def test_every_option_of_every_command_has_help(capsys):
    missing = []
    for path, cmd in commands():
        for p in cmd.params:
            if isinstance(p, click.Option) and not (p.help or "").strip() and "--help" not in p.opts:
                missing.append(f"fpsom {' '.join(path)} {'/'.join(p.opts)}")
        code, out, _ = run([*path, "--help"], capsys)
        assert code == 0 and "Options:" in out
    assert missing == [], "options without help: " + ", ".join(missing)


def test_one_spelling_for_lattices_resolutions_and_arm_configuration():
    for path, cmd in commands():
        opts = {o: p for p in cmd.params if isinstance(p, click.Option) for o in p.opts}
        if "-n" in opts or "--n" in opts:
            assert "-n" in opts and "--n" in opts and opts["-n"] is opts["--n"], f"{path}: -n and --n"
        assert "--quantise" not in opts, f"{path}: resolutions are --rw/--rth/--rA"
        if "--config" in opts:
            assert isinstance(opts["--config"].type, click.Choice), f"{path}: --config is a choice list"
        if "--search" in opts:
            assert "exact" not in opts["--search"].type.choices or "brute" in opts["--search"].type.choices


def test_bit_width_error_names_the_option_and_budget_error_the_units(capsys):
    code, _, err = run(["build", "-n", "4", "--rw", "40", "-o", "x.npz"], capsys)
    assert code == 2 and "--rw" in err and "r-w" not in err
    from fixedpoint_som.optimum import parse_bytes
    assert parse_bytes("256kiB") == 256 * 1024
    with pytest.raises(ValueError, match="KiB"):
        parse_bytes("256kb")


def test_evaluate_and_sweep_columns_are_one_schema(tmp_path, capsys):
    t = tmp_path / "t.npz"
    assert run(["build", "-n", "4", "--rw", "10", "--rth", "10", "--rA", "10", "-o", str(t)], capsys)[0] == 0
    code, out, _ = run(["evaluate", str(t), "--random", "200", "--format", "json"], capsys)
    ev = json.loads(out)
    code2, out2, _ = run(["sweep", "-n", "4", "--rw", "10", "--rth", "10", "--rA", "10", "--random", "200",
                          "--format", "json"], capsys)
    sw = json.loads(out2)
    assert code == code2 == 0
    for doc in (ev, sw):
        cols = list(doc["rows"][0])
        assert unregistered(cols) == []
        assert doc["columns"] == {c: COLUMNS[c][0] for c in cols}
        p = doc["provenance"]
        for key in ("tool_version", "protocol_version", "seed", "random_points", "arm", "workspace", "kind"):
            assert key in p
        for v in doc["rows"][0].values():       # typed values: never a formatted string standing for numbers
            assert v is None or isinstance(v, (int, float, bool, list))
    shared = set(ev["rows"][0]) & set(sw["rows"][0])
    assert {"n", "N", "r_w", "e_max_mm", "e_joint_max_deg", "storage_bytes"} <= shared
    for c in shared - {"e_la_max_mm"}:
        if isinstance(ev["rows"][0][c], (int, float)):
            assert ev["rows"][0][c] == pytest.approx(sw["rows"][0][c], rel=1e-9), c


# Every command that writes results, with small arguments ({t}: a 4^3 table, {pts}: points, {log}: a robot log).
# Each runs in JSON and CSV; a command with --format that is missing here fails the test below.
RESULT_COMMANDS = [
    ["workspace"],
    ["evaluate", "{t}", "--random", "100"],
    ["evaluate", "{t}", "--samples", "{log}"],
    ["lookup", "{t}", "{pts}"],
    ["lookup", "{t}", "{codes}", "--raw"],
    ["lookup", "{t}", "{poses}", "--pose"],
    ["evaluate", "{t}", "--pose", "--poses", "200"],
    ["certify", "{t}", "--pose"],
    ["storage"],
    ["sweep", "-n", "4", "--rw", "10", "--rth", "10", "--rA", "10", "--random", "100", "--layout", "words"],
    ["sweep", "-n", "4", "--rw", "10", "--rth", "10", "--rA", "10", "--random", "100", "--pose", "--poses", "200",
     "--bound"],
    ["optimize", "--kinds", "llm", "--tolerance", "5mm", "--quick-model", "--random", "300", "--pose", "--poses", "200"],
    ["fit-la", "--sizes", "4,5,6", "--random", "100"],
    ["path", "-n", "4", "--samples", "3"],
    ["magnification", "--dim", "1", "-n", "20", "--steps", "2000", "--seeds", "0,1"],
    ["optimize", "--kinds", "llm", "--tolerance", "5mm", "--quick-model", "--random", "300", "--max-n", "8"],
    ["chip", "{t}", "--no-count", "--random", "100"],
    ["certify", "{t}", "--worst", "2"],
    ["ranges", "{t}"],
    ["arms"],
    ["arms", "stanford"],
    ["info", "{t}"],
]
PROVENANCE_KEYS = ("tool", "tool_version", "protocol_version", "seed", "random_points", "arm", "workspace", "kind")


def _csv_tables(text):
    """(provenance keys, [(header, rows)]) of a CSV result: '# key: value' lines, then tables ('# table: NAME')."""
    import csv
    import io
    keys, tables, lines = [], [], []
    for line in text.splitlines():
        if line.startswith("# table: "):
            tables.append(lines)
            lines = []
        elif line.startswith("# "):
            keys.append(line[2:].split(":")[0])
        else:
            lines.append(line)
    tables.append(lines)
    out = []
    for t in tables:
        if t:
            rows = list(csv.reader(io.StringIO("\n".join(t))))
            out.append((rows[0], rows[1:]))
    return keys, out


@pytest.fixture(scope="module")
def result_inputs(tmp_path_factory):
    """The files RESULT_COMMANDS read: a 4^3 table, metre points, raw codes and a simulated robot log."""
    from fixedpoint_som.learning import log_text, simulate_log
    from fixedpoint_som.robot import Workspace
    from fixedpoint_som.table import build_table, save_table
    d = tmp_path_factory.mktemp("results")
    save_table(build_table(Workspace(), 4, 10, 10, 10), d / "t.npz")
    (d / "p.csv").write_text("x,y,z\n0.0,-0.55,0.65\n0.1,-0.5,0.7\n")
    (d / "c.csv").write_text("x,y,z\n10,20,30\n500,600,700\n")
    (d / "log.csv").write_text(log_text(*simulate_log(Workspace(), 50, 0.0, seed=4)))
    (d / "poses.csv").write_text("x_m,y_m,z_m,qw,qx,qy,qz\n0.0,-0.55,0.5,0.0,1.0,0.0,0.0\n0.05,-0.5,0.55,0.0,0.9950041652780258,0.09983341664682815,0.0\n")
    return {"{t}": str(d / "t.npz"), "{pts}": str(d / "p.csv"), "{codes}": str(d / "c.csv"), "{log}": str(d / "log.csv"),
            "{poses}": str(d / "poses.csv")}


def test_every_command_with_a_format_is_checked_for_provenance():
    covered = {a[0] for a in RESULT_COMMANDS}
    with_format = {p[0] for p, cmd in commands() if any("--format" in o.opts for o in cmd.params
                                                         if isinstance(o, click.Option))}
    assert with_format <= covered, f"commands with --format not in RESULT_COMMANDS: {sorted(with_format - covered)}"


@pytest.mark.parametrize("args", [pytest.param(a, id=" ".join(a[:2]), marks=[pytest.mark.slow] if a[0] == "optimize"
                                               else []) for a in RESULT_COMMANDS])
def test_every_result_carries_provenance_and_registered_columns(args, result_inputs, capsys):
    """Each result-writing command, in JSON and CSV: provenance first, every column in the schema
    (cli/schema.py) with its unit, JSON values typed (numbers, booleans, lists, null; strings only for labels)."""
    argv = [result_inputs.get(a, a) for a in args]
    given = PROVENANCE_KEYS
    for fmt in ("json", "csv"):
        if args[0] == "info" and fmt == "csv":
            continue   # info: a table description (table or json)
        code, out, err = run([*argv, "--format", fmt], capsys)
        assert code == 0, (argv, fmt, err)
        if fmt == "csv":   # the short provenance: every key JSON gives a value, no null, one table per stream
            keys, tables = _csv_tables(out)
            assert all(k in keys for k in given), (keys, given)
            assert not any(line.endswith(": None") for line in out.splitlines() if line.startswith("# "))
            assert "# workspace: {" not in out
            assert all(len(line) < 200 for line in out.splitlines() if line.startswith("# ")), out[:400]
            assert len(tables) == 1 and unregistered(tables[0][0]) == [], [h for h, _ in tables]
            _pandas_reads(out)
            continue
        doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))   # strict JSON
        assert all(k in doc["provenance"] for k in PROVENANCE_KEYS), doc["provenance"]
        given = [k for k in PROVENANCE_KEYS if doc["provenance"][k] is not None]
        if args[0] == "info":
            continue
        cols = doc["columns"]
        assert unregistered(cols) == [] and cols == {c: COLUMNS[c][0] for c in cols}, unregistered(cols)
        tables = [v if isinstance(v, list) else [v] for k, v in doc.items() if k not in ("provenance", "columns")
                  and isinstance(v, (list, dict)) and v and isinstance(v if isinstance(v, dict) else v[0], dict)
                  and set(v if isinstance(v, dict) else v[0]) <= set(cols)]
        assert tables
        for rows in tables:
            for r in rows:
                for c, v in r.items():
                    assert v is None or isinstance(v, (int, float, bool, list)) or COLUMNS[c][0] in ("", "unit"), \
                        (c, v)


def _pandas_reads(text):
    """The documented recipe reads the CSV: ``pandas.read_csv(f, comment="#")``, every column with a unit numeric
    (a vector is columns of numbers, never a packed string), the labels' columns text or booleans."""
    import io
    pd = pytest.importorskip("pandas")
    df = pd.read_csv(io.StringIO(text), comment="#")
    assert len(df.columns) == len(set(df.columns)) and len(df) >= 1
    for c in df.columns:
        if COLUMNS[c][0] != "":
            assert pd.api.types.is_numeric_dtype(df[c]), (c, df[c].dtype, list(df[c][:3]))
    return df


def test_workspace_json_is_typed(capsys):
    code, out, _ = run(["workspace", "--format", "json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["provenance"]["workspace"]["edge"] == 0.35
    for r in doc["rows"]:
        for k in ("value", "limit", "slack"):
            assert r[k] is None or isinstance(r[k], (int, float, list))
        assert r["where_m"] is None or len(r["where_m"]) == 3


# (command, args) an option of which the chosen mode does not use: refused, one line, exit 2, nothing written.
# t.npz is a 4^3 llm table, v.npz a 4^3 trilinear one (made in the test's directory).
REFUSED = [
    (["train", "-n", "3", "--steps", "10", "--hot-sigma", "0.02", "-o", "x.npz"], "--hot-sigma is not used"),
    (["train", "-n", "3", "--steps", "10", "--samples", "p.csv", "--rule", "paper", "-o", "x.npz"],
     "--rule is not used"),   # --samples alone learns from a robot log (issue 16)
    (["train", "-n", "3", "--shape", "3x3x3", "--steps", "10", "-o", "x.npz"], "not both"),
    (["train", "-n", "3", "--steps", "10", "--mode", "float", "--rounding", "floor", "-o", "x.npz"],
     "--rounding is not used with --mode float"),
    (["train", "-n", "3", "--steps", "10", "--curve-random", "10", "-o", "x.npz"], "--curve-random is used only"),
    (["train", "-n", "3", "--steps", "10", "--density", "samples", "--hot-weight", "0.2", "-o", "x.npz"],
     "--hot-weight is not used with --density samples"),
    (["train", "-n", "3", "--steps", "10", "--kappa-max", "50", "-o", "x.npz"], "--kappa-max is not used"),
    (["magnification", "--dim", "1", "--bins", "3"], "--bins is not used"),
    (["magnification", "--dim", "1", "--edge", "0.3"], "--edge is not used with --dim 1"),
    (["magnification", "--dim", "3", "--hot-sigma", "0.1"], "--hot-sigma is not used with --density uniform"),
    (["magnification", "--dim", "3", "--slope", "2"], "--slope is not used with --dim 3"),
    (["path", "-n", "4", "--rw", "10"], "all three"),
    (["build", "-n", "4", "--kind", "trilinear", "--rA", "8", "-o", "x.npz"], "--rA is not used with --kind trilinear"),
    (["build", "-n", "4", "--arm", "stanford", "--elbow-margin", "0.1", "-o", "x.npz"], "--elbow-margin is not used"),
    (["evaluate", "t.npz", "--random", "0", "--seed", "3"], "--seed is not used with --random 0"),
    (["evaluate", "t.npz", "--samples", "p.csv", "--no-bound"], "--bound is not used with --samples"),
    (["evaluate", "v.npz", "--search", "brute"], "--search is not used with a trilinear table"),
    (["lookup", "v.npz", "--search", "grid"], "--search is not used with a trilinear table"),
    (["sweep", "-n", "4", "--word-bits", "16"], "--word-bits is not used without --layout"),
    (["sweep", "-n", "4", "--chip-distance", "l1"], "--chip-distance is not used without --chip"),
    (["sweep", "-n", "4", "--kind", "trilinear", "--rA", "8:12:4"], "--rA is not used with --kind trilinear"),
    (["sweep", "-n", "4", "--scheduler", "tcp://1.2.3.4:8786"], "--scheduler is not used"),
    (["sweep", "-n", "4", "--executor", "dask", "--workers", "3"], "--workers is not used with --executor dask"),
    (["fit-la", "--random", "0", "--seed", "2"], "--seed is not used with --random 0"),
    (["optimize", "--budget", "1MB", "--max-n", "20"], "--max-n is not used with --budget"),
    (["optimize", "--budget", "1MB", "--kinds", "llm,trilinear", "--layout", "words"], "--layout is used only with --kinds llm"),
    (["optimize", "--budget", "1MB", "--layout", "native"], "--layout is used only with --kinds llm"),
    (["optimize", "--budget", "1MB", "--kinds", "cubic"], "unknown table kind 'cubic'; choose llm, trilinear, blend, curvature"),
    (["optimize", "--kinds", "llm", "--budget", "1MB", "--target", "cortex-m0"], "--target is not used without --count-code"),
    (["optimize", "--kinds", "llm", "--budget", "1MB", "--layout", "native", "--word-bits", "8"], "--word-bits is not used"),
    (["chip", "t.npz", "--random", "0", "--seed", "1"], "--seed is not used with --random 0"),
    (["certify", "t.npz", "--cells", "--worst", "3"], "--worst is not used with --cells"),
    (["export-c", "t.npz", "-o", "cdir", "--search", "grid", "--index-shift", "3"], "--index-shift is not used"),
    (["export-c", "t.npz", "-o", "cdir", "--index-shift", "3"], "--index-shift is not used with the grid search"),
    (["export-c", "t.npz", "-o", "cdir", "--layout", "native", "--word-bits", "16"], "--word-bits is not used"),
    (["export-c", "v.npz", "-o", "cdir", "--index-shift", "3"], "--index-shift is not used with a trilinear table"),
    (["ranges", "v.npz", "--search", "brute"], "--search is not used with a trilinear table"),
    (["arms", "--tip", "3"], "--tip is not used without an ARM"),
    (["arms", "puma560", "--dh", "--format", "json"], "--format is not used with --dh"),
]


@pytest.fixture(scope="module")
def refusal_dir(tmp_path_factory):
    from fixedpoint_som.robot import Workspace
    from fixedpoint_som.table import build_table, save_table
    from fixedpoint_som.kinds import build_kind_table
    d = tmp_path_factory.mktemp("refused")
    save_table(build_table(Workspace(), 4, 10, 10, 10), d / "t.npz")
    save_table(build_kind_table(Workspace(), "trilinear", (4, 4, 4), 10, 10, 10), d / "v.npz")
    (d / "p.csv").write_text("x,y,z\n0.0,-0.55,0.65\n")
    return d


@pytest.mark.parametrize("args,needle", REFUSED, ids=[" ".join(a[:3]) + " " + n[:20] for a, n in REFUSED])
def test_unused_options_are_refused(args, needle, capsys, refusal_dir, monkeypatch):
    monkeypatch.chdir(refusal_dir)
    code, out, err = run(args, capsys)
    assert code == 2 and needle in err and err.count("\n") == 1, err
    assert not (refusal_dir / "x.npz").exists() and not (refusal_dir / "cdir").exists() and out == ""


def test_every_rule_of_the_unused_table_names_real_options():
    """A rule naming a parameter its command does not have would never fire (cli/modes.py)."""
    from cli.modes import UNUSED
    cmds = {p[0]: cmd for p, cmd in commands()}
    for name, rules in UNUSED.items():
        assert name in cmds, name
        params = {p.name for p in cmds[name].params}
        for rule in rules:
            assert set(rule.options) <= params, (name, set(rule.options) - params)


def test_info_shows_kind_arm_formats_and_checksum(tmp_path, capsys):
    t = tmp_path / "t.npz"
    main_code = run(["build", "-n", "4", "--rw", "12", "--rth", "11", "--rA", "10", "-o", str(t)], capsys)[0]
    assert main_code == 0
    code, out, _ = run(["info", str(t), "--format", "json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["kind"] == "llm" and d["arm"] == "puma560" and len(d["checksum_sha256"]) == 64
    assert d["shape"] == [4, 4, 4] and d["storage_bits"] == 64 * (36 + 33 + 90)
    from fixedpoint_som.table import load_table
    tb = load_table(t)
    assert d["formats"][0]["scale"] == tb.fmt.positions[0].scale and d["formats"][3]["unit"] == "rad"
    code, out, _ = run(["info", str(t)], capsys)
    assert code == 0 and "offset + scale * q" in out and "theta3" in out and "sha256" in out
    v = tmp_path / "v.npz"    # a vertex kind: no prototypes, gradient codes (docs/kinds.md)
    assert run(["build", "-n", "3", "--kind", "blend", "--rw", "12", "--rth", "11", "--rA", "10", "-o", str(v)],
               capsys)[0] == 0
    code, out, _ = run(["info", str(v), "--format", "json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["kind"] == "blend" and [r["quantity"] for r in d["formats"]][:3] == ["theta1", "theta2",
                                                                                                "theta3"]
    assert d["N"] == 64 and len(d["formats"]) == 6
    code, out, _ = run(["info", str(v)], capsys)
    assert code == 0 and "64 vertices" in out and "bits per vertex" in out
    code, _, err = run(["info", str(tmp_path / "missing.npz")], capsys)
    assert code == 2 and err.count("\n") == 1
    s = tmp_path / "s.npz"    # another arm: its name, and its branch by the seed posture (no PUMA configuration)
    assert run(["build", "--arm", "stanford", "-n", "3", "--rw", "10", "--rth", "10", "--rA", "10", "-o", str(s)],
               capsys)[0] == 0
    code, out, _ = run(["info", str(s), "--format", "json"], capsys)
    assert code == 0 and json.loads(out)["arm"] == "stanford"
    code, out, _ = run(["info", str(s)], capsys)
    assert code == 0 and "arm stanford," in out and "the branch of posture" in out and "no arm" not in out


def test_write_table_is_confirmed(tmp_path, capsys):
    t = tmp_path / "o.npz"
    code, _, err = run(["optimize", "--kinds", "llm", "--tolerance", "5mm", "--quick-model", "--random", "300", "--max-n", "8",
                        "--write-table", str(t)], capsys)
    assert code == 0 and t.exists() and f"wrote {t}" in err


def test_provenance_names_the_arm_and_no_arm_where_there_is_none():
    from cli.schema import provenance
    from fixedpoint_som.robot import Workspace, builtin
    assert provenance(ws=Workspace())["arm"] == "puma560"
    assert provenance(ws=Workspace.for_arm(builtin("stanford")))["arm"] == "stanford"
    assert provenance(ws=Workspace.armless((0.0, -0.55, 0.65), 0.35))["arm"] is None   # learned from a log
    assert provenance()["arm"] is None and provenance()["workspace"] is None            # storage, the 1-D chain
