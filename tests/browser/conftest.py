"""Fixtures of the browser tests: a real `cornerlab serve` and the system Chromium.

The service runs on a free loopback port with a fresh SQLite file and the three reference
setups loaded; Playwright drives `/usr/bin/chromium` (the Debian package, `make system-deps`),
never a browser it downloads itself.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Browser, ConsoleMessage, Page, Playwright, sync_playwright

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SCREENSHOTS = REPO / "test-output" / "screenshots"
# Generous: the first start migrates the database and loads three setups with their tyre files.
STARTUP_TIMEOUT_S = 60.0


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@dataclass
class ServedApp:
    """A running service: its base URL and a small JSON client for arranging test data."""

    url: str
    log: Path

    def get(self, path: str) -> Any:
        with urllib.request.urlopen(f"{self.url}{path}", timeout=30) as response:
            return json.loads(response.read())

    def post(self, path: str, body: dict[str, Any]) -> Any:
        request = urllib.request.Request(
            f"{self.url}{path}",
            data=json.dumps(body).encode(),
            headers={"Content-Type": "application/json"},
            method="POST",
        )
        with urllib.request.urlopen(request, timeout=30) as response:
            return json.loads(response.read())

    def setup_id(self, name: str) -> int:
        for row in self.get("/api/setups")["data"]:
            if row["name"] == name:
                return int(row["id"])
        raise AssertionError(f"no setup named {name!r} in the library")

    def wait_job(self, job_id: int, timeout_s: float = 120.0) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            job: dict[str, Any] = self.get(f"/api/jobs/{job_id}")
            if job["status"] in ("done", "failed", "cancelled"):
                return job
            time.sleep(0.2)
        raise AssertionError(f"job {job_id} did not finish within {timeout_s} s")


CORNERLAB = Path(sys.executable).with_name("cornerlab")
"""The console script installed beside this interpreter: what a user runs."""


@contextmanager
def serve(workdir: Path) -> Iterator[ServedApp]:
    """Run `cornerlab serve` on a free port over `workdir/cornerlab.db` until the block ends."""
    port = _free_port()
    log = workdir / "serve.log"
    command = [
        str(CORNERLAB),
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--database-url",
        _database_url(workdir),
        "--load-examples",
        str(REPO / "examples" / "setups"),
        # Two worker processes: "Run and compare" runs its two jobs side by side.
        "--workers",
        "2",
    ]
    with log.open("wb") as out:
        # Own process group, so teardown stops the server and its worker processes together.
        process = subprocess.Popen(
            command, cwd=workdir, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    try:
        while True:
            if process.poll() is not None:
                raise RuntimeError(f"cornerlab serve exited early:\n{log.read_text()}")
            try:
                with urllib.request.urlopen(f"{url}/api/health", timeout=2) as response:
                    if response.status == 200:
                        break
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"cornerlab serve not healthy after {STARTUP_TIMEOUT_S} s")
            time.sleep(0.2)
        yield ServedApp(url=url, log=log)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=5)


def _database_url(workdir: Path) -> str:
    return f"sqlite:///{workdir / 'cornerlab.db'}"


def create_token(workdir: Path, name: str) -> str:
    """`cornerlab token create` on the database of `serve(workdir)`; returns the token."""
    done = subprocess.run(
        [
            str(CORNERLAB),
            "token",
            "create",
            "--name",
            name,
            "--database-url",
            _database_url(workdir),
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    return done.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="session")
def served_app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServedApp]:
    with serve(tmp_path_factory.mktemp("served")) as app:
        yield app


@pytest.fixture(scope="session")
def playwright_instance() -> Iterator[Playwright]:
    with sync_playwright() as playwright:
        yield playwright


@pytest.fixture(scope="session")
def browser(playwright_instance: Playwright) -> Iterator[Browser]:
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install the Debian package with `make system-deps`")
    browser = playwright_instance.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
    yield browser
    browser.close()


@dataclass
class ConsoleLog:
    """Console errors and uncaught exceptions of a page; some tests expect a few (a 422)."""

    errors: list[str] = field(default_factory=list)
    expected: list[str] = field(default_factory=list)

    def unexpected(self) -> list[str]:
        return [e for e in self.errors if not any(x in e for x in self.expected)]


@pytest.fixture
def console() -> ConsoleLog:
    return ConsoleLog()


@pytest.fixture
def page(browser: Browser, served_app: ServedApp, console: ConsoleLog) -> Iterator[Page]:
    context = browser.new_context(
        viewport={"width": 1280, "height": 900}, base_url=served_app.url, accept_downloads=True
    )
    page = context.new_page()
    page.set_default_timeout(30_000)

    def on_console(message: ConsoleMessage) -> None:
        if message.type == "error":
            console.errors.append(f"console: {message.text}")

    page.on("console", on_console)
    page.on("pageerror", lambda error: console.errors.append(f"pageerror: {error}"))
    yield page
    context.close()
    assert console.unexpected() == [], "the dashboard logged errors to the console"


def screenshot(page: Page, name: str) -> Path:
    """Save a full-page screenshot under test-output/screenshots/ and return its path.

    Also checks the page fits the 1280 px viewport: nothing scrolls sideways.
    """
    width = page.evaluate("document.documentElement.scrollWidth")
    viewport = page.viewport_size
    assert viewport is not None and width <= viewport["width"], f"{name}: {width} px wide"
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path
