"""The package's layout rules: no module imports another module's underscore names, and a
private module is imported only from inside its own package."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(
    path
    for folder in ("wbc", "robots", "experiments", "bench", "examples")
    if (ROOT / folder).exists()
    for path in (ROOT / folder).rglob("*.py")
)


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """``(absolute module, imported names)`` of every ``from X import ...`` in the file."""
    package = (
        _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    )
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            found.append((module, [alias.name for alias in node.names]))
    return found


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_underscore_name_crosses_a_module_border(path):
    for module, names in _imports(path):
        private = [name for name in names if name.startswith("_") and name != "__future__"]
        assert not private, f"{path.name} imports {private} from {module}"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_private_modules_stay_inside_their_package(path):
    importer = _module_name(path)
    for module, _ in _imports(path):
        parts = module.split(".")
        for depth, part in enumerate(parts):
            if part.startswith("_") and not part.startswith("__"):
                owner = ".".join(parts[:depth])
                assert importer.startswith(owner + ".") or importer == owner, (
                    f"{importer} imports the private module {module}"
                )


def _project_imports(path: Path) -> list[tuple[str, bool]]:
    """``(imported project module, at module level)`` of every import in the file: the module
    itself when it is a file or package of this project, else the module a ``from`` names."""
    package = (
        _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    )
    tree = ast.parse(path.read_text())
    top_level = {id(node) for node in tree.body}
    for node in tree.body:  # imports under a module-level ``if`` (TYPE_CHECKING) count as top
        if isinstance(node, ast.If):
            top_level.update(id(child) for child in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join([*parts[: len(parts) - node.level + 1], *([base] if base else [])])
            modules = [base, *(f"{base}.{alias.name}" for alias in node.names)]
        else:
            continue
        found.extend((module, id(node) in top_level) for module in modules if module in MODULES)
    return found


MODULES = {_module_name(path): path for path in SOURCES}


def test_experiments_have_no_import_circle():
    """Every import counted, those inside functions too: a circle broken by a function-level
    import is still a circle."""
    graph = {
        name: {module for module, _ in _project_imports(path) if module != name}
        for name, path in MODULES.items()
        if name.startswith("experiments")
    }
    done: set[str] = set()

    def visit(name: str, trail: list[str]) -> None:
        if name in trail:
            raise AssertionError("import circle: " + " -> ".join([*trail, name]))
        if name in done or name not in graph:
            return
        for module in sorted(graph[name]):
            visit(module, [*trail, name])
        done.add(name)

    for name in sorted(graph):
        visit(name, [])


@pytest.mark.parametrize(
    "path",
    [path for name, path in MODULES.items() if name.startswith("experiments.setter.")],
    ids=lambda p: str(p.relative_to(ROOT)),
)
def test_setter_modules_import_each_other_at_module_level(path):
    nested = [module for module, top in _project_imports(path) if not top]
    assert not nested, f"{path.name} imports {nested} inside a function"
