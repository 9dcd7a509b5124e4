"""Loading the reference setups (`examples/setups/*.json`) and their tyres into a new database."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from cornerlab.service import store
from cornerlab.service.db import count_rows
from cornerlab.service.models import Setup

log = logging.getLogger("cornerlab.service")

AUTHOR = "cornerlab examples"


def _inline_csv_tables(raw: Any, parsed: Any) -> Any:
    """`raw` with every `{"csv": path}` table replaced by its parsed form from `parsed`."""
    if isinstance(raw, dict):
        if set(raw) == {"csv"}:
            return parsed
        return {
            k: _inline_csv_tables(v, parsed.get(k) if isinstance(parsed, dict) else None)
            for k, v in raw.items()
        }
    if isinstance(raw, list) and isinstance(parsed, list) and len(raw) == len(parsed):
        return [_inline_csv_tables(r, p) for r, p in zip(raw, parsed, strict=True)]
    return raw


def library_body(path: Path, session: Session) -> dict[str, Any]:
    """The setup at `path` as the service stores it: self-contained.

    Each `tir_file` is uploaded to the tyre library and replaced by its `tir_sha256`; each CSV
    table reference is replaced by the table it names.
    """
    from cornerlab.setup import parse_setup

    body: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    parsed = parse_setup(body, base_dir=path.parent).model_dump(mode="json")
    body = _inline_csv_tables(body, parsed)
    tyres = body.get("tyres") or {}
    for position in store.TYRE_POSITIONS:
        spec = tyres.get(position)
        if isinstance(spec, dict) and "tir_file" in spec:
            tir_path = (path.parent / spec.pop("tir_file")).resolve()
            # The file's bytes: for a UTF-8 file the library hash equals the command line's.
            tyre, _ = store.store_tyre(session, tir_path.read_bytes(), tir_path.name, author=AUTHOR)
            spec["tir_sha256"] = tyre.sha256
    return body


def load_examples(session: Session, setups_dir: Path) -> list[int]:
    """Store every `*.json` setup in `setups_dir` when the database has no setup yet.

    Returns the new setup ids (none when the database already had setups).
    """
    if count_rows(session, Setup) > 0:
        return []
    ids: list[int] = []
    for path in sorted(setups_dir.glob("*.json")):
        body = library_body(path, session)
        setup = store.create_setup(
            session, body, author=AUTHOR, note=f"reference setup loaded from {path.name}"
        )
        ids.append(setup.id)
        log.info("loaded %s as setup %d", path.name, setup.id)
    return ids
