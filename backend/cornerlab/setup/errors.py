"""Setup errors as one line per problem: `suspension.rear.motion_ratio must be > 0 (got -0.5)`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

TYRE_MODEL_TAGS = frozenset({"linear", "simple_mf", "mf"})


class SetupError(ValueError):
    """A setup problem found after schema validation (a tyre or table file), naming the field.

    Parameters
    ----------
    field : Dotted path of the field (`tyres.front.tir_file`), or "" for the whole file.
    message : What is wrong, phrased to follow the path (`cannot read ...: No such file`).
        `SetupError(message)` alone is a problem without a field.
    """

    def __init__(self, field: str, message: str | None = None) -> None:
        if message is None:
            field, message = "", field
        super().__init__(f"{field} {message}" if field else message)
        self.field = field
        self.message = message


def field_path(loc: Sequence[str | int]) -> str:
    """Dotted path of a pydantic error location; list indices as `[3]`.

    The discriminator tag pydantic inserts after `tyres.front` (`mf`, `linear`, ...) is dropped,
    so paths read as in the JSON (`tyres.front.tir_file`).
    """
    parts: list[str | int] = []
    for k, item in enumerate(loc):
        if (
            item in TYRE_MODEL_TAGS
            and k >= 2
            and loc[k - 2] == "tyres"
            and loc[k - 1] in ("front", "rear")
        ):
            continue
        parts.append(item)
    text = ""
    for item in parts:
        if isinstance(item, int):
            text += f"[{item}]"
        elif item == "[key]":
            text += " key"
        else:
            text += f".{item}" if text else str(item)
    return text


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    return repr(value)


_TYPE_WORDS = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "string_type": "a string",
    "bool_type": "true or false",
    "list_type": "a list",
    "dict_type": "an object",
    "model_type": "an object",
    "model_attributes_type": "an object",
}


def format_error(error: Any) -> str:
    """One line for one entry of `ValidationError.errors()`."""
    path = field_path(error["loc"]) or "setup"
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "missing":
        return f"{path} is required"
    if kind == "extra_forbidden":
        return f"{path} is not a known field (misspelt?)"
    if kind in _TYPE_WORDS:
        return f"{path} must be {_TYPE_WORDS[kind]} (got {_describe(value)})"
    if kind == "literal_error":
        return f"{path} must be {ctx.get('expected', '?')} (got {_describe(value)})"
    if kind == "union_tag_invalid":
        return (
            f"{path}.model must be one of {ctx.get('expected_tags', '?')} "
            f"(got {ctx.get('tag', '?')!r})"
        )
    if kind == "union_tag_not_found":
        return f"{path}.model is required"
    if kind == "string_pattern_mismatch":
        return f"{path} must match {ctx.get('pattern', '?')} (got {_describe(value)})"
    if kind == "string_too_short":
        return f"{path} must not be empty"
    if kind in ("greater_than_equal", "less_than_equal", "greater_than", "less_than"):
        op = {
            "greater_than_equal": ">=",
            "less_than_equal": "<=",
            "greater_than": ">",
            "less_than": "<",
        }[kind]
        limit = next(iter(ctx.values()), "?")
        return f"{path} must be {op} {limit} (got {_describe(value)})"
    message = str(error["msg"])
    if message.startswith("Value error, "):
        message = message[len("Value error, ") :]
    return f"{path} {message}"


def format_errors(exc: ValidationError) -> list[str]:
    """One line per problem, each starting with the dotted field path."""
    return [format_error(error) for error in exc.errors()]
