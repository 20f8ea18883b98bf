"""Rendering rows as table, CSV or JSON, written atomically to a file or to stdout."""
from __future__ import annotations

import csv
import io
import json
import math

from fixedpoint_som.fileio import atomic_write, write_stdout

FORMATS = ("table", "csv", "json")


def _cell(v, step: float | None = None) -> str:
    """A value as the aligned table shows it; ``step`` (a code step of the column's quantity) sets the decimals
    so that one step shows."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return "x".join(str(x) for x in v)
    if v is None:
        return ""
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if step:
            return f"{v:.{max(0, math.ceil(-math.log10(step)))}f}"
        if v != 0 and (abs(v) >= 1e7 or abs(v) < 1e-3):
            return f"{v:.4g}"
        return f"{v:.4f}".rstrip("0").rstrip(".") if abs(v) < 1e4 else f"{v:.1f}"
    return str(v)


def _is_text(values) -> bool:
    """A column of labels or booleans (left-aligned, and the one a narrow terminal shortens)."""
    vals = [v for v in values if v is not None and v != ""]
    return bool(vals) and all(isinstance(v, (str, bool)) for v in vals)


def wide_option(ctx, param, value):
    """Callback of ``--wide``: tables keep every column whole, however wide the terminal."""
    if value:
        ctx.meta["fpsom.wide"] = True
    return value


def table_width() -> int | None:
    """The width an aligned table must fit: the terminal's when stdout is one (or COLUMNS is set), none with
    --wide or when writing to a pipe or file."""
    import os
    import shutil
    import sys
    import click
    ctx = click.get_current_context(silent=True)
    if ctx is not None and ctx.meta.get("fpsom.wide"):
        return None
    if os.environ.get("COLUMNS", "").isdigit():
        return max(40, int(os.environ["COLUMNS"]))
    if sys.stdout.isatty():
        return max(40, shutil.get_terminal_size().columns)
    return None


def _shorten(text: str, width: int) -> str:
    return text if len(text) <= width else text[:max(1, width - 1)] + "…"


def _fit(columns, cells, widths, text_cols, width):
    """Narrow the text columns (the widest first, never below their header or 8 characters) until the row
    fits ``width``; numbers are never cut."""
    widths = list(widths)
    total = sum(widths) + 2 * (len(widths) - 1)
    while total > width:
        cand = [i for i in text_cols if widths[i] > max(len(columns[i]), 8)]
        if not cand:
            break
        i = max(cand, key=lambda k: widths[k])
        floor = max(len(columns[i]), 8)
        others = [widths[k] for k in cand if k != i]
        target = max(floor, widths[i] - (total - width), max(others) if others else floor)
        target = min(target, widths[i] - 1)          # at least one character per round: the loop ends
        total -= widths[i] - target
        widths[i] = target
    return [[_shorten(v, widths[i]) for i, v in enumerate(row)] for row in cells], widths


def _csv_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return "" if v is None else v


def csv_columns(rows: list[dict], columns: list[str]) -> tuple[list[dict], list[str]]:
    """Rows and columns with every vector spread over columns of its own (cli.schema.vector_columns):
    ``where_m`` [x, y, z] -> ``where_x_m, where_y_m, where_z_m``; a [low, high] range -> ``value_low``,
    ``value_high``.  A column that also holds plain numbers keeps them (empty where a row has a vector)."""
    from .schema import vector_columns
    out_cols, spread = [], {}
    for c in columns:
        vecs = [r.get(c) for r in rows if isinstance(r.get(c), (list, tuple))]
        if not vecs:
            out_cols.append(c)
            continue
        names = vector_columns(c, max(len(v) for v in vecs))
        if any(r.get(c) is not None and not isinstance(r.get(c), (list, tuple)) for r in rows):
            out_cols.append(c)
        out_cols.extend(names)
        spread[c] = names
    if not spread:
        return rows, columns
    new = []
    for r in rows:
        r = dict(r)
        for c, names in spread.items():
            v = r.get(c)
            if isinstance(v, (list, tuple)):
                r[c] = None
                r.update({n: (v[i] if i < len(v) else None) for i, n in enumerate(names)})
        new.append(r)
    return new, out_cols


def _json_value(v):
    """A value JSON can hold: a non-finite float (no bound, no value) is null; containers recursively."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v


def json_text(doc) -> str:
    """Strict JSON (never NaN or Infinity, which JSON does not have), indented, one trailing newline."""
    return json.dumps(_json_value(doc), indent=1, allow_nan=False) + "\n"


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.10g}"
    if isinstance(v, (list, tuple)):
        return ",".join(_short(x) for x in v)
    return str(v)


def workspace_summary(wsd: dict) -> str:
    """The workspace of a provenance in a few keys: centre, edge and the branch (configuration or posture)."""
    keys = [f"centre_m={_short(wsd.get('centre'))}", f"edge_m={_short(wsd.get('edge'))}"]
    if wsd.get("armless"):
        keys.append("arm=none")
    elif wsd.get("config"):
        keys.append(f"config={wsd['config']}")
    elif wsd.get("posture"):
        keys.append(f"posture={_short(wsd['posture'])}")
    return " ".join(keys)


def provenance_lines(provenance: dict) -> str:
    """The short ``# key: value`` lines that start a CSV result: null values left out, the workspace as a few
    keys (:func:`workspace_summary`; --format json has all of it), lists comma-separated."""
    lines = []
    for k, v in provenance.items():
        if v is None:
            continue
        if k == "workspace" and isinstance(v, dict):
            v = workspace_summary(v)
        elif isinstance(v, dict):
            v = json.dumps(v, separators=(",", ":"))
        lines.append(f"# {k}: {_short(v)}\n")
    return "".join(lines)


def render(rows: list[dict], fmt: str, columns=None, title: str | None = None, provenance: dict | None = None,
           steps: dict | None = None) -> str:
    """Text of ``rows`` (list of dicts) as an aligned table, CSV or JSON.

    With ``provenance`` (:func:`cli.schema.provenance`) JSON is ``{"provenance", "columns"
    (name: unit), "rows"}`` and CSV starts with ``# key: value`` lines; without, JSON is the
    list of rows.  JSON values keep their types (a non-finite number is null: strict JSON); CSV
    writes booleans as true/false.  The aligned table fits the terminal (:func:`table_width`; ``--wide``: every
    column whole), shows booleans as yes/no, text left-aligned and numbers right-aligned; ``steps`` ({column:
    code step}) prints a column with the decimals that show one step of its code.
    """
    from .schema import canonical
    rows, columns = canonical(rows, columns)
    columns = list(columns or (rows[0].keys() if rows else []))
    if fmt == "json":
        body = [{c: r.get(c) for c in columns} for r in rows]
        if provenance is not None:
            from .schema import units
            body = {"provenance": provenance, "columns": units(columns), "rows": body}
        return json_text(body)
    if fmt == "csv":
        buf = io.StringIO()
        if provenance is not None:
            buf.write(provenance_lines(provenance))
        rows, columns = csv_columns(rows, columns)
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(columns)
        for r in rows:
            w.writerow([_csv_value(r.get(c)) for c in columns])
        return buf.getvalue()
    steps = steps or {}
    cells = [[_cell(r.get(c, ""), steps.get(c)) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(columns)]
    text_cols = [i for i, c in enumerate(columns) if _is_text([r.get(c) for r in rows])]
    width = table_width()
    if width is not None:
        cells, widths = _fit(columns, cells, widths, text_cols, width)
    lines = []
    if title:
        import textwrap
        lines.extend(textwrap.wrap(title, width) if width else [title])

    def line(vals):
        return "  ".join(v.ljust(wd) if i in text_cols else v.rjust(wd)
                         for i, (v, wd) in enumerate(zip(vals, widths))).rstrip()
    lines.append(line([_shorten(c, wd) for c, wd in zip(columns, widths)]))
    lines.append("  ".join("-" * wd for wd in widths))
    for row in cells:
        lines.append(line(row))
    return "\n".join(lines) + "\n"


def render_tables(tables: dict, fmt: str, provenance: dict, columns: dict | None = None, titles: dict | None = None,
                  extra: dict | None = None) -> str:
    """Several named tables ({name: rows}) as one result: JSON ``{"provenance", "columns" (name: unit of every
    table's columns), NAME: rows, ..., **extra}``; the aligned tables one after another, with ``titles``
    (CSV: :func:`emit_tables`, one table per file).  A table given as
    one dict (a single record, e.g. certify's certificate) stays one dict in JSON."""
    from .schema import canonical, units
    columns, titles = columns or {}, titles or {}
    canon, single = {}, {name for name, rows in tables.items() if isinstance(rows, dict)}
    for name, rows in tables.items():
        rows, cols = canonical([rows] if name in single else rows, columns.get(name))
        canon[name] = (rows, list(cols or (rows[0].keys() if rows else [])))
    if fmt == "json":
        allcols = list(dict.fromkeys(c for _, cols in canon.values() for c in cols))
        doc = {"provenance": provenance, "columns": units(allcols)}
        for name, (rows, cols) in canon.items():
            body = [{c: r.get(c) for c in cols} for r in rows]
            doc[name] = body[0] if name in single else body
        doc.update(extra or {})
        return json_text(doc)
    if fmt == "csv":
        raise ValueError("one table per CSV stream: use emit_tables (the first table; the others in files of "
                         "their own)")
    return "\n".join(render(rows, "table", cols, title=titles.get(name)) for name, (rows, cols) in canon.items())


def sibling_path(out: str, name: str) -> str:
    """The file of table ``name`` beside the CSV result ``out``: ``fit.csv`` -> ``fit.NAME.csv``."""
    import os
    stem, ext = os.path.splitext(out)
    return f"{stem}.{name}{ext or '.csv'}"


def emit_tables(tables: dict, fmt: str, provenance: dict, out: str | None, columns: dict | None = None,
                titles: dict | None = None, extra: dict | None = None) -> None:
    """Several named tables as one result (:func:`render_tables`), written to ``out`` or stdout.

    CSV holds one table per file or stream (so ``pandas.read_csv(f, comment="#")`` reads it): the first table
    goes to ``out`` (or stdout); each other table, with the same provenance lines, to its own file beside
    ``out`` (:func:`sibling_path`), or -- on stdout -- is named on stderr with the two ways to get it
    (``-o FILE`` or ``--format json``)."""
    if fmt != "csv":
        emit(render_tables(tables, fmt, provenance, columns, titles, extra), out)
        return
    import click
    from .schema import canonical
    columns = columns or {}
    first = True
    for name, rows in tables.items():
        rows, cols = canonical([rows] if isinstance(rows, dict) else rows, columns.get(name))
        text = render(rows, "csv", cols, provenance={**provenance, "table": name})
        if first:
            emit(text, out)
            first = False
        elif out and out != "-":
            from fixedpoint_som.fileio import declare_output
            declare_output(sibling_path(out, name))      # an output of the command: written with the others
            emit(text, sibling_path(out, name))
            click.echo(f"the {name} table goes to {sibling_path(out, name)} (one table per CSV file)", err=True)
        else:
            click.echo(f"fpsom: note: the {name} table is not in this CSV (one table per CSV stream): give -o FILE "
                       f"(it goes to FILE.{name}.csv) or --format json", err=True)


def emit(text: str, out: str | None) -> None:
    """Text to ``out`` or to stdout, through the command's outputs transaction (written at its end)."""
    if out and out != "-":
        atomic_write(out, text)
    else:
        write_stdout(text)
