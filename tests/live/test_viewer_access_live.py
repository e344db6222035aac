"""The viewer's access rule as a user meets it: ``swarmlab serve --preset``, its
printed watch and control links opened in headless Chromium (two browser
contexts: two people), screenshots of both kept in
``test-artifacts/viewer-watcher.png`` and ``test-artifacts/viewer-controller.png``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from tests.live.browser import ARTIFACTS, CHROMIUM, CHROMIUM_FLAGS, free_port

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("viewer-live")]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """The server and the two links it printed for its first session."""
    api_port, viewer_port = free_port(), free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--api-port", str(api_port), "--viewer-port", str(viewer_port),
         "--preset", "lab-two-rooms", "--speed", "5"],
        env={**os.environ, "SWARMLAB_FRAME_RATE": "10",  # fewer renders: software WebGL shares two cores
             "SWARMLAB_DATA_DIR": str(tmp_path_factory.mktemp("data"))},  # its own store, not ./data
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
    threading.Thread(target=read, daemon=True).start()
    base = f"http://127.0.0.1:{api_port}"
    deadline = time.monotonic() + 40
    links = None
    while time.monotonic() < deadline and proc.poll() is None:
        text = "".join(lines)
        watch = re.search(r"Swarm Lab viewer: (\S+/viewer/\w+/)\s", text)
        control = re.search(r"control link:\s+(\S+\?token=\S+)", text)
        if watch and control:
            try:
                if httpx.get(f"{base}/api/v1/healthz", timeout=1).status_code == 200:
                    links = (watch.group(1), control.group(1))
                    break
            except httpx.HTTPError:
                pass
        time.sleep(0.2)
    if links is None:
        proc.kill()
        pytest.fail(f"swarmlab serve printed no watch and control links:\n{''.join(lines)}")
    sid = links[0].rstrip("/").rsplit("/", 1)[1]
    yield base, sid, links[0].replace("localhost", "127.0.0.1"), links[1].replace("localhost", "127.0.0.1")
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()


def _open(browser, url: str, shot: Path | None = None):
    """A page in its own browser context (its own cookies: another person), connected, screenshot taken."""
    context = browser.new_context(viewport={"width": 1100, "height": 720})
    page = context.new_page()
    console: list[str] = []
    page.on("console", lambda m: console.append(m.text))
    page.goto(url)
    deadline = time.monotonic() + 30
    while not any(m.startswith("Connected!") for m in console) and time.monotonic() < deadline:
        page.wait_for_timeout(200)
    assert any(m.startswith("Connected!") for m in console), console[-10:]
    page.get_by_text("Download metrics CSV").wait_for(timeout=15_000)
    page.wait_for_timeout(1500)  # the scene, a few frames and the per-client panel
    if shot is not None:
        page.screenshot(path=str(shot))
    return context, page, console


def _until(predicate, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while not predicate() and time.monotonic() < end:
        time.sleep(0.1)
    return predicate()


def test_the_watch_link_shows_no_controls_and_the_control_link_does(served):
    base, sid, watch, control = served
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make test` installs Debian's chromium before the tests")
    from playwright.sync_api import sync_playwright

    ARTIFACTS.mkdir(exist_ok=True)
    api = f"{base}/api/v1/sessions/{sid}"
    token = control.split("?token=", 1)[1]
    port = base.rsplit(":", 1)[1]
    with sync_playwright() as p:
        # one rendering page at a time: software WebGL on two busy cores starves a second page's input
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS)
        try:
            context, watcher, console = _open(browser, watch, ARTIFACTS / "viewer-watcher.png")
            # the websocket URL drops the page's query: why the relay keeps the token in a cookie
            assert any(m.startswith(f"Connecting to: ws://127.0.0.1:{port}/viewer/{sid} ") for m in console), console

            for name in ("Pause", "Resume", "Reset", "Step", "Add robots", "Remove barrier door"):
                assert watcher.get_by_role("button", name=name).count() == 0, name
            assert watcher.get_by_role("button", name="Unlock").count() == 1
            assert watcher.get_by_text("Download metrics CSV").count() == 1
            assert token not in watcher.content()
            # the watcher types the token into its panel and gets the controls at once
            # (viser's text box has no id for its label: the first input after the label "Token")
            watcher.locator("xpath=//*[normalize-space(text())='Token']/following::input[1]").fill(token)
            watcher.wait_for_timeout(300)
            watcher.get_by_role("button", name="Unlock").click(timeout=20_000)
            watcher.get_by_role("button", name="Reset").wait_for(timeout=20_000)
            assert watcher.get_by_role("button", name="Unlock").count() == 0
            context.close()

            context, controller, _ = _open(browser, control, ARTIFACTS / "viewer-controller.png")
            assert controller.get_by_role("button", name="Pause").count() == 1
            assert controller.get_by_role("button", name="Reset").count() == 1
            assert controller.get_by_text("You control this session").count() == 1
            controller.get_by_role("button", name="Pause").click(timeout=20_000)
            assert _until(lambda: httpx.get(api).json()["status"] == "paused")
            controller.get_by_role("button", name="Resume").wait_for(timeout=20_000)
            context.close()
        finally:
            browser.close()
