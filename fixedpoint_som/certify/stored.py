"""The certificate as it travels with the table: the record the table file stores (table.fileformat)."""
from __future__ import annotations

import math

from .bound import DEFAULT_GAP, Certificate, certify

METHOD = "fixedpoint_som.certify: interval bound over every box of the cube (docs/certify.md)"


def certificate_record(table, cert: Certificate) -> dict:
    """The table file's ``certificate`` record of ``cert``, computed on ``table`` (see table.fileformat).

    ``e_joint_bound_deg`` is None when the joint-space bound is not finite.
    """
    from fixedpoint_som.measure import PROTOCOL_VERSION
    from fixedpoint_som.table import table_digest
    jb = math.degrees(cert.joint_bound)
    return {"e_bound_mm": float(cert.bound * 1e3), "e_found_mm": float(cert.found * 1e3),
            "e_joint_bound_deg": float(jb) if math.isfinite(jb) else None, "method": METHOD,
            "protocol_version": int(PROTOCOL_VERSION), "gap": float(cert.gap), "table_sha256": table_digest(table)}


def certified_record(table, gap: float = DEFAULT_GAP) -> dict:
    """Certify ``table`` now and return its record (for ``certify --write`` and ``optimize --write-table``)."""
    return certificate_record(table, certify(table, gap=gap))


def save_certified(table, path, gap: float = DEFAULT_GAP) -> dict:
    """Certify ``table`` and save it to ``path`` with its certificate in the file; returns the record."""
    from fixedpoint_som.table import save_table
    record = certified_record(table, gap)
    save_table(table, path, certificate=record)
    return record
