"""HTTP header values the routes build from user data."""

from __future__ import annotations

import re
import unicodedata
from urllib.parse import quote

# What may stand in a quoted-string file name as is: printable ASCII less `"` and `\`.
_UNSAFE_ASCII = re.compile(r'[^\x20-\x7e]|["\\]')


def ascii_filename(filename: str, default: str = "download") -> str:
    """A file name for the plain `filename=` parameter: accents dropped (`é` -> `e`), every
    other character outside printable ASCII and every `"` or `\\` replaced by `_`."""
    decomposed = unicodedata.normalize("NFKD", filename)
    stripped = "".join(c for c in decomposed if not unicodedata.combining(c))
    safe = _UNSAFE_ASCII.sub("_", stripped).strip()
    return safe or default


def content_disposition(disposition: str, filename: str) -> str:
    """A `Content-Disposition` value that any file name can be put in (RFC 6266).

    `filename=` carries an ASCII fallback for old clients, `filename*=` the exact name as
    UTF-8, percent-encoded (RFC 5987); a header is Latin-1 on the wire, so a name such as
    `名前.tir` cannot go in as it is, and a `"` would end the quoted string.
    """
    fallback = ascii_filename(filename)
    exact = quote(filename, safe="")
    if exact == fallback:
        return f'{disposition}; filename="{fallback}"'
    return f"{disposition}; filename=\"{fallback}\"; filename*=UTF-8''{exact}"
