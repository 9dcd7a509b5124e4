"""Cross-site request refusal and the security headers of every answer (ASGI middleware).

A page on another site can make a browser send a simple form or multipart POST to a service on
the loopback address, token or not; browsers send `Origin` with every such request (and
`Sec-Fetch-Site`), so a write whose origin is not the service's own is refused with 403. Clients
that are not browsers (scripts, the command line, curl) send neither header and are not
affected. The dashboard's own requests carry its own origin.
"""

from __future__ import annotations

import base64
import hashlib
import re
from collections.abc import Iterable
from urllib.parse import urlsplit

from starlette.datastructures import Headers, MutableHeaders
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from cornerlab.service.errors import error_body

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
_DEFAULT_PORTS = {"http": "80", "https": "443"}


def _origin_netlocs(origin: str) -> set[str]:
    """`host[:port]` forms under which an origin's server is addressed (lower case)."""
    parts = urlsplit(origin.strip().lower())
    if parts.scheme not in _DEFAULT_PORTS or not parts.netloc:
        return set()
    try:
        port = parts.port
    except ValueError:  # a port that is not a number: no server of ours
        return set()
    netloc = parts.netloc
    default = _DEFAULT_PORTS[parts.scheme]
    if port is None:
        return {netloc, f"{netloc}:{default}"}
    if str(port) == default:
        return {netloc, netloc.removesuffix(f":{default}")}
    return {netloc}


class CrossSiteWriteRefusal:
    """Refuse (403) a request that is not GET, HEAD or OPTIONS when the browser says it comes
    from another origin.

    The service's own origin is the one of the `Host` the request was sent to; `trusted_origins`
    adds others (e.g. `https://cornerlab.example.com` behind a proxy that rewrites `Host`).
    `Origin: null` (sandboxed frames, `file:` pages) is not an origin and is refused. Without an
    `Origin`, `Sec-Fetch-Site` other than `same-origin` or `none` is refused too.
    """

    def __init__(self, app: ASGIApp, trusted_origins: Iterable[str] = ()) -> None:
        self.app = app
        self.trusted = {o.strip().lower().rstrip("/") for o in trusted_origins if o.strip()}

    def refusal(self, headers: Headers) -> str | None:
        """Why the request is refused, or None."""
        origin = headers.get("origin")
        if origin is not None:
            if origin.strip().lower().rstrip("/") in self.trusted:
                return None
            host = (headers.get("host") or "").strip().lower()
            if host and host in _origin_netlocs(origin):
                return None
            return (
                f"cross-site write refused: Origin {origin!r} is not this service's own "
                f"(http://{host or '?'}); add it to CORNERLAB_TRUSTED_ORIGINS if it is yours"
            )
        site = headers.get("sec-fetch-site")
        if site is not None and site.strip().lower() not in ("same-origin", "none"):
            return f"cross-site write refused: Sec-Fetch-Site is {site!r}"
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and scope["method"] not in SAFE_METHODS:
            headers = Headers(scope=scope)
            problem = self.refusal(headers)
            if problem is not None:
                loc = ["header", "Origin" if "origin" in headers else "Sec-Fetch-Site"]
                response = JSONResponse(error_body(loc, problem, "forbidden"), status_code=403)
                await response(scope, receive, send)
                return
        await self.app(scope, receive, send)


# --- security headers -----------------------------------------------------------------------

CONTENT_SECURITY_POLICY = "; ".join(
    [
        "default-src 'self'",
        # Scripts only from files of this origin: no inline script, no eval.
        "script-src 'self'",
        # Plotly sets inline styles on the elements it draws.
        "style-src 'self' 'unsafe-inline'",
        # Plotly's image export and the page's empty favicon are data:/blob: URLs.
        "img-src 'self' data: blob:",
        "connect-src 'self'",
        "object-src 'none'",
        "base-uri 'none'",
        "form-action 'self'",
        "frame-ancestors 'none'",
    ]
)
"""The policy of the dashboard and of every API answer."""

SECURITY_HEADERS = {
    "Content-Security-Policy": CONTENT_SECURITY_POLICY,
    "X-Content-Type-Options": "nosniff",
    # frame-ancestors for current browsers, X-Frame-Options for old ones: no framing at all.
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
}

_INLINE_SCRIPT = re.compile(r"<script>(.*?)</script>", re.DOTALL)


def policy_allowing_inline_scripts(html: str) -> str:
    """`CONTENT_SECURITY_POLICY` that also allows exactly the inline scripts of `html` by their
    sha256 (the generated Swagger UI page starts itself with one)."""
    hashes = [
        "'sha256-" + base64.b64encode(hashlib.sha256(body.encode()).digest()).decode() + "'"
        for body in _INLINE_SCRIPT.findall(html)
    ]
    return CONTENT_SECURITY_POLICY.replace(
        "script-src 'self'", " ".join(["script-src 'self'", *hashes])
    )


class SecurityHeaders:
    """Add `SECURITY_HEADERS` to every HTTP answer that does not set them itself."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for name, value in SECURITY_HEADERS.items():
                    if name not in headers:
                        headers[name] = value
            await send(message)

        await self.app(scope, receive, with_headers)
