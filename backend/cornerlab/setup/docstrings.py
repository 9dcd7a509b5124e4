"""Field descriptions from attribute docstrings, read once per module.

The setup models describe their fields with a docstring under each attribute (as pydantic's
`use_attribute_docstrings` reads them). Pydantic reads them per class, walking the call stack
and parsing the class's source block on every class creation; for the setup schema that was
a quarter of its build, paid by every command line start. Here a module's source is parsed
once, and each model of it gets the same descriptions before its schema is first built (the
models are declared with `defer_build=True`).

Parsing a module still costs ~7 ms, so what it yields is kept beside the module's byte code
(where Python caches it, `importlib.util.cache_from_source`), keyed by the source's hash:
a changed source is parsed again, and where the cache cannot be written it is parsed each time.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import json
import os
import sys
from pathlib import Path
from typing import Any

from pydantic import BaseModel

ClassDocs = dict[str, tuple[set[str], dict[str, str]]]
"""Per top-level class: its annotated attribute names and their docstrings."""


def _class_docstrings(tree: ast.Module) -> ClassDocs:
    """Per top-level class: its annotated attribute names and their docstrings."""
    out: ClassDocs = {}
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


def _cache_path(source_file: str) -> Path | None:
    if sys.implementation.cache_tag is None:  # an interpreter that keeps no byte-code cache
        return None
    try:
        return Path(importlib.util.cache_from_source(source_file)).with_suffix(".docstrings.json")
    except ValueError:  # a path cache_from_source cannot map
        return None


def _read_cache(path: Path, key: str) -> ClassDocs | None:
    try:
        cached: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
        if cached.get("source_sha256") != key:
            return None
        return {name: (set(names), dict(docs)) for name, (names, docs) in cached["classes"].items()}
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _write_cache(path: Path, key: str, classes: ClassDocs) -> None:
    if sys.dont_write_bytecode:
        return
    body = {
        "source_sha256": key,
        "classes": {name: [sorted(names), docs] for name, (names, docs) in classes.items()},
    }
    # Written aside and renamed: a concurrent import reads the old file or the new one whole.
    part = path.with_name(f"{path.name}.{os.getpid()}.part")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        part.write_text(json.dumps(body), encoding="utf-8")
        os.replace(part, path)
    except OSError:
        part.unlink(missing_ok=True)


def module_docstrings(module_name: str) -> ClassDocs:
    """The attribute docstrings of the module's top-level classes, from the cache beside its
    byte code when it was made from the same source, else parsed (and cached)."""
    module = sys.modules[module_name]
    source = inspect.getsource(module)
    key = hashlib.sha256(source.encode("utf-8")).hexdigest()
    path = _cache_path(module.__file__) if module.__file__ else None
    classes = None if path is None else _read_cache(path, key)
    if classes is None:
        classes = _class_docstrings(ast.parse(source))
        if path is not None:
            _write_cache(path, key, classes)
    return classes


def describe_fields(module_name: str) -> None:
    """Give every field of the module's models without a description its attribute docstring:
    the docstring in the class that declares the field, else in the nearest base class of the
    module that declares it (an inherited field keeps its base's description)."""
    module = sys.modules[module_name]
    classes = module_docstrings(module_name)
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
