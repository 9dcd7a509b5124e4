"""The package's layering: the physics imports no web or database package (only `service/` may),
nothing outside `cli/` imports the command line, and no two modules import each other, even
through function-local imports."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "backend" / "cornerlab"
FORBIDDEN = {"fastapi", "sqlalchemy", "starlette", "uvicorn", "alembic", "pydantic_settings"}


def imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


def test_physics_modules_import_no_web_or_database_package() -> None:
    checked = 0
    offenders = {}
    for path in PACKAGE.rglob("*.py"):
        if "service" in path.relative_to(PACKAGE).parts:
            continue
        checked += 1
        bad = imported_roots(path) & FORBIDDEN
        if bad:
            offenders[str(path.relative_to(PACKAGE))] = sorted(bad)
    assert checked > 20  # the walk really saw the package
    assert offenders == {}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imported_modules(name: str) -> set[str]:
    """The package's modules `name` imports anywhere in its file (function-local imports too),
    with the packages whose `__init__` such an import runs."""
    path = MODULES[name]
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        candidates: list[str] = []
        if isinstance(node, ast.Import):
            candidates = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            # `from cornerlab import compute` imports the module cornerlab.compute.
            candidates = [module, *(f"{module}.{alias.name}" for alias in node.names)]
        for candidate in candidates:
            if candidate not in MODULES or candidate == name:
                continue
            found.add(candidate)
            parts = candidate.split(".")
            for k in range(1, len(parts)):
                parent = ".".join(parts[:k])
                # A module's own packages are initialised before it: no edge to them.
                if parent in MODULES and not name.startswith(parent + "."):
                    found.add(parent)
    return found


def import_cycles() -> list[list[str]]:
    """Groups of modules that import each other (strongly connected components, Tarjan)."""
    graph = {name: imported_modules(name) for name in MODULES}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                cycles.append(sorted(group))

    for name in sorted(graph):
        if name not in index:
            visit(name)
    return cycles


def test_the_walk_sees_imports_of_every_form() -> None:
    # Absolute, `from package import module`, relative and function-local imports.
    assert "cornerlab.kinds.base" in imported_modules("cornerlab.kinds.ymd")
    assert "cornerlab.kinds" in imported_modules("cornerlab.compute")
    assert "cornerlab.results" in imported_modules(
        "cornerlab.service.jobs"
    )  # `from cornerlab import results`
    assert "cornerlab.setup" in imported_modules("cornerlab.cli.setup_io")  # inside a function
    assert "cornerlab.setup.convert" in imported_modules("cornerlab.setup")


def test_no_import_cycle_inside_the_package() -> None:
    assert import_cycles() == []


def test_only_the_command_line_imports_the_command_line() -> None:
    offenders = {
        name: sorted(m for m in imported_modules(name) if m.split(".")[:2] == ["cornerlab", "cli"])
        for name in MODULES
        if name.split(".")[:2] != ["cornerlab", "cli"]
    }
    assert {name: found for name, found in offenders.items() if found} == {}
