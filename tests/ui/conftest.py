"""Fixtures of the browser tests: a live ``stribeck serve`` on 127.0.0.1 and Debian's chromium,
driven by Playwright for Python (Playwright's own browser builds are not used: ``executable_path``
points at the system binary, which ``make test`` installs with apt-get when it is missing).

Every page runs in a context that lets requests reach the live server only: anything else (a CDN,
a web font) is aborted and recorded in ``page.offsite``, so a test can prove the page works
air-gapped. Console errors and uncaught exceptions are recorded in ``page.console_errors``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from playwright.sync_api import sync_playwright

from tests.reliability.server import REPO, LocalServer

#: Screenshots and other files a run leaves for people to look at (gitignored).
ARTIFACTS = Path(os.environ.get("STRIBECK_TEST_ARTIFACTS", REPO / "tmp" / "artifacts"))


def chromium_executable() -> str:
    path = os.environ.get("STRIBECK_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(path).exists():
        raise RuntimeError(f"no chromium at {path}: `make test` installs it (apt-get install chromium)")
    return path


@pytest.fixture(scope="session")
def ui_server(tmp_path_factory):
    # Its own job store: the page's compares and sweeps are queued jobs.
    with LocalServer({"STRIBECK_DATA_DIR": str(tmp_path_factory.mktemp("ui-data"))}) as server:
        yield server


@pytest.fixture(scope="session")
def browser():
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium_executable(), headless=True)
        yield browser
        browser.close()


@pytest.fixture
def page(browser, ui_server):
    context = browser.new_context(viewport={"width": 1280, "height": 900}, accept_downloads=True)
    offsite: list[str] = []

    def only_the_server(route):
        if route.request.url.startswith(ui_server.url + "/"):
            route.continue_()
        else:
            offsite.append(route.request.url)
            route.abort()

    context.route("**/*", only_the_server)
    page = context.new_page()
    page.offsite = offsite
    page.console_errors = []
    page.on("console", lambda message: message.type == "error" and page.console_errors.append(message.text))
    page.on("pageerror", lambda error: page.console_errors.append(f"uncaught: {error}"))
    page.set_default_timeout(120_000)
    yield page
    context.close()


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS
