"""What a table configuration really costs in flash: the layout's image, the search index, the code.

``fpsom optimize --budget`` counts, for each candidate configuration (n, r_w, r_theta, r_A) of
a converged table (grid search, so no index), :func:`FlashCost.__call__`:

* ``image_bytes``: the chosen layout's exact image (:func:`firmware_model.memory.layout_bytes`);
* ``index_bytes``: the static search index (0 for the grid search of a converged table; for a
  table exported with exact search, :attr:`firmware_model.codegen.Export.index_bytes`);
* ``code_bytes`` (``count_code``): the measured ``.text`` of ``NAME.o`` -- the lookup and the
  conversions: ``NAME_lookup`` and ``NAME_lookup_um`` on a core without FPU (built with
  ``NAME_NO_FLOAT``), and also ``NAME_lookup_f`` on one with a single-precision FPU (cortex-m4f) --
  compiled -Os by the target's compiler (any target of :mod:`firmware_model.targets`), read
  from the object file by :meth:`firmware_model.targets.Target.object`.  Measured on the
  candidate's own table (the code depends on n and the widths through its constants), and
  cached on disk beside the error model (key: target, layout, word bits, configuration,
  the compiler's version and the text of the templates).

``flash_bytes`` is their sum; a candidate whose ``flash_bytes`` exceed the budget is never
feasible and never chosen.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile

from . import targets
from .memory import layout_bytes

CODE_CACHE_VERSION = 1


class FlashCost:
    """Callable: configuration -> {'image_bytes', 'index_bytes', 'code_bytes', 'flash_bytes'}."""

    def __init__(self, ws, layout: str = "bitpacked", word_bits: int = 32, count_code: bool = False,
                 target: str = targets.DEFAULT):
        self.target = targets.get(target).name          # ValueError listing the choices
        self.ws, self.layout, self.word_bits = ws, layout, int(word_bits)
        self.count_code = bool(count_code)
        self._memo: dict = {}
        if count_code:
            targets.get(target).tool("gcc")

    def __call__(self, c) -> dict:
        c = tuple(int(v) for v in c)
        if c not in self._memo:
            n, rw, rth, ra = c
            try:
                image = layout_bytes(n ** 3, rw, rth, ra, self.layout, self.word_bits)
            except ValueError:
                image = None
            code = self._code_bytes(c) if (self.count_code and image is not None) else 0
            flash = None if image is None or code is None else image + code
            self._memo[c] = {"image_bytes": image, "index_bytes": 0, "code_bytes": code, "flash_bytes": flash}
        return self._memo[c]

    def bytes(self, c) -> float:
        """Total flash bytes of ``c`` (inf when the layout cannot hold it: never within a budget)."""
        v = self(c)["flash_bytes"]
        return float("inf") if v is None else float(v)

    # -- measured code size, cached
    def _code_key(self, c) -> dict:
        from importlib import resources         # the templates' text is part of the key
        tdir = resources.files(__package__).joinpath("templates")
        h = hashlib.sha256()
        for name in sorted(p.name for p in tdir.iterdir() if p.name.endswith(".in")):
            h.update(tdir.joinpath(name).read_bytes())
        t = targets.get(self.target)
        return {"v": CODE_CACHE_VERSION, "target": self.target, "layout": self.layout, "word_bits": self.word_bits,
                "config": list(c), "workspace": self.ws.to_dict(), "templates": h.hexdigest(),
                "cflags": list(t.cflags + t.common_flags), "cc": t.compiler_version()}

    def _code_bytes(self, c) -> int | None:
        from fixedpoint_som.optimum.cache import cache_dir
        key = self._code_key(c)
        d = cache_dir()
        path = None
        if d is not None:
            hsh = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:32]
            path = os.path.join(d, "code_sizes", f"{hsh}.json")
            try:
                with open(path, encoding="utf-8") as fh:
                    got = json.load(fh)
                if got.get("key") == key:
                    return int(got["text"])
            except (OSError, ValueError, KeyError, TypeError):
                pass
        text = measure_code_bytes(self.ws, c, self.layout, self.word_bits, self.target)
        if path is not None and text is not None:
            from fixedpoint_som.fileio import atomic_write
            try:
                os.makedirs(os.path.dirname(path), exist_ok=True)
                atomic_write(path, json.dumps({"key": key, "text": text}) + "\n")
            except OSError:
                pass
        return text


def measure_code_bytes(ws, c, layout: str, word_bits: int, target: str) -> int | None:
    """``.text`` bytes of the exported lookup and conversions of configuration ``c`` for ``target``.

    None when the export refuses the configuration (e.g. widths the C API cannot hold).
    """
    from fixedpoint_som.table import build_table
    from .codegen import Export
    from .errors import ParameterError
    n, rw, rth, ra = c
    try:
        ex = Export(build_table(ws, n, rw, rth, ra), "t", layout=layout, word_bits=word_bits, golden=1)
    except (ParameterError, ValueError):
        return None
    t = targets.get(target)
    with tempfile.TemporaryDirectory() as d:
        ex.write(d)
        return t.object(d, "t", t.no_float_flags("t")).text
