"""The FastAPI application: REST under `/api`, OpenAPI at `/docs`, the dashboard at `/`."""

from __future__ import annotations

import logging
import multiprocessing
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from multiprocessing import forkserver
from typing import Any

from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from cornerlab import SOLVER_VERSION
from cornerlab.service.db import make_engine, make_session_factory
from cornerlab.service.errors import AuthenticationError, InvalidInputError, ServiceError
from cornerlab.service.jobs import JobFunction, execute
from cornerlab.service.routes import api_router
from cornerlab.service.runner import Runner, make_runner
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
            {"detail": f"request body larger than {self.max_bytes} bytes"}, status_code=413
        )
        await response(scope, receive, send)


def _warm_up(runner: Runner) -> None:
    """Start the local pool's forkserver now, in the background, so it imports numpy, scipy and
    the solver before the first job rather than during it (issue 15: the first job after start
    was several times slower than the next)."""
    if runner.name == "local" and "forkserver" in multiprocessing.get_all_start_methods():
        threading.Thread(target=forkserver.ensure_running, name="warm-up", daemon=True).start()


def _service_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ServiceError)
    if isinstance(exc, InvalidInputError):
        return JSONResponse({"detail": exc.errors}, status_code=422)
    headers = {"WWW-Authenticate": "Bearer"} if isinstance(exc, AuthenticationError) else None
    return JSONResponse({"detail": str(exc)}, status_code=exc.status_code, headers=headers)


SWAGGER_UI_ASSETS = "/vendor/swagger-ui"
"""Where the vendored swagger-ui-dist files are served (frontend/vendor/swagger-ui/)."""


def _offline_docs(app: FastAPI) -> None:
    """Swagger UI at `/docs` from the vendored files, so it works without internet access."""
    oauth2_redirect = "/docs/oauth2-redirect"

    @app.get("/docs", include_in_schema=False)
    def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url or "/openapi.json",
            title=f"{app.title} API",
            swagger_js_url=f"{SWAGGER_UI_ASSETS}/swagger-ui-bundle.js",
            swagger_css_url=f"{SWAGGER_UI_ASSETS}/swagger-ui.css",
            swagger_favicon_url=f"{SWAGGER_UI_ASSETS}/favicon-32x32.png",
            oauth2_redirect_url=oauth2_redirect,
            # The default online validator would fetch a badge from validator.swagger.io.
            swagger_ui_parameters={"validatorUrl": None},
        )

    @app.get(oauth2_redirect, include_in_schema=False)
    def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()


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
    app.include_router(api_router)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    frontend = settings.frontend_dir
    if frontend.is_dir():
        app.mount("/", StaticFiles(directory=frontend, html=True), name="frontend")
    return app


def app_factory() -> Any:
    """`uvicorn --factory cornerlab.service.app:app_factory` entry point."""
    return create_app()
