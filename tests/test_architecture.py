"""The shape of the code, read with ``ast``: import directions, module and function sizes.

Every ``import`` statement counts, at any depth of a module (inside functions and under
``if TYPE_CHECKING:`` too): a direction that is forbidden at run time is forbidden for the
type checker as well.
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
    ("harness.engines", "harness.cliparser"),
    ("harness.engines", "harness.cliargs"),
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
