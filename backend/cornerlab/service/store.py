"""Storage logic behind the thin routes: setups and their revisions, tyre files, results.

Setup bodies are checked here exactly as the command line checks a setup file
(`cornerlab.setup.parse_setup` then `to_vehicle`), with tyre files taken from the library by
sha256. Errors are raised as `InvalidInputError` whose `loc` is the field's path in the body.
"""

from __future__ import annotations

import copy
import hashlib
import json
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError
from sqlalchemy import Select, func, select, update
from sqlalchemy.orm import Session

from cornerlab.service.errors import ConflictError, InvalidInputError, NotFoundError
from cornerlab.service.models import (
    Job,
    Result,
    Setup,
    SetupRevision,
    SetupRevisionTyre,
    Track,
    Tyre,
    utcnow,
)

TYRE_POSITIONS = ("front", "rear")
MAX_FILENAME = 255
"""Longest tyre file name kept [characters] (what file systems allow)."""
SETUP_LOC = ("body", "setup")


def page(session: Session, query: Select[Any], limit: int, offset: int) -> tuple[list[Any], int]:
    """One page of a query's rows and the number of rows of all pages."""
    total = session.scalar(select(func.count()).select_from(query.order_by(None).subquery()))
    return list(session.scalars(query.limit(limit).offset(offset))), int(total or 0)


# --- setups -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class CheckedSetup:
    """A setup body that passed every check, with what the database records about it."""

    body: dict[str, Any]
    name: str
    sha256: str
    tyre_sha256: dict[str, str]
    warnings: list[dict[str, Any]]
    """Plausibility warnings (`cornerlab.setup.plausibility`), locations inside the body."""
    sheet: dict[str, Any]
    """Derived values (`cornerlab.setup.sheet.setup_sheet`)."""


def _json_loc(loc: Sequence[str | int]) -> list[str | int]:
    """A pydantic error location as a path in the JSON: without the tyre-model union tag."""
    from cornerlab.setup.errors import TYRE_MODEL_TAGS

    return [
        item
        for k, item in enumerate(loc)
        if not (
            item in TYRE_MODEL_TAGS
            and k >= 2
            and loc[k - 2] == "tyres"
            and loc[k - 1] in TYRE_POSITIONS
        )
    ]


def _pydantic_errors(exc: ValidationError, prefix: Sequence[str]) -> list[dict[str, Any]]:
    return [
        {"loc": [*prefix, *_json_loc(err["loc"])], "msg": err["msg"], "type": err["type"]}
        for err in exc.errors(include_url=False)
    ]


def _tyre_references(session: Session, body: dict[str, Any]) -> dict[str, str]:
    """Axle -> sha256 of each library tyre file the body uses; file paths are refused."""
    tyres = body.get("tyres")
    refs: dict[str, str] = {}
    if not isinstance(tyres, dict):
        return refs
    for position in TYRE_POSITIONS:
        spec = tyres.get(position)
        if not isinstance(spec, dict):
            continue
        loc = (*SETUP_LOC, "tyres", position)
        if "tir_file" in spec:
            raise InvalidInputError.single(
                (*loc, "tir_file"),
                "the service reads tyre files from its library only: upload the .tir file to "
                "POST /api/tyres and give its tir_sha256 instead of tir_file",
            )
        sha = spec.get("tir_sha256")
        if sha is None:
            continue
        if not isinstance(sha, str) or session.get(Tyre, sha.lower()) is None:
            raise InvalidInputError.single(
                (*loc, "tir_sha256"),
                f"no tyre file with sha256 {sha!r} in the library (upload it to POST /api/tyres)",
            )
        refs[position] = sha.lower()
    return refs


def tyre_texts(session: Session, hashes: Sequence[str]) -> dict[str, str]:
    """The text of each stored tyre file, by sha256."""
    rows = session.scalars(select(Tyre).where(Tyre.sha256.in_(list(hashes)))).all()
    return {row.sha256: row.text for row in rows}


def check_setup(session: Session, body: dict[str, Any]) -> CheckedSetup:
    """Check a setup body as the command line does; `InvalidInputError` names the field."""
    from cornerlab.setup import SetupError, parse_setup, setup_sha256, to_vehicle
    from cornerlab.setup.sheet import setup_sheet

    try:
        setup = parse_setup(body)
    except ValidationError as exc:
        raise InvalidInputError(_pydantic_errors(exc, SETUP_LOC)) from exc
    refs = _tyre_references(session, body)
    texts = tyre_texts(session, list(refs.values()))

    def tyre_text(sha256: str) -> str:
        return texts[sha256.lower()]  # KeyError: to_vehicle reports the field

    try:
        vehicle = to_vehicle(setup, tyre_text=tyre_text)
    except SetupError as exc:
        field = str(getattr(exc, "field", "") or "")
        loc = [*SETUP_LOC, *[p for p in field.split(".") if p]]
        raise InvalidInputError([{"loc": loc, "msg": str(exc), "type": "value_error"}]) from exc
    except (ValueError, TypeError, ArithmeticError) as exc:
        # A combination the schema let through but the vehicle model cannot take: still the
        # client's input, so a 422 rather than a 500.
        raise InvalidInputError.single(SETUP_LOC, f"cannot build a vehicle: {exc}") from exc
    sheet = setup_sheet(setup, vehicle)
    return CheckedSetup(
        body=copy.deepcopy(body),
        name=str(getattr(setup, "name", None) or body.get("name") or "unnamed"),
        sha256=setup_sha256(setup),
        tyre_sha256=refs,
        warnings=sheet["warnings"],
        sheet=sheet,
    )


def _add_revision(
    session: Session,
    setup: Setup,
    checked: CheckedSetup,
    *,
    revision: int,
    parent: int | None,
    based_on: int | None,
    author: str,
    note: str,
) -> SetupRevision:
    row = SetupRevision(
        setup_id=setup.id,
        revision=revision,
        parent_revision=parent,
        based_on_revision=based_on,
        author=author,
        note=note,
        created_at=utcnow(),
        name=checked.name,
        sha256=checked.sha256,
        body=checked.body,
    )
    session.add(row)
    session.flush()
    for position, sha in checked.tyre_sha256.items():
        session.add(SetupRevisionTyre(setup_revision_id=row.id, position=position, tyre_sha256=sha))
    setup.latest_revision = revision
    setup.name = checked.name
    session.flush()
    session.refresh(row)
    return row


@dataclass(frozen=True)
class SetupRecord:
    """How a setup is filed in the library (not physics): car, event, session, tags."""

    car: str = ""
    event: str = ""
    session: str = ""
    tags: tuple[str, ...] = ()


def normalise_tags(tags: Sequence[str]) -> list[str]:
    """Tags without a leading `#` or surrounding blanks, empty ones dropped, first of each kept."""
    out: list[str] = []
    for tag in tags:
        text = tag.strip().lstrip("#").strip()
        if text and text not in out:
            out.append(text)
    return out


def create_setup(
    session: Session,
    body: dict[str, Any],
    *,
    author: str,
    note: str,
    record: SetupRecord | None = None,
    source: tuple[int, int] | None = None,
) -> Setup:
    """A new setup with `body` as revision 1; `source` is the (setup id, revision) it copies."""
    checked = check_setup(session, body)
    if source is not None:
        get_revision(session, *source)  # NotFoundError names what is missing
    record = record or SetupRecord()
    setup = Setup(
        name=checked.name,
        author=author,
        created_at=utcnow(),
        latest_revision=1,
        car=record.car,
        event=record.event,
        session_name=record.session,
        tags=normalise_tags(record.tags),
        source_setup_id=source[0] if source else None,
        source_revision=source[1] if source else None,
    )
    session.add(setup)
    session.flush()
    _add_revision(
        session,
        setup,
        checked,
        revision=1,
        parent=None,
        based_on=None,
        author=author,
        note=note,
    )
    return setup


def update_record(
    session: Session,
    setup_id: int,
    *,
    car: str | None = None,
    event: str | None = None,
    session_name: str | None = None,
    tags: Sequence[str] | None = None,
) -> Setup:
    """Change how a setup is filed; None leaves a field as it is. Makes no revision."""
    setup = get_setup(session, setup_id)
    if car is not None:
        setup.car = car.strip()
    if event is not None:
        setup.event = event.strip()
    if session_name is not None:
        setup.session_name = session_name.strip()
    if tags is not None:
        setup.tags = normalise_tags(tags)
    session.flush()
    return setup


def lock_setup(session: Session, setup_id: int) -> Setup:
    """Setup `setup_id` with the database's write lock on it, held until the session ends.

    A no-op UPDATE is the first statement of the transaction: PostgreSQL locks the row, SQLite
    (which ignores SELECT ... FOR UPDATE) takes its database write lock, so a second writer
    waits here (up to the busy timeout) and then reads the first one's revision.
    """
    locked = session.execute(
        update(Setup)
        .where(Setup.id == setup_id)
        .values(latest_revision=Setup.latest_revision)
        .execution_options(synchronize_session=False)
    )
    if not locked.rowcount:  # type: ignore[attr-defined]
        raise NotFoundError(f"setup {setup_id} not found", ("path", "setup_id"))
    setup = session.get(Setup, setup_id, populate_existing=True)
    assert setup is not None
    return setup


def add_revision(
    session: Session,
    setup_id: int,
    body: dict[str, Any],
    *,
    author: str,
    note: str,
    based_on: int | None = None,
    parent_revision: int | None = None,
) -> tuple[SetupRevision, bool]:
    """A new revision on top of the latest one of setup `setup_id`, and True; or, when the body
    is the latest revision's setup (same canonical sha256), that revision and False: nothing new
    is stored.

    `based_on` is the revision the body was edited from (default: the latest).

    Writers of one setup are serialised (`lock_setup`). `parent_revision`, when given, is the
    revision the edit was made on top of: once another revision has been stored on top of it,
    the edit is a `ConflictError` (409) and nothing is stored.
    """
    current = get_setup(session, setup_id).latest_revision
    if based_on is not None and not 1 <= based_on <= current:
        raise InvalidInputError.single(
            ("body", "based_on_revision"),
            f"based_on_revision must be an existing revision in [1, {current}] (got {based_on})",
        )
    # The expensive check runs before the lock, so writers wait only for each other's insert.
    checked = check_setup(session, body)
    setup = lock_setup(session, setup_id)
    latest = setup.latest_revision
    parent = get_revision(session, setup_id, latest)
    if parent.sha256 == checked.sha256:
        return parent, False
    if parent_revision is not None:
        loc = ("body", "parent_revision")
        if parent_revision > latest:
            raise InvalidInputError.single(
                loc,
                f"must be an existing revision of setup {setup_id}, at most {latest} "
                f"(got {parent_revision})",
            )
        if parent_revision != latest:
            raise ConflictError(
                f"the edit was made on revision {parent_revision}, but revision {latest} is the "
                f"latest of setup {setup_id} now: fetch it, apply the edit there and send "
                f"parent_revision {latest}",
                loc,
            )
    row = _add_revision(
        session,
        setup,
        checked,
        revision=latest + 1,
        parent=latest,
        based_on=latest if based_on is None else based_on,
        author=author,
        note=note,
    )
    return row, True


def revert(
    session: Session, setup_id: int, revision: int, *, author: str, note: str
) -> tuple[SetupRevision, bool]:
    """A new revision whose body is revision `revision`'s (history is never rewritten), and
    True; the latest revision and False when it already has that body."""
    old = get_revision(session, setup_id, revision)
    return add_revision(
        session,
        setup_id,
        copy.deepcopy(old.body),
        author=author,
        note=note or f"revert to r{revision}",
        based_on=revision,
    )


def get_setup(session: Session, setup_id: int) -> Setup:
    setup = session.get(Setup, setup_id)
    if setup is None:
        raise NotFoundError(f"setup {setup_id} not found")
    return setup


def get_revision(session: Session, setup_id: int, revision: int | None = None) -> SetupRevision:
    """Revision `revision` of a setup (the latest when None)."""
    setup = get_setup(session, setup_id)
    number = setup.latest_revision if revision is None else revision
    row = session.scalar(
        select(SetupRevision).where(
            SetupRevision.setup_id == setup_id, SetupRevision.revision == number
        )
    )
    if row is None:
        raise NotFoundError(f"revision {number} of setup {setup_id} not found")
    return row


@dataclass(frozen=True)
class SetupFilter:
    """Library filters: exact car, event, session and tag; `text` anywhere (case-insensitive)
    in the name, car, event, session, tags or the latest revision's notes."""

    include_archived: bool = False
    car: str | None = None
    event: str | None = None
    session: str | None = None
    tag: str | None = None
    text: str | None = None


def _matches(setup: Setup, latest: SetupRevision | None, where: SetupFilter) -> bool:
    tags = list(setup.tags or [])
    notes = str((latest.body if latest is not None else {}).get("notes") or "")
    if where.tag is not None and where.tag.strip().lstrip("#") not in tags:
        return False
    if where.text:
        needle = where.text.strip().lower()
        haystack = [setup.name, setup.car, setup.event, setup.session_name, notes, *tags]
        return any(needle in str(value).lower() for value in haystack)
    return True


def list_setups(
    session: Session,
    *,
    include_archived: bool = False,
    where: SetupFilter | None = None,
    limit: int | None = None,
    offset: int = 0,
) -> tuple[list[tuple[Setup, SetupRevision | None]], int]:
    """Setups (oldest first) with their latest revision, one page of them, and how many match."""
    where = where or SetupFilter(include_archived=include_archived)
    query = (
        select(Setup, SetupRevision)
        .outerjoin(
            SetupRevision,
            (SetupRevision.setup_id == Setup.id)
            & (SetupRevision.revision == Setup.latest_revision),
        )
        .order_by(Setup.id)
    )
    if not (where.include_archived or include_archived):
        query = query.where(Setup.archived.is_(False))
    for column, value in (
        (Setup.car, where.car),
        (Setup.event, where.event),
        (Setup.session_name, where.session),
    ):
        if value is not None:
            query = query.where(column == value.strip())
    rows: list[tuple[Setup, SetupRevision | None]] = [
        (setup, latest)
        for setup, latest in session.execute(query).tuples()
        if _matches(setup, latest, where)
    ]
    chosen = rows[offset:] if limit is None else rows[offset : offset + limit]
    return chosen, len(rows)


def list_revisions(
    session: Session, setup_id: int, *, limit: int, offset: int
) -> tuple[list[SetupRevision], int]:
    get_setup(session, setup_id)
    query = (
        select(SetupRevision)
        .where(SetupRevision.setup_id == setup_id)
        .order_by(SetupRevision.revision)
    )
    return page(session, query, limit, offset)


def set_archived(session: Session, setup_id: int, archived: bool) -> Setup:
    """Archive (hide from the listing) or restore a setup; nothing is ever deleted."""
    setup = get_setup(session, setup_id)
    setup.archived = archived
    setup.archived_at = utcnow() if archived else None
    session.flush()
    return setup


def revision_tyres(revision: SetupRevision) -> dict[str, str]:
    return {link.position: link.tyre_sha256 for link in revision.tyres}


# --- tyres ------------------------------------------------------------------------------------


def decode_tyre_file(data: bytes) -> tuple[str, str]:
    """(text, encoding) of an uploaded .tir file: UTF-8, else Latin-1 (old files); encoding the
    text with that encoding gives `data` back exactly."""
    try:
        return data.decode("utf-8"), "utf-8"
    except UnicodeDecodeError:
        return data.decode("latin-1"), "latin-1"


def tyre_file_bytes(tyre: Tyre) -> bytes:
    """A stored tyre file exactly as it was uploaded."""
    return tyre.text.encode(tyre.encoding or "utf-8")


def check_tyre_text(text: str, filename: str) -> int | None:
    """Parse a .tir file as the solver will; return its FITTYP. Raise `InvalidInputError`."""
    from cornerlab.tyre import MagicFormulaTyre

    try:
        tyre = MagicFormulaTyre.from_text(text, source=filename)
    except (ValueError, KeyError, TypeError) as exc:
        raise InvalidInputError.single(("body", "file"), f"not a usable .tir file: {exc}") from exc
    fittyp = getattr(tyre, "fittyp", None)
    if fittyp is None:
        fittyp = getattr(getattr(tyre, "params", None), "fittyp", None)
    return int(fittyp) if isinstance(fittyp, int | float) else None


def store_tyre(session: Session, data: bytes, filename: str, *, author: str) -> tuple[Tyre, bool]:
    """Store a tyre file once under the sha256 of its bytes; return it and whether it was new.

    The file is parsed as the solver will read it first (`InvalidInputError` at `body.file`,
    naming the key and line of a bad value such as `nan`); it is kept so that it is served
    back byte for byte (`tyre_file_bytes`).
    """
    if len(filename) > MAX_FILENAME:
        raise InvalidInputError.single(
            ("body", "file"),
            f"the file name must be at most {MAX_FILENAME} characters (got {len(filename)})",
        )
    sha = hashlib.sha256(data).hexdigest()
    existing = session.get(Tyre, sha)
    if existing is not None:
        return existing, False
    text, encoding = decode_tyre_file(data)
    if not text.strip():
        raise InvalidInputError.single(("body", "file"), "the tyre file is empty")
    fittyp = check_tyre_text(text, filename)
    tyre = Tyre(
        sha256=sha,
        filename=filename,
        size_bytes=len(data),
        fittyp=fittyp,
        author=author,
        created_at=utcnow(),
        text=text,
        encoding=encoding,
    )
    session.add(tyre)
    session.flush()
    return tyre, True


def get_tyre(session: Session, sha256: str) -> Tyre:
    tyre = session.get(Tyre, sha256.lower())
    if tyre is None:
        raise NotFoundError(f"tyre {sha256} not found")
    return tyre


def list_tyres(session: Session, *, limit: int, offset: int) -> tuple[list[Tyre], int]:
    return page(session, select(Tyre).order_by(Tyre.created_at, Tyre.sha256), limit, offset)


# --- tracks -----------------------------------------------------------------------------------

TRACK_FILE_LOC = ("body", "file")


def read_track_file(text: str, filename: str, name: str | None = None) -> Any:
    """The track of a file's text as a lap reads it (`cornerlab.track.parse_track`), closed
    when it closes (a circuit), else open; `InvalidInputError` at `body.file` naming the file,
    line and column of the first problem."""
    from cornerlab.track import TrackError, parse_track

    body = text.removeprefix("\ufeff")  # as `cornerlab track` reads a file (utf-8-sig)
    try:
        closed = parse_track(body, path=filename, name=name)
    except TrackError:
        pass  # e.g. a centreline that does not close: read it as an open path
    else:
        # A closed track turns through ±360°; one that does not is an open path.
        if not any("turns through ±360°" in w for w in closed.warnings):
            return closed
    try:
        return parse_track(body, path=filename, name=name, closed=False)
    except TrackError as exc:
        raise InvalidInputError.single(TRACK_FILE_LOC, str(exc), "track_error") from exc


def store_track(
    session: Session, data: bytes, filename: str, *, name: str | None, author: str
) -> tuple[Track, bool]:
    """Store a track file once under the sha256 of its bytes; return it and whether it was new.

    The file must be UTF-8 text of one of SPEC §8's forms; it is read as a lap will read it
    first (`read_track_file`) and kept byte for byte."""
    from cornerlab.track import corners, track_json

    sha = hashlib.sha256(data).hexdigest()
    existing = session.get(Track, sha)
    if existing is not None:
        return existing, False
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InvalidInputError.single(
            TRACK_FILE_LOC,
            f"{filename}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x}): save the file "
            "as UTF-8",
            "track_error",
        ) from exc
    if not text.strip():
        raise InvalidInputError.single(TRACK_FILE_LOC, f"{filename}: the track file is empty")
    clean = (name or "").strip() or None
    summary: dict[str, Any] | None
    try:
        track = read_track_file(text, filename, clean)
        summary = {**track_json(track), "corners": len(corners(track))}
    except InvalidInputError as exc:
        # Not a track: a measured lap (distance or time, speed) is stored for lap comparisons.
        summary = _measured_summary(text, filename, clean)
        if summary is None:
            raise exc from None
    row = Track(
        sha256=sha,
        filename=filename[:300],
        name=str(summary["name"])[:200],
        form=str(summary["form"]),
        length_m=float(summary["length_m"]),
        closed=bool(summary["closed"]),
        corners=int(summary["corners"]),
        tightest_radius_m=summary["tightest_radius_m"],
        size_bytes=len(data),
        author=author,
        created_at=utcnow(),
        text=text,
    )
    session.add(row)
    session.flush()
    return row, True


def _measured_summary(text: str, filename: str, name: str | None) -> dict[str, Any] | None:
    """What the library records of a measured lap (`form` `measured`), or None if it is not
    one either."""
    from pathlib import PurePath

    from cornerlab.lap_compare import parse_measured_lap
    from cornerlab.track import TrackError

    try:
        lap = parse_measured_lap(text.removeprefix("\ufeff"), path=filename)
    except TrackError:
        return None
    return {
        "name": name or PurePath(filename).stem,
        "form": "measured",
        "length_m": float(lap.distance[-1]),
        "closed": False,
        "corners": 0,
        "tightest_radius_m": None,
    }


def get_track(session: Session, sha256: str) -> Track:
    track = session.get(Track, sha256.lower())
    if track is None:
        raise NotFoundError(f"track {sha256} not found")
    return track


def list_tracks(session: Session, *, limit: int, offset: int) -> tuple[list[Track], int]:
    return page(session, select(Track).order_by(Track.created_at, Track.sha256), limit, offset)


def track_texts(session: Session, hashes: Sequence[str]) -> dict[str, str]:
    """The text of each stored track file, by sha256 (unknown hashes are left out)."""
    wanted = [h.lower() for h in hashes]
    rows = session.scalars(select(Track).where(Track.sha256.in_(wanted))).all()
    return {row.sha256: row.text for row in rows}


# --- results ----------------------------------------------------------------------------------


def result_bytes(result: Result) -> bytes:
    """The stored result JSON, as the UTF-8 bytes it was written with."""
    return zlib.decompress(result.body_zlib)


def result_body(result: Result) -> dict[str, Any]:
    body: dict[str, Any] = json.loads(result_bytes(result))
    return body


def list_jobs(
    session: Session, *, setup_id: int | None, status: str | None, limit: int, offset: int
) -> tuple[list[Job], int]:
    """Jobs newest first, optionally of one setup or in one status."""
    query = select(Job).order_by(Job.id.desc())
    if setup_id is not None:
        query = query.join(SetupRevision).where(SetupRevision.setup_id == setup_id)
    if status is not None:
        query = query.where(Job.status == status)
    return page(session, query, limit, offset)


def list_results(
    session: Session, *, setup_id: int | None, kind: str | None, limit: int, offset: int
) -> tuple[list[Result], int]:
    """Stored results newest first, optionally of one setup or of one kind."""
    query = select(Result).order_by(Result.id.desc())
    if setup_id is not None:
        query = query.join(SetupRevision).where(SetupRevision.setup_id == setup_id)
    if kind is not None:
        query = query.where(Result.kind == kind)
    return page(session, query, limit, offset)


def get_job(session: Session, job_id: int) -> Job:
    job = session.get(Job, job_id)
    if job is None:
        raise NotFoundError(f"job {job_id} not found")
    return job


def get_result(session: Session, result_id: int) -> Result:
    result = session.get(Result, result_id)
    if result is None:
        raise NotFoundError(f"result {result_id} not found")
    return result
