"""Field descriptions from attribute docstrings, read once per module.

The setup models describe their fields with a docstring under each attribute (as pydantic's
`use_attribute_docstrings` reads them). Pydantic reads them per class, walking the call stack
and parsing the class's source block on every class creation; for the setup schema that was
a quarter of its build, paid by every command line start. Here a module's source is parsed
once, and each model of it gets the same descriptions before its schema is first built (the
models are declared with `defer_build=True`).
"""

from __future__ import annotations

import ast
import inspect
import sys

from pydantic import BaseModel


def _class_docstrings(tree: ast.Module) -> dict[str, tuple[set[str], dict[str, str]]]:
    """Per top-level class: its annotated attribute names and their docstrings."""
    out: dict[str, tuple[set[str], dict[str, str]]] = {}
    for node in tree.body:
        if not isinstance(node, ast.ClassDef):
            continue
        names: set[str] = set()
        docs: dict[str, str] = {}
        target: str | None = None
        for stmt in node.body:
            if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
                target = stmt.target.id
                names.add(target)
                continue
            if (
                target is not None
                and isinstance(stmt, ast.Expr)
                and isinstance(stmt.value, ast.Constant)
                and isinstance(stmt.value.value, str)
            ):
                docs[target] = inspect.cleandoc(stmt.value.value)
            target = None
        out[node.name] = (names, docs)
    return out


def describe_fields(module_name: str) -> None:
    """Give every field of the module's models without a description its attribute docstring:
    the docstring in the class that declares the field, else in the nearest base class of the
    module that declares it (an inherited field keeps its base's description)."""
    module = sys.modules[module_name]
    tree = ast.parse(inspect.getsource(module))
    classes = _class_docstrings(tree)
    for value in vars(module).values():
        if not (
            isinstance(value, type)
            and issubclass(value, BaseModel)
            and value.__module__ == module_name
        ):
            continue
        for name, info in value.__pydantic_fields__.items():
            if info.description is not None:
                continue
            for owner in value.__mro__:
                if owner.__module__ != module_name or owner.__name__ not in classes:
                    continue
                declared, docs = classes[owner.__name__]
                if name in declared:
                    if name in docs:
                        info.description = docs[name]
                    break
