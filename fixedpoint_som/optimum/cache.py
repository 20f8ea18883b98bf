"""On-disk cache of the fitted error model (5.2): one fit per workspace, arm, protocol and grid.

Fitting the model measures some 50 tables (tens of seconds); the result depends only on
the workspace (cube, configuration, the arm's geometry and limits, margins), the test
protocol (:data:`fixedpoint_som.measure.PROTOCOL_VERSION`, the number of random points
and the seed) and the measurement grid (full or quick).  The cache key is the SHA-256 of
exactly those, with :data:`CACHE_VERSION` (raised whenever the fit itself changes), so a
stale entry is never read: a different key is a different file.

Where: ``$FPSOM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/fpsom`` or ``~/.cache/fpsom``;
``FPSOM_CACHE_DIR=off`` disables it.  Entries are written atomically (a concurrent
reader sees the old file or the new one); an unreadable entry is refitted and replaced.
"""
from __future__ import annotations

import hashlib
import json
import os

from fixedpoint_som.fileio import atomic_write

from .model import ErrorModel

CACHE_VERSION = 1


def cache_dir() -> str | None:
    """The cache directory, or None when disabled (``FPSOM_CACHE_DIR=off``)."""
    d = os.environ.get("FPSOM_CACHE_DIR")
    if d is not None:
        return None if d.strip().lower() in ("", "off", "0", "none") else d
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "fpsom")


def model_key(ws, n_random: int, seed: int, quick: bool) -> dict:
    """What the fitted model depends on (the cache key, before hashing)."""
    from fixedpoint_som.measure import PROTOCOL_VERSION
    return {"cache_version": CACHE_VERSION, "protocol_version": PROTOCOL_VERSION, "workspace": ws.to_dict(),
            "n_random": int(n_random), "seed": int(seed), "quick": bool(quick)}


def kind_model_key(ws, kind: str, n_random: int, seed: int, grid: dict) -> dict:
    """What a vertex kind's fitted error model (:class:`fixedpoint_som.optimum.kinds.KindModel`) depends on."""
    from fixedpoint_som.measure import PROTOCOL_VERSION
    return {"cache_version": CACHE_VERSION, "protocol_version": PROTOCOL_VERSION, "workspace": ws.to_dict(),
            "kind": kind, "n_random": int(n_random), "seed": int(seed), "grid": grid}


def _path(key: dict) -> str | None:
    d = cache_dir()
    if d is None:
        return None
    h = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:32]
    return os.path.join(d, "error_models", f"{h}.json")


def load_fields(key: dict) -> dict | None:
    """The cached model fields for ``key``, or None (absent, disabled, unreadable or for another key)."""
    p = _path(key)
    if p is None or not os.path.exists(p):
        return None
    try:
        with open(p, encoding="utf-8") as fh:
            d = json.load(fh)
        if d.get("key") != json.loads(json.dumps(key)):
            return None
        return dict(d["model"])
    except (OSError, ValueError, TypeError, KeyError):
        return None


def store_fields(key: dict, fields: dict) -> str | None:
    """Write a model's ``fields`` under ``key``; returns the path (None when disabled or not writable)."""
    p = _path(key)
    if p is None:
        return None
    try:
        os.makedirs(os.path.dirname(p), exist_ok=True)
        atomic_write(p, json.dumps({"key": key, "model": fields}, indent=1, sort_keys=True) + "\n")
    except OSError:
        return None
    return p


def load_model(key: dict) -> ErrorModel | None:
    """The cached model (5.2) for ``key``, or None (absent, disabled, unreadable or for another key)."""
    d = load_fields(key)
    try:
        return None if d is None else ErrorModel(**d)
    except TypeError:
        return None


def store_model(key: dict, model: ErrorModel) -> str | None:
    """Write ``model`` under ``key``; returns the path (None when disabled or not writable)."""
    return store_fields(key, model.to_dict())
