"""Running the app under uvicorn (kept here so the command-line layer imports no web server)."""

from __future__ import annotations

import uvicorn

from cornerlab.service.app import create_app
from cornerlab.service.settings import Settings


def run_server(settings: Settings, host: str, port: int) -> None:
    """Serve the dashboard and REST API until interrupted."""
    uvicorn.run(create_app(settings), host=host, port=port, log_level="info")
