"""The CLI package's shape: the group defined once, command modules registering on it, no import cycle."""
import ast
import os

import click

CLI_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "cli")


def _cli_imports() -> dict:
    """module name -> set of cli modules it imports (relative or absolute, any depth in the file)."""
    mods = {f[:-3] for f in os.listdir(CLI_DIR) if f.endswith(".py")}
    graph = {}
    for m in mods:
        tree = ast.parse(open(os.path.join(CLI_DIR, m + ".py"), encoding="utf-8").read())
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                if node.level == 1:
                    if node.module:
                        deps.add(node.module.split(".")[0])
                    else:
                        deps.update(a.name for a in node.names)
                elif node.level == 0 and node.module and node.module.split(".")[0] == "cli":
                    parts = node.module.split(".")
                    if len(parts) > 1:
                        deps.add(parts[1])
                    else:
                        deps.update(a.name for a in node.names)
            elif isinstance(node, ast.Import):
                for a in node.names:
                    parts = a.name.split(".")
                    if parts[0] == "cli" and len(parts) > 1:
                        deps.add(parts[1])
        graph[m] = {d for d in deps if d in mods and d != m}
    return graph


def _cycle(graph):
    state = {}

    def visit(m, stack):
        state[m] = 1
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                return stack + [m, d]
            if d not in state:
                c = visit(d, stack + [m])
                if c:
                    return c
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            c = visit(m, [])
            if c:
                return c
    return None


def test_no_import_cycle_among_cli_modules():
    graph = _cli_imports()
    assert "main" in graph and "app" in graph
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph))}"


def test_cycle_detector_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) is not None
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_nothing_imports_main_and_the_group_is_defined_once():
    graph = _cli_imports()
    assert not [m for m, deps in graph.items() if "main" in deps]
    import cli.app
    import cli.main
    assert cli.main.cli is cli.app.cli and isinstance(cli.app.cli, click.Group)
    assert {"build", "train", "path", "sweep", "optimize", "magnification", "export-c", "reproduce",
            "workspace", "lookup", "evaluate", "storage", "fit-la", "ranges"} <= set(cli.app.cli.commands)
