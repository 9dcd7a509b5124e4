"""`/docs` is Swagger UI from vendored files: no external URL, every asset served."""

from __future__ import annotations

import asyncio
import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest
from fastapi import FastAPI

from cornerlab.service.app import SWAGGER_UI_ASSETS, create_app
from cornerlab.service.settings import Settings
from tests.service.conftest import REPO

VENDORED = REPO / "frontend" / "vendor" / "swagger-ui"
# Attribute URLs and the `url: '...'` of the Swagger UI configuration.
URL_PATTERN = re.compile(r"""(?:src|href)=["']([^"']+)["']|\burl:\s*["']([^"']+)["']""")


class Client:
    """GET requests straight into the ASGI app, without its lifespan: the docs need neither the
    database nor the supervisor."""

    def __init__(self, app: FastAPI) -> None:
        self.app = app

    def get(self, url: str) -> httpx.Response:
        async def fetch() -> httpx.Response:
            transport = httpx.ASGITransport(app=self.app)
            async with httpx.AsyncClient(transport=transport, base_url="http://test") as http:
                response = await http.get(url)
                await response.aread()
                return response

        # In a thread of its own: another test (Playwright's sync API) may leave an event loop
        # running in this one, and asyncio.run refuses to nest.
        with ThreadPoolExecutor(max_workers=1) as pool:
            return pool.submit(lambda: asyncio.run(fetch())).result()


@pytest.fixture
def client(tmp_path: Path) -> Client:
    settings = Settings(
        database_url=f"sqlite:///{tmp_path / 'unused.db'}", frontend_dir=REPO / "frontend"
    )
    return Client(create_app(settings))


def _urls(html: str) -> list[str]:
    return [a or b for a, b in URL_PATTERN.findall(html)]


def test_docs_reference_only_local_assets_and_they_load(client: Client) -> None:
    page = client.get("/docs")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    html = page.text
    # Nothing on the page points off the machine (a CDN, the online validator, a favicon).
    assert "http://" not in html and "https://" not in html and "//cdn" not in html
    assert '"validatorUrl": null' in html
    urls = _urls(html)
    assert f"{SWAGGER_UI_ASSETS}/swagger-ui-bundle.js" in urls
    assert f"{SWAGGER_UI_ASSETS}/swagger-ui.css" in urls
    assert "/openapi.json" in urls
    for url in urls:
        assert url.startswith("/") and not url.startswith("//"), url
        response = client.get(url)
        assert response.status_code == 200, url
        if url.startswith(SWAGGER_UI_ASSETS):
            # Served byte for byte from frontend/vendor/swagger-ui/.
            local = VENDORED / url.removeprefix(SWAGGER_UI_ASSETS + "/")
            assert response.content == local.read_bytes(), url
    bundle = client.get(f"{SWAGGER_UI_ASSETS}/swagger-ui-bundle.js")
    assert "javascript" in bundle.headers["content-type"]
    assert b"SwaggerUIBundle" in bundle.content
    assert "text/css" in client.get(f"{SWAGGER_UI_ASSETS}/swagger-ui.css").headers["content-type"]


def test_css_loads_nothing_remote_and_licence_is_vendored() -> None:
    css = (VENDORED / "swagger-ui.css").read_text(encoding="utf-8")
    remote = [u for u in re.findall(r"url\(([^)]*)\)", css) if "//" in u and "data:" not in u]
    assert remote == []
    assert "Apache License" in (VENDORED / "LICENSE").read_text(encoding="utf-8")


def test_oauth2_redirect_is_local_and_redoc_is_off(client: Client) -> None:
    redirect = client.get("/docs/oauth2-redirect")
    assert redirect.status_code == 200
    assert "https://" not in redirect.text and "http://" not in redirect.text
    # ReDoc would load its script from a CDN; it is not offered.
    assert client.get("/redoc").status_code == 404
    assert "/redoc" not in client.get("/openapi.json").json()["paths"]
