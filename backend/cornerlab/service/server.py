"""Running the app under uvicorn (kept here so the command-line layer imports no web server)."""

from __future__ import annotations

import socket

import uvicorn
from fastapi import FastAPI

from cornerlab.service.app import create_app
from cornerlab.service.settings import Settings


class _Server(uvicorn.Server):
    """uvicorn waits for open connections before it shuts the app down; event streams of
    running jobs would keep it waiting until their jobs end, so they are ended first."""

    def __init__(self, config: uvicorn.Config, app: FastAPI) -> None:
        super().__init__(config)
        self._app = app

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        supervisor = getattr(self._app.state, "supervisor", None)
        if supervisor is not None:
            supervisor.events.close()
        await super().shutdown(sockets)


def run_server(settings: Settings, host: str, port: int) -> None:
    """Serve the dashboard and REST API until interrupted."""
    app = create_app(settings)
    _Server(uvicorn.Config(app, host=host, port=port, log_level="info"), app).run()
