"""The FastAPI application: REST under `/api`, OpenAPI at `/docs`, the dashboard at `/`."""

from __future__ import annotations

import logging
import multiprocessing
import re
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from multiprocessing import forkserver
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import IntegrityError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import HTMLResponse, JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from cornerlab import SOLVER_VERSION
from cornerlab.service.db import make_engine, make_session_factory
from cornerlab.service.errors import STATUS_TYPES, AuthenticationError, ServiceError, error_body
from cornerlab.service.events import JobEvents
from cornerlab.service.jobs import JobFunction, execute
from cornerlab.service.routes import api_router
from cornerlab.service.runner import Runner, make_runner
from cornerlab.service.security import (
    SAFE_METHODS,
    CrossSiteWriteRefusal,
    SecurityHeaders,
    policy_allowing_inline_scripts,
)
from cornerlab.service.settings import Settings, get_settings
from cornerlab.service.supervisor import Supervisor

log = logging.getLogger("cornerlab.service")


class BodySizeLimit:
    """Answer 413 to a request whose body is larger than `max_bytes`, before the route runs.

    Checks Content-Length when given and counts the bytes of chunked bodies as they arrive.
    """

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        length = headers.get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            await self._reject(scope, receive, send)
            return
        # Buffer the body up to the limit so a chunked upload cannot bypass it.
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await self._reject(scope, receive, send)
                return
            chunks.append(chunk)
            more = bool(message.get("more_body", False))
        body = b"".join(chunks)
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _reject(self, scope: Scope, receive: Receive, send: Send) -> None:
        response = JSONResponse(
            error_body(["body"], f"request body larger than {self.max_bytes} bytes", "too_large"),
            status_code=413,
        )
        await response(scope, receive, send)


def _warm_up(runner: Runner) -> None:
    """Start the local pool's forkserver now, in the background, so it imports numpy, scipy and
    the solver before the first job rather than during it (issue 15: the first job after start
    was several times slower than the next)."""
    if runner.name == "local" and "forkserver" in multiprocessing.get_all_start_methods():
        threading.Thread(target=forkserver.ensure_running, name="warm-up", daemon=True).start()


# --- one body for every 4xx: {"detail": [{"loc", "msg", "type"}]} -------------------------------


def _service_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ServiceError)
    headers = {"WWW-Authenticate": "Bearer"} if isinstance(exc, AuthenticationError) else None
    return JSONResponse({"detail": exc.errors}, status_code=exc.status_code, headers=headers)


def _validation_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    detail = [{"loc": list(e["loc"]), "msg": e["msg"], "type": e["type"]} for e in exc.errors()]
    return JSONResponse({"detail": detail}, status_code=422)


def _integrity_error(_request: Request, exc: Exception) -> JSONResponse:
    # A write the database refused for a constraint another writer got to first (the routes
    # serialise the writers they know of; this is the backstop): the client's request conflicts
    # with the current state, it may retry, and the error is not the server's.
    log.warning("write refused by a database constraint: %s", exc)
    return JSONResponse(
        error_body(
            [], "the write conflicts with another one made at the same time: retry", "conflict"
        ),
        status_code=409,
    )


def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    headers = dict(exc.headers or {})
    if exc.status_code == 405 and "Allow" not in headers:
        # The static dashboard (the only other source of a 405) serves GET and HEAD.
        headers["Allow"] = "GET, HEAD"
    kind = STATUS_TYPES.get(exc.status_code, "error")
    return JSONResponse(
        error_body([], str(exc.detail), kind), status_code=exc.status_code, headers=headers
    )


API_METHODS = ["GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"]


def _path_methods(app: FastAPI) -> list[tuple[re.Pattern[str], set[str]]]:
    """(path regex, methods) of every documented API path, from the app's OpenAPI."""
    table = getattr(app.state, "path_methods", None)
    if table is None:
        table = []
        for template, operations in app.openapi().get("paths", {}).items():
            pattern = re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(template))
            table.append((re.compile(f"^{pattern}$"), {m.upper() for m in operations}))
        app.state.path_methods = table
    return table


def _no_such_endpoint(request: Request) -> None:
    """Under `/api`, a path no route serves is a 404, a known path with another method a 405
    whose `Allow` lists every method of every route at that path (GET and POST of `/api/jobs`)."""
    path = request.scope["path"]
    allowed: set[str] = set()
    for pattern, methods in _path_methods(request.app):
        if pattern.match(path):
            allowed |= methods
    if allowed:
        listed = ", ".join(sorted(allowed))
        raise StarletteHTTPException(
            405,
            f"{request.method} is not allowed on {path} (allowed: {listed})",
            headers={"Allow": listed},
        )
    raise StarletteHTTPException(404, f"no endpoint {path}")


_ERROR_REF = {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorBody"}}}
_GENERIC_ERRORS = {
    "400": "Malformed request (e.g. a multipart body that cannot be parsed).",
    "422": "Bad input; each `detail[].loc` names the field or query parameter.",
}


def _document_errors(app: FastAPI) -> None:
    """Every operation documents its 4xx answers with the one error body: 400 and 422
    everywhere, 401 where a bearer token is taken, 403 on writes (cross-site refusal), 413
    where there is a body."""
    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        schema = build()
        for operations in schema.get("paths", {}).values():
            for method, operation in operations.items():
                responses = operation.setdefault("responses", {})
                if method.upper() not in SAFE_METHODS:
                    responses.setdefault(
                        "403",
                        {"description": "Sent by a browser page of another origin (`Origin`)."},
                    )
                for code, text in _GENERIC_ERRORS.items():
                    responses.setdefault(code, {"description": text})
                if operation.get("security"):
                    responses.setdefault(
                        "401", {"description": "A token is needed: `Authorization: Bearer`."}
                    )
                if "requestBody" in operation:
                    responses.setdefault(
                        "413", {"description": "Body larger than `CORNERLAB_MAX_BODY_BYTES`."}
                    )
                for code, response in responses.items():
                    if code.startswith("4"):
                        response["content"] = _ERROR_REF
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]


SWAGGER_UI_ASSETS = "/vendor/swagger-ui"
"""Where the vendored swagger-ui-dist files are served (frontend/vendor/swagger-ui/)."""


def _offline_docs(app: FastAPI) -> None:
    """Swagger UI at `/docs` from the vendored files, so it works without internet access."""
    oauth2_redirect = "/docs/oauth2-redirect"

    @app.get("/docs", include_in_schema=False)
    def swagger_ui() -> HTMLResponse:
        return _with_inline_scripts(
            get_swagger_ui_html(
                openapi_url=app.openapi_url or "/openapi.json",
                title=f"{app.title} API",
                swagger_js_url=f"{SWAGGER_UI_ASSETS}/swagger-ui-bundle.js",
                swagger_css_url=f"{SWAGGER_UI_ASSETS}/swagger-ui.css",
                swagger_favicon_url=f"{SWAGGER_UI_ASSETS}/favicon-32x32.png",
                oauth2_redirect_url=oauth2_redirect,
                # The default online validator would fetch a badge from validator.swagger.io.
                swagger_ui_parameters={"validatorUrl": None},
            )
        )

    @app.get(oauth2_redirect, include_in_schema=False)
    def swagger_ui_redirect() -> HTMLResponse:
        return _with_inline_scripts(get_swagger_ui_oauth2_redirect_html())


def _with_inline_scripts(page: HTMLResponse) -> HTMLResponse:
    """The generated Swagger UI pages start with an inline script: allow it by its hash only."""
    page.headers["Content-Security-Policy"] = policy_allowing_inline_scripts(
        bytes(page.body).decode()
    )
    return page


def create_app(
    settings: Settings | None = None,
    *,
    runner: Runner | None = None,
    job_function: JobFunction = execute,
) -> FastAPI:
    """The service app; its lifespan opens the database and runs the job supervisor.

    The database must already be migrated (`cornerlab serve` does it, or `alembic upgrade head`).
    """
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        engine = make_engine(settings.database_url, busy_timeout_ms=settings.sqlite_busy_timeout_ms)
        app.state.sessions = make_session_factory(engine)
        job_runner = runner or make_runner(
            dask_scheduler=settings.dask_scheduler,
            workers=settings.workers,
            job_function=job_function,
        )
        supervisor = Supervisor(
            app.state.sessions,
            job_runner,
            poll_interval_s=settings.poll_interval_s,
            progress_write_interval_s=settings.progress_write_interval_s,
            cancel_grace_s=settings.cancel_grace_s,
            events=JobEvents(max_per_client=settings.max_event_streams_per_client),
        )
        app.state.supervisor = supervisor
        supervisor.start()
        _warm_up(job_runner)
        log.info("cornerlab service up: runner %s, database %s", job_runner.name, engine.url)
        try:
            yield
        finally:
            supervisor.stop()
            engine.dispose()

    app = FastAPI(
        title="cornerlab",
        version=SOLVER_VERSION,
        summary="Steady-state cornering solver and setup library (SPEC §7).",
        lifespan=lifespan,
        # /docs is served from vendored files below; ReDoc would need a CDN, so it is off.
        docs_url=None,
        redoc_url=None,
    )
    _offline_docs(app)
    app.state.settings = settings
    app.add_exception_handler(ServiceError, _service_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(IntegrityError, _integrity_error)
    app.include_router(api_router)
    # After every API route, before the dashboard's catch-all mount.
    app.add_api_route(
        "/api/{path:path}",
        _no_such_endpoint,
        methods=API_METHODS,
        include_in_schema=False,
        name="no_such_endpoint",
    )
    _document_errors(app)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    # Added last, so they run first: a cross-site write is refused before its body is read.
    app.add_middleware(CrossSiteWriteRefusal, trusted_origins=settings.trusted_origins)
    app.add_middleware(SecurityHeaders)
    frontend = settings.frontend_dir
    if frontend.is_dir():
        app.mount("/", StaticFiles(directory=frontend, html=True), name="frontend")
    return app


def app_factory() -> Any:
    """`uvicorn --factory cornerlab.service.app:app_factory` entry point."""
    return create_app()
