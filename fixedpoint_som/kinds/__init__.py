"""Table kinds: one :class:`TableKind` object per kind, registered once in :data:`KINDS`.

A kind is everything that differs between the tables the tool can make: how one is built from
the workspace and quantised, what it stores (its (5.1) counterpart) and how much memory building
it takes, its float reference and integer lookup (raw codes -> joint codes and status), its error
protocol, its certificate and the exact error of a code, its rows in a sweep, and its optimiser
(the grid of resolutions it searches).  Each member calls the one function of the stage that owns
it (``table/`` data and formats, ``lookup/`` the answer, ``measure/`` the protocol, ``certify/``
the bound, ``sweep/`` and ``optimum/``): this package sits above those stages and composes them.
Consumers take a table's kind with :func:`kind_of` and call its members; none branches on a
kind's name (tests/test_architecture.py).  The target side (memory image, range plan, C text)
is keyed by the same names in ``firmware_model``.

========== ========================================================== ===========================
kind       stores                                                     answer
========== ========================================================== ===========================
llm        w, Theta, A at the N = n^3 neurons (the paper's table)     nearest neuron's (4.1)
trilinear  Theta at the (n+1)^3 cell corners                          trilinear interpolation
blend      Theta and G = d theta/d x at the (n+1)^3 cell corners      trilinear + 1/2 blend of the
                                                                      vertex models' linear terms
curvature  Theta and D = G(v) - G(v + e_a) along the cell edges       the blend rule from D
========== ========================================================== ===========================

Adding a kind: its data type and formats in ``table/`` (or reuse one), its lookup in ``lookup/``,
its protocol in ``measure/`` and certificate in ``certify/`` where they are new arithmetic, one
module here with its :class:`TableKind` subclass, and one :func:`register` call below; a table
file whose ``kind`` it names is read by the table type listed in ``table.fileformat.TABLE_TYPES``.
"""
from __future__ import annotations

from .base import DEFAULT_KIND, KindError, TableKind  # noqa: F401
from .llm import LLMKind
from .vertex import VertexKind

KINDS: dict[str, TableKind] = {}
"""The registered kinds by name, in registration order (the CLI's choices are these keys)."""


def register(kind: TableKind) -> TableKind:
    """Add ``kind`` (a :class:`TableKind`) to :data:`KINDS`; a name already registered is refused."""
    if not isinstance(kind, TableKind):
        raise TypeError(f"register takes a TableKind, got {type(kind).__name__}")
    if kind.name in KINDS:
        raise ValueError(f"table kind {kind.name!r} is already registered")
    KINDS[kind.name] = kind
    return kind


register(LLMKind())
for _name in VertexKind.NAMES:
    register(VertexKind(_name))


def names() -> tuple[str, ...]:
    """The registered kinds' names, in order."""
    return tuple(KINDS)


def get_kind(name) -> TableKind:
    """The :class:`TableKind` called ``name`` (a TableKind is returned as it is; KindError, listing the choices, if none)."""
    if isinstance(name, TableKind):
        return name
    k = KINDS.get(str(name).strip().lower() if name is not None else DEFAULT_KIND)
    if k is None:
        raise KindError(name, KINDS)
    return k


def parse_kinds(text) -> list[TableKind]:
    """Kinds from 'llm,trilinear' (or a sequence of names), validated, in order, without repeats."""
    parts = text.split(",") if isinstance(text, str) else list(text)
    out: list[TableKind] = []
    for p in parts:
        k = get_kind(p)
        if k not in out:
            out.append(k)
    if not out:
        raise KindError("", KINDS)
    return out


def kind_of(table) -> TableKind:
    """The :class:`TableKind` of any table object (every table carries its kind's name as ``table.kind``)."""
    return get_kind(table.kind)


def build_kind_table(ws, kind, n, r_w: int, r_theta: int, r_A: int):
    """The integer table of ``kind`` (a name or a TableKind) on lattice/grid ``n`` at the given resolutions."""
    return get_kind(kind).build(ws, n, r_w, r_theta, r_A)


def require_kind(table, kinds, what: str) -> None:
    """KindError unless ``table``'s kind is one of ``kinds``: for commands that exist only for some kinds."""
    allowed = [get_kind(k).name for k in kinds]
    if table.kind not in allowed:
        raise KindError(table.kind, allowed, what)
