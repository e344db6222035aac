"""The lab as a user meets it: ``swarmlab serve`` in a subprocess on free
ports, driven over HTTP, and its viewer opened in headless Chromium.

The screenshot is kept in ``test-artifacts/viewer.png``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.live.browser import ARTIFACTS, CHROMIUM, CHROMIUM_FLAGS, free_port
from tests.waiting import wait_for

pytestmark = pytest.mark.xdist_group("live-server")  # one server for the module, on one worker

ADMIN = "live-test-admin-token-0123456789"  # the teacher's token: the viewer link with it controls any session


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    api_port, viewer_port = free_port(), free_port()
    env = {**os.environ, "SWARMLAB_MAX_SESSIONS": "4", "SWARMLAB_ADMIN_TOKEN": ADMIN,
           "SWARMLAB_DATA_DIR": str(tmp_path_factory.mktemp("data"))}  # its own store and custom presets
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--api-port", str(api_port), "--viewer-port", str(viewer_port),
         "--preset", "aggregation-strategy-4", "--speed", "20"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{api_port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{base}/api/v1/healthz", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            pytest.fail(f"swarmlab serve exited early:\n{proc.stdout.read() if proc.stdout else ''}")
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail("swarmlab serve did not answer /healthz within 60 s")
    yield base, f"http://127.0.0.1:{viewer_port}"
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("swarmlab serve did not stop within 15 s of SIGTERM")


def test_a_session_is_driven_over_http(server):
    base, _ = server
    api = f"{base}/api/v1"
    with httpx.Client(timeout=30) as c:
        s = c.post(f"{api}/sessions", json={"preset": "lab-two-rooms", "speed": 5}).json()
        sid = s["id"]
        assert c.delete(f"{api}/sessions/{sid}/robots/3").status_code == 401  # changes need the token
        c.headers["Authorization"] = f"Bearer {s['token']}"
        assert c.delete(f"{api}/sessions/{sid}/robots/3").status_code == 200
        assert c.delete(f"{api}/sessions/{sid}/barriers/door").json()["barriers_removed"] == ["door"]
        assert c.patch(f"{api}/sessions/{sid}/params", json={"p_turn": 0.1}).json()["params"]["p_turn"] == 0.1
        time.sleep(1.0)
        info = c.get(f"{api}/sessions/{sid}").json()
        assert info["status"] == "running" and info["step"] > 0 and info["robots_dead"] == 1
        csv_text = c.get(f"{api}/sessions/{sid}/metrics.csv").text
        assert csv_text.splitlines()[0].startswith("step,time_s,robots_alive")
        assert len(csv_text.splitlines()) >= 2
        assert c.get(f"{api}/sessions/{sid}/snapshot").json()["barriers"] == []
        assert c.delete(f"{api}/sessions/{sid}").status_code == 204


def test_the_viewer_shows_the_arena_and_robots_in_chromium(server):
    base, viewer_base = server
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make test` installs Debian's chromium before the tests")
    from PIL import Image
    from playwright.sync_api import sync_playwright

    sessions = httpx.get(f"{base}/api/v1/sessions").json()
    sid = next(s["id"] for s in sessions if s["preset"] == "aggregation-strategy-4")
    assert httpx.get(f"{viewer_base}/viewer/{sid}/").status_code == 200  # the viewer port serves it too
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / "viewer.png"
    console: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.on("console", lambda m: console.append(m.text))
            page.goto(f"{base}/viewer/{sid}/?token={ADMIN}")  # a controlling link: watchers have no buttons
            page.wait_for_selector("canvas", timeout=30_000)
            deadline = time.monotonic() + 30
            while not any(m.startswith("Connected!") for m in console) and time.monotonic() < deadline:
                page.wait_for_timeout(200)
            assert any(m.startswith("Connected!") for m in console), console[-10:]
            page.wait_for_timeout(4000)  # scene replay and a few frames
            page.screenshot(path=str(shot))
            assert "Swarm Lab" in page.content()
            # the panel's controls act on the session, as the API sees it
            api = f"{base}/api/v1/sessions/{sid}"
            page.get_by_role("button", name="Pause").click(timeout=10_000)
            assert wait_for(lambda: httpx.get(api).json()["status"] == "paused")
            box = page.get_by_label("p_leave")
            box.fill("0.5")
            box.press("Enter")
            assert wait_for(lambda: httpx.get(api).json()["params"]["p_leave"] == 0.5)
            page.get_by_role("button", name="Resume").click(timeout=10_000)
            assert wait_for(lambda: httpx.get(api).json()["status"] == "running")
        finally:
            browser.close()
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    scene = img[:, : int(img.shape[1] * 0.7)]  # left of the side panel
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    floor = (r > 190) & (g > 190) & (b > 180) & (abs(r - g) < 20) & (r < 250)
    robots_green = (g > 110) & (g > r + 50) & (g > b + 50)  # strategy 4 robots approach: green LEDs
    assert floor.mean() > 0.05, f"arena floor covers only {floor.mean():.1%} of the view"
    assert robots_green.sum() > 40, f"only {robots_green.sum()} robot-green pixels"
