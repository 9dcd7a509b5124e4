"""The physics package stays free of web and database imports (only `service/` may use them)."""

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
