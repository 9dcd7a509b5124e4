"""HEAD answers: the headers a GET would send, without its body."""

from __future__ import annotations

from fastapi.responses import Response


def headers_only(response: Response) -> Response:
    """The same status and headers (Content-Length included), no body."""
    return Response(status_code=response.status_code, headers=dict(response.headers))
