"""The shape of the code, read with ``ast``: import directions, module and function sizes.

Every ``import`` statement counts, at any depth of a module (inside functions and under
``if TYPE_CHECKING:`` too): a direction that is forbidden at run time is forbidden for the
type checker as well, and an import deferred into a function still ties the two modules
together, so it closes a cycle as any other import does.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("lbcs", "models", "harness")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60
LONG_REASON = "Over 60 lines:"  # a function's docstring that starts a paragraph with this says why

# (importer prefix, imported prefix): the importer must not import that package.
FORBIDDEN = [
    ("lbcs", "models"),
    ("lbcs", "harness"),
    ("models", "harness"),
    ("harness.engines", "harness.sweeps"),
    ("harness.engines", "harness.cli"),
    ("harness.scenario", "harness.engines"),
]


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def sources(*packages: str) -> list[Path]:
    return sorted(p for pkg in packages for p in (ROOT / pkg).rglob("*.py"))


def imports(path: Path, root: Path = ROOT) -> list[tuple[int, str, list[str]]]:
    """(line, absolute module, imported names) of every import in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module_name(path, root).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved against this module's package
                base = package[: len(package) - node.level + 1]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            out.append((node.lineno, name, [alias.name for alias in node.names]))
    return out


def import_graph(paths: list[Path], root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the modules among ``paths`` it imports. ``from p import n`` imports the
    module ``p.n`` where that is one of them, else ``p``. The parent packages that Python
    initialises before a submodule are not edges: ``harness/cli/__init__.py`` importing
    ``harness.cli.commands``, which imports ``harness.cli.args``, is no cycle."""
    modules = {module_name(p, root): p for p in paths}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        graph[name] = set()
        for _, imported, names in imports(path, root):
            submodules = {f"{imported}.{n}" for n in names} & modules.keys()
            graph[name] |= submodules
            if len(submodules) < len(names) or not names:  # ``import p`` or a name defined in p
                graph[name] |= {imported} & modules.keys()
        graph[name].discard(name)
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One shortest cycle ``[a, b, ..., a]`` per strongly connected group of modules
    (Tarjan's algorithm; a group of one module is no cycle)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    groups: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:  # v is the root of a group: the group is on the stack above it
            group = set()
            while v not in group:
                group.add(stack.pop())
            if len(group) > 1:
                groups.append(group)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [shortest_cycle(graph, group) for group in groups]


def shortest_cycle(graph: dict[str, set[str]], group: set[str]) -> list[str]:
    """The shortest path from the group's first module back to it, inside the group."""
    start = min(group)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & group):
                if w == start:
                    return paths[v] + [start]
                if w not in paths:
                    paths[w] = paths[v] + [w]
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no cycle through {start}")  # a strongly connected group has one


def within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def test_imports_parse_relative_and_nested_forms(tmp_path):
    # the reader itself, on a file written here: a nested TYPE_CHECKING import and a
    # relative one are both found and resolved
    pkg = tmp_path / "models"
    pkg.mkdir()
    (pkg / "x.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from harness.scenario import Scenario\n"
        "def f():\n    from . import names\n"
    )
    found = {name for _, name, _ in imports(pkg / "x.py", tmp_path)}
    assert found == {"typing", "harness.scenario", "models"}


def test_import_cycles_are_found_through_function_level_imports(tmp_path):
    # a package written here: a -> b at the top, b -> a inside a function (a cycle); the
    # package's __init__ imports c, which imports its sibling a (no cycle); d -> e -> f -> d
    pkg = tmp_path / "models"
    pkg.mkdir()
    files = {"__init__": "from models import c\n", "a": "from models.b import x\n",
             "b": "def x():\n    from models import a\n", "c": "from models.a import y\n",
             "d": "import models.e\n", "e": "from models import f\n", "f": "from . import d\n"}
    for name, text in files.items():
        (pkg / f"{name}.py").write_text(text)
    graph = import_graph(sorted(pkg.glob("*.py")), tmp_path)
    assert graph["models"] == {"models.c"} and graph["models.c"] == {"models.a"}
    assert sorted(import_cycles(graph)) == [["models.a", "models.b", "models.a"],
                                            ["models.d", "models.e", "models.f", "models.d"]]


def test_no_import_cycle_between_modules():
    cycles = import_cycles(import_graph(sources(*PACKAGES)))
    assert not cycles, ("import cycles (a constant or type that two modules share belongs in the lower one):\n"
                        + "\n".join(" -> ".join(c) for c in cycles))


@pytest.mark.parametrize("importer, imported", FORBIDDEN)
def test_no_forbidden_import_direction(importer, imported):
    bad = [f"{path.relative_to(ROOT)}:{line} imports {name}"
           for path in sources(*PACKAGES) if within(module_name(path), importer)
           for line, name, names in imports(path)
           if within(name, imported) or any(within(f"{name}.{n}", imported) for n in names)]
    assert not bad, f"{importer} must not import {imported}:\n" + "\n".join(bad)


def test_no_private_name_imported_from_another_module():
    bad = [f"{path.relative_to(ROOT)}:{line} imports {n} from {name}"
           for path in sources(*PACKAGES)
           for line, name, names in imports(path) if name.split(".")[0] in PACKAGES
           for n in names if n.startswith("_") and name != module_name(path)]
    assert not bad, "a _private name is used outside its module:\n" + "\n".join(bad)


def test_harness_modules_are_at_most_400_lines():
    long = {str(p.relative_to(ROOT)): n for p in sources("harness")
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def is_stub(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """A declaration without a body of its own (``...``), as in a Protocol."""
    body = node.body[1:] if ast.get_docstring(node) is not None else node.body
    return len(body) == 1 and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
        and body[0].value.value is Ellipsis


def undocumented(tree: ast.AST, where: str, prefix: str = "") -> list[str]:
    """Public functions (but stubs) and classes of ``tree`` without a docstring."""
    out = []
    for child in ast.iter_child_nodes(tree):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
            public = not child.name.startswith("_") or child.name == "__call__"
            if public and not is_stub(child) and ast.get_docstring(child) is None:
                out.append(f"{where}:{child.lineno} {prefix}{child.name}")
        elif isinstance(child, ast.ClassDef) and not child.name.startswith("_"):
            if ast.get_docstring(child) is None:
                out.append(f"{where}:{child.lineno} class {prefix}{child.name}")
            out += undocumented(child, where, f"{prefix}{child.name}.")
    return out


def test_public_functions_and_classes_have_docstrings():
    missing = [m for path in sources(*PACKAGES)
               for m in undocumented(ast.parse(path.read_text()), str(path.relative_to(ROOT)))]
    assert not missing, "public functions and classes without a docstring:\n" + "\n".join(missing)


def test_functions_are_at_most_60_lines_or_say_why():
    long = []
    for path in sources("harness", "models"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES and LONG_REASON not in (ast.get_docstring(node) or ""):
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({length} lines)")
    assert not long, (f"functions over {MAX_FUNCTION_LINES} lines whose docstring does not say why "
                      f"('{LONG_REASON} ...'):\n" + "\n".join(long))
