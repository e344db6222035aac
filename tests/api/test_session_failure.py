"""A behaviour that raises during a requested step (POST /step, not the background runner, which
tests/api/test_sessions_api.py covers) fails its own session with the error, visible in GET
/sessions/{id} and the list, and every other session keeps stepping."""

from __future__ import annotations

from tests.api.conftest import API, auth, new_session


def test_a_behaviour_raising_in_a_requested_step_fails_only_its_session(client):
    bad = new_session(client)["id"]
    good = new_session(client, "foraging-basic")["id"]

    def explode(*_args, **_kwargs):
        raise RuntimeError("gripper jammed")
    client.app.state.manager.get(bad).sim.behaviour.step = explode

    r = client.post(f"{API}/sessions/{bad}/step", json={"n": 5}, headers=auth(bad))
    assert r.status_code == 409 and "gripper jammed" in r.json()["detail"]
    s = client.get(f"{API}/sessions/{bad}").json()
    assert s["status"] == "failed" and "RuntimeError: gripper jammed" in s["error"] and s["step"] == 0
    listed = {x["id"]: x["status"] for x in client.get(f"{API}/sessions").json()}
    assert listed[bad] == "failed" and listed[good] == "paused"
    assert client.post(f"{API}/sessions/{bad}/step", json={"n": 1}, headers=auth(bad)).status_code == 409  # failed

    r = client.post(f"{API}/sessions/{good}/step", json={"n": 5}, headers=auth(good))
    assert r.status_code == 200 and r.json()["step"] == 5 and r.json()["error"] is None
    assert client.get(f"{API}/sessions/{bad}/snapshot").status_code == 200  # still readable
