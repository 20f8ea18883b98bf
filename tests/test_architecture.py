"""Architecture rules that no single stage's tests can see (issue 17).

1. Private names stay in their package.  A name whose last component starts with
   ``_`` (a module ``lookup._kernels`` or an attribute ``api._search``; dunders such as
   ``__version__`` and ``__future__`` are not private) may be imported only inside the
   package that owns it: the owner of ``fixedpoint_som.lookup._kernels`` is
   ``fixedpoint_som.lookup``, of ``fixedpoint_som.lookup.api._search`` also
   ``fixedpoint_som.lookup`` (the package of the module ``api``), of
   ``firmware_model._controller_kernels`` ``firmware_model``.  Subpackages of the owner
   are inside it.  Scanned: every ``.py`` file of the source trees in ``SCANNED``
   (tests/ are exempt: they may reach a private kernel to check it against a
   reference).  Caught: ``from X import _name``, ``import X._mod``, ``from X._mod import
   name``, relative forms of these, ``importlib.import_module("X._mod")``, and attribute
   access ``M._name`` / ``M.sub._name`` on a name bound by an import.
2. The equation table of the ``fixedpoint_som`` docstring: every backticked dotted path
   in it resolves (module path imported, the rest by getattr).
"""
from __future__ import annotations

import ast
import importlib
import os
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("fixedpoint_som", "firmware_model", "cli", "reproduce", "benchmarks")
LANDING = "integrator removes the marker once the stage helpers have landed"


# --------------------------------------------------------------------------- the private-name rule

def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def first_private(parts) -> int | None:
    return next((i for i, p in enumerate(parts) if is_private(p)), None)


@dataclass(frozen=True)
class Violation:
    file: str
    line: int
    name: str      # the dotted path that was reached
    owner: str     # the package that owns the private component
    importer: str  # the package of the importing file

    def __str__(self):
        return f"{self.file}:{self.line}: {self.name} (private to {self.owner}) used from {self.importer}"


class Tree:
    """Module names of a source tree: which dotted paths are packages, which are modules."""

    def __init__(self, root: Path, tops=SCANNED):
        self.root = root
        self.packages: set[str] = set()
        self.modules: set[str] = set()
        self.script_dirs: set[str] = set()
        for top in tops:
            base = root / top
            if not base.is_dir():
                continue
            if not (base / "__init__.py").exists():
                self.script_dirs.add(top)   # scripts run with their directory on sys.path
            for f in base.rglob("*.py"):
                rel = f.relative_to(root).with_suffix("")
                parts = rel.parts
                if parts[-1] == "__init__":
                    self.packages.add(".".join(parts[:-1]))
                else:
                    self.modules.add(".".join(parts))
            # a directory of scripts (benchmarks/) is a package for this rule
            self.packages.add(top)

    def module_of(self, path: Path) -> tuple[str, str]:
        """(module name, package name) of a source file."""
        parts = path.relative_to(self.root).with_suffix("").parts
        if parts[-1] == "__init__":
            name = ".".join(parts[:-1])
            return name, name
        return ".".join(parts), ".".join(parts[:-1])

    def owner(self, dotted: str) -> str | None:
        """The package owning the first private component of ``dotted`` (None: nothing private)."""
        parts = dotted.split(".")
        i = first_private(parts)
        if i is None:
            return None
        # the longest prefix before the private component that is a package or a module of ours
        for j in range(i, 0, -1):
            prefix = ".".join(parts[:j])
            if prefix in self.packages:
                return prefix
            if prefix in self.modules:
                return prefix.rpartition(".")[0] or prefix
        return ".".join(parts[:i]) or "<top level>"   # not our code: owned by whatever it names

    def localise(self, dotted: str, package: str) -> str:
        """A script-style import (``from _common import x`` in benchmarks/) names a sibling module."""
        head = dotted.split(".")[0]
        if package in self.script_dirs and f"{package}.{head}" in self.modules | self.packages:
            return f"{package}.{dotted}"
        return dotted


def _inside(importer: str, owner: str) -> bool:
    return importer == owner or importer.startswith(owner + ".")


def _resolve_relative(package: str, level: int, module: str | None) -> str:
    base = package.split(".")
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join([*base, *([module] if module else [])])


def _dotted(node) -> list[str] | None:
    """``a.b.c`` of an attribute chain on a Name, else None."""
    out = []
    while isinstance(node, ast.Attribute):
        out.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        out.append(node.id)
        return out[::-1]
    return None


def violations_in_source(source: str, tree: Tree, module: str, package: str, file: str) -> list[Violation]:
    mod = ast.parse(source, filename=file)
    found: dict[tuple[int, str], Violation] = {}
    bound: dict[str, str] = {}     # local name -> dotted path it was imported as

    def check(dotted: str, line: int):
        owner = tree.owner(dotted)
        if owner is not None and not _inside(package, owner):
            parts = dotted.split(".")
            dotted = ".".join(parts[: first_private(parts) + 1])   # report the private component once
            found.setdefault((line, dotted), Violation(file, line, dotted, owner, package or "<top level>"))

    for node in ast.walk(mod):
        if isinstance(node, ast.Import):
            for a in node.names:
                name = tree.localise(a.name, package)
                check(name, node.lineno)
                if a.asname:
                    bound[a.asname] = name
                else:
                    head = a.name.split(".")[0]
                    bound[head] = tree.localise(head, package)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _resolve_relative(package, node.level, node.module)
            else:
                base = tree.localise(node.module or "", package)
            if base == "__future__":
                continue
            check(base, node.lineno)
            for a in node.names:
                if a.name == "*":
                    continue
                full = f"{base}.{a.name}" if base else a.name
                check(full, node.lineno)
                bound[a.asname or a.name] = full
        elif isinstance(node, ast.Call):
            f = _dotted(node.func)
            if f and f[-1] == "import_module" and node.args and isinstance(node.args[0], ast.Constant) \
                    and isinstance(node.args[0].value, str):
                target = node.args[0].value
                if target.startswith("."):
                    level = len(target) - len(target.lstrip("."))
                    target = _resolve_relative(package, level, target.lstrip(".") or None)
                check(target, node.lineno)
    # attribute access on imported names (second pass: the bindings are known)
    for node in ast.walk(mod):
        if isinstance(node, ast.Attribute):
            chain = _dotted(node)
            if chain and chain[0] in bound and any(is_private(p) for p in chain[1:]):
                check(".".join([bound[chain[0]], *chain[1:]]), node.lineno)
    return sorted(found.values(), key=lambda v: (v.file, v.line, v.name))


def scan(root: Path = ROOT, tops=SCANNED) -> list[Violation]:
    tree = Tree(root, tops)
    out = []
    for top in tops:
        for f in sorted((root / top).rglob("*.py")):
            module, package = tree.module_of(f)
            out += violations_in_source(f.read_text(), tree, module, package, str(f.relative_to(root)))
    return out


def test_no_private_name_crosses_a_package():
    bad = scan()
    assert not bad, f"{len(bad)} imports of private names from outside their package:\n" + \
        "\n".join(str(v) for v in bad)


# the checker itself, on a synthetic tree (these must pass today)

@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    root = tmp_path_factory.mktemp("toy")
    files = {
        "pkg/__init__.py": "", "pkg/a/__init__.py": "", "pkg/a/_k.py": "", "pkg/a/api.py": "",
        "pkg/a/sub/__init__.py": "", "pkg/a/sub/m.py": "", "pkg/b/__init__.py": "", "pkg/b/m.py": "",
        "tools/_common.py": "", "tools/bench.py": "",
    }
    for p, text in files.items():
        (root / p).parent.mkdir(parents=True, exist_ok=True)
        (root / p).write_text(text)
    return Tree(root, ("pkg", "tools"))


def _names(tree, where, src):
    module, package = tree.module_of(tree.root / where)
    return [(v.line, v.name) for v in violations_in_source(textwrap.dedent(src), tree, module, package, where)]


def test_checker_catches_the_three_import_forms(toy):
    src = """
        from pkg.a import _k
        import pkg.a._k
        from pkg.a._k import kernel
        from pkg.a.api import _helper, public
        import pkg.a._k as K
    """
    assert _names(toy, "pkg/b/m.py", src) == [
        (2, "pkg.a._k"), (3, "pkg.a._k"), (4, "pkg.a._k"), (5, "pkg.a.api._helper"), (6, "pkg.a._k")]


def test_checker_catches_attribute_access_and_import_module(toy):
    src = """
        import importlib
        from pkg.a import api
        import pkg.a
        api._search(1)
        pkg.a.api._use_exact
        api.public
        importlib.import_module("pkg.a._k")
    """
    assert _names(toy, "pkg/b/m.py", src) == [
        (5, "pkg.a.api._search"), (6, "pkg.a.api._use_exact"), (8, "pkg.a._k")]


def test_checker_allows_the_owning_package_and_dunders(toy):
    src = """
        from __future__ import annotations
        from pkg import __version__
        from pkg.a import _k
        from . import _k as K2
        from ._k import kernel
        from .api import _helper
        import pkg.a._k
    """
    assert _names(toy, "pkg/a/api.py", src) == []
    assert _names(toy, "pkg/a/sub/m.py", "from .. import _k\nfrom pkg.a.api import _helper\n") == []
    assert _names(toy, "pkg/a/sub/m.py", "from ...b import _m\n") == [(1, "pkg.b._m")]
    assert _names(toy, "tools/bench.py", "from _common import machine\n") == []
    assert _names(toy, "pkg/b/m.py", "from tools._common import machine\n") == [(1, "tools._common")]


def test_checker_resolves_relative_imports(toy):
    assert _names(toy, "pkg/b/m.py", "from ..a import _k\nfrom ..a.api import _helper\n") == [
        (1, "pkg.a._k"), (2, "pkg.a.api._helper")]
    assert _names(toy, "pkg/b/__init__.py", "from ..a._k import f\n") == [(1, "pkg.a._k")]


# --------------------------------------------------------------------------- the equation table

def equation_table() -> list[tuple[str, list[str]]]:
    """(row text, backticked dotted paths) for every row of the docstring's equation table."""
    import fixedpoint_som
    doc = fixedpoint_som.__doc__ or ""
    m = re.search(r"^Equation -> function\n-+\n(.*?)\n(=+[ =]*)\n.*?\n\2\n(.*?)\n\2\n", doc, re.S | re.M)
    assert m, "fixedpoint_som's docstring has no 'Equation -> function' table"
    rows = []
    for line in m.group(3).splitlines():
        if line.strip():
            rows.append((line.strip(), re.findall(r"(?<!`)`([A-Za-z_][\w.]*)`(?!`)", line)))
    return rows


def resolve(path: str):
    """``lookup.winner_grid`` -> the object ``fixedpoint_som.lookup.winner_grid``."""
    parts = f"fixedpoint_som.{path}".split(".")
    for i in range(len(parts), 0, -1):
        name = ".".join(parts[:i])
        try:
            obj = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name is not None and name.startswith(e.name):
                continue            # not a module: the rest are attributes
            raise
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(path)


def test_equation_table_names_resolve():
    rows = equation_table()
    assert len(rows) >= 10
    missing = []
    for text, paths in rows:
        assert re.match(r"\((\d\.\d|FK|code)\)", text), f"row does not start with an equation number: {text!r}"
        assert paths, f"row names no function: {text!r}"
        for p in paths:
            try:
                obj = resolve(p)
            except (ImportError, AttributeError) as e:
                missing.append(f"{p}: {type(e).__name__}: {e}")
                continue
            assert callable(obj), f"{p} is not a function"
    assert not missing, "equation table names that do not exist:\n" + "\n".join(missing)


def test_equation_table_covers_the_equations():
    eqs = {re.match(r"\((\d\.\d|FK|code)\)", t).group(1) for t, _ in equation_table()}
    assert {"2.1", "2.2", "2.4", "3.1", "3.2", "4.1", "4.2", "4.3", "5.1", "5.2", "5.3", "FK", "code"} <= eqs


def test_equation_table_names_are_public():
    private = [p for _, paths in equation_table() for p in paths if any(is_private(c) for c in p.split("."))]
    assert not private, "equation homes not exported under a public name: " + ", ".join(private)


# --------------------------------------------------------------------------- the stage order

def stage_order() -> list[str]:
    """The stages of the ``fixedpoint_som`` docstring's "Stage packages, in import order" list, in order."""
    import fixedpoint_som
    doc = fixedpoint_som.__doc__
    head = "Stage packages, in import order"
    assert head in doc, f"the package docstring lacks the section {head!r}"
    section = doc[doc.index(head):].split("\n\n", 2)[1]   # after the heading and its paragraph
    order = []
    for line in section.splitlines():
        m = re.match(r"([a-z_]+)(/|\.py)\s", line)
        if not m:
            break
        order.append(m.group(1))
    return order


def stage_of(module: str) -> str | None:
    """The stage of a dotted module name inside fixedpoint_som (None: the package itself or not ours)."""
    parts = module.split(".")
    if parts[0] != "fixedpoint_som" or len(parts) < 2:
        return None
    return parts[1]


def imports_of(source: str, module: str, package: str) -> list[tuple[int, str]]:
    """(line, dotted target) of every import in a source file, relative ones resolved, function-level included."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve_relative(package, node.level, node.module) if node.level else (node.module or "")
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{a.name}") for a in node.names if a.name != "*"]
        elif isinstance(node, ast.Call):
            f = _dotted(node.func)
            if f and f[-1] == "import_module" and node.args and isinstance(node.args[0], ast.Constant):
                out.append((node.lineno, str(node.args[0].value)))
    return out


def stage_violations(root: Path = ROOT, order=None) -> list[str]:
    order = order or stage_order()
    rank = {s: i for i, s in enumerate(order)}
    tree = Tree(root, ("fixedpoint_som",))
    bad = {}
    for f in sorted((root / "fixedpoint_som").rglob("*.py")):
        module, package = tree.module_of(f)
        here = stage_of(module)
        if here is None:
            continue
        if here not in rank:
            bad[(str(f), 0)] = f"{f.relative_to(root)}: stage {here!r} is not in the package docstring's stage order"
            continue
        for line, target in imports_of(f.read_text(), module, package):
            there = stage_of(target)
            if there is None or there == here:
                continue
            if there not in rank:
                continue   # an attribute of the package (fixedpoint_som.__version__)
            if rank[there] > rank[here]:   # one report per import statement
                bad.setdefault((str(f), line), f"{f.relative_to(root)}:{line}: {here} imports {target} "
                                               f"(stage {there} comes after it)")
    return [bad[k] for k in sorted(bad)]


def test_stage_order_lists_every_stage():
    order = stage_order()
    have = {p.name if p.is_dir() else p.stem for p in (ROOT / "fixedpoint_som").iterdir()
            if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py" and p.stem != "__init__")}
    assert set(order) == have, f"stage order {order} does not list exactly the stages {sorted(have)}"


def test_stages_import_downward_only():
    bad = stage_violations()
    assert not bad, f"{len(bad)} imports against the stage order of the fixedpoint_som docstring:\n" + "\n".join(bad)


def test_stage_checker_catches_a_function_level_upward_import(tmp_path):
    pkg = tmp_path / "fixedpoint_som"
    for stage, text in {"table": "def f():\n    from fixedpoint_som.lookup import x\n",
                        "lookup": "from ..table import y\n"}.items():
        (pkg / stage).mkdir(parents=True)
        (pkg / stage / "__init__.py").write_text(text)
    (pkg / "__init__.py").write_text("")
    bad = stage_violations(tmp_path, ["table", "lookup"])
    assert len(bad) == 1 and "table imports fixedpoint_som.lookup" in bad[0]


# --------------------------------------------------------------------------- no fork on a kind's name

KIND_CHECKED = ("fixedpoint_som", "cli", "reproduce", "firmware_model")
"""The packages where no module but a kind's own branches on a kind's name."""

KIND_MODULES = ("fixedpoint_som/kinds/", "fixedpoint_som/table/kinds/", "fixedpoint_som/lookup/vertex.py",
                "fixedpoint_som/lookup/_vertex_kernels.py", "fixedpoint_som/measure/vertex.py",
                "fixedpoint_som/certify/vertex.py", "fixedpoint_som/certify/_kernels_vertex.py")
"""A kind's own modules (paths relative to the repository; a trailing / is a whole package)."""


def _kind_names(node, names) -> list[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names:
        return [node.value]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [e.value for e in node.elts if isinstance(e, ast.Constant) and e.value in names]
    return []


def kind_forks_in_source(source: str, names, file: str = "<source>") -> list[str]:
    """Every branch on a kind's name: a comparison with a kind-name string (or a collection of them),
    ``getattr(x, "kind", default)``, ``x.get("kind", default)``, and a literal list or dict of kind names."""
    bad = []
    for node in ast.walk(ast.parse(source)):
        what = None
        if isinstance(node, ast.Compare):
            if any(_kind_names(n, names) for n in [node.left, *node.comparators]):
                what = "comparison with a kind name"
        elif isinstance(node, ast.Call):
            f = _dotted(node.func) or ([node.func.attr] if isinstance(node.func, ast.Attribute) else [])
            args = node.args
            key = args[1] if f == ["getattr"] and len(args) == 3 else args[0] if f and f[-1] == "get" and \
                isinstance(node.func, ast.Attribute) and len(args) == 2 else None
            if isinstance(key, ast.Constant) and key.value == "kind":
                what = f"{f[-1]}(..., 'kind', default): a table without a kind assumed to be one"
        elif isinstance(node, (ast.Tuple, ast.List, ast.Set)) and len(set(_kind_names(node, names))) >= 2:
            what = "a literal list of kind names (the registry's names are fixedpoint_som.kinds.KINDS)"
        elif isinstance(node, ast.Dict) and len({k.value for k in node.keys if isinstance(k, ast.Constant)
                                                 and k.value in names}) >= 2:
            what = "a dict keyed by kind names (a kind's member belongs on its TableKind)"
        if what:
            bad.append(f"{file}:{node.lineno}: {what}")
    return bad


def kind_forks(root: Path = ROOT, tops=KIND_CHECKED, own=KIND_MODULES) -> list[str]:
    from fixedpoint_som.kinds import KINDS
    bad = []
    for top in tops:
        for f in sorted((root / top).rglob("*.py")):
            rel = f.relative_to(root).as_posix()
            if any(rel.startswith(m) if m.endswith("/") else rel == m for m in own):
                continue
            bad += kind_forks_in_source(f.read_text(), set(KINDS), rel)
    return bad


def test_no_consumer_branches_on_a_kind_name():
    bad = kind_forks()
    assert not bad, f"{len(bad)} branches on a table kind's name outside the kinds' own modules " \
                    f"(move the behaviour into a TableKind member):\n" + "\n".join(bad)


@pytest.mark.parametrize("text", [
    'if t.kind == "llm":\n    pass\n',
    'ok = k in ("blend", "curvature")\n',
    'k = getattr(t, "kind", "llm")\n',
    'k = meta.get("kind", "llm")\n',
    'CHOICES = ["llm", "trilinear"]\n',
    'GRID = {"llm": 1, "blend": 2}\n',
])
def test_kind_fork_checker_catches(text):
    assert kind_forks_in_source(text, {"llm", "trilinear", "blend", "curvature"})


def test_kind_fork_checker_allows_registry_lookups():
    ok = 'k = kind_of(t)\nif k.uses_r_A:\n    pass\nrows = [r for r in rows if r["kind"] == k.name]\nx = meta.get("kind")\n'
    assert not kind_forks_in_source(ok, {"llm", "trilinear", "blend", "curvature"})


def test_test_modules_have_unique_basenames():
    """pytest imports test modules by basename (no packages under tests/): two test_x.py in different folders
    stop the whole collection ("import file mismatch")."""
    import collections
    root = os.path.dirname(__file__)
    names = collections.Counter(f for _, _, files in os.walk(root) for f in files
                                if f.startswith("test_") and f.endswith(".py"))
    assert [n for n, c in names.items() if c > 1] == []
