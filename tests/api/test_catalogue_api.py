"""Health, behaviours, presets and the OpenAPI contract."""

from __future__ import annotations

from app.behaviours import registry
from app.presets import preset_ids
from tests.api.conftest import API


def test_healthz(client):
    r = client.get(f"{API}/healthz")
    assert r.status_code == 200 and r.json()["status"] == "ok" and r.json()["sessions"] == 0
    assert client.get("/healthz").json()["status"] == "ok"


def test_behaviours_list_every_registered_behaviour(client):
    names = [b["name"] for b in client.get(f"{API}/behaviours").json()]
    assert names == list(registry())


def test_behaviour_detail_gives_its_params_schema_from_the_one_params_model(client):
    b = client.get(f"{API}/behaviours/aggregation").json()
    props = b["params_schema"]["properties"]
    assert props["p_leave"]["maximum"] == 1 and props["p_leave"]["minimum"] == 0
    assert b["defaults"]["p_leave"] == 1e-4 and "sound" in b["sensors"] and "ecs_10cm" in b["metrics"]
    r = client.get(f"{API}/behaviours/telepathy")
    assert r.status_code == 404 and "telepathy" in r.json()["detail"]


def test_presets_list_and_detail(client):
    ids = [p["id"] for p in client.get(f"{API}/presets").json()]
    assert ids == preset_ids()
    p = client.get(f"{API}/presets/lab-two-rooms").json()
    assert p["behaviour"] == "random_walk" and p["world"]["barriers"][0]["id"] == "door"
    assert p["params"]["p_turn"] == 0.02  # defaults resolved


def test_preset_ids_cannot_reach_outside_the_presets_folder(client):
    for bad in ("..%2Fpyproject", "%2E%2E%2F%2E%2E%2Fetc%2Fpasswd", "nope", "..", "%2Fetc%2Fpasswd"):
        r = client.get(f"{API}/presets/{bad}")
        assert r.status_code == 404, bad
    for bad in ("%2E%2E", "..pyproject", "Random-Walk", "random-walk%00", "random-walk%0A", "a" * 65, "-x"):
        r = client.get(f"{API}/presets/{bad}")
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["path", "preset_id"], (bad, r.text)


def test_openapi_documents_every_endpoint_with_its_models(client):
    doc = client.get("/openapi.json").json()
    paths = doc["paths"]
    s = f"{API}/sessions/{{session_id}}"
    expected = {
        f"{API}/healthz": {"get"}, f"{API}/behaviours": {"get"}, f"{API}/behaviours/{{name}}": {"get"},
        f"{API}/presets": {"get"}, f"{API}/presets/{{preset_id}}": {"get"},
        f"{API}/sessions": {"get", "post"}, s: {"get", "delete"},
        f"{s}/pause": {"post"}, f"{s}/resume": {"post"}, f"{s}/step": {"post"}, f"{s}/reset": {"post"},
        f"{s}/speed": {"put"}, f"{s}/params": {"patch"}, f"{s}/robots": {"post"},
        f"{s}/robots/{{robot_id}}": {"delete"}, f"{s}/barriers/{{barrier_id}}": {"delete"},
        f"{s}/preset": {"post"}, f"{s}/metrics": {"get"}, f"{s}/metrics.csv": {"get"},
        f"{s}/snapshot": {"get"}, f"{s}/fields/{{name}}": {"get"},
    }
    for path, methods in expected.items():
        assert path in paths, path
        assert methods <= set(paths[path]), path
    for name in ("SessionCreate", "SessionPublic", "RobotsAdd", "SnapshotPublic", "FieldPublic", "MetricsSeries"):
        assert name in doc["components"]["schemas"], name
    ok = paths[f"{API}/sessions"]["post"]["responses"]["201"]["content"]["application/json"]["schema"]
    assert ok["$ref"].endswith("/SessionCreated")
    created = doc["components"]["schemas"]["SessionCreated"]["properties"]
    assert {"token", "control_url", "id", "viewer_url"} <= set(created)
    assert "token" not in doc["components"]["schemas"]["SessionPublic"]["properties"]
