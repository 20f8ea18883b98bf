"""Rendering rows as table, CSV or JSON, written atomically to a file or to stdout."""
from __future__ import annotations

import csv
import io
import json
import math

from fixedpoint_som.fileio import atomic_write, write_stdout

FORMATS = ("table", "csv", "json")


def _cell(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else ""
    if isinstance(v, (list, tuple)):
        return "x".join(str(x) for x in v)
    if v is None:
        return ""
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if v != 0 and (abs(v) >= 1e7 or abs(v) < 1e-3):
            return f"{v:.4g}"
        return f"{v:.4f}".rstrip("0").rstrip(".") if abs(v) < 1e4 else f"{v:.1f}"
    return str(v)


def _csv_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "x".join(str(x) for x in v)
    return "" if v is None else v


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


def provenance_lines(provenance: dict) -> str:
    """The ``# key: value`` lines that start a CSV result (dicts and lists as JSON)."""
    return "".join(f"# {k}: {json.dumps(v) if isinstance(v, (dict, list)) else v}\n" for k, v in provenance.items())


def render(rows: list[dict], fmt: str, columns=None, title: str | None = None, provenance: dict | None = None) -> str:
    """Text of ``rows`` (list of dicts) as an aligned table, CSV or JSON.

    With ``provenance`` (:func:`cli.schema.provenance`) JSON is ``{"provenance", "columns"
    (name: unit), "rows"}`` and CSV starts with ``# key: value`` lines; without, JSON is the
    list of rows.  JSON values keep their types (a non-finite number is null: strict JSON); CSV
    writes booleans as true/false.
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
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(columns)
        for r in rows:
            w.writerow([_csv_value(r.get(c)) for c in columns])
        return buf.getvalue()
    cells = [[_cell(r.get(c, "")) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(columns)]
    lines = []
    if title:
        lines.append(title)
    lines.append("  ".join(c.rjust(wd) for c, wd in zip(columns, widths)))
    lines.append("  ".join("-" * wd for wd in widths))
    for row in cells:
        lines.append("  ".join(v.rjust(wd) for v, wd in zip(row, widths)))
    return "\n".join(lines) + "\n"


def render_tables(tables: dict, fmt: str, provenance: dict, columns: dict | None = None, titles: dict | None = None,
                  extra: dict | None = None) -> str:
    """Several named tables ({name: rows}) as one result: JSON ``{"provenance", "columns" (name: unit of every
    table's columns), NAME: rows, ..., **extra}``; CSV the provenance lines, then each table after a
    ``# table: NAME`` line; the aligned tables one after another, with ``titles``.  A table given as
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
        text = provenance_lines(provenance)
        for name, (rows, cols) in canon.items():
            text += f"# table: {name}\n" + render(rows, "csv", cols)
        return text
    return "\n".join(render(rows, "table", cols, title=titles.get(name)) for name, (rows, cols) in canon.items())


def emit(text: str, out: str | None) -> None:
    """Text to ``out`` or to stdout, through the command's outputs transaction (written at its end)."""
    if out and out != "-":
        atomic_write(out, text)
    else:
        write_stdout(text)
