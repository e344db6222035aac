from __future__ import annotations

import warnings

import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from app.api.app import create_app
from app.settings import Settings
from tests.waiting import wait_for  # noqa: F401  (the API tests import it from here)

API = "/api/v1"


ADMIN = "admin-token-for-the-tests-0123456789"

TOKENS: dict[str, str] = {}
"""Each session's control token by id, as POST /sessions gave it (ids are random: no clash between tests)."""


@pytest.fixture
def settings(tmp_path) -> Settings:
    return Settings(max_sessions=3, max_robots_per_session=60, max_steps_per_call=500, max_speed=100.0,
                    viewer=False, data_dir=tmp_path, admin_token=ADMIN)


@pytest.fixture
def client(settings: Settings):
    with TestClient(create_app(settings)) as c:
        yield c


def new_session(client, preset: str = "aggregation-strategy-1", **body) -> dict:
    """Create a (paused) session; the answer includes its ``token``, also kept for ``auth(id)``."""
    r = client.post(f"{API}/sessions", json={"preset": preset, "running": False, **body})
    assert r.status_code == 201, r.text
    TOKENS[r.json()["id"]] = r.json()["token"]
    return r.json()


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def auth(session_id: str) -> dict[str, str]:
    """The headers that control the session ``session_id`` (created with new_session)."""
    return bearer(TOKENS[session_id])




def field_of(response) -> list:
    """The loc of the first error of a 422 answer."""
    assert response.status_code == 422, response.text
    return response.json()["detail"][0]["loc"]
