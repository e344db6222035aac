"""Who may change what over REST: the token rule on every changing route (no
token 401, another's 403, nothing changes; its own or the admin's 2xx),
public_read, custom presets, preset-id slugs, body size, CORS."""

from __future__ import annotations

import json
import warnings

import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from app.api.app import create_app
from app.settings import Settings
from tests.api.conftest import ADMIN, API, auth, bearer, field_of, new_session, wait_for

# (method, path after /sessions/{id}, body, created running?)
CHANGES = [
    ("patch", "/params", {"p_turn": 0.1}, False),
    ("post", "/pause", None, True),
    ("post", "/resume", None, False),
    ("put", "/speed", {"speed": 7}, False),
    ("post", "/step", {"n": 3}, False),
    ("post", "/reset", None, False),
    ("delete", "/robots/3", None, False),
    ("post", "/robots", {"count": 2}, False),
    ("delete", "/barriers/door", None, False),
    ("post", "/preset", {"preset": "random-walk", "robots": 20}, False),
    ("delete", "", None, False),
]


def state(client, sid: str) -> dict:
    """What a change could alter (the clock only when the session is paused)."""
    s = client.get(f"{API}/sessions/{sid}").json()
    keep = ("preset", "status", "running", "speed", "params", "robots_alive", "robots_dead", "barriers",
            "generation") + (() if s["running"] else ("step",))
    return {**{k: s[k] for k in keep}, "ids": client.get(f"{API}/sessions/{sid}/snapshot").json()["ids"]}


def send(client, method: str, sid: str, path: str, body, headers=None):
    kwargs = {"headers": headers or {}}
    if body is not None:
        kwargs["json"] = body
    return client.request(method.upper(), f"{API}/sessions/{sid}{path}", **kwargs)


@pytest.mark.parametrize("method, path, body, running", CHANGES, ids=[f"{m} {p or '/'}" for m, p, _, _ in CHANGES])
def test_every_change_needs_the_sessions_token_or_the_admins(client, method, path, body, running):
    target = new_session(client, "lab-two-rooms", running=running, speed=1)
    other = new_session(client, "lab-two-rooms")
    sid = target["id"]
    before = state(client, sid)

    r = send(client, method, sid, path, body)
    assert r.status_code == 401, r.text
    assert r.headers["www-authenticate"] == "Bearer" and "Authorization: Bearer" in r.json()["detail"]
    assert state(client, sid) == before
    for wrong in (bearer(other["token"]), bearer(target["token"][:-1]), {"Authorization": f"Basic {target['token']}"}):
        r = send(client, method, sid, path, body, wrong)
        assert r.status_code in (401, 403), (wrong, r.text)
        assert state(client, sid) == before
    assert send(client, method, sid, path, body, bearer(other["token"])).status_code == 403

    r = send(client, method, sid, path, body, auth(sid))
    assert 200 <= r.status_code < 300, r.text
    if path:
        assert state(client, sid) != before
    else:
        assert client.get(f"{API}/sessions/{sid}").status_code == 404

    admin_target = new_session(client, "lab-two-rooms", running=running, speed=1)["id"]
    r = send(client, method, admin_target, path, body, bearer(ADMIN))
    assert 200 <= r.status_code < 300, r.text


def test_unknown_session_is_404_before_the_token_is_asked_for(client):
    assert client.post(f"{API}/sessions/nosuch/pause").status_code == 404


def test_no_token_is_401_even_with_a_bad_body(client):
    sid = new_session(client)["id"]
    assert client.patch(f"{API}/sessions/{sid}/params", json={"p_leave": 7}).status_code == 401
    assert client.put(f"{API}/sessions/{sid}/speed", json={"speed": "fast"}).status_code == 401


def test_the_create_answer_alone_shows_the_token(client):
    s = new_session(client)
    assert len(s["token"]) >= 24 and s["control_url"] == f"/viewer/{s['id']}/?token={s['token']}"
    for answer in (client.get(f"{API}/sessions/{s['id']}").json(), client.get(f"{API}/sessions").json()[0],
                   client.post(f"{API}/sessions/{s['id']}/pause", headers=auth(s["id"])).json()):
        assert "token" not in answer and "control_url" not in answer
        assert s["token"] not in json.dumps(answer)
    assert new_session(client)["token"] != s["token"]


def test_openapi_declares_the_bearer_scheme_and_the_401_403_answers(client):
    doc = client.get("/openapi.json").json()
    assert doc["components"]["securitySchemes"]["ControlToken"] == {
        "type": "http", "scheme": "bearer", "description": doc["components"]["securitySchemes"]["ControlToken"][
            "description"]}
    s = f"{API}/sessions/{{session_id}}"
    changing = [(s, "delete"), (f"{s}/pause", "post"), (f"{s}/resume", "post"), (f"{s}/step", "post"),
                (f"{s}/reset", "post"), (f"{s}/speed", "put"), (f"{s}/params", "patch"), (f"{s}/robots", "post"),
                (f"{s}/robots/{{robot_id}}", "delete"), (f"{s}/barriers/{{barrier_id}}", "delete"),
                (f"{s}/preset", "post"), (f"{API}/sweeps/{{sweep_id}}", "delete"),
                (f"{API}/presets/{{preset_id}}", "delete")]
    for path, method in changing:
        op = doc["paths"][path][method]
        assert op["security"] == [{"ControlToken": []}], (path, method)
        assert {"401", "403", "404"} <= set(op["responses"]), (path, method)
    for path in (s, f"{s}/metrics", f"{s}/snapshot", f"{s}/fields/{{name}}", f"{API}/sweeps/{{sweep_id}}"):
        op = doc["paths"][path]["get"]
        assert op["security"] == [{}, {"ControlToken": []}] and {"401", "403"} <= set(op["responses"]), path
    assert "security" not in doc["paths"][f"{API}/sessions"]["post"]
    assert doc["components"]["schemas"]["SessionCreate"]["properties"]["preset"]["pattern"].startswith("^[a-z0-9]")


# -- public_read false -------------------------------------------------------

@pytest.fixture
def closed(tmp_path):
    settings = Settings(viewer=False, data_dir=tmp_path, admin_token=ADMIN, public_read=False, max_sessions=3)
    with TestClient(create_app(settings)) as c:
        yield c


def test_public_read_false_closes_reading_to_the_token_holders(closed):
    a, b = new_session(closed), new_session(closed)
    r = closed.get(f"{API}/sessions")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert [s["id"] for s in closed.get(f"{API}/sessions", headers=auth(a["id"])).json()] == [a["id"]]
    assert {s["id"] for s in closed.get(f"{API}/sessions", headers=bearer(ADMIN)).json()} == {a["id"], b["id"]}
    assert closed.get(f"{API}/sessions", headers=bearer("x" * 24)).json() == []
    for path in ("", "/metrics", "/metrics.csv", "/snapshot", "/fields", "/fields/robot_density"):
        url = f"{API}/sessions/{a['id']}{path}"
        assert closed.get(url).status_code == 401, path
        assert closed.get(url, headers=auth(b["id"])).status_code == 403, path
        assert closed.get(url, headers=auth(a["id"])).status_code == 200, path
        assert closed.get(url, headers=bearer(ADMIN)).status_code == 200, path
    assert closed.get(f"{API}/sessions/nosuch").status_code == 404
    for open_path in ("/healthz", "/behaviours", "/behaviours/aggregation", "/presets", "/presets/random-walk",
                      "/sweeps/ready"):
        assert closed.get(f"{API}{open_path}").status_code == 200, open_path
    assert closed.get(f"{API}/sweeps").status_code == 401
    assert closed.get(f"{API}/sweeps", headers=bearer(ADMIN)).json() == []


def test_public_read_true_reads_without_a_token(client):
    sid = new_session(client)["id"]
    for path in ("", "/metrics", "/metrics.csv", "/snapshot", "/fields", "/fields/robot_density"):
        assert client.get(f"{API}/sessions/{sid}{path}").status_code == 200, path


# -- preset ids are slugs ----------------------------------------------------

BAD_IDS = ["../pyproject", "../../etc/passwd", "/etc/passwd", "..", "a/b", "a%2Fb", "x\x00", "random-walk\n",
           "Random-Walk", "-x", "a" * 65, "", "c:\\x"]


@pytest.mark.parametrize("bad", BAD_IDS)
def test_a_preset_id_that_is_not_a_slug_is_a_422_naming_the_field(client, bad):
    assert field_of(client.post(f"{API}/sessions", json={"preset": bad})) == ["body", "preset"]
    sid = new_session(client)["id"]
    assert field_of(client.post(f"{API}/sessions/{sid}/preset", json={"preset": bad}, headers=auth(sid))) == [
        "body", "preset"]
    assert field_of(client.post(f"{API}/presets", json={"id": bad, "preset": {}})) == ["body", "id"]
    assert field_of(client.post(f"{API}/sweeps", json={"preset": bad})) == ["body", "preset"]
    assert field_of(client.post(f"{API}/sweeps", json={"sweep": bad})) == ["body", "sweep"]


def test_extends_outside_the_presets_folder_is_refused(client):
    for bad in ("../pyproject", "/etc/passwd", "x\x00"):
        r = client.post(f"{API}/presets", json={"id": "sneaky", "preset": {"extends": bad}})
        assert field_of(r) == ["body", "preset", "extends"], r.text
    assert client.get(f"{API}/presets/sneaky").status_code == 404


# -- custom presets -----------------------------------------------------------

MINE = {"extends": "random-walk", "version": 1, "description": "a faster turner", "params": {"p_turn": 0.1}}


def add_preset(client, preset_id: str = "my-walk", preset: dict | None = None) -> dict:
    r = client.post(f"{API}/presets", json={"id": preset_id, "preset": preset or MINE})
    assert r.status_code == 201, r.text
    return r.json()


def test_a_custom_preset_is_validated_stored_listed_and_runs(client, settings):
    made = add_preset(client)
    assert made["id"] == "my-walk" and made["custom"] and made["params"]["p_turn"] == 0.1 and len(made["token"]) >= 24
    assert made["behaviour"] == "random_walk" and made["world"]["barriers"] == []  # the rest from random-walk
    stored = json.loads((settings.data_dir / "presets" / "my-walk.json").read_text())
    assert stored["preset"]["params"] == {"p_turn": 0.1} and made["token"] not in json.dumps(stored)
    listed = {p["id"]: p["custom"] for p in client.get(f"{API}/presets").json()}
    assert listed["my-walk"] is True and listed["random-walk"] is False
    detail = client.get(f"{API}/presets/my-walk").json()
    assert "token" not in detail and detail["params"]["p_turn"] == 0.1
    s = new_session(client, "my-walk", robots=10)
    assert s["preset"] == "my-walk" and s["params"]["p_turn"] == 0.1
    assert client.post(f"{API}/sessions/{s['id']}/step", json={"n": 20}, headers=auth(s["id"])).json()["step"] == 20
    other = new_session(client)["id"]
    r = client.post(f"{API}/sessions/{other}/preset", json={"preset": "my-walk", "robots": 10}, headers=auth(other))
    assert r.status_code == 200 and r.json()["preset"] == "my-walk"


def test_custom_presets_survive_a_restart(settings):
    with TestClient(create_app(settings)) as c:
        add_preset(c, "kept")
    with TestClient(create_app(settings)) as c:
        assert "kept" in [p["id"] for p in c.get(f"{API}/presets").json()]
        assert c.post(f"{API}/sessions", json={"preset": "kept", "robots": 5}).status_code == 201


@pytest.mark.parametrize("preset, loc", [
    ({**MINE, "colour": "red"}, ["colour"]),
    ({**MINE, "params": {"p_turn": 5}}, ["params", "p_turn"]),
    ({**MINE, "params": {"p_trun": 0.1}}, ["params", "p_trun"]),
    ({**MINE, "world": {"robots": -1}}, ["world", "robots"]),
    ({**MINE, "world": {"robtos": 5}}, ["world", "robtos"]),
    ({**MINE, "steps": 0}, ["steps"]),
    ({**MINE, "extends": "no-such-preset"}, ["extends"]),
    ({**MINE, "id": "another-id"}, ["id"]),
    ({"version": 1, "description": "no behaviour"}, ["behaviour"]),
    ({**MINE, "behaviour": "telepathy"}, []),
    ({**MINE, "world": {"robots": 50}, "events": [{"at_step": 5, "action": "add_robots", "count": 11}]},
     ["events", 0, "count"]),  # 61 robots: above max_robots_per_session=60 of these tests
])
def test_a_bad_custom_preset_is_a_422_naming_the_field_and_is_not_stored(client, settings, preset, loc):
    r = client.post(f"{API}/presets", json={"id": "bad-one", "preset": preset})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:2 + len(loc)] == ["body", "preset", *loc]
    assert client.get(f"{API}/presets/bad-one").status_code == 404
    assert not (settings.data_dir / "presets" / "bad-one.json").exists()


def test_a_custom_preset_may_not_take_a_built_in_id_or_overwrite_another(client):
    r = client.post(f"{API}/presets", json={"id": "random-walk", "preset": MINE})
    assert r.status_code == 409 and "built-in" in r.json()["detail"]
    assert client.get(f"{API}/presets/random-walk").json()["params"]["p_turn"] == 0.02
    add_preset(client)
    r = client.post(f"{API}/presets", json={"id": "my-walk", "preset": {**MINE, "params": {"p_turn": 0.3}}})
    assert r.status_code == 409
    assert client.get(f"{API}/presets/my-walk").json()["params"]["p_turn"] == 0.1


def test_custom_presets_are_bounded_in_size_and_number(tmp_path):
    settings = Settings(viewer=False, data_dir=tmp_path, max_custom_presets=2, max_preset_bytes=2000)
    with TestClient(create_app(settings)) as c:
        r = c.post(f"{API}/presets", json={"id": "big", "preset": {**MINE, "description": "x" * 3000}})
        assert r.status_code == 413 and "max_preset_bytes=2000" in r.json()["detail"]
        add_preset(c, "one")
        add_preset(c, "two")
        r = c.post(f"{API}/presets", json={"id": "three", "preset": MINE})
        assert r.status_code == 429 and "max_custom_presets=2" in r.json()["detail"]
        assert sorted(p.name for p in (tmp_path / "presets").iterdir()) == ["one.json", "two.json"]


def test_deleting_a_custom_preset_needs_its_token_or_the_admins(client):
    mine, theirs = add_preset(client, "mine"), add_preset(client, "theirs")
    r = client.delete(f"{API}/presets/mine")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert client.delete(f"{API}/presets/mine", headers=bearer(theirs["token"])).status_code == 403
    assert client.get(f"{API}/presets/mine").status_code == 200
    assert client.delete(f"{API}/presets/mine", headers=bearer(mine["token"])).status_code == 204
    assert client.get(f"{API}/presets/mine").status_code == 404
    assert client.delete(f"{API}/presets/mine", headers=bearer(mine["token"])).status_code == 404
    assert client.delete(f"{API}/presets/theirs", headers=bearer(ADMIN)).status_code == 204
    r = client.delete(f"{API}/presets/random-walk", headers=bearer(ADMIN))
    assert r.status_code == 403 and "built in" in r.json()["detail"]
    assert client.get(f"{API}/presets/random-walk").status_code == 200
    assert client.delete(f"{API}/presets/%2E%2E", headers=bearer(ADMIN)).status_code == 422
    assert client.delete(f"{API}/presets/..%2Fpyproject", headers=bearer(ADMIN)).status_code == 404


# -- request bodies and CORS ------------------------------------------------------

@pytest.fixture
def small(tmp_path):
    with TestClient(create_app(Settings(viewer=False, data_dir=tmp_path, max_body_bytes=2048))) as c:
        yield c


def test_a_body_above_max_body_bytes_is_413_by_its_length(small):
    body = json.dumps({"preset": "random-walk", "params": {}, "pad": "x" * 3000})
    r = small.post(f"{API}/sessions", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "max_body_bytes=2048" in r.json()["detail"]
    assert small.get(f"{API}/sessions").json() == []


def test_a_chunked_body_is_counted_and_stopped_at_the_limit(small):
    def chunks(n: int):
        yield b'{"preset": "random-walk", "robots": 3'
        for _ in range(n):
            yield b" " * 500
        yield b"}"

    r = small.post(f"{API}/sessions", content=chunks(10), headers={"content-type": "application/json"})
    assert "content-length" not in {k.lower() for k in r.request.headers}
    assert r.status_code == 413 and "max_body_bytes=2048" in r.json()["detail"]
    assert small.get(f"{API}/sessions").json() == []
    r = small.post(f"{API}/sessions", content=chunks(2), headers={"content-type": "application/json"})
    assert r.status_code == 201, r.text  # a chunked body within the limit goes through whole


def test_the_body_limit_lets_websockets_through():
    from starlette.applications import Starlette
    from starlette.routing import WebSocketRoute

    from app.api.limits import BodyLimit

    async def echo(ws):
        await ws.accept()
        await ws.send_text(await ws.receive_text())
        await ws.close()

    app = BodyLimit(Starlette(routes=[WebSocketRoute("/ws", echo)]), max_bytes=1024)
    with TestClient(app) as c, c.websocket_connect("/ws") as ws:
        ws.send_text("y" * 5000)  # websocket frames are not request bodies
        assert ws.receive_text() == "y" * 5000


PREFLIGHT = {"Origin": "http://class.example", "Access-Control-Request-Method": "POST",
             "Access-Control-Request-Headers": "authorization,content-type"}


def test_cors_is_closed_by_default(client):
    r = client.options(f"{API}/sessions", headers=PREFLIGHT)
    assert "access-control-allow-origin" not in r.headers
    r = client.get(f"{API}/healthz", headers={"Origin": "http://class.example"})
    assert "access-control-allow-origin" not in r.headers


def test_cors_allows_the_configured_origins_only(tmp_path):
    settings = Settings(viewer=False, data_dir=tmp_path, cors_origins=["http://class.example"])
    with TestClient(create_app(settings)) as c:
        r = c.options(f"{API}/sessions", headers=PREFLIGHT)
        assert r.status_code == 200 and r.headers["access-control-allow-origin"] == "http://class.example"
        assert "authorization" in r.headers["access-control-allow-headers"].lower()
        r = c.get(f"{API}/healthz", headers={"Origin": "http://class.example"})
        assert r.headers["access-control-allow-origin"] == "http://class.example"
        r = c.options(f"{API}/sessions", headers={**PREFLIGHT, "Origin": "http://elsewhere.example"})
        assert "access-control-allow-origin" not in r.headers


# -- sweeps --------------------------------------------------------------------

@pytest.fixture
def sweeping(tmp_path):
    settings = Settings(viewer=False, data_dir=tmp_path, admin_token=ADMIN, sweep_workers=1, max_sweeps_running=2,
                        max_robots_per_session=60)
    with TestClient(create_app(settings)) as c:
        yield c


def _until(client, url: str, done, timeout: float = 60) -> dict:
    assert wait_for(lambda: done(client.get(url).json()), timeout), client.get(url).json()
    return client.get(url).json()


@pytest.mark.xdist_group("sweeps")
def test_cancelling_a_sweep_needs_its_token_or_the_admins(sweeping):
    long = {"preset": "random-walk", "grid": {"robots": [10]}, "seeds": 40, "steps": 3000}
    a, b = sweeping.post(f"{API}/sweeps", json=long).json(), sweeping.post(f"{API}/sweeps", json=long).json()
    assert len(a["token"]) >= 24 and a["token"] != b["token"]
    assert "token" not in sweeping.get(f"{API}/sweeps/{a['id']}").json()
    assert all("token" not in s for s in sweeping.get(f"{API}/sweeps").json())
    r = sweeping.delete(f"{API}/sweeps/{a['id']}")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert sweeping.delete(f"{API}/sweeps/{a['id']}", headers=bearer(b["token"])).status_code == 403
    assert sweeping.get(f"{API}/sweeps/{a['id']}").json()["state"] == "running"
    assert sweeping.delete(f"{API}/sweeps/{a['id']}", headers=bearer(a["token"])).status_code == 204
    assert sweeping.delete(f"{API}/sweeps/{b['id']}", headers=bearer(ADMIN)).status_code == 204
    assert {s["state"] for s in sweeping.get(f"{API}/sweeps").json()} == {"cancelled"}
    assert sweeping.delete(f"{API}/sweeps/nosuch").status_code == 404


@pytest.mark.xdist_group("sweeps")
def test_a_sweep_of_a_custom_preset_runs_it_even_after_the_preset_is_deleted(sweeping, tmp_path):
    made = add_preset(sweeping, "quick-walk", {**MINE, "steps": 40, "world": {"robots": 6}})
    r = sweeping.post(f"{API}/sweeps", json={"preset": "quick-walk", "grid": {"p_turn": [0.05, 0.5]}, "seeds": 1})
    assert r.status_code == 202, r.text
    assert sweeping.delete(f"{API}/presets/quick-walk", headers=bearer(made["token"])).status_code == 204
    info = _until(sweeping, f"{API}/sweeps/{r.json()['id']}", lambda s: s["state"] != "running")
    assert info["state"] == "done" and info["runs_done"] == 2 and info["steps"] == 40, info
    table = sweeping.get(f"{API}/sweeps/{info['id']}/results.csv").text.splitlines()
    assert len(table) == 3 and table[1].split(",")[table[0].split(",").index("robots_alive")] == "6.0"


@pytest.mark.xdist_group("sweeps")
def test_a_sweep_token_survives_a_restart_and_reading_follows_public_read(tmp_path):
    settings = Settings(viewer=False, data_dir=tmp_path, admin_token=ADMIN, sweep_workers=1, public_read=False)
    with TestClient(create_app(settings)) as c:
        made = c.post(f"{API}/sweeps", json={"preset": "random-walk", "steps": 10, "grid": {"robots": [5]}}).json()
        url = f"{API}/sweeps/{made['id']}"
        assert c.get(url).status_code == 401
        assert wait_for(lambda: c.get(url, headers=bearer(ADMIN)).json()["state"] == "done", 60)
    with TestClient(create_app(settings)) as c:  # a new server on the same store
        assert c.get(url).status_code == 401 and c.get(url, headers=bearer("y" * 24)).status_code == 403
        assert c.get(url, headers=bearer(made["token"])).json()["runs_done"] == 1
        assert c.get(f"{url}/results.csv").status_code == 401
        assert c.get(f"{url}/results.csv", headers=bearer(made["token"])).status_code == 200
        assert [s["id"] for s in c.get(f"{API}/sweeps", headers=bearer(made["token"])).json()] == [made["id"]]
        assert c.get(f"{API}/sweeps", headers=bearer("y" * 24)).json() == []
        assert c.delete(url).status_code == 401
        assert c.delete(url, headers=bearer("y" * 24)).status_code == 403
        r = c.delete(url, headers=bearer(made["token"]))
        assert r.status_code == 409 and "not running" in r.json()["detail"]  # allowed; the sweep is done


def test_a_stored_custom_preset_that_no_longer_loads_is_left_out_of_the_list(client, settings):
    add_preset(client, "stale")
    path = settings.data_dir / "presets" / "stale.json"
    record = json.loads(path.read_text())
    record["preset"]["params"] = {"no_longer_a_param": 1}
    path.write_text(json.dumps(record))
    ids = [p["id"] for p in client.get(f"{API}/presets").json()]
    assert "stale" not in ids and "random-walk" in ids
    r = client.post(f"{API}/sessions", json={"preset": "stale"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "preset"]
