"""NaN and Infinity in request bodies (Python's JSON parser takes them): a clear 422, never a 500,
and never a session broken by a value that got through. Found after the OpenAPI fuzz, which only
sends strict JSON."""

from __future__ import annotations

import pytest

from tests.api.conftest import API, auth, field_of, new_session

JSON = {"Content-Type": "application/json"}


@pytest.mark.parametrize("number", ["NaN", "Infinity", "-Infinity"])
def test_a_non_finite_speed_is_a_422_not_a_500(client, number):
    r = client.post(f"{API}/sessions", content=f'{{"preset": "aggregation-strategy-1", "speed": {number}}}',
                    headers=JSON)
    assert r.status_code == 422, r.text
    assert any(e["loc"][:2] == ["body", "speed"] for e in r.json()["detail"])


@pytest.mark.parametrize("body", ['{"count": 1, "headings": [NaN]}', '{"count": 1, "headings": [Infinity]}',
                                  '{"count": 1, "positions": [[NaN, 0.0]]}'])
def test_a_non_finite_robot_pose_is_refused_and_the_session_keeps_running(client, body):
    sid = new_session(client)["id"]
    r = client.post(f"{API}/sessions/{sid}/robots", content=body, headers={**JSON, **auth(sid)})
    assert field_of(r)[:2] == ["body", "headings" if "headings" in body else "positions"]
    assert client.post(f"{API}/sessions/{sid}/step", json={"n": 3}, headers=auth(sid)).status_code == 200
    assert client.get(f"{API}/sessions/{sid}").json()["status"] == "paused"
