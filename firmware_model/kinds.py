"""The firmware side of every table kind, registered once: ``FIRMWARE_KINDS`` (keyed as ``fixedpoint_som.kinds.KINDS``).

One :class:`FirmwareKind` per kind gives what the target needs of it:

* its field groups (:func:`firmware_model.memory.image_bytes`, the one image-bytes rule) and the
  layouts its C reads (``layouts``; any other is refused with one line);
* its *part* of the C export (``part(table, layout, word_bits, search, acc_bits, index_shift)``):
  the memory image, the range plan, the raw-code lookup emulated bit for bit, the ``NAME.c``
  text of ``NAME_lookup`` and the kind's lines of ``NAME.h``.  Everything else of the export --
  the integer µm, float and double entries, cube-bound macros, status bits, accuracy, golden
  vectors, host and qemu test programs -- is :class:`firmware_model.codegen.Export`'s, the same
  for every kind;
* its range plan rows (``fpsom ranges``) and its instruction count on a target of :mod:`firmware_model.targets`.

``llm``'s part is :class:`firmware_model.codegen.LlmPart` (the emulated controller,
:mod:`firmware_model.memory`, :mod:`firmware_model.ranges`), the vertex kinds' is
:class:`firmware_model.kinds_export.VertexPart`.  A new kind adds its entry here and its part
in its own module.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from fixedpoint_som.kinds import KINDS, get_kind

from .errors import ParameterError
from .memory import image_bytes as _group_bytes


@dataclass(frozen=True)
class FirmwareKind:
    """The target side of one table kind (every member a plain function or value)."""

    name: str
    layouts: tuple          # the layouts its C reads, the default first
    searches: tuple         # winner searches of its C lookup (() : it indexes its cell directly)
    field_groups: Callable  # (r_w, r_theta, r_A) -> ((array, fields per entry, width, signed), ...)
    part: Callable          # (table, layout, word_bits, search, acc_bits, index_shift) -> the kind's export part
    plan_rows: Callable     # (table, search, acc_bits) -> rows of `fpsom ranges`
    instructions: Callable  # (table, count, target) -> median instructions per lookup on target (ToolMissing)

    def check_layout(self, layout: str) -> str:
        """``layout`` if this kind's C reads it, else ParameterError (one line, the choices)."""
        if layout not in self.layouts:
            raise ParameterError(f"a {self.name} table has the layouts {', '.join(self.layouts)}, not {layout!r}",
                                 "layout")
        return layout

    def image_bytes(self, n, r_w: int, r_theta: int, r_A: int, layout: str, word_bits: int = 32) -> int:
        """Image bytes of a table of this kind on lattice/grid ``n`` without building it."""
        self.check_layout(layout)
        return _group_bytes(self.field_groups(r_w, r_theta, r_A), get_kind(self.name).entries(n), layout,
                            word_bits)


def _llm_entry() -> FirmwareKind:
    from .memory import LAYOUTS, llm_field_groups

    def part(table, layout, word_bits, search, acc_bits, index_shift):
        from .codegen import LlmPart
        return LlmPart(table, layout, word_bits, search, acc_bits, index_shift)

    def plan_rows(table, search, acc_bits):
        from .ranges import analyse, describe
        return describe(analyse(table, search, acc_bits))

    def instructions(table, count, target):
        from .counts import measurements
        rows, _ = measurements(table, table.workspace, count=count, layouts=(("native", 32),),
                               searches=("grid",), float_points=2, target=target)
        return rows[0]["median"]
    return FirmwareKind("llm", ("bitpacked",) + tuple(x for x in LAYOUTS if x != "bitpacked"),
                        ("auto", "grid", "exact", "brute"), llm_field_groups, part, plan_rows, instructions)


def _vertex_entry(name: str) -> FirmwareKind:
    from . import kinds_export as kx
    return FirmwareKind(name, kx.LAYOUTS, (), lambda r_w, r_theta, r_A: kx.field_groups(name, r_theta, r_A),
                        kx.VertexPart, lambda table, search, acc_bits: kx.describe_plan(kx.vertex_plan(table, acc_bits)),
                        lambda table, count, target: kx.vertex_measure(table, "native", count=count,
                                                                       target=target)["median"])


FIRMWARE_KINDS = {k.name: _llm_entry() if k.entry == "neuron" else _vertex_entry(k.name) for k in KINDS.values()}
"""Every kind of ``fixedpoint_som.kinds.KINDS`` (tests/firmware/test_export_kinds.py checks the keys)."""


def firmware_kind(table_or_name) -> FirmwareKind:
    """The :class:`FirmwareKind` of a table (by its kind) or of a kind name (KindError if unknown)."""
    name = table_or_name if isinstance(table_or_name, str) else table_or_name.kind
    return FIRMWARE_KINDS[get_kind(name).name]


def image_bytes(kind: str, n, r_w: int, r_theta: int, r_A: int, layout: str, word_bits: int = 32) -> int:
    """Image bytes of a ``kind`` table on ``n`` in ``layout``: the one rule (:func:`firmware_model.memory.image_bytes`)."""
    return firmware_kind(kind).image_bytes(n, r_w, r_theta, r_A, layout, word_bits)


def lookup_instructions(table, count: int = 100, target: str | None = None):
    """Median instructions per lookup of a table's C on ``target`` (default ``targets.DEFAULT``), native
    layout (llm: grid search); ToolMissing without its toolchain or emulator."""
    from .targets import DEFAULT
    return firmware_kind(table).instructions(table, count, target or DEFAULT)


def worst_instructions(table, target: str | None = None, layout: str = "native", count: int = 100,
                        seed: int = 0) -> tuple[int, bool]:
    """Instructions per ``NAME_lookup`` of a table's C on ``target`` (a name of :mod:`firmware_model.targets`,
    default its ``DEFAULT``): (count, certified).

    :func:`firmware_model.wcet.certify`'s worst case over every input code (certified True) -- the winner
    search's model for llm, the clamp, cell-edge, saturation and (bitpacked) read paths for a vertex kind --,
    or its largest measured count (random, clamp and adversarial inputs) when the model does not certify one
    (certified False).  Raises ToolMissing without the target's tools.
    """
    from . import targets
    from .codegen import Export
    from .wcet import certify
    t = targets.get(target or targets.DEFAULT)
    ex = Export(table, "fpsom_count", layout=layout, golden=8)
    r = certify(ex, t.name, count, seed)
    return (int(r.wcet), True) if r.wcet is not None else (int(max(r.adversarial_max, r.max_random)), False)
