"""Every session endpoint over FastAPI's TestClient, with the bad inputs."""

from __future__ import annotations

import csv
import io

from tests.api.conftest import API, auth, field_of, new_session, wait_for


def test_create_session_answers_with_its_state(client):
    s = new_session(client, seed=7)
    assert s["preset"] == "aggregation-strategy-1" and s["seed"] == 7
    assert s["status"] == "paused" and s["step"] == 0 and s["robots_alive"] == 20 and s["robots_dead"] == 0
    assert s["viewer_url"] == f"/viewer/{s['id']}/"
    assert client.get(f"{API}/sessions/{s['id']}").json()["id"] == s["id"]
    assert [x["id"] for x in client.get(f"{API}/sessions").json()] == [s["id"]]


def test_create_session_rejects_unknown_preset_with_404(client):
    r = client.post(f"{API}/sessions", json={"preset": "no-such-preset"})
    assert r.status_code == 404 and "no-such-preset" in r.json()["detail"]


def test_create_session_rejects_bad_and_unknown_params_naming_the_field(client):
    assert field_of(client.post(f"{API}/sessions", json={"preset": "aggregation-strategy-1",
                                                          "params": {"p_leave": 3}})) == ["body", "params", "p_leave"]
    assert field_of(client.post(f"{API}/sessions", json={"preset": "aggregation-strategy-1",
                                                          "params": {"p_lave": 0.1}})) == ["body", "params", "p_lave"]
    assert field_of(client.post(f"{API}/sessions", json={"preset": "aggregation-strategy-1", "seed": -1})) == [
        "body", "seed"]
    assert field_of(client.post(f"{API}/sessions", json={"preset": "aggregation-strategy-1", "colour": 1})) == [
        "body", "colour"]
    assert client.get(f"{API}/sessions").json() == []


def test_create_session_refuses_more_robots_than_the_limit(client):
    r = client.post(f"{API}/sessions", json={"preset": "aggregation-strategy-1", "robots": 61})
    assert field_of(r) == ["body", "robots"] and "max_robots_per_session=60" in r.json()["detail"][0]["msg"]


def test_sessions_are_limited_in_number_with_429_naming_the_limit(client, settings):
    for _ in range(settings.max_sessions):
        new_session(client)
    r = client.post(f"{API}/sessions", json={"preset": "aggregation-strategy-1"})
    assert r.status_code == 429 and "max_sessions=3" in r.json()["detail"]


def test_unknown_session_is_404_with_its_id_on_every_route(client):
    for method, path in [("get", ""), ("delete", ""), ("post", "/pause"), ("post", "/resume"), ("post", "/reset"),
                         ("get", "/metrics"), ("get", "/metrics.csv"), ("get", "/snapshot"),
                         ("get", "/fields/robot_density"), ("delete", "/robots/0"), ("delete", "/barriers/door")]:
        r = getattr(client, method)(f"{API}/sessions/nosuch{path}")
        assert r.status_code == 404 and "nosuch" in r.json()["detail"], (method, path, r.text)
    assert client.post(f"{API}/sessions/nosuch/step", json={"n": 1}).status_code == 404
    assert client.put(f"{API}/sessions/nosuch/speed", json={"speed": 2}).status_code == 404
    assert client.patch(f"{API}/sessions/nosuch/params", json={"p_leave": 0.1}).status_code == 404


def test_step_runs_exactly_n_steps_while_paused_and_respects_the_limit(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    assert client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 25}).json()["step"] == 25
    assert client.post(f"{API}/sessions/{sid}/step", headers=h).json()["step"] == 26
    r = client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 501})
    assert field_of(r) == ["body", "n"] and "max_steps_per_call=500" in r.json()["detail"][0]["msg"]
    assert field_of(client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 0})) == ["body", "n"]
    assert client.get(f"{API}/sessions/{sid}").json()["step"] == 26


def test_pause_stops_the_clock_and_resume_restarts_it(client):
    sid = new_session(client, speed="max")["id"]
    h = auth(sid)
    client.post(f"{API}/sessions/{sid}/resume", headers=h)
    assert wait_for(lambda: client.get(f"{API}/sessions/{sid}").json()["step"] > 20)
    paused = client.post(f"{API}/sessions/{sid}/pause", headers=h).json()
    assert paused["status"] == "paused" and not paused["running"]
    step = paused["step"]
    assert not wait_for(lambda: client.get(f"{API}/sessions/{sid}").json()["step"] != step, timeout=0.5)
    client.post(f"{API}/sessions/{sid}/resume", headers=h)
    assert wait_for(lambda: client.get(f"{API}/sessions/{sid}").json()["step"] > step)


def test_speed_accepts_a_factor_or_max_and_refuses_beyond_the_limit(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    assert client.put(f"{API}/sessions/{sid}/speed", headers=h, json={"speed": 4}).json()["speed"] == 4
    assert client.put(f"{API}/sessions/{sid}/speed", headers=h, json={"speed": "max"}).json()["speed"] == "max"
    r = client.put(f"{API}/sessions/{sid}/speed", headers=h, json={"speed": 101})
    assert field_of(r) == ["body", "speed"] and "max_speed" in r.json()["detail"][0]["msg"]
    assert field_of(client.put(f"{API}/sessions/{sid}/speed", headers=h, json={"speed": 0}))[:2] == ["body", "speed"]
    fast = client.put(f"{API}/sessions/{sid}/speed", headers=h, json={"speed": "fast"})
    assert field_of(fast)[:2] == ["body", "speed"]


def test_patch_params_changes_the_run_live_without_resetting_it(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 30})
    s = client.patch(f"{API}/sessions/{sid}/params", headers=h, json={"p_leave": 0.25}).json()
    assert s["params"]["p_leave"] == 0.25 and s["step"] == 30
    assert client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 5}).json()["step"] == 35


def test_patch_session_rejects_unknown_param(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    r = client.patch(f"{API}/sessions/{sid}/params", headers=h, json={"p_leeve": 0.2})
    assert field_of(r) == ["body", "params", "p_leeve"]
    r = client.patch(f"{API}/sessions/{sid}/params", headers=h, json={"p_leave": -0.5, "p_return": 0.5})
    assert field_of(r) == ["body", "params", "p_leave"]
    params = client.get(f"{API}/sessions/{sid}").json()["params"]
    assert params["p_leave"] == 1e-4 and params["p_return"] == 1e-3  # nothing of a refused patch is applied


def test_add_robots_at_random_or_at_positions(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    r = client.post(f"{API}/sessions/{sid}/robots", headers=h, json={"count": 3})
    assert r.status_code == 201 and r.json()["ids"] == [20, 21, 22]
    r = client.post(f"{API}/sessions/{sid}/robots", headers=h, json={"count": 1, "positions": [[0.9, -0.9]]})
    assert r.json()["ids"] == [23]
    snap = client.get(f"{API}/sessions/{sid}/snapshot").json()
    k = snap["ids"].index(23)
    assert (snap["x"][k], snap["y"][k]) == (0.9, -0.9)
    assert client.get(f"{API}/sessions/{sid}").json()["robots_alive"] == 24


def test_add_robots_refuses_bad_positions_and_the_robot_limit(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    r = client.post(f"{API}/sessions/{sid}/robots", headers=h, json={"count": 1, "positions": [[5.0, 0.0]]})
    assert field_of(r) == ["body", "positions"]
    r = client.post(f"{API}/sessions/{sid}/robots", headers=h, json={"count": 2, "positions": [[0.0, 0.0]]})
    assert field_of(r) == ["body", "positions"]
    r = client.post(f"{API}/sessions/{sid}/robots", headers=h, json={"count": 41})
    assert field_of(r) == ["body", "count"] and "max_robots_per_session=60" in r.json()["detail"][0]["msg"]
    assert field_of(client.post(f"{API}/sessions/{sid}/robots", headers=h, json={"count": 0})) == ["body", "count"]
    assert client.get(f"{API}/sessions/{sid}").json()["robots_alive"] == 20


def test_kill_powers_a_robot_down_and_remove_takes_it_out(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    assert client.delete(f"{API}/sessions/{sid}/robots/4", headers=h).json() == {"robot_id": 4, "removed": False}
    s = client.get(f"{API}/sessions/{sid}").json()
    assert (s["robots_alive"], s["robots_dead"]) == (19, 1)
    snap = client.get(f"{API}/sessions/{sid}/snapshot").json()
    assert snap["alive"][snap["ids"].index(4)] is False
    assert client.delete(f"{API}/sessions/{sid}/robots/5?remove=true", headers=h).json()["removed"] is True
    snap = client.get(f"{API}/sessions/{sid}/snapshot").json()
    assert 5 not in snap["ids"] and len(snap["ids"]) == 19
    r = client.delete(f"{API}/sessions/{sid}/robots/5", headers=h)
    assert r.status_code == 404 and "robot 5" in r.json()["detail"]
    assert client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 20}).json()["step"] == 20  # the run goes on


def test_remove_barrier_once_then_409_and_unknown_404(client):
    s = new_session(client, "lab-two-rooms")
    assert s["barriers"] == ["door"]
    r = client.delete(f"{API}/sessions/{s['id']}/barriers/door", headers=auth(s['id']))
    assert r.status_code == 200 and r.json()["barriers"] == [] and r.json()["barriers_removed"] == ["door"]
    r = client.delete(f"{API}/sessions/{s['id']}/barriers/door", headers=auth(s['id']))
    assert r.status_code == 409 and "already removed" in r.json()["detail"]
    r = client.delete(f"{API}/sessions/{s['id']}/barriers/window", headers=auth(s['id']))
    assert r.status_code == 404 and "window" in r.json()["detail"]


def test_reset_returns_to_step_zero_and_replays_the_same_run(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 300})
    first = client.get(f"{API}/sessions/{sid}/metrics.csv").text
    client.patch(f"{API}/sessions/{sid}/params", headers=h, json={"p_leave": 0.5})
    s = client.post(f"{API}/sessions/{sid}/reset", headers=h).json()
    assert s["step"] == 0 and s["params"]["p_leave"] == 1e-4 and s["generation"] == 1
    client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 300})
    assert client.get(f"{API}/sessions/{sid}/metrics.csv").text == first


def test_load_preset_replaces_the_run_and_keeps_the_session(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    s = client.post(f"{API}/sessions/{sid}/preset", headers=h, json={"preset": "lab-two-rooms", "seed": 3}).json()
    assert (s["id"], s["preset"], s["behaviour"], s["seed"], s["step"]) == (sid, "lab-two-rooms", "random_walk", 3, 0)
    assert s["robots_alive"] == 30 and s["barriers"] == ["door"]
    r = client.post(f"{API}/sessions/{sid}/preset", headers=h, json={"preset": "nope"})
    assert r.status_code == 404
    r = client.post(f"{API}/sessions/{sid}/preset", headers=h,
                    json={"preset": "lab-two-rooms", "params": {"p_leave": 0.1}})
    assert field_of(r) == ["body", "params", "p_leave"]
    assert client.get(f"{API}/sessions/{sid}").json()["preset"] == "lab-two-rooms"


def test_metrics_json_and_csv_download_agree(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    for _ in range(2):
        client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 500})  # the preset samples every 500 steps
    m = client.get(f"{API}/sessions/{sid}/metrics").json()
    assert "ecs_10cm" in m["names"] and "robots_alive" in m["names"]
    assert m["series"]["step"] == [0, 500, 1000] and m["series"]["time_s"] == [0.0, 50.0, 100.0]
    assert all(len(v) == 3 for v in m["series"].values())
    r = client.get(f"{API}/sessions/{sid}/metrics.csv")
    assert r.headers["content-type"].startswith("text/csv")
    disposition = r.headers["content-disposition"]
    assert disposition.startswith('attachment; filename="aggregation-strategy-1_seed1_step1000_')
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0][:2] == ["step", "time_s"] and rows[0][2:] == m["names"]
    assert [int(row[0]) for row in rows[1:]] == m["series"]["step"]


def test_snapshot_and_fields(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 50})
    snap = client.get(f"{API}/sessions/{sid}/snapshot").json()
    assert snap["step"] == 50 and len(snap["ids"]) == len(snap["x"]) == len(snap["led"]) == 20
    assert all(abs(x) < 1.0 for x in snap["x"]) and snap["state"] is not None
    assert client.get(f"{API}/sessions/{sid}/fields").json() == ["robot_density"]
    f = client.get(f"{API}/sessions/{sid}/fields/robot_density").json()
    assert (f["nx"], f["ny"]) == (40, 40) and f["extent"] == [-1.0, 1.0, -1.0, 1.0]
    assert abs(sum(map(sum, f["values"])) - 1.0) < 1e-9
    r = client.get(f"{API}/sessions/{sid}/fields/pheromone")
    assert r.status_code == 404 and "robot_density" in r.json()["detail"]


def test_delete_session_then_it_is_gone(client):
    sid = new_session(client)["id"]
    h = auth(sid)
    assert client.delete(f"{API}/sessions/{sid}", headers=h).status_code == 204
    assert client.get(f"{API}/sessions/{sid}").status_code == 404
    assert client.delete(f"{API}/sessions/{sid}", headers=h).status_code == 404


def test_a_failing_behaviour_fails_its_session_and_the_others_keep_running(client):
    bad = new_session(client, speed="max")["id"]
    good = new_session(client, speed="max")["id"]
    session = client.app.state.manager.get(bad)

    def explode(*_args, **_kwargs):
        raise RuntimeError("sensor on fire")
    session.sim.behaviour.step = explode
    client.post(f"{API}/sessions/{bad}/resume", headers=auth(bad))
    client.post(f"{API}/sessions/{good}/resume", headers=auth(good))
    assert wait_for(lambda: client.get(f"{API}/sessions/{bad}").json()["status"] == "failed")
    s = client.get(f"{API}/sessions/{bad}").json()
    assert "sensor on fire" in s["error"] and not s["running"]
    assert client.post(f"{API}/sessions/{bad}/resume", headers=auth(bad)).status_code == 409
    step = client.get(f"{API}/sessions/{good}").json()["step"]
    assert wait_for(lambda: client.get(f"{API}/sessions/{good}").json()["step"] > step)
    reset = client.post(f"{API}/sessions/{bad}/reset", headers=auth(bad))
    assert reset.json()["status"] == "paused"  # a fresh run clears the failure


def test_snapshot_lists_every_puck_with_its_type_puck_sets_included(client):
    sid = new_session(client, "deneubourg-sorting")["id"]
    h = auth(sid)
    client.post(f"{API}/sessions/{sid}/step", headers=h, json={"n": 5})
    objects = client.get(f"{API}/sessions/{sid}/snapshot").json()["objects"]
    assert len(objects) == 60 and {o["kind"] for o in objects} == {"puck"}
    assert sorted({o["colour"] for o in objects}) == [0, 1]
    assert sum(o["colour"] == 1 for o in objects) == 30
