"""Reader for TNO / Adams tyre property files (`.tir`).

A `.tir` file is a list of `[SECTION]` blocks of `KEY = value` lines. `$` starts a comment
(outside quotes), `!` at the start of a line comments the whole line, strings are in single
quotes, and a few sections (`[SHAPE]`) hold bare numeric table rows under a `{header}` line.
Keys are case-insensitive and stored in upper case. The same key may appear in two sections
(`MASS` is a unit in `[UNITS]` and a value in `[INERTIA]`); coefficient look-ups skip the
non-coefficient sections `[UNITS]` and `[MDI_HEADER]`. Unknown keys and sections are kept.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

TirValue = float | str
"""A property value: a number, or the text of a (quoted or bare) string."""

# Sections whose keys are not tyre properties: a coefficient look-up never reads them.
_NON_PROPERTY_SECTIONS = frozenset({"UNITS", "MDI_HEADER"})

_SECTION_RE = re.compile(r"^\[\s*([A-Za-z0-9_ .\-]+?)\s*\]$")
_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
# Fortran-style exponents (1.0D+03) appear in files written by older tools.
_FORTRAN_EXPONENT_RE = re.compile(r"(?<=[0-9.])[dD](?=[+\-]?[0-9])")


class TirError(ValueError):
    """A malformed `.tir` file or a missing/invalid property; the message names the line."""


def sha256_of_text(text: str) -> str:
    """Hex SHA-256 of the UTF-8 bytes of `text` (the key of a stored tyre file)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class TirFile:
    """A parsed property file.

    Attributes
    ----------
    source : Name used in error messages (a path or `<name>`).
    sections : Section name -> key -> value, upper-case names, in file order.
    line_numbers : (section, key) -> 1-based line number of the entry.
    tables : Section name -> numeric rows of bare tables (e.g. `[SHAPE]`).
    """

    source: str
    sections: dict[str, dict[str, TirValue]]
    line_numbers: dict[tuple[str, str], int] = field(default_factory=dict)
    tables: dict[str, list[tuple[float, ...]]] = field(default_factory=dict)

    @property
    def units(self) -> dict[str, str]:
        """The `[UNITS]` section (LENGTH, FORCE, ANGLE, MASS, TIME, ...), lower-case values."""
        return {k: str(v).lower() for k, v in self.sections.get("UNITS", {}).items()}

    def locate(self, key: str) -> tuple[str, TirValue] | None:
        """(section, value) of the first property `key` outside `[UNITS]`/`[MDI_HEADER]`."""
        name = key.upper()
        for section, entries in self.sections.items():
            if section in _NON_PROPERTY_SECTIONS:
                continue
            if name in entries:
                return section, entries[name]
        return None

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and self.locate(key) is not None

    def line_of(self, key: str) -> int | None:
        """Line number of property `key` (as found by `locate`), None when absent."""
        found = self.locate(key)
        if found is None:
            return None
        return self.line_numbers.get((found[0], key.upper()))

    def number(self, key: str, default: float | None = None) -> float:
        """Numeric property `key`; `default` when absent, TirError when absent without default."""
        found = self.locate(key)
        if found is None:
            if default is None:
                raise TirError(f"{self.source}: missing property {key.upper()}")
            return default
        section, value = found
        if isinstance(value, str):
            line = self.line_numbers.get((section, key.upper()))
            raise TirError(f"{self.source}:{line}: {key.upper()} must be a number (got {value!r})")
        return value

    def string(self, key: str, default: str | None = None) -> str | None:
        """Property `key` as text (numbers are formatted), `default` when absent."""
        found = self.locate(key)
        if found is None:
            return default
        value = found[1]
        return value if isinstance(value, str) else f"{value:g}"


def _strip_comment(text: str, source: str, line: int) -> str:
    """Remove a `$` comment that is outside single quotes; reject unterminated quotes."""
    in_quote = False
    for i, char in enumerate(text):
        if char == "'":
            in_quote = not in_quote
        elif char == "$" and not in_quote:
            return text[:i]
    if in_quote:
        raise TirError(f"{source}:{line}: unterminated quoted string")
    return text


def _parse_value(raw: str, source: str, line: int, key: str) -> TirValue:
    raw = raw.strip()
    if not raw:
        raise TirError(f"{source}:{line}: {key} has no value")
    if raw.startswith("'"):
        end = raw.find("'", 1)
        if end < 0:
            raise TirError(f"{source}:{line}: unterminated quoted string")
        if raw[end + 1 :].strip():
            raise TirError(f"{source}:{line}: unexpected text after the quoted value of {key}")
        return raw[1:end].strip()
    try:
        number = float(_FORTRAN_EXPONENT_RE.sub("e", raw))
    except ValueError:
        # A bare word (e.g. FILE_FORMAT = ASCII) is kept as text; a coefficient that must be a
        # number is checked, with this line number, when a model reads it.
        if " " in raw or "=" in raw:
            raise TirError(f"{source}:{line}: cannot read the value of {key}: {raw!r}") from None
        return raw
    if not math.isfinite(number):
        # nan, inf or a number beyond the float range (1e309): no tyre property is one, and
        # it would silently turn the forces into NaN.
        raise TirError(f"{source}:{line}: {key} must be a finite number (got {raw!r})")
    return number


def _table_row(text: str, source: str, line: int) -> tuple[float, ...] | None:
    try:
        row = tuple(float(_FORTRAN_EXPONENT_RE.sub("e", t)) for t in text.split())
    except ValueError:
        return None
    if not all(math.isfinite(value) for value in row):
        raise TirError(f"{source}:{line}: table row values must be finite numbers (got {text!r})")
    return row


def parse_tir(text: str, source: str = "<tir>") -> TirFile:
    """Parse the text of a `.tir` property file.

    Parameters
    ----------
    text : File contents (any line endings).
    source : Name used in error messages, e.g. the path.

    Returns
    -------
    TirFile with every section, key (unknown ones included) and table row.

    Raises
    ------
    TirError : `source:line: reason` for a malformed line, a key outside any section, a key
        repeated within one section, a number that is not finite (nan, inf, 1e309), or a file
        without any section.
    """
    sections: dict[str, dict[str, TirValue]] = {}
    line_numbers: dict[tuple[str, str], int] = {}
    tables: dict[str, list[tuple[float, ...]]] = {}
    current: str | None = None
    for number, raw_line in enumerate(text.splitlines(), start=1):
        stripped = raw_line.strip()
        if not stripped or stripped.startswith(("!", "$")):
            continue
        body = _strip_comment(stripped, source, number).strip()
        if not body:
            continue
        if body.startswith("["):
            match = _SECTION_RE.match(body)
            if match is None:
                raise TirError(f"{source}:{number}: malformed section header {body!r}")
            current = match.group(1).upper()
            sections.setdefault(current, {})
            continue
        if body.startswith("{"):
            if not body.endswith("}"):
                raise TirError(f"{source}:{number}: malformed table header {body!r}")
            continue
        if "=" not in body:
            row = _table_row(body, source, number)
            if row is None or current is None:
                raise TirError(f"{source}:{number}: expected KEY = value (got {body!r})")
            tables.setdefault(current, []).append(row)
            continue
        key_text, value_text = body.split("=", 1)
        key = key_text.strip().upper()
        if not _KEY_RE.match(key):
            raise TirError(f"{source}:{number}: malformed key {key_text.strip()!r}")
        if current is None:
            raise TirError(f"{source}:{number}: {key} appears before any [SECTION]")
        entries = sections[current]
        if key in entries:
            first = line_numbers[(current, key)]
            raise TirError(
                f"{source}:{number}: {key} repeated in [{current}] (first on line {first})"
            )
        entries[key] = _parse_value(value_text, source, number, key)
        line_numbers[(current, key)] = number
    if not sections:
        raise TirError(f"{source}:1: no [SECTION] found; not a .tir property file")
    return TirFile(source=source, sections=sections, line_numbers=line_numbers, tables=tables)


def read_tir_text(path: str | Path) -> str:
    """Text of a `.tir` file, line endings kept (UTF-8, falling back to Latin-1 for old files)."""
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def load_tir(path: str | Path) -> TirFile:
    """Read and parse a `.tir` file (see `read_tir_text` and `parse_tir`)."""
    return parse_tir(read_tir_text(path), source=str(path))
